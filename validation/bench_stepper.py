"""Stepper throughput: marker-steps per second on one core, and the cost exponent in markers.

Cases: 10^3 curves x 64 markers, one curve of 10^5 markers (the issue's two targets), and a
sweep of single curves (M = 10^3 .. 3 10^5) and of 64-marker curve counts for the exponent of
time per step against total markers (least-squares slope of log t against log M). The timed
region is the compiled loop alone (``StepperState.advance``: geometry, BGN assembly, cyclic
block solve for two right-hand sides, exact quadratic closure, checks), best of 3 repeats,
after a warm-up call; wall time and the thread's CPU time are both recorded (the CPU time is
the fair single-core figure on a shared, loaded machine; the exponent uses it); plus one ``Simulation.run`` of the 10^3 x 64 case to show the Python
overhead between chunks (intervals of 10 steps).

Usage: ``python validation/bench_stepper.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import bench_main, figure_path  # noqa: E402

from sharpfront import Params, Simulation  # noqa: E402
from sharpfront.front import FrontState  # noqa: E402
from sharpfront.stepper import StepperState  # noqa: E402


def _loop(c, R, m):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    return np.c_[c[0] + R * np.cos(th), c[1] + R * np.sin(th)]


def front_many(n_curves, m=64, spacing=0.5):
    R = spacing * m / (2 * np.pi)
    g = int(math.ceil(math.sqrt(n_curves)))
    L = g * 3.0 * R
    curves = [_loop(((i % g + 0.5) * L / g, (i // g + 0.5) * L / g), R, m) for i in range(n_curves)]
    return FrontState.from_curves(curves, L)


def front_one(m, spacing=0.5):
    R = spacing * m / (2 * np.pi)
    L = 3.0 * R
    return FrontState.from_curves([_loop((L / 2, L / 2), R, m)], L)


def time_stepper(front, n_steps, repeats=3):
    shift = front.L * front.winding.astype(float)
    h = float(np.median(front.perimeters() / front.curve_sizes()))
    dt = 0.1 * h * h  # the cost per step does not depend on dt; short runs stay far from vanishing
    target = float(np.sum(front.signed_areas()))
    kw = dict(target=target, lin=0.0, h_lo=0.0, h_hi=np.inf, area_min=0.0)
    st = StepperState(front.points, front.offsets, shift, np.zeros(0), np.zeros(0))
    st.advance(dt, 2, **kw)  # warm-up (compile/cache load) and BDF2 history
    best = np.inf
    best_cpu = np.inf
    for _ in range(repeats):
        s2 = st.copy()
        t0 = time.perf_counter()
        c0 = time.thread_time()
        steps, flag, *_ = s2.advance(dt, n_steps, **kw)
        el = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        assert steps == n_steps and flag == 0, (steps, flag)
        best = min(best, el)
        best_cpu = min(best_cpu, cpu)
    return best / n_steps, best_cpu / n_steps


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    rows = []
    budget = 2e6 if quick else 1e7  # marker-steps per timing
    targets = {"1e3 curves x 64": front_many(1000), "1 curve x 1e5": front_one(100_000)}
    for name, fr in targets.items():
        n = max(3, int(budget / fr.n_markers))
        tps, cps = time_stepper(fr, n)
        rows.append(
            {
                "case": name,
                "markers": fr.n_markers,
                "curves": fr.n_curves,
                "steps": n,
                "s_per_step": tps,
                "cpu_s_per_step": cps,
                "marker_steps_per_s": fr.n_markers / tps,
                "marker_steps_per_cpu_s": fr.n_markers / cps,
            }
        )
    singles = [1000, 10_000, 100_000] if quick else [1000, 3000, 10_000, 30_000, 100_000, 300_000]
    manys = [10, 100, 1000] if quick else [10, 100, 1000, 10_000]
    sweep = {"single": [], "many": []}
    for m in singles:
        fr = front_one(m)
        tps = time_stepper(fr, max(3, int(budget / m)))[1]
        sweep["single"].append((m, tps))
    for k in manys:
        fr = front_many(k)
        tps = time_stepper(fr, max(3, int(budget / fr.n_markers)))[1]
        sweep["many"].append((fr.n_markers, tps))
    expo = {}
    for key, pts in sweep.items():
        M = np.array([p[0] for p in pts], float)
        t = np.array([p[1] for p in pts])
        expo[key] = float(np.polyfit(np.log(M), np.log(t), 1)[0])
    # Simulation.run overhead for the 10^3 x 64 case (chunks of 10 steps)
    P = Params(n_star=0.2, C=0.3125, eps=0.3, L=targets["1e3 curves x 64"].L)
    fr = targets["1e3 curves x 64"]
    dt = 0.025
    sim = Simulation(fr, P, closure="area", spacing=0.5, dt=dt, model="polygons")
    sim.run(2 * dt)
    t0 = time.perf_counter()
    res = sim.run(2 * dt + dt * (20 if quick else 100), trackers=())
    el = time.perf_counter() - t0
    sim_rate = fr.n_markers * res.n_steps / el
    fig, ax = plt.subplots(figsize=(5, 4))
    for key, pts in sweep.items():
        M = np.array([p[0] for p in pts], float)
        t = np.array([p[1] for p in pts])
        ax.loglog(M, t, "o-", label=f"{key} (exponent {expo[key]:.2f})")
    ax.set_xlabel("total markers M")
    ax.set_ylabel("CPU seconds per step")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "bench_stepper"), dpi=120)
    plt.close(fig)
    for r in rows:
        print(
            f"{r['case']:18s} {r['marker_steps_per_s'] / 1e6:8.2f} M marker-steps/s (wall), "
            f"{r['marker_steps_per_cpu_s'] / 1e6:8.2f} M per CPU second"
        )
    print(f"exponents: {expo}; Simulation.run (1e3 x 64): {sim_rate / 1e6:.2f} M marker-steps/s")
    return {
        "rows": rows,
        "sweep": {k: [{"markers": m, "s_per_step": t} for m, t in v] for k, v in sweep.items()},
        "exponent": expo,
        "simulation_run_marker_steps_per_s": sim_rate,
        "target_marker_steps_per_s": 1e7,
        "load_average": os.getloadavg(),
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
