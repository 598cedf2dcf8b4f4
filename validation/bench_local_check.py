"""Cost of the compiled local contact check (``_spatial.local_check``) inside real runs.

Two scenes, each run once per call of this script, with the polygon tracker's defaults
(``Topology()``: local checks, ``local_radius = 3``):

* ``coarsening``: the 10^4 -> 10^2 coarsening of docs/performance.md §5 (radii 2.5-4.5, area
  fraction 0.2, h = 1, area closure, ``model="polygons"``; ``--quick``: 10^3 -> 10), run in
  growing ``run()`` windows as in the lead's ``prof10k.py``;
* ``hybrid``: ``validation/hybrid_vs_polygons.py``'s 10^3-cluster scene, ``model="auto"`` to
  t = 400 (``--quick``: t = 100).

Every call of the compiled kernel ``_local_check_kernel`` is timed on the thread's CPU clock
(``time.thread_time``), split into checks of every curve (start of each ``run()``) and
checks of a subset; the whole run's thread CPU, steps, marker-steps (``StepperState.advance``)
and events are recorded. ``BENCH_LC_SUMMARY=1`` hands the stepper's per-curve summary
(``StepperState.curve_box`` / ``curve_area`` / ``curve_perimeter`` when ``summary_ok`` and
the checked front is the state's markers) to ``local_check(summary=...)``, the call-site edit
this measures (the returned areas are then the stepper's, equal to the shoelace sums up to
rounding, so the event sequence may differ at round-off). ``BENCH_LC_SCENES=coarsening`` (or
``hybrid``) runs one scene.

Before/after: run the same script with ``PYTHONPATH`` on a ``git worktree`` of the old commit
(the kernel is wrapped by name, whatever its signature); compare on the same machine,
interleaved, CPU time. Writes ``bench_local_check.json`` and ``local_check_calls.png`` (per-call
times against the markers of the front).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from _common import bench_main, coarsening_simulation, figure_path


def _instrument(use_summary, sim_ref):
    """Wrap the kernel (timing) and, with ``use_summary``, ``local_check`` (the summary)."""
    from sharpfront import _spatial
    from sharpfront.stepper import StepperState

    log = []
    kern = _spatial._local_check_kernel

    def timed(pts, off, winding, L, Q, *rest):
        t0 = time.thread_time_ns()
        r = kern(pts, off, winding, L, Q, *rest)
        log.append((time.thread_time_ns() - t0, off.shape[0] - 1, pts.shape[0], Q.shape[0]))
        return r

    _spatial._local_check_kernel = timed
    lc = _spatial.local_check
    passed = [0, 0]

    def with_summary(front, *a, **k):
        st = sim_ref[0].state if sim_ref[0] is not None else None
        if (
            st is not None
            and getattr(st, "summary_ok", False)
            and np.shares_memory(front.points, st.X)
            and st.curve_area.shape == (front.n_curves,)
        ):
            k["summary"] = (st.curve_box, st.curve_area, st.curve_perimeter)
            passed[0] += 1
        else:
            passed[1] += 1
        return lc(front, *a, **k)

    if use_summary:
        _spatial.local_check = with_summary
    ms = [0]
    adv = StepperState.advance

    def counted(self, dt, n, **kw):
        r = adv(self, dt, n, **kw)
        ms[0] += r[0] * self.X.shape[0]
        return r

    StepperState.advance = counted

    def undo():
        _spatial._local_check_kernel = kern
        _spatial.local_check = lc
        StepperState.advance = adv

    return log, ms, passed, undo


def _coarsening(quick):
    n0 = 1000 if quick else 10000
    sim = coarsening_simulation(n0)

    def go():
        t_sim, sl = 0.0, 1.0
        while sim.observables()["clusters"] > n0 // 100:
            t_sim += sl
            sim.run(t_sim)
            sl = min(sl * 1.25, 0.2 * sim.t + 1.0)

    return f"{n0} -> {n0 // 100} coarsening", sim, go


def _hybrid(quick):
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import hybrid_vs_polygons as hv

    params, front = hv.make_scene(1000, seed=7)
    t_end = 100.0 if quick else 400.0
    box = [None]

    def go():
        box[0] = hv.run_model(params, front, "auto", t_end, np.linspace(0, t_end, 41))

    return f"hybrid auto, 10^3 scene, t = {t_end:g}", box, go


def _one(name, quick, use_summary):
    import sharpfront

    sim_ref = [None]
    if name == "hybrid":
        # warm (compile / cache load) outside the timing
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import hybrid_vs_polygons as hv

        p, f = hv.make_scene(1000, seed=7)
        hv.run_model(p, f, "auto", 20.0, np.linspace(0, 20, 3))
        label, box, go = _hybrid(quick)
        # the Simulation is made inside run_model: catch it for the summary hand-over
        from sharpfront import Simulation

        init = Simulation.__init__

        def keep(self, *a, **k):
            init(self, *a, **k)
            sim_ref[0] = self

        Simulation.__init__ = keep
    else:
        label, sim, go = _coarsening(quick)
        sim_ref[0] = sim
    log, ms, passed, undo = _instrument(use_summary, sim_ref)
    c0 = time.thread_time()
    try:
        go()
    finally:
        cpu = time.thread_time() - c0
        undo()
        if name == "hybrid":
            Simulation.__init__ = init
    a = np.array(log, float).reshape(-1, 4)
    full = a[:, 3] == a[:, 1]
    sim = sim_ref[0]
    row = {
        "scene": name,
        "label": label,
        "tree": str(Path(sharpfront.__file__).resolve().parents[1]),
        "summary_handed_in": bool(use_summary),
        "summary_calls": passed[0] if use_summary else 0,
        "cpu_s": cpu,
        "steps": int(sim.step_count),
        "marker_steps": int(ms[0]),
        "M_marker_steps_per_cpu_s": ms[0] / cpu / 1e6,
        "events": len(sim.event_log),
        "checks": int(a.shape[0]),
        "checks_every_curve": int(full.sum()),
        "kernel_s": a[:, 0].sum() / 1e9,
        "kernel_every_s": a[full, 0].sum() / 1e9,
        "kernel_subset_s": a[~full, 0].sum() / 1e9,
        "ms_per_check": a[:, 0].mean() / 1e6 if a.size else 0.0,
        "ms_per_subset_check_mean": a[~full, 0].mean() / 1e6 if (~full).any() else 0.0,
        "ms_per_subset_check_median": float(np.median(a[~full, 0])) / 1e6 if (~full).any() else 0.0,
        "load": os.getloadavg()[0],
    }
    print(
        f"{label} [{row['tree']}, summary {use_summary}]: cpu {cpu:.2f} s, {row['steps']} steps, "
        f"{ms[0] / 1e6:.1f} M marker-steps ({row['M_marker_steps_per_cpu_s']:.2f} M/s), "
        f"{row['events']} events; {row['checks']} checks ({row['checks_every_curve']} of "
        f"every curve): kernel {row['kernel_s']:.3f} s = {row['ms_per_check']:.3f} ms per "
        f"check; every-curve {row['kernel_every_s']:.3f} s, subset {row['kernel_subset_s']:.3f}"
        f" s ({row['ms_per_subset_check_mean']:.3f} mean / "
        f"{row['ms_per_subset_check_median']:.3f} median ms)",
        flush=True,
    )
    return row, a


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    use_summary = os.environ.get("BENCH_LC_SUMMARY", "0") == "1"
    scenes = os.environ.get("BENCH_LC_SCENES", "coarsening,hybrid").split(",")
    rows = []
    fig, ax = plt.subplots(figsize=(6, 4))
    for name in scenes:
        row, a = _one(name.strip(), quick, use_summary)
        rows.append(row)
        ax.loglog(a[:, 2], a[:, 0] / 1e6, ".", ms=2, label=f"{row['label']}")
    ax.set_xlabel("markers of the front")
    ax.set_ylabel("local check kernel, ms (thread CPU)")
    ax.set_title(f"local checks (summary handed in: {use_summary})", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "local_check_calls"), dpi=100)
    plt.close(fig)
    return {"rows": rows}


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
