"""Polygon marker-steps of "auto" against all-polygons on the hybrid's ripening scene (issue #10).

The wall-time ratio polygons/auto that issue #10 asks for (>= 10x) is bounded by how much
polygon work "auto" keeps: with an equal cost per marker-step the CPU ratio cannot exceed the
ratio of the two runs' marker-steps. This benchmark counts them on the scene of
``validation/hybrid_vs_polygons.py`` (1000 clusters to t = 400; ``--quick``: 300 to t = 300),
for all-polygons and for "auto" at tolerances 0.2 (the default), 0.3 and 0.5, and says why
auto's loops stay polygons: at every switcher check (after it has switched) each remaining loop
is counted as *shaped* (shape error above the tolerance: a merger product still relaxing) or
*near* (round enough, but another interface is within the margin); both are time-averaged over
the run (each check's count held until the next check).

Also recorded per run: steps, compiled chunks, process CPU of ``Simulation.run`` and the thread
CPU of the compiled chunks (``StepperState.advance``), so that the cost per polygon
marker-step of either model can be read off. Prints the figures and writes
``bench_hybrid_markers.json`` and ``marker_budget.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _common import bench_main, figure_path
from hybrid_vs_polygons import make_scene, run_model

TOLERANCES = (0.2, 0.3, 0.5)


def _counted_run(params, front, model, t_end, tolerance=None):
    """One run with marker-step counting (and, for auto, the per-check reasons)."""
    from sharpfront.hybrid import ModelSwitcher, shape_errors
    from sharpfront.stepper import StepperState

    chunks = []
    checks = []
    advance = StepperState.advance
    check = ModelSwitcher.check

    def counted_advance(self, dt, n_steps, **kw):
        c0 = time.thread_time()
        r = advance(self, dt, n_steps, **kw)
        chunks.append((self.X.shape[0], self.S.size, r[0], time.thread_time() - c0))
        return r

    def counted_check(self, sim, horizon=None):
        r = check(self, sim, horizon)
        fr = sim._front_view()
        shaped = near = 0
        if fr.n_curves:
            se = shape_errors(fr)
            m = np.diff(fr.offsets)
            s = se["error"] > self.tolerance
            shaped, near = int(m[s].sum()), int(m[~s].sum())
        checks.append((float(sim.t), shaped, near))
        return r

    StepperState.advance = counted_advance
    ModelSwitcher.check = counted_check
    try:
        kw = {} if tolerance is None else {"tolerance": tolerance}
        out = run_model(params, front, model, t_end, np.linspace(0.0, t_end, 41), **kw)
    finally:
        StepperState.advance = advance
        ModelSwitcher.check = check
    a = np.array(chunks, dtype=float).reshape(-1, 4)
    steps = a[:, 2]
    row = {
        "model": model,
        "tolerance": tolerance,
        "steps": int(out["n_steps"]),
        "chunks": int(a.shape[0]),
        "cpu_s": float(out["cpu_s"]),
        "chunk_cpu_s": float(a[:, 3].sum()),
        "marker_steps": float(np.sum(a[:, 0] * steps)),
        "mean_polygon_markers": float(np.sum(a[:, 0] * steps) / max(steps.sum(), 1.0)),
        "mean_circles": float(np.sum(a[:, 1] * steps) / max(steps.sum(), 1.0)),
        "N_end": int(out["N"][-1]),
    }
    if checks:
        c = np.array(checks)
        w = np.diff(c[:, 0], append=t_end)
        row["time_avg_shaped_markers"] = float(np.sum(c[:, 1] * w) / w.sum())
        row["time_avg_near_markers"] = float(np.sum(c[:, 2] * w) / w.sum())
        row["check_series"] = {"t": c[:, 0], "shaped": c[:, 1], "near": c[:, 2]}
    return row


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    n_clusters, t_end = (300, 300.0) if quick else (1000, 400.0)
    params, front = make_scene(n_clusters, seed=7)
    pw, fw = make_scene(12, seed=1)
    for m in ("polygons", "auto"):  # compile / load every kernel first
        run_model(pw, fw, m, 20.0, np.linspace(0, 20.0, 3))
    ref = _counted_run(params, front, "polygons", t_end)
    rows = [ref]
    for tol in TOLERANCES:
        rows.append(_counted_run(params, front, "auto", t_end, tolerance=tol))
    for r in rows:
        r["marker_step_ratio"] = ref["marker_steps"] / r["marker_steps"]
        r["cpu_ratio"] = ref["cpu_s"] / r["cpu_s"]
        r["ns_per_polygon_marker_step"] = 1e9 * r["cpu_s"] / r["marker_steps"]
        r["chunk_ns_per_polygon_marker_step"] = 1e9 * r["chunk_cpu_s"] / r["marker_steps"]
        extra = ""
        if r["model"] == "auto":
            extra = (
                f", time-averaged polygon markers {r['time_avg_shaped_markers']:.0f} shaped + "
                f"{r['time_avg_near_markers']:.0f} near"
            )
        print(
            f"{r['model']:8s} tol={r['tolerance']}: {r['steps']} steps, {r['chunks']} chunks, "
            f"{r['marker_steps'] / 1e6:.2f} M marker-steps (mean {r['mean_polygon_markers']:.0f} "
            f"polygon markers, {r['mean_circles']:.0f} circles), CPU {r['cpu_s']:.2f} s "
            f"(chunks {r['chunk_cpu_s']:.3f} s), marker-step ratio {r['marker_step_ratio']:.2f}, "
            f"CPU ratio {r['cpu_ratio']:.2f}{extra}"
        )
    # a 10x CPU ratio needs auto's whole cost per polygon marker-step at or below this
    budget_ns = 1e9 * ref["cpu_s"] / 10.0 / rows[1]["marker_steps"]
    print(
        f"10x at the default tolerance needs auto <= {ref['cpu_s'] / 10:.3f} s CPU: "
        f"{budget_ns:.0f} ns per polygon marker-step for everything (the reference spends "
        f"{ref['ns_per_polygon_marker_step']:.0f}; auto's compiled chunks alone "
        f"{rows[1]['chunk_ns_per_polygon_marker_step']:.0f})"
    )
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for r in rows[1:]:
        s = r["check_series"]
        ax[0].step(s["t"], s["shaped"] + s["near"], where="post", label=f"auto {r['tolerance']}")
    s = rows[1]["check_series"]
    ax[0].step(s["t"], s["shaped"], where="post", ls="--", c="k", lw=0.8,
               label="0.2: shaped only")  # fmt: skip
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("polygon markers at switcher checks")
    ax[0].legend(fontsize=7)
    lab = ["polygons"] + [f"auto {t}" for t in TOLERANCES]
    x = np.arange(len(rows))
    ax[1].bar(x - 0.2, [r["marker_step_ratio"] for r in rows], 0.4, label="marker-step ratio")
    ax[1].bar(x + 0.2, [r["cpu_ratio"] for r in rows], 0.4, label="CPU ratio")
    ax[1].axhline(10.0, c="r", lw=0.8, ls=":")
    ax[1].set_xticks(x, lab)
    ax[1].set_ylabel("polygons / model")
    ax[1].legend(fontsize=7)
    fig.suptitle(f"{n_clusters} clusters to t = {t_end:g}: polygon work kept by auto", fontsize=9)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "marker_budget"), dpi=110)
    plt.close(fig)
    return {
        "n_clusters": n_clusters,
        "t_end": t_end,
        "runs": rows,
        "budget_ns_per_polygon_marker_step_for_10x": budget_ns,
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
