"""Tests of sharpfront.sweep: grids, seeds, executors (pool, Dask), failures, crashes, resume."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from sharpfront import Params
from sharpfront.sweep import (
    SweepResult,
    _figures_from_run,
    expand_grid,
    load_sweep,
    relax_single_cluster,
    sweep,
    task_key,
    task_seed,
)

TESTS_DIR = str(Path(__file__).resolve().parent)
if TESTS_DIR not in sys.path:  # worker processes import the task module by name
    sys.path.insert(0, TESTS_DIR)

import sweep_tasks  # noqa: E402

P0 = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)
RUN_COLUMNS = {"wall_time", "cpu_time", "host", "pid", "started", "finished", "attempts"}


def strip_run_columns(table):
    """Rows without the columns that legitimately differ between executions."""
    return [{k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in table]


# ----------------------------------------------------------------------------- grid, keys, seeds
def test_expand_grid_product_order_and_lists():
    pts = expand_grid({"L": [100, 200], "eps": np.array([0.3, 0.4])})
    assert pts == [
        {"L": 100, "eps": 0.3},
        {"L": 100, "eps": 0.4},
        {"L": 200, "eps": 0.3},
        {"L": 200, "eps": 0.4},
    ]
    assert all(type(p["eps"]) is float for p in pts)
    assert expand_grid([{"a": 1}, {"a": 2, "b": "x"}]) == [{"a": 1}, {"a": 2, "b": "x"}]
    assert expand_grid(None) == [{}]


@pytest.mark.parametrize(
    "grid, exc, word",
    [
        ({"L": 100}, TypeError, "L"),
        ({"L": "abc"}, TypeError, "L"),
        ({"L": []}, ValueError, "L"),
        ({"L": [1.0, math.nan]}, ValueError, "finite"),
        ([{"a": 1}, {"a": 1}], ValueError, "twice"),
        ([], ValueError, "empty"),
        (42, TypeError, "grid"),
        ({"L": [object()]}, TypeError, "L"),
    ],
)
def test_expand_grid_bad_input(grid, exc, word):
    with pytest.raises(exc, match=word):
        expand_grid(grid)


def test_task_seed_is_deterministic_and_independent_per_point():
    a = task_seed(7, {"L": 100.0}, 0)
    assert a == task_seed(7, {"L": 100.0}, 0)
    assert 0 <= a < 2**63
    others = {
        task_seed(7, {"L": 100.0}, 1),
        task_seed(7, {"L": 200.0}, 0),
        task_seed(8, {"L": 100.0}, 0),
    }
    assert a not in others and len(others) == 3
    # common random numbers: the seed is that of SeedSequence(base).spawn(n)[j]
    child = np.random.SeedSequence(7).spawn(3)[2]
    expected = int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert task_seed(7, {"L": 100.0}, 2, common=True) == expected
    assert task_seed(7, {"L": 200.0}, 2, common=True) == expected
    with pytest.raises(ValueError, match="base_seed"):
        task_seed(-1, {}, 0)
    with pytest.raises(ValueError, match="seed_index"):
        task_seed(0, {}, -1)


def test_task_key_stable_unique_and_file_safe():
    k = task_key({"L": 100.0, "name": "a b/c"}, 1)
    assert k == task_key({"L": 100.0, "name": "a b/c"}, 1)
    assert k != task_key({"L": 100.0, "name": "a b/c"}, 0)
    assert k.startswith("L=100_name=a_b_c_s1-")
    assert "/" not in k and " " not in k
    long = task_key({"x" * 200: 1}, 0)
    assert len(long) < 70


# ----------------------------------------------------------------------------- serial runs
def test_relaxation_sweep_matches_cubic_equilibrium(tmp_path):
    """The demo task integrates dR/dt; its end state must be the cubic's stable root."""
    res = sweep(
        relax_single_cluster,
        grid={"L": [100.0, 200.0, 400.0]},
        params=P0,
        seeds=2,
        out_dir=tmp_path / "s",
        executor="serial",
    )
    assert isinstance(res, SweepResult) and res.complete and res.n_tasks == 6
    for row in res.table:
        p = P0.replace(L=row["L"])
        r_u, r_s = p.equilibrium_radii()
        assert row["status"] == "ok" and row["fate"] == "stable"
        assert row["R0"] != pytest.approx(r_s, rel=1e-3)  # really started off equilibrium
        assert row["R_final"] == pytest.approx(r_s, rel=1e-8)
        assert row["ng_final"] == pytest.approx(p.eps - math.pi * r_s**2 / p.L**2, rel=1e-8)
        assert row["R_final"] > row["r_min"]
        series = np.load(tmp_path / "s" / "tasks" / row["key"] / "series.npz")
        assert series["R"][0] == pytest.approx(row["R0"], rel=1e-12)
    # the two seeds of one L start from different radii
    r0 = res.column("R0", L=100.0)
    assert r0.shape == (2,) and r0[0] != r0[1]


def test_relaxation_below_unstable_radius_vanishes(tmp_path):
    r_u = P0.equilibrium_radii()[0]
    res = sweep(
        relax_single_cluster,
        grid={"r0": [0.9 * r_u, 1.1 * r_u]},
        params=P0,
        out_dir=tmp_path,
        executor="serial",
    )
    small, large = res.table
    assert small["fate"] == "vanished" and small["R_final"] == 0.0
    # independent reference: t_v = int_0^S0 dS / (2 - 2 mu (Delta - pi S / L^2) sqrt(S))
    from scipy.integrate import quad

    mu, d, L2 = P0.mu, P0.supersaturation, P0.L**2
    s0 = small["R0"] ** 2
    t_ref, _ = quad(lambda s: 1.0 / (2.0 - 2.0 * mu * (d - np.pi * s / L2) * np.sqrt(s)), 0, s0,
                    epsabs=0, epsrel=1e-12, limit=200)  # fmt: skip
    assert small["t_vanish"] == pytest.approx(t_ref, rel=1e-6)
    assert small["t_vanish"] > s0 / 2  # slower than bare curvature flow: the gas feeds it
    assert large["fate"] == "stable"
    assert large["R_final"] == pytest.approx(P0.equilibrium_radii()[1], rel=1e-8)


def test_tables_on_disk_round_trip(tmp_path):
    res = sweep(
        sweep_tasks.noisy_mean,
        grid={"L": [1.0, 2.0]},
        params=P0,
        seeds=3,
        out_dir=tmp_path,
        executor="serial",
    )
    on_disk = json.loads((tmp_path / "results.json").read_text())
    assert on_disk == res.table
    with open(tmp_path / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["key"] for r in rows] == [r["key"] for r in res.table]
    assert [float(r["mean"]) for r in rows] == [r["mean"] for r in res.table]  # repr round-trips
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["definition"]["func"] == "sweep_tasks:noisy_mean"
    assert [t["seed"] for t in manifest["tasks"]] == [r["seed"] for r in res.table]
    loaded = load_sweep(tmp_path)
    assert loaded.table == res.table and loaded.complete
    # figures are the task's own numbers, recomputable from the recorded seed
    row = res.table[4]
    x = np.random.default_rng(row["seed"]).standard_normal(200) * row["L"]
    assert row["mean"] == float(x.mean())
    assert np.array_equal(np.load(tmp_path / "tasks" / row["key"] / "samples.npy"), x)
    out = res.to_csv(tmp_path / "copy.csv")
    assert out.read_text() == (tmp_path / "results.csv").read_text()


def test_dict_base_with_dotted_keys_and_kwargs(tmp_path):
    base = {"params": {"L": 50.0, "eps": 0.3}, "run": {"t_end": 1.0}}
    res = sweep(
        sweep_tasks.echo,
        grid={"params.L": [60.0, 70.0], "run.t_end": [2.0]},
        params=base,
        kwargs={"flag": True},
        seeds=[11, 12],
        out_dir=tmp_path,
        executor="serial",
    )
    assert [r["seed"] for r in res.table] == [11, 12, 11, 12]
    first = res.table[0]
    assert first["arg"] == {"params": {"L": 60.0, "eps": 0.3}, "run": {"t_end": 2.0}}
    assert first["kwargs"] == {"flag": True}
    assert first["out_name"] == first["key"]
    assert base["params"]["L"] == 50.0  # the base is not modified


def test_params_base_routes_other_names_to_kwargs(tmp_path):
    res = sweep(
        sweep_tasks.echo,
        grid={"eps": [0.25], "level": [3]},
        params=P0,
        kwargs={"level": 1, "other": "x"},
        out_dir=tmp_path,
        executor="serial",
    )
    (row,) = res.table
    assert row["arg"]["params"]["eps"] == 0.25 and row["arg"]["params"]["L"] == 100.0
    assert row["kwargs"] == {"level": 3, "other": "x"}


def test_wrong_return_type_is_a_recorded_failure(tmp_path):
    res = sweep(sweep_tasks.not_a_dict, out_dir=tmp_path, executor="serial")
    (row,) = res.table
    assert row["status"] == "failed" and "must return a dict" in row["error"]
    rec = json.loads((tmp_path / "tasks" / row["key"] / "record.json").read_text())
    assert "Traceback" in rec["traceback"]


def test_non_finite_figures_are_kept(tmp_path):
    res = sweep(sweep_tasks.non_finite, out_dir=tmp_path, executor="serial")
    (row,) = res.table
    assert row["status"] == "ok" and math.isnan(row["fit"]) and row["t_blowup"] == math.inf
    (back,) = json.loads((tmp_path / "results.json").read_text())
    assert math.isnan(back["fit"]) and back["t_blowup"] == math.inf
    with open(tmp_path / "results.csv", newline="") as fh:
        (csv_row,) = list(csv.DictReader(fh))
    assert math.isnan(float(csv_row["fit"])) and float(csv_row["t_blowup"]) == math.inf


def test_bad_arguments_raise(tmp_path):
    with pytest.raises(TypeError, match="top-level"):
        sweep(lambda p, s, o: {}, out_dir=tmp_path)
    with pytest.raises(ValueError, match="seeds"):
        sweep(sweep_tasks.echo, seeds=0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="seeds"):
        sweep(sweep_tasks.echo, seeds=[1, 1], out_dir=tmp_path)
    with pytest.raises(ValueError, match="workers"):
        sweep(sweep_tasks.echo, workers=0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="workers"):
        sweep(sweep_tasks.echo, workers=2, executor="serial", out_dir=tmp_path)
    with pytest.raises(TypeError, match="executor"):
        sweep(sweep_tasks.echo, executor=3.0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="invalid parameters"):
        sweep(sweep_tasks.echo, grid={"eps": [0.3, 0.01]}, params=P0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="base_seed"):
        sweep(sweep_tasks.echo, base_seed=-3, out_dir=tmp_path)
    with pytest.raises(TypeError, match="params"):
        sweep(sweep_tasks.echo, params=[1, 2], out_dir=tmp_path)
    with pytest.raises(ValueError, match="module:function"):
        sweep("no_colon_here", out_dir=tmp_path)
    with pytest.raises(TypeError, match="kwargs"):
        sweep(sweep_tasks.echo, kwargs={"x": object()}, out_dir=tmp_path)
    assert not (tmp_path / "manifest.json").exists()  # nothing written on bad input


def test_package_level_sweep_stays_callable(tmp_path):
    """``sharpfront.sweep(...)`` works on every access, although importing the submodule binds
    the package attribute to the module."""
    import sharpfront
    import sharpfront.sweep as mod

    assert callable(sharpfront.sweep) and callable(mod)
    res = sharpfront.sweep(sweep_tasks.echo, out_dir=tmp_path, executor="serial")
    assert isinstance(res, SweepResult) and res.complete


def test_string_func_reference(tmp_path):
    res = sweep("sweep_tasks:echo", out_dir=tmp_path, executor="serial", seeds=1)
    assert res.complete and res.manifest["definition"]["func"] == "sweep_tasks:echo"


# ----------------------------------------------------------------------------- resume
def test_failure_is_recorded_and_resume_reruns_only_it(tmp_path):
    fail = tmp_path / "FAIL"
    fail.touch()
    kw = {"fail_file": str(fail), "bad_L": 2.0}
    spec = dict(grid={"L": [1.0, 2.0, 3.0]}, params=P0, seeds=2, kwargs=kw, workers=2)
    res = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "s", **spec)
    assert res.n_run == 6 and res.n_ok == 4 and res.n_failed == 2
    bad = res.failed
    assert {r["L"] for r in bad} == {2.0}
    assert all("planned failure at L = 2.0" in r["error"] for r in bad)
    good_before = {r["key"]: r for r in res.table if r["status"] == "ok"}

    fail.unlink()
    res2 = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "s", **spec)
    assert res2.n_skipped == 4 and res2.n_run == 2 and res2.complete
    assert sorted(r["attempts"] for r in res2.table) == [1, 1, 1, 1, 2, 2]
    for r in res2.table:  # the tasks done before were not run again
        if r["key"] in good_before:
            assert r == good_before[r["key"]]
    # and the final table equals that of one clean run into a fresh folder
    clean = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "clean", **spec)
    assert strip_run_columns(res2.table) == strip_run_columns(clean.table)

    res3 = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "s", **spec)
    assert res3.n_run == 0 and res3.n_skipped == 6


def test_keep_failed_records_when_not_retrying(tmp_path):
    fail = tmp_path / "FAIL"
    fail.touch()
    spec = dict(
        grid={"L": [1.0, 2.0]},
        params=P0,
        kwargs={"fail_file": str(fail), "bad_L": 1.0},
        executor="serial",
        out_dir=tmp_path / "s",
    )
    sweep(sweep_tasks.noisy_mean, **spec)
    fail.unlink()
    res = sweep(sweep_tasks.noisy_mean, retry_failed=False, **spec)
    assert res.n_run == 0 and res.n_failed == 1


def test_resume_refuses_a_different_sweep(tmp_path):
    sweep(sweep_tasks.echo, grid={"L": [1.0]}, params=P0, out_dir=tmp_path, executor="serial")
    with pytest.raises(ValueError, match="points"):
        sweep(sweep_tasks.echo, grid={"L": [2.0]}, params=P0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="base_seed"):
        sweep(sweep_tasks.echo, grid={"L": [1.0]}, params=P0, base_seed=1, out_dir=tmp_path)
    with pytest.raises(ValueError, match="func"):
        sweep(sweep_tasks.noisy_mean, grid={"L": [1.0]}, params=P0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="resume"):
        sweep(sweep_tasks.echo, grid={"L": [1.0]}, params=P0, out_dir=tmp_path, resume=False)


def test_interrupted_sweep_keeps_finished_tasks_and_resumes(tmp_path):
    stop = tmp_path / "STOP"
    stop.touch()
    spec = dict(
        grid={"L": [1.0, 2.0, 3.0]},
        params=P0,
        kwargs={"interrupt_file": str(stop), "bad_L": 2.0},
        executor="serial",
        out_dir=tmp_path / "s",
    )
    with pytest.raises(KeyboardInterrupt):
        sweep(sweep_tasks.noisy_mean, **spec)
    partial = load_sweep(tmp_path / "s")
    assert [r["L"] for r in partial.table] == [1.0] and not partial.complete
    assert json.loads((tmp_path / "s" / "results.json").read_text()) == partial.table
    stop.unlink()
    res = sweep(sweep_tasks.noisy_mean, **spec)
    assert res.n_skipped == 1 and res.n_run == 2 and res.complete


def test_resume_refuses_changed_task_list(tmp_path):
    sweep(sweep_tasks.echo, grid={"L": [1.0]}, params=P0, out_dir=tmp_path, executor="serial")
    m = json.loads((tmp_path / "manifest.json").read_text())
    m["tasks"][0]["seed"] += 1  # as if written by a version that derived seeds differently
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ValueError, match="different task keys or seeds"):
        sweep(sweep_tasks.echo, grid={"L": [1.0]}, params=P0, out_dir=tmp_path)


def test_worker_crash_is_isolated_and_resumable(tmp_path):
    """A task that kills its worker process loses nothing else; resume completes the sweep."""
    crash = tmp_path / "CRASH"
    crash.touch()
    spec = dict(
        grid={"L": [1.0, 2.0, 3.0, 4.0]},
        params=P0,
        kwargs={"crash_file": str(crash), "bad_L": 3.0},
        workers=2,
        out_dir=tmp_path / "s",
    )
    res = sweep(sweep_tasks.noisy_mean, **spec)
    status = {r["L"]: r["status"] for r in res.table}
    assert status == {1.0: "ok", 2.0: "ok", 3.0: "crashed", 4.0: "ok"}
    (bad,) = res.failed
    assert "BrokenProcessPool" in bad["error"]
    crash.unlink()
    res2 = sweep(sweep_tasks.noisy_mean, **spec)
    assert res2.n_run == 1 and res2.complete


def test_given_process_pool_that_breaks_is_replaced(tmp_path):
    crash = tmp_path / "CRASH"
    crash.touch()
    pool = cf.ProcessPoolExecutor(max_workers=2)
    try:
        with pytest.warns(RuntimeWarning, match="broke"):
            res = sweep(
                sweep_tasks.noisy_mean,
                grid={"L": [1.0, 2.0, 3.0]},
                params=P0,
                kwargs={"crash_file": str(crash), "bad_L": 2.0},
                executor=pool,
                out_dir=tmp_path / "s",
            )
    finally:
        pool.shutdown()
    assert [r["status"] for r in res.table] == ["ok", "crashed", "ok"]


def test_default_executor_is_a_pool_sized_to_the_machine():
    from sharpfront.sweep import _Engine

    eng = _Engine(None, None)
    try:
        assert isinstance(eng.ex, cf.ProcessPoolExecutor)
        assert eng.workers == eng.window == len(os.sched_getaffinity(0))
    finally:
        eng.close()


def test_given_executor_is_used_and_not_shut_down(tmp_path):
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        res = sweep(
            sweep_tasks.noisy_mean, grid={"L": [1.0, 2.0]}, params=P0, out_dir=tmp_path, executor=ex
        )
        assert res.complete
        assert ex.submit(int, "3").result() == 3  # still usable
    assert {r["pid"] for r in res.table} == {os.getpid()}


def test_progress_bar_forced_on(tmp_path):
    import io

    buf = io.StringIO()
    sweep(
        sweep_tasks.echo,
        grid={"L": [1.0, 2.0, 3.0]},
        params=P0,
        out_dir=tmp_path,
        executor="serial",
        progress=True,
        progress_stream=buf,
    )
    text = buf.getvalue()
    assert "3/3" in text and "ok=3" in text and "failed=0" in text and text.endswith("\n")


# ----------------------------------------------------------------------------- pool vs Dask
@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = TESTS_DIR + (os.pathsep + old if old else "")
    try:
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
        client = distributed.Client(cluster)
        yield client
        client.close()
        cluster.close()
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old


def test_local_pool_and_dask_give_identical_tables(tmp_path, dask_client):
    fail = tmp_path / "FAIL"
    fail.touch()
    spec = dict(
        grid={"L": [1.0, 2.0, 3.0]},
        params=P0,
        seeds=3,
        base_seed=2024,
        kwargs={"fail_file": str(fail), "bad_L": 2.0},
    )
    pool = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "pool", workers=2, **spec)
    dask = sweep(sweep_tasks.noisy_mean, out_dir=tmp_path / "dask", executor=dask_client, **spec)
    assert pool.n_ok == 6 and pool.n_failed == 3
    assert strip_run_columns(pool.table) == strip_run_columns(dask.table)
    worker_pids = set(dask_client.run(os.getpid).values())
    assert {r["pid"] for r in dask.table} <= worker_pids and os.getpid() not in worker_pids
    # the Dask result is resumable through the client's concurrent.futures executor as well
    fail.unlink()
    again = sweep(
        sweep_tasks.noisy_mean,
        out_dir=tmp_path / "dask",
        executor=dask_client.get_executor(pure=False),
        **spec,
    )
    assert again.n_run == 3 and again.complete
    # a scheduler address: the sweep opens (and closes) its own client
    by_address = sweep(
        sweep_tasks.noisy_mean,
        out_dir=tmp_path / "addr",
        executor=dask_client.scheduler.address,
        **spec,
    )
    assert strip_run_columns(by_address.table) == strip_run_columns(again.table)
    relax = dict(grid={"L": [100.0, 300.0]}, params=P0, seeds=2)
    a = sweep(relax_single_cluster, out_dir=tmp_path / "ra", executor="serial", **relax)
    b = sweep(relax_single_cluster, out_dir=tmp_path / "rb", executor=dask_client, **relax)
    assert strip_run_columns(a.table) == strip_run_columns(b.table)


def test_cli_sweep_with_workers_and_scheduler(tmp_path, dask_client, capsys):
    from sharpfront.cli import main

    toml = tmp_path / "relax.toml"
    toml.write_text(
        "[sweep]\n"
        'task = "sharpfront.sweep:relax_single_cluster"\n'
        'out_dir = "out"\n'
        "seeds = 2\n"
        "base_seed = 5\n"
        "[params]\n"
        "n_star = 0.2\nC = 0.3125\neps = 0.3\nL = 100.0\n"
        "[grid]\n"
        "L = [100.0, 200.0]\n"
        "[kwargs]\n"
        "spread = 0.1\n"
    )
    assert main(["sweep", str(toml), "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "4 ok" in out
    local = load_sweep(tmp_path / "out")
    assert local.complete and {r["L"] for r in local.table} == {100.0, 200.0}
    for r in local.table:
        assert r["R_final"] == pytest.approx(P0.replace(L=r["L"]).equilibrium_radii()[1], rel=1e-8)
    addr = dask_client.scheduler.address
    rc = main(["sweep", str(toml), "--scheduler", addr, "--out", str(tmp_path / "d")])
    assert rc == 0
    remote = load_sweep(tmp_path / "d")
    assert strip_run_columns(remote.table) == strip_run_columns(local.table)
    # resume via the CLI: nothing left to do
    assert main(["sweep", str(toml), "--workers", "1"]) == 0
    assert "0 run" in capsys.readouterr().out


def test_cli_scene_sweep_with_dotted_grid(tmp_path, capsys):
    pytest.importorskip("sharpfront.runner")
    from sharpfront.cli import main

    (tmp_path / "two.toml").write_text(
        '[scene]\nname = "two"\n'
        "[params]\nn_star = 0.2\nC = 0.3125\neps = 0.3\nL = 200.0\n"
        '[initial]\ngenerator = "radii"\n[initial.args]\nradii = [20.0, 30.0]\n'
        '[model]\nkind = "circles"\nclosure = "area"\n'
        "[run]\nt_end = 5.0\nseed = 1\nt_first = 1.0\nfactor = 2.0\n"
        "[output]\nplots = false\n"
    )
    (tmp_path / "sw.toml").write_text(
        '[sweep]\ntask = "scene"\nscene = "two.toml"\nseeds = 2\n'
        "[grid]\nparams.L = [200.0, 300.0]\n"
    )
    assert main(["sweep", str(tmp_path / "sw.toml"), "--serial", "--no-progress"]) == 0
    res = load_sweep(tmp_path / "sw_sweep")
    assert res.complete and res.n_tasks == 4
    assert {r["params.L"] for r in res.table} == {200.0, 300.0}
    for r in res.table:  # area closure: two clusters, total area conserved
        assert r["clusters_final"] == 2
        assert r["area_final"] == pytest.approx(np.pi * (20.0**2 + 30.0**2), rel=1e-6)
        assert (tmp_path / "sw_sweep" / "tasks" / r["key"] / "run").is_dir()
    assert main(["sweep", str(tmp_path / "sw.toml"), "--dry-run"]) == 0
    assert "4 tasks of sharpfront.sweep:run_scene_task" in capsys.readouterr().out


def test_cli_task_module_beside_file_and_local_scheduler(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from sharpfront.cli import main

    monkeypatch.setattr(sys, "path", list(sys.path))  # the command adds the file's folder
    monkeypatch.setenv("PYTHONPATH", os.environ.get("PYTHONPATH", ""))
    (tmp_path / "mytasks_cli.py").write_text(
        "def run(params, seed, out_dir, k=1):\n"
        "    return {'v': params.L * k, 'seed_mod': seed % 7}\n"
    )
    (tmp_path / "s.toml").write_text(
        '[sweep]\ntask = "mytasks_cli:run"\nseeds = 2\n'
        "[params]\nn_star = 0.2\nC = 0.3125\neps = 0.3\nL = 100.0\n"
        "[grid]\nL = [100.0, 200.0]\n[kwargs]\nk = 3\n"
    )
    assert main(["sweep", str(tmp_path / "s.toml"), "--workers", "2"]) == 0
    rc = main(["sweep", str(tmp_path / "s.toml"), "--scheduler", "local", "--workers", "2",
               "--out", str(tmp_path / "d")])  # fmt: skip
    assert rc == 0
    a, b = load_sweep(tmp_path / "s_sweep"), load_sweep(tmp_path / "d")
    assert [r["v"] for r in a.table] == [300.0, 300.0, 600.0, 600.0]
    assert strip_run_columns(a.table) == strip_run_columns(b.table)
    assert {r["pid"] for r in b.table}.isdisjoint({r["pid"] for r in a.table} | {os.getpid()})


@pytest.mark.parametrize(
    "text, word",
    [
        ("[sweep]\nseeds = 2\n", "task"),
        ('[sweep]\ntask = "a:b"\n[gird]\nL = [1]\n', "gird"),
        ('[sweep]\ntask = "a:b"\nseed = 3\n', "seed"),
        ('[sweep]\ntask = "a:b"\n[params]\nn_star = 0.2\n[base]\nx = 1\n', "not both"),
        ('[sweep]\ntask = "a:b"\n[grid]\nL = [1]\n[[points]]\nL = 2\n', "not both"),
        ('[sweep]\ntask = "a:b"\n[params]\nn_star = 0.2\nC = 1\n', "exactly"),
        ('[sweep]\ntask = "a:b"\n[params]\nn_star = 1.2\nC = 1\neps = 0.3\nL = 9\n', "n_star"),
        ('[sweep]\ntask = "scene"\n', "scene"),
        ('[sweep]\ntask = "a:b"\nscene = "x.toml"\n', "only used"),
        ("[sweep\n", "TOML"),
    ],
)
def test_read_sweep_file_errors(tmp_path, text, word):
    from sharpfront.sweep import read_sweep_file

    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=word):
        read_sweep_file(f)


def test_read_sweep_file_physical_params_and_points(tmp_path):
    from sharpfront.sweep import read_sweep_file

    f = tmp_path / "s.toml"
    f.write_text(
        '[sweep]\ntask = "sweep_tasks:echo"\nout_dir = "o"\nseeds = [3, 4]\n'
        "[params]\nforce_ratio = 1.2\nb = 0.8888888888888888\nC = 1.0\neps = 0.25\nL = 50.0\n"
        "[[points]]\nL = 60.0\n[[points]]\nL = 70.0\neps = 0.3\n"
    )
    spec = read_sweep_file(f)
    assert spec["params"] == Params.from_physical(1.2, 8 / 9, 1.0, 0.25, 50.0)
    assert spec["grid"] == [{"L": 60.0}, {"L": 70.0, "eps": 0.3}]
    assert spec["out_dir"] == tmp_path / "o" and spec["seeds"] == [3, 4]
    res = sweep(**spec, executor="serial")
    assert [r["arg"]["params"]["L"] for r in res.table] == [60.0, 60.0, 70.0, 70.0]


def test_cli_bad_file(tmp_path, capsys):
    from sharpfront.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep]\nseeds = 2\n")
    assert main(["sweep", str(bad)]) == 2
    assert "task" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.toml")]) == 2


# ----------------------------------------------------------------------------- scene adapter
def test_figures_from_run_result_objects():
    class Res:
        t = np.array([0.0, 1.0, 2.0])
        ng = np.array([0.1, 0.09, 0.08])
        clusters = np.array([5, 4, 3])
        status = "finished"
        events = [1, 2]

    figs = _figures_from_run(Res())
    assert figs == {
        "t_final": 2.0,
        "ng_final": 0.08,
        "clusters_final": 3,
        "run_status": "finished",
        "n_events": 2,
    }

    class Log:
        kind = ["vanish", "hole_escape", "vanish"]

        def __len__(self):
            return 3

    class RunResult:
        status, success, wall_time = "finished", True, 1.25
        series = {"t": [0.0, 4.0], "clusters": np.array([2, 1]), "name": ["a", "b"]}
        events = Log()

    assert _figures_from_run(RunResult()) == {
        "run_status": "finished",
        "success": True,
        "run_wall_time": 1.25,
        "t_final": 4.0,
        "clusters_final": 1,
        "n_events": 3,
        "events_hole_escape": 1,
        "events_vanish": 2,
    }
    assert _figures_from_run({"a": np.float64(1.5), "status": "ok"}) == {
        "a": 1.5,
        "run_status": "ok",
    }
    assert _figures_from_run(None) == {}


def test_run_scene_task_through_runner(tmp_path):
    runner = pytest.importorskip("sharpfront.runner")
    if not hasattr(runner, "run_scene"):
        pytest.skip("sharpfront.runner has no run_scene yet")
    from sharpfront.scenefile import load_scene
    from sharpfront.sweep import run_scene_task

    scene = load_scene(
        {
            "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 200.0},
            "initial": {"generator": "radii", "args": {"radii": [20.0, 30.0]}},
            "model": {"kind": "circles", "closure": "area"},
            "run": {"t_end": 5.0, "seed": 1, "t_first": 1.0, "factor": 2.0},
            "output": {"plots": False},
        }
    )
    res = sweep(
        run_scene_task,
        grid={"params.L": [200.0, 250.0]},
        params=scene,
        seeds=2,
        out_dir=tmp_path,
        executor="serial",
    )
    assert res.complete, res.failed
    assert res.table[0]["seed"] != res.table[1]["seed"]
