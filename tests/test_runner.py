"""run_scene / resume / the run, resume and plot commands, on the real models."""

import importlib.util
import json
import math

import numpy as np
import pytest

from sharpfront.cli import main
from sharpfront.runner import resume, run_scene
from sharpfront.scenefile import dumps, load_scene, validate_scene
from sharpfront.storage import RunFolder
from sharpfront.trackers import Tracker

# The circle ensemble is built by another helper; these tests need it (skip, not fail, if absent).
needs_ensemble = pytest.mark.skipif(
    importlib.util.find_spec("sharpfront.ensemble") is None,
    reason="sharpfront.ensemble (CircleEnsemble) is not available",
)


def ensemble_scene(**run):
    return {
        "scene": {"name": "small", "description": "test ensemble"},
        "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 600.0},
        "initial": {
            "generator": "random_circles",
            "args": {
                "area_fraction": 0.1,
                "radius_sampler": {"distribution": "uniform", "low": 4.0, "high": 12.0},
            },
        },
        "model": {"kind": "circles", "closure": "area"},
        "run": {"t_end": 3000.0, "seed": 4, "output": "log", "t_first": 1.0, "factor": 1.15, **run},
        "output": {"plots": False, "animation": False},
    }


class Crash(Tracker):
    def __init__(self, t):
        super().__init__([t])

    def handle(self, model, t):
        raise KeyboardInterrupt("simulated crash")


def assert_same_folders(a, b):
    for name in ("series.csv", "events.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    fa, fb = RunFolder(a), RunFolder(b)
    assert [i for i, _ in fa.list_snapshots()] == [i for i, _ in fb.list_snapshots()]
    for which in (-1, "final"):
        sa, sb = fa.load_snapshot(which), fb.load_snapshot(which)
        assert sa.keys() == sb.keys()
        for k in sa:
            np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)


@needs_ensemble
def test_ensemble_run_folder_contents(tmp_path):
    res = run_scene(ensemble_scene(), out_dir=tmp_path / "r", progress=False, command="test")
    assert res.status == "finished" and res.success and res.model == "circles"
    meta = json.loads((tmp_path / "r" / "metadata.json").read_text())
    for key in ("params", "derived", "seed", "sharpfront_version", "command", "machine", "initial"):
        assert key in meta
    assert meta["status"] == "finished" and meta["command"] == "test" and meta["seed"] == 4
    assert meta["derived"]["ng_eq"] == pytest.approx(0.05)
    s = res.series
    n0 = meta["initial"]["n"]
    assert s["clusters"][0] == n0 and s["clusters"][-1] < n0 / 5
    assert np.all(np.diff(s["clusters"]) <= 0)
    # area closure: the area column is conserved; n_g stays above ng_eq (curvature)
    np.testing.assert_allclose(s["area"], s["area"][0], rtol=1e-12)
    assert np.all(s["ng"] > 0.05)
    assert len(res.events) == n0 - s["clusters"][-1]  # every vanishing logged (no coalescence)
    assert set(res.events.kind) == {"vanish"}
    # snapshots: circles with centres, restart state, and the stored scene round-trips
    snap = res.load_snapshot(-1)
    assert float(snap["t"]) == 3000.0 and snap["circle_radii"].size == s["clusters"][-1]
    assert "state__S" in snap
    np.testing.assert_allclose(np.pi * np.sum(snap["circle_radii"] ** 2), s["area"][-1], rtol=1e-12)
    assert RunFolder(res.run_dir).read_scene() == validate_scene(ensemble_scene())


@needs_ensemble
def test_ensemble_resume_bitwise_after_a_first_run(tmp_path):
    """Resume is bit-identical also after the process has run another ensemble."""
    scene = ensemble_scene()
    run_scene(scene, out_dir=tmp_path / "warm", progress=False)
    run_scene(scene, out_dir=tmp_path / "a", progress=False)
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene, out_dir=tmp_path / "b", progress=False, trackers=[Crash(700.0)])
    res = resume(tmp_path / "b", progress=False)
    assert res.status == "finished"
    assert_same_folders(tmp_path / "a", tmp_path / "b")


@needs_ensemble
def test_ensemble_resume_after_crash_is_bitwise_identical(tmp_path):
    scene = ensemble_scene()
    run_scene(scene, out_dir=tmp_path / "a", progress=False)
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene, out_dir=tmp_path / "b", progress=False, trackers=[Crash(700.0)])
    meta = RunFolder(tmp_path / "b").read_metadata()
    assert meta["status"] == "interrupted"
    res = resume(tmp_path / "b", progress=False)
    assert res.status == "finished"
    assert RunFolder(tmp_path / "b").read_metadata()["resumed"][0]["from_t"] < 700.0
    assert_same_folders(tmp_path / "a", tmp_path / "b")
    # resuming a finished run does nothing
    again = resume(tmp_path / "b", progress=False)
    assert again.status == "finished" and again.model_result is None


@needs_ensemble
def test_reservoir_and_radii_generator_and_n_stop(tmp_path):
    scene = ensemble_scene(n_stop=20)
    scene["initial"] = {
        "generator": "radii",
        "args": {"n": 300, "radius_sampler": {"distribution": "uniform", "low": 4.0, "high": 12.0}},
    }
    scene["model"]["closure"] = "reservoir"
    scene["run"]["t_end"] = 1e6
    res = run_scene(scene, out_dir=tmp_path / "r", progress=False)
    assert res.status == "n_stop" and res.success
    s = res.series
    assert s["clusters"][-1] == 20  # a final row at the stop, between output times
    L2 = 600.0**2
    np.testing.assert_allclose(s["area"] / L2 + s["ng"], 0.3, rtol=1e-12)
    snap = res.load_snapshot("final")
    assert "circle_centers" not in snap and snap["circle_radii"].size == s["clusters"][-1]


@needs_ensemble
def test_cli_run_resume_plot(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(dumps(validate_scene(ensemble_scene())))
    out = tmp_path / "run"
    rc = main(["run", str(path), "--out", str(out), "--no-progress", "--no-animation",
               "--set", "run.t_end=500.0", "--set", "output.plots=true"])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "status     : finished" in text and "ng.png" in text
    assert RunFolder(out).read_scene()["run"]["t_end"] == 500.0
    assert main(["resume", str(out), "--no-progress"]) == 0
    assert main(["plot", str(out), "--no-animation"]) == 0
    assert "scaling.png" in capsys.readouterr().out
    # an existing folder is refused with a clear message
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 2
    assert "exists and is not empty" in capsys.readouterr().err


def test_cli_errors_name_the_key(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    scene = ensemble_scene()
    scene["run"]["t_end"] = -3.0
    scene["model"]["closur"] = "area"
    path.write_text(dumps(scene))
    assert main(["run", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "run.t_end = -3.0" in err and "did you mean 'closure'" in err
    assert main(["run", "no_such_scene", "--no-progress"]) == 2
    assert "built-in scenes" in capsys.readouterr().err
    assert main(["run", "--set", "t_end=4", "--print-scene"]) == 2
    assert main(["run", "single_cluster", "--set", "initial.args.radius=-5.0", "--out",
                 str(tmp_path / "neg"), "--no-progress"]) == 2  # fmt: skip
    assert "initial.args (scenes.circle): radius = -5.0" in capsys.readouterr().err
    assert not (tmp_path / "neg").exists()  # no folder for a scene that cannot start
    assert main(["plot", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err


def test_cli_list_and_print_scene(capsys):
    assert main(["run", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("default", "ripening", "ostwald", "upquench", "single_cluster", "hole_escape",
                 "dissolving"):  # fmt: skip
        assert name in out
    assert main(["run", "--print-scene", "--set", "run.seed=9"]) == 0
    import tomllib

    printed = tomllib.loads(capsys.readouterr().out)
    assert printed["run"]["seed"] == 9
    assert validate_scene(printed)["scene"]["name"] == "default"


@needs_ensemble
def test_ripening_scene_runs_and_shows_ripening(tmp_path):
    res = run_scene("ripening", out_dir=tmp_path / "d", progress=False, plots=False)
    assert res.success
    s = res.series
    assert s["clusters"][-1] < s["clusters"][0] / 10  # coarsening happened
    assert s["ng"][-1] < s["ng"][0]  # n_g relaxes towards ng_eq
    assert math.isclose(load_scene("ripening")["run"]["t_end"], s["t"][-1])


def test_default_scene_is_the_paper_upquench():
    d, u = load_scene(None), load_scene("upquench")
    assert d["scene"]["name"] == "default" and d["initial"]["generator"] == "continuum"
    d.pop("scene"), u.pop("scene")
    assert d == u
    p = d["params"]
    assert (p["n_star"], p["C"], p["L"]) == (0.2, 0.3125, 500.0)  # ng_eq = 0.05, Fig. 2 box


def test_dissolving_scene_start(tmp_path):
    """Holes open and merge in a dissolving precipitate, n_g rises (short run)."""
    scene = load_scene("dissolving")
    scene["run"]["t_end"] = 60.0
    scene["output"]["plots"] = False
    res = run_scene(scene, out_dir=tmp_path / "d", progress=False)
    assert res.success, res.message
    s = res.series
    assert s["holes"][0] == 172 and s["holes"][-1] < 172
    assert np.all(np.diff(s["ng"]) > 0)  # the precipitate dissolves into the undersaturated gas
    assert {"merge", "hole_vanish"} & set(res.events.kind)
    np.testing.assert_allclose(s["area"] / 500.0**2 + s["ng"], 0.8, rtol=1e-12)


# ------------------------------------------------------------------------------ polygon model
def polygon_scene(name, t_end, interval):
    s = load_scene(name)
    s["run"]["t_end"] = t_end
    s["run"]["interval"] = interval
    s["output"]["plots"] = False
    return s


def test_single_cluster_polygon_run_matches_circle_ode(tmp_path):
    from sharpfront.reference import single_circle

    scene = polygon_scene("single_cluster", 200.0, 20.0)
    res = run_scene(scene, out_dir=tmp_path / "c", progress=False)
    assert res.status == "finished" and res.model == "polygons"
    s = res.series
    exact = single_circle(res.params, 25.0, 200.0, closure="reservoir")
    R_exact = np.array([exact.radii(t)[0] for t in s["t"]])
    # the polygon's equivalent radius against the ODE (stepper accuracy is tested in its own
    # suite; here: the runner feeds the right scene, closure and times)
    R_poly = np.sqrt(s["area"] / np.pi)
    np.testing.assert_allclose(R_poly, R_exact, rtol=5e-4)  # measured 1.3e-4 (inscribed 158-gon)
    np.testing.assert_allclose(s["area"] / 200.0**2 + s["ng"], 0.3, rtol=1e-12)
    snap = res.load_snapshot(-1)
    assert snap["front_offsets"].tolist() == [0, snap["front_points"].shape[0]]


def test_polygon_resume_after_crash_is_bitwise_identical(tmp_path):
    """Through a topology event (the hole escapes at t ~ 112): crash at t = 70, resume."""
    scene = polygon_scene("hole_escape", 160.0, 8.0)
    a = run_scene(scene, out_dir=tmp_path / "a", progress=False)
    assert "hole_escape" in a.events.kind
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene, out_dir=tmp_path / "b", progress=False, trackers=[Crash(70.0)])
    b = resume(tmp_path / "b", progress=False)
    assert b.status == a.status == "finished"
    assert_same_folders(tmp_path / "a", tmp_path / "b")


def continuum_scene():
    return {
        "scene": {"name": "cont"},
        "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 128.0},
        "initial": {"generator": "continuum", "args": {"t_start": 150.0}},
        "model": {"closure": "reservoir"},
        "run": {"t_end": 400.0, "output": "fixed", "interval": 50.0, "seed": 1},
        "output": {"plots": False},
    }


def test_continuum_generator_hands_over_and_resumes(tmp_path):
    """The up-quench pipeline on a small box: continuum to t_start, its contour to polygons."""
    a = run_scene(continuum_scene(), out_dir=tmp_path / "a", progress=False)
    assert a.status == "finished" and a.model == "polygons"
    s = a.series
    assert s["t"][0] == 150.0 and s["t"][-1] == 400.0 and s["clusters"][0] >= 1
    np.testing.assert_allclose(s["area"] / 128.0**2 + s["ng"], 0.3, rtol=1e-12)
    meta = RunFolder(a.run_dir).read_metadata()["initial"]
    assert meta["generator"] == "continuum" and meta["t_start"] == 150.0
    cont = np.loadtxt(a.run_dir / "continuum.csv", delimiter=",", skiprows=1)
    assert cont[0, 0] == 0.0 and cont[-1, 0] == pytest.approx(150.0)
    np.testing.assert_allclose(cont[:, 1] + cont[:, 2], 0.3, rtol=1e-12)  # L^-2 int n + n_g = eps
    assert meta["ng_continuum"] == pytest.approx(cont[-1, 1])
    with pytest.raises(KeyboardInterrupt):
        run_scene(continuum_scene(), out_dir=tmp_path / "b", progress=False, trackers=[Crash(270)])
    resume(tmp_path / "b", progress=False)
    assert_same_folders(tmp_path / "a", tmp_path / "b")


@needs_ensemble
def test_file_generator_polygons_and_circles(tmp_path, monkeypatch):
    from sharpfront import scenes

    monkeypatch.chdir(tmp_path)
    f = scenes.circle(200.0, 20.0)
    np.savez("front.npz", **{k: v for k, v in f.to_arrays().items() if k != "L"})
    scene = polygon_scene("single_cluster", 20.0, 10.0)
    scene["initial"] = {"generator": "file", "path": "front.npz", "args": None}
    res = run_scene(scene, out_dir=tmp_path / "p", progress=False)
    assert res.model == "polygons" and res.series["area"][0] == pytest.approx(f.precipitate_area())
    assert RunFolder(res.run_dir).read_scene()["initial"]["path"] == str(tmp_path / "front.npz")
    np.savez("radii.npz", radii=np.array([5.0, 8.0, 13.0]))
    scene = ensemble_scene()
    scene["initial"] = {"generator": "file", "path": "radii.npz"}
    scene["model"]["kind"] = "auto"
    res = run_scene(scene, out_dir=tmp_path / "c", progress=False)
    assert res.model == "circles" and res.series["clusters"][0] == 3


def test_early_stop_exit_status_and_error_status(tmp_path, capsys):
    out = tmp_path / "t"
    rc = main(["run", "hole_escape", "--out", str(out), "--no-progress", "--no-plots",
               "--set", "model.topology=false", "--set", "run.t_end=160.0"])  # fmt: skip
    assert rc == 1  # the rims touch at t ~ 112 and, without topology, the run stops there
    meta = RunFolder(out).read_metadata()
    assert meta["status"] == "topology" and meta["topology"] is False
    s = RunFolder(out).read_series()
    assert 100.0 < s["t"][-1] < 160.0  # final row at the stop
    assert "status     : topology" in capsys.readouterr().out
    again = resume(out, progress=False)  # a model stop is not resumed (it would repeat)
    assert again.status == "topology" and again.model_result is None

    class Boom(Tracker):
        def handle(self, model, t):
            raise RuntimeError("boom")

    scene = polygon_scene("single_cluster", 20.0, 10.0)
    with pytest.raises(RuntimeError, match="boom"):
        run_scene(scene, out_dir=tmp_path / "e", progress=False, trackers=[Boom([5.0])])
    meta = RunFolder(tmp_path / "e").read_metadata()
    assert meta["status"] == "error" and "boom" in meta["message"]
