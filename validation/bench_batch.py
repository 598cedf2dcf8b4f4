"""Per-event-batch bookkeeping of the 10^4 -> 10^2 coarsening run (issue #8), split by function.

Scene: the polygon tracker's coarsening benchmark (validation/_common.py
``coarsening_simulation``: 10^4 clusters, ``Topology()`` defaults, ``model="polygons"``), one
uninterrupted ``Simulation.run(819.2)`` (86 clusters left). Each round runs, per library tree,

* ``plain``: the run alone: thread CPU, steps, events, marker-steps (counted in
  ``StepperState.advance``) per CPU second, and a hash of the event log and final markers;
* ``split``: the same run with every bookkeeping function wrapped by a thread-CPU timer
  (exclusive times: a wrapped callee is not counted in its caller): ``observables``,
  ``_set_front``, ``Topology._drop``, ``_remesh``, ``_log_vanished``, ``EventLog.append`` /
  ``extend_columns`` and the compiled passes they call (names prefixed ``K``), next to
  ``advance``, ``Topology.apply`` and ``check_local`` for scale. The wrappers add ~1 us per
  call (~50 000 calls), so ``split`` totals run a little above ``plain``.

``--base TREE`` runs the same in alternating subprocesses with the library of another checkout
(``PYTHONPATH=TREE``, e.g. a ``git worktree`` of an older commit); names missing there are
skipped. ``--cache-root DIR`` gives each tree its own numba cache ``DIR/<tree name>``
(emptied first, then warmed by a small run, so no timed run compiles).

Usage::

    python validation/bench_batch.py [--base /tmp/wt] [--rounds 3] [--cache-root /tmp/nbc]
        [--n0 10000] [--t-end 819.2] [--quick] [--out DIR]

``--quick``: N0 = 1000 to t = 60, one round. Writes ``result.json`` and ``bookkeeping.png``
into ``--out`` (default ``validation/out/bench_batch/``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "out" / "bench_batch"
#: (module, owner attribute or None for a module function, name) of the timed functions
BOOK = (
    ("sharpfront.simulation", "Simulation", "observables"),
    ("sharpfront.simulation", "Simulation", "_set_front"),
    ("sharpfront.simulation", "Simulation", "_remesh"),
    ("sharpfront.simulation", "Simulation", "_log_vanished"),
    ("sharpfront.topology", "Topology", "_drop"),
    ("sharpfront.events", "EventLog", "append"),
    ("sharpfront.events", "EventLog", "extend_columns"),
)
KERNELS = (
    ("sharpfront._geometry_kernels", "_observables_kernel"),
    ("sharpfront._geometry_kernels", "_carry_state_kernel"),
    ("sharpfront._geometry_kernels", "_signed_areas"),
    ("sharpfront._geometry_kernels", "_perimeters"),
    ("sharpfront._events_kernels", "_compact_kernel"),
    ("sharpfront._events_kernels", "_carry_prev_kernel"),
    ("sharpfront.remesh", "_remesh"),
)
SCALE = (
    ("sharpfront.stepper", "StepperState", "advance"),
    ("sharpfront.topology", "Topology", "apply"),
    ("sharpfront.topology", "Topology", "check_local"),
)


def worker(n0: int, t_end: float, split: bool) -> dict:
    """One run of the scene; with ``split`` the exclusive thread CPU of each timed function."""
    import importlib

    sys.path.insert(0, str(HERE))
    from _common import coarsening_simulation, counting_marker_steps

    sim = coarsening_simulation(n0)
    acc: dict[str, float] = {}
    stack: list[float] = []
    tt = time.thread_time

    def timed(f, key):
        def w(*a, **k):
            t0 = tt()
            stack.append(0.0)
            try:
                return f(*a, **k)
            finally:
                d = tt() - t0
                inner = stack.pop()
                acc[key] = acc.get(key, 0.0) + d - inner
                if stack:
                    stack[-1] += d

        return w

    if split:
        for mod, owner, name in BOOK + SCALE:
            cls = getattr(importlib.import_module(mod), owner)
            raw = cls.__dict__.get(name)
            if raw is None:
                continue  # not in this tree
            if isinstance(raw, staticmethod):
                setattr(cls, name, staticmethod(timed(raw.__func__, name)))
            else:
                setattr(cls, name, timed(raw, name))
        for mod, name in KERNELS:
            m = importlib.import_module(mod)
            if hasattr(m, name):  # the callers import them from the module at call time
                setattr(m, name, timed(getattr(m, name), "K" + name))
    with counting_marker_steps() as ms:
        c0 = tt()
        sim.run(t_end)
        cpu = tt() - c0
    h = hashlib.sha1(repr(list(sim.event_log.rows())).encode())
    h.update(sim.state.X.tobytes() + sim.state.Xp.tobytes())
    book = {k: v for k, v in acc.items() if k not in {s[2] for s in SCALE}}
    return {
        "cpu": cpu,
        "steps": sim.step_count,
        "events": len(sim.event_log),
        "marker_steps": ms[0],
        "rate": ms[0] / cpu,
        "hash": h.hexdigest()[:16],
        "split": acc,
        "bookkeeping": float(sum(book.values())),
    }


def _run(tree, cache, args, split):
    env = dict(os.environ, PYTHONPATH=tree)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    cmd = [sys.executable, __file__, "--worker", "--n0", str(args[0]), "--t-end", str(args[1])]
    p = subprocess.run(cmd + (["--split"] if split else []), env=env, capture_output=True,
                       text=True, check=True)  # fmt: skip
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="checkout to compare against (PYTHONPATH)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating subprocess rounds")
    ap.add_argument("--n0", type=int, default=10000)
    ap.add_argument("--t-end", type=float, default=819.2)
    ap.add_argument("--cache-root", default=None, help="per-tree NUMBA_CACHE_DIR under this")
    ap.add_argument("--quick", action="store_true", help="N0 = 1000 to t = 60, one round")
    ap.add_argument("--out", default=str(OUT), help="output folder")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--split", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.quick and not args.worker:
        args.n0, args.t_end, args.rounds = 1000, 60.0, 1
    if args.n0 < 10 or not args.t_end > 0:
        raise ValueError(f"--n0 must be >= 10 and --t-end > 0, got {args.n0}, {args.t_end}")
    if args.worker:
        print(json.dumps(worker(args.n0, args.t_end, args.split)))
        return 0
    trees = {"now": str(HERE.parent)}
    if args.base:
        trees = {"base": str(Path(args.base).resolve()), **trees}
    caches = {k: None for k in trees}
    if args.cache_root:
        import shutil

        for name in trees:
            caches[name] = Path(args.cache_root).resolve() / name
            shutil.rmtree(caches[name], ignore_errors=True)
            caches[name].mkdir(parents=True)
    for name, tree in trees.items():  # warm each cache (compiles outside the timed runs)
        _run(tree, caches[name], (200, 10.0), False)
    runs = {k: {"plain": [], "split": []} for k in trees}
    for r in range(args.rounds):
        for name, tree in trees.items():
            for mode in ("plain", "split"):
                res = _run(tree, caches[name], (args.n0, args.t_end), mode == "split")
                runs[name][mode].append(res)
                print(
                    f"round {r + 1} {name:>4} {mode:>5}: cpu {res['cpu']:6.2f} s, "
                    f"{res['steps']} steps, {res['events']} events, "
                    f"{res['rate'] / 1e6:5.2f} M marker-steps/CPU s"
                    + (f", bookkeeping {res['bookkeeping']:.3f} s" if mode == "split" else "")
                    + f"  [{res['hash']}]"
                )
    summary = {}
    for name in trees:
        sp = runs[name]["split"]
        keys = sorted({k for r in sp for k in r["split"]})
        summary[name] = {
            "cpu_plain": [r["cpu"] for r in runs[name]["plain"]],
            "rate_plain": [r["rate"] for r in runs[name]["plain"]],
            "bookkeeping": [r["bookkeeping"] for r in sp],
            "median_split": {
                k: float(np.median([r["split"].get(k, 0.0) for r in sp])) for k in keys
            },
            "steps": sp[0]["steps"],
            "events": sp[0]["events"],
            "hash": sp[0]["hash"],
        }
    print()
    for name, s in summary.items():
        print(
            f"{name:>4}: plain CPU {', '.join(f'{v:.2f}' for v in s['cpu_plain'])} s; "
            f"bookkeeping {', '.join(f'{v:.3f}' for v in s['bookkeeping'])} s; "
            f"{s['steps']} steps, {s['events']} events"
        )
        print("      " + ", ".join(f"{k} {v:.3f}" for k, v in s["median_split"].items()))
    if "base" in summary:
        pb, pn = summary["base"]["cpu_plain"], summary["now"]["cpu_plain"]
        bb, bn = summary["base"]["bookkeeping"], summary["now"]["bookkeeping"]
        print(f"pairs base/now: CPU {', '.join(f'{a / b:.3f}' for a, b in zip(pb, pn))}; "
              f"bookkeeping {', '.join(f'{a / b:.2f}' for a, b in zip(bb, bn))}")  # fmt: skip
        same = summary["base"]["hash"] == summary["now"]["hash"]
        print(f"same event log and final markers: {same}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "trees": trees,
        "numba_cache_dirs": {k: str(v) for k, v in caches.items()},
        "rounds": args.rounds,
        "n0": args.n0,
        "t_end": args.t_end,
        "load": os.getloadavg(),
    }
    (out / "result.json").write_text(json.dumps({"meta": meta, "runs": runs, "summary": summary}))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        keys = sorted(
            {
                k
                for s in summary.values()
                for k in s["median_split"]
                if k not in {x[2] for x in SCALE}
            }
        )
        fig, ax = plt.subplots(figsize=(8, 3.8))
        x = np.arange(len(keys))
        w = 0.8 / len(summary)
        for i, (name, s) in enumerate(summary.items()):
            ax.bar(x + i * w, [s["median_split"].get(k, 0.0) for k in keys], w, label=name)
        ax.set_xticks(x + 0.4 - w / 2, keys, rotation=35, ha="right")
        ax.set_ylabel("thread CPU per run [s] (median)")
        ax.set_title(f"per-event-batch bookkeeping, N0 = {args.n0}, run({args.t_end})")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "bookkeeping.png", dpi=120)
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        pass
    print(f"wrote {out / 'result.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
