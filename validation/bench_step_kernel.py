"""Cost of the compiled step (``_run_chunk``) per marker-step on fronts of a real coarsening run.

Fronts: the 10^4-cluster coarsening scene of docs/performance.md §5 (radii 2.5-4.5, area
fraction 0.2, h = 1, area closure, ``Topology()`` defaults, ``model="polygons"``), the stepper
state and the keyword arguments of the first ``StepperState.advance`` call at or after
t = 1, 10, 100 of that run (captured once into ``validation/out/bench_step_kernel/fronts.npz``;
``--recapture`` redoes it). Each front is advanced from a fresh copy of the captured state

* ``one``: exactly as the run called it (one step, the run's budget and per-curve limits),
  on a fresh copy of the state (fresh scratch memory, as a state built after an event),
* ``one_ws``: the same, the copy taking over the previous copy's workspaces
  (``StepperState.adopt_workspace``, where the library has it; else as ``one``),
* ``eight_ws``: up to 8 steps of the same dt with the per-curve limits off (``inf``), no budget
  and no remesh / small-loop stops (the flags are still computed),

and the thread CPU time of ``advance`` alone is divided by the marker-steps it committed.
``--base TREE`` times the same fronts with the library of another checkout (e.g. a
``git worktree`` of an older commit) in alternating subprocesses (``PYTHONPATH=TREE``), so
the two are compared on the same machine state; the ratio base/now is reported.
``--cache-root DIR`` gives each tree its own numba cache ``DIR/<tree name>`` (emptied first), so
that neither loads machine code compiled from another checkout's sources (docs/performance.md
§6, stale caches).

Usage::

    python validation/bench_step_kernel.py [--base /tmp/wt] [--rounds 3] [--reps 15]
        [--cache-root /tmp/nbc]

Writes ``validation/out/bench_step_kernel/result.json`` and ``.../ns_per_marker_step.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import coarsening_simulation

HERE = Path(__file__).resolve().parent
OUT = HERE / "out" / "bench_step_kernel"
TIMES = (1.0, 10.0, 100.0)
STATE_KEYS = ("X", "Xp", "offsets", "shift", "has_prev", "S", "Sp", "csign", "chas_prev")


def capture(path: Path, n0: int = 10000) -> None:
    """Run the coarsening scene to ``max(TIMES)`` and save the states and advance arguments."""
    from sharpfront.stepper import StepperState

    sim = coarsening_simulation(n0)
    saved: dict[str, np.ndarray] = {}
    todo = list(TIMES)
    real = StepperState.advance

    def wrap(self, dt, n_steps, **kw):
        if todo and sim.t >= todo[0] and n_steps == 1:
            tag = f"t{int(todo.pop(0))}"
            for k in STATE_KEYS:
                saved[f"{tag}_{k}"] = getattr(self, k).copy()
            saved[f"{tag}_dt"] = np.array([dt, self.dt_prev, sim.t])
            scal = {k: v for k, v in kw.items() if k not in ("curve_limits", "round_loop")}
            saved[f"{tag}_kw"] = np.array(json.dumps(scal))
            if kw.get("curve_limits") is not None:
                saved[f"{tag}_clim"] = np.asarray(kw["curve_limits"], float).copy()
            if kw.get("round_loop") is not None:
                saved[f"{tag}_round"] = np.asarray(kw["round_loop"], float)
        return real(self, dt, n_steps, **kw)

    StepperState.advance = wrap
    try:
        t, sl = 0.0, 1.0
        while todo:
            t += sl
            sim.run(t)
            sl = min(sl * 1.25, 0.2 * sim.t + 1.0)
    finally:
        StepperState.advance = real
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **saved)


def _load(path: Path):
    z = np.load(path)
    fronts = []
    for t in TIMES:
        tag = f"t{int(t)}"
        st = {k: z[f"{tag}_{k}"] for k in STATE_KEYS}
        dt, dt_prev, t_sim = (float(v) for v in z[f"{tag}_dt"])
        kw = json.loads(str(z[f"{tag}_kw"]))
        clim = z[f"{tag}_clim"] if f"{tag}_clim" in z else None
        rnd = tuple(z[f"{tag}_round"]) if f"{tag}_round" in z else None
        fronts.append((tag, st, dt, dt_prev, t_sim, kw, clim, rnd))
    return fronts


def worker(path: Path, reps: int) -> dict:
    """Time the captured fronts with whatever ``sharpfront`` this process imports."""
    import sharpfront
    from sharpfront.stepper import StepperState

    res = {"library": str(Path(sharpfront.__file__).parent)}
    for tag, arrays, dt, dt_prev, t_sim, kw, clim, rnd in _load(path):
        proto = StepperState.__new__(StepperState)
        for k, v in arrays.items():
            setattr(proto, k, v.copy())
        proto.dt_prev = dt_prev
        M = proto.X.shape[0]
        n = proto.offsets.size - 1
        # the run loop reuses the per-curve step strain of the previous chunk (reuse_strain):
        # give every copy that cache, as the run had it
        from sharpfront import _stepper_kernels as K

        strain = np.zeros((2, n))
        o = proto.offsets
        for c in range(n):
            strain[:, c] = K._step_strain(
                proto.X, proto.Xp, o[c], o[c + 1] - o[c], proto.shift[c, 0], proto.shift[c, 1]
            )
        kw = {k: v for k, v in kw.items() if k != "reuse_strain"}
        for mode in ("one", "one_ws", "eight_ws"):
            kwm = dict(kw)
            if mode.startswith("one"):
                n_steps = 1
                lim = clim
                rnd_m = rnd
            else:
                n_steps = 8
                kwm["budget"] = math.inf
                # no remesh / small-loop / too-far stops (same code path: flags still computed)
                kwm.update(h_lo=0.0, h_hi=math.inf, area_min=0.0, ratio_max=math.inf)
                kwm["step_max"] = 1e9
                lim = None if clim is None else np.full_like(clim, np.inf)
                rnd_m = None
            ns = []
            steps_done = None
            prev = None
            for r in range(reps + 1):
                st = proto.copy()
                if mode.endswith("_ws") and prev is not None and hasattr(st, "adopt_workspace"):
                    st.adopt_workspace(prev)
                prev = st
                st._strain = (strain.copy(), st.X, st.Xp)
                c0 = time.thread_time()
                steps, *_ = st.advance(
                    dt, n_steps, curve_limits=lim, round_loop=rnd_m, reuse_strain=True, **kwm
                )
                cpu = time.thread_time() - c0
                if r == 0:  # the first call loads the numba cache
                    continue
                steps_done = steps
                ns.append(1e9 * cpu / max(steps * M, 1))
            res[f"{tag}_{mode}"] = {
                "t": t_sim,
                "markers": M,
                "curves": n,
                "steps": steps_done,
                "ns_per_marker_step": ns,
            }
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="checkout to compare against (PYTHONPATH)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating subprocess rounds")
    ap.add_argument("--reps", type=int, default=15, help="timed advances per front and round")
    ap.add_argument("--recapture", action="store_true")
    ap.add_argument(
        "--cache-root", default=None, help="per-tree fresh NUMBA_CACHE_DIR under this folder"
    )
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    path = OUT / "fronts.npz"
    if args.worker:
        print(json.dumps(worker(path, args.reps)))
        return 0
    if args.recapture or not path.exists():
        c0 = time.process_time()
        capture(path)
        print(f"captured fronts in {time.process_time() - c0:.1f} s CPU -> {path}")
    trees = {"now": str(HERE.parent)}
    if args.base:
        trees = {"base": str(Path(args.base).resolve()), **trees}
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    caches = {}
    if args.cache_root:
        import shutil

        for name in trees:
            caches[name] = Path(args.cache_root).resolve() / name
            shutil.rmtree(caches[name], ignore_errors=True)
            caches[name].mkdir(parents=True)
    for _ in range(args.rounds):
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=tree)
            if name in caches:
                env["NUMBA_CACHE_DIR"] = str(caches[name])
            p = subprocess.run(
                [sys.executable, __file__, "--worker", "--reps", str(args.reps)],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            runs[name].append(json.loads(p.stdout.strip().splitlines()[-1]))
    keys = [k for k in runs["now"][0] if k != "library"]
    summary = {}
    print(f"{'front':>10} {'markers':>8} {'steps':>5} " + " ".join(f"{n:>12}" for n in trees))
    for k in keys:
        row = {}
        for name in trees:
            allns = [v for r in runs[name] for v in r[k]["ns_per_marker_step"]]
            row[name] = float(np.median(allns))
        info = runs["now"][0][k]
        summary[k] = {
            "markers": info["markers"],
            "curves": info["curves"],
            "t": info["t"],
            "steps_now": info["steps"],
            "steps_base": runs["base"][0][k]["steps"] if "base" in runs else None,
            "median_ns_per_marker_step": row,
        }
        if "base" in row:
            summary[k]["ratio_base_over_now"] = row["base"] / row["now"]
        cols = " ".join(f"{row[n]:12.1f}" for n in trees)
        extra = f"  ratio {row['base'] / row['now']:.2f}x" if "base" in row else ""
        print(f"{k:>10} {info['markers']:8d} {info['steps']:5d} {cols}{extra}")
    OUT.mkdir(parents=True, exist_ok=True)
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "trees": trees,
        "numba_cache_dirs": {k: str(v) for k, v in caches.items()},
        "rounds": args.rounds,
        "reps": args.reps,
        "load": os.getloadavg(),
    }
    (OUT / "result.json").write_text(json.dumps({"meta": meta, "fronts": summary}, indent=1))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 3.5))
        x = np.arange(len(keys))
        w = 0.8 / len(trees)
        for i, name in enumerate(trees):
            ax.bar(
                x + i * w,
                [summary[k]["median_ns_per_marker_step"][name] for k in keys],
                w,
                label=name,
            )
        ax.set_xticks(x + 0.4 - w / 2, keys, rotation=30)
        ax.set_ylabel("ns per marker-step (thread CPU)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(OUT / "ns_per_marker_step.png", dpi=120)
    except ImportError:  # pragma: no cover
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
