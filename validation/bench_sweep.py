"""Benchmark: speed-up of a 64-task parameter sweep with 1 vs 2 local workers (and Dask).

Two task kinds, 64 tasks each (4 variations x 16 seeds):

* ``ripening``: a circle-ensemble scene (2000 clusters, area closure, to t = 200) through
  :func:`sharpfront.sweep.run_scene_task` and the runner, writing a run folder per task
  (~0.3 s of work per task) -- what a seed-averaged coarsening study does;
* ``tiny``: :func:`sharpfront.sweep.relax_single_cluster` (~3 ms per task), which measures the
  per-task overhead of the sweep machinery (submission, pickling, record and table writes).

Each configuration runs into a fresh folder, so the wall time includes the pool start-up
(worker processes importing sharpfront and loading the cached numba kernels). The speed-up is
``T(1 worker) / T(2 workers)``; the ideal on this 2-core machine is 2. Repeats are interleaved
(1, 2, 1, 2, ...) and the median is reported, because the machine is shared.

Run: ``python validation/bench_sweep.py [--quick] [--out DIR]`` (quick: 16 tasks, no Dask).
Writes ``bench_sweep.json`` and ``bench_sweep.png`` into ``validation/out/bench_sweep/``.
"""

from __future__ import annotations

import os
import shutil
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import bench_main, figure_path  # noqa: E402


def _ripening_scene():
    from sharpfront.scenefile import load_scene

    return load_scene(
        {
            "scene": {"name": "bench_sweep", "description": "2000 circles, area closure"},
            "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 2000.0},
            "initial": {
                "generator": "radii",
                "args": {
                    "n": 2000,
                    "radius_sampler": {"distribution": "uniform", "low": 5.0, "high": 15.0},
                },
            },
            "model": {"kind": "circles", "closure": "area"},
            "run": {"t_end": 200.0, "seed": 1, "t_first": 1.0, "factor": 1.2},
            "output": {"plots": False},
        }
    )


def _specs(n_seeds: int):
    from sharpfront import Params
    from sharpfront.sweep import relax_single_cluster, run_scene_task

    return {
        "ripening": dict(
            func=run_scene_task,
            params=_ripening_scene(),
            grid={"params.eps": [0.26, 0.28, 0.3, 0.32]},
            seeds=n_seeds,
        ),
        "tiny": dict(
            func=relax_single_cluster,
            params=Params(0.2, 0.3125, 0.3, 100.0),
            grid={"L": [100.0, 200.0, 300.0, 400.0]},
            seeds=n_seeds,
            kwargs={"save": False},
        ),
    }


def _run_once(spec, out: Path, executor=None, workers=None):
    from sharpfront.sweep import sweep

    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    res = sweep(**spec, out_dir=out, executor=executor, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    if not res.complete:
        raise RuntimeError(f"benchmark sweep had failures: {res.failed[:3]}")
    task_time = sum(r["wall_time"] for r in res.table)
    cpu_time = sum(r["cpu_time"] for r in res.table)
    return wall, task_time, cpu_time, res


def bench(quick: bool, out_dir: Path) -> dict:
    n_seeds = 4 if quick else 16
    repeats = 1 if quick else 3
    specs = _specs(n_seeds)
    work = Path(out_dir) / "sweeps"
    rows = []
    load0 = os.getloadavg()
    tables = {}
    for kind, spec in specs.items():
        for rep in range(repeats):
            for workers in (1, 2):
                wall, task_time, cpu, res = _run_once(spec, work / f"{kind}-{workers}",
                                                      workers=workers)  # fmt: skip
                tables[(kind, workers)] = res.table
                rows.append(
                    {
                        "task": kind,
                        "executor": "processes",
                        "workers": workers,
                        "repeat": rep,
                        "n_tasks": res.n_tasks,
                        "wall_s": wall,
                        "sum_task_s": task_time,
                        "sum_task_cpu_s": cpu,
                        "cpu_share": cpu / task_time,
                        "overhead_per_task_ms": 1e3 * (wall * workers - task_time) / res.n_tasks,
                    }
                )
                print(f"{kind:9s} processes x{workers}: {wall:7.2f} s wall, "
                      f"{task_time:7.2f} s inside tasks, {cpu:7.2f} s CPU in tasks, "
                      f"load {os.getloadavg()[0]:.1f}")  # fmt: skip
    if not quick:
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover
            LocalCluster = None
        if LocalCluster is not None:
            with (
                LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
                ) as cluster,  # fmt: skip
                Client(cluster) as client,
            ):
                for kind, spec in specs.items():
                    wall, task_time, cpu, res = _run_once(spec, work / f"{kind}-dask",
                                                          executor=client)  # fmt: skip
                    tables[(kind, "dask")] = res.table
                    rows.append(
                        {
                            "task": kind,
                            "executor": "dask LocalCluster",
                            "workers": 2,
                            "repeat": 0,
                            "n_tasks": res.n_tasks,
                            "wall_s": wall,
                            "sum_task_s": task_time,
                            "sum_task_cpu_s": cpu,
                            "cpu_share": cpu / task_time,
                            "overhead_per_task_ms": 1e3 * (wall * 2 - task_time) / res.n_tasks,
                        }
                    )
                    print(f"{kind:9s} dask x2     : {wall:7.2f} s wall (cluster already up)")
    load1 = os.getloadavg()

    # identical figures whatever the executor (only the run columns differ)
    run_cols = {"wall_time", "cpu_time", "host", "pid", "started", "finished", "attempts", "run_dir",
                "run_wall_time"}  # fmt: skip

    def strip(t):
        return [{k: v for k, v in r.items() if k not in run_cols} for r in t]

    identical = {
        kind: all(strip(tables[k]) == strip(tables[(kind, 1)]) for k in tables if k[0] == kind)
        for kind in specs
    }

    summary = {}
    for kind in specs:
        t1 = statistics.median(r["wall_s"] for r in rows if r["task"] == kind
                               and r["executor"] == "processes" and r["workers"] == 1)  # fmt: skip
        t2 = statistics.median(r["wall_s"] for r in rows if r["task"] == kind
                               and r["executor"] == "processes" and r["workers"] == 2)  # fmt: skip
        cpu_share_2 = statistics.median(r["cpu_share"] for r in rows if r["task"] == kind
                                        and r["executor"] == "processes" and r["workers"] == 2)  # fmt: skip
        w1 = [r["wall_s"] for r in rows if r["task"] == kind and r["executor"] == "processes"
              and r["workers"] == 1]  # fmt: skip
        w2 = [r["wall_s"] for r in rows if r["task"] == kind and r["executor"] == "processes"
              and r["workers"] == 2]  # fmt: skip
        summary[kind] = {
            "wall_1_worker_s": t1,
            "wall_2_workers_s": t2,
            "speedup": t1 / t2,
            # each 2-worker run against the 1-worker run just before it (load drifts slowly)
            "speedup_paired": [a / b for a, b in zip(w1, w2)],
            # CPU the 2 workers got while in a task, per second of task wall time (1 = a full
            # core each); below 1 they waited for cores the other jobs on the machine held
            "cpu_share_2_workers": cpu_share_2,
        }
        print(f"{kind:9s} speed-up 1 -> 2 workers: {t1 / t2:.2f} (median of {repeats}); "
              f"CPU share of the 2 workers {cpu_share_2:.2f}")  # fmt: skip
    _plot(rows, summary, figure_path(out_dir, "bench_sweep"))
    return {
        "description": "64-task sweep (4 variations x 16 seeds), 1 vs 2 local worker processes",
        "quick": quick,
        "repeats": repeats,
        "loadavg_before": load0,
        "loadavg_after": load1,
        "cpu_count": os.cpu_count(),
        "identical_tables_across_executors": identical,
        "summary": summary,
        "rows": rows,
    }


def _plot(rows, summary, path):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(summary), figsize=(4.5 * len(summary), 3.6))
    for ax, kind in zip(axes, summary):
        labels, walls = [], []
        for r in rows:
            if r["task"] != kind:
                continue
            lab = f"{'dask' if r['executor'] != 'processes' else 'pool'} x{r['workers']}"
            labels.append(lab)
            walls.append(r["wall_s"])
        ax.bar(range(len(walls)), walls, color=["C0" if "x1" in x else "C1" for x in labels])
        ax.set_xticks(range(len(walls)), labels, rotation=45, ha="right")
        ax.set_ylabel("wall time of the sweep [s]")
        ax.set_title(f"{kind}: speed-up {summary[kind]['speedup']:.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__, description=__doc__.splitlines()[0]))
