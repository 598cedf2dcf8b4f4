r"""Scaling of the polygon tracker: cost per step against markers and against clusters, with
topology detection, and the numba compile / cache-load time of a fresh process.

Measured (one core, ``NUMBA_NUM_THREADS=1``; both wall time and the thread's CPU time, the CPU
time being the fair single-core figure on a shared, loaded machine):

* **markers**: one round curve of M markers (M = 10^3 ... 10^6, spacing 0.5): the compiled
  stepper alone (``StepperState.advance``: geometry, assembly, cyclic solve, closure) per step,
  and one topology detection call (``Topology.needs_surgery``: segment table, loop areas,
  spatial hash on the torus) per call;
* **clusters**: N = 10 ... 10^4 round clusters of random radius (R uniform in [4, 6], spacing
  0.5, ~63 markers each, on a jittered grid) under the area closure, so small ones shrink
  and large ones grow: the same two timings plus a full ``Simulation.run`` with the topology
  hook (chunks, remesh checks, detection at the hook's displacement budget, Python between
  chunks), reported per step and per marker-step;
* fitted exponents: least-squares slope of log(cost) against log(M) (goal <= 1.1);
* **compile time**: a fresh Python process with an empty ``NUMBA_CACHE_DIR`` imports the
  package, builds two circles and runs a Simulation with the topology hook through a
  vanishing (first run: every kernel is compiled); a second fresh process with the same cache
  folder does the same (cache load only; goal <= 2 s). Also ``import sharpfront`` alone.

Usage: ``python validation/bench_scaling.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import bench_main, figure_path  # noqa: E402

from sharpfront import Params, Simulation  # noqa: E402
from sharpfront.front import FrontState  # noqa: E402

H = 0.5  # marker spacing of every scene here


def _loop(c, R, m):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    return np.c_[c[0] + R * np.cos(th), c[1] + R * np.sin(th)]


def one_curve(m: int, spacing: float = H) -> FrontState:
    """One round curve of ``m`` markers in a box 3 radii wide."""
    R = spacing * m / (2 * np.pi)
    L = 3.0 * R
    return FrontState.from_curves([_loop((L / 2, L / 2), R, m)], L)


def many_clusters(n: int, rng: np.random.Generator, spacing: float = H) -> FrontState:
    """``n`` round clusters, R uniform in [4, 6], on a jittered square grid of pitch 16."""
    g = int(math.ceil(math.sqrt(n)))
    pitch = 16.0
    L = g * pitch
    radii = rng.uniform(4.0, 6.0, n)
    jit = rng.uniform(-1.5, 1.5, (n, 2))
    curves = []
    for i in range(n):
        c = ((i % g + 0.5) * pitch + jit[i, 0], (i // g + 0.5) * pitch + jit[i, 1])
        m = max(8, int(round(2 * np.pi * radii[i] / spacing)))
        curves.append(_loop(c, radii[i], m))
    return FrontState.from_curves(curves, L)


def _best(fn, repeats: int) -> tuple[float, float]:
    """Best wall and best thread-CPU seconds of ``fn()`` over ``repeats`` calls."""
    bw = bc = math.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        bw = min(bw, time.perf_counter() - t0)
        bc = min(bc, time.thread_time() - c0)
    return bw, bc


def stepper_cost(front: FrontState, n_steps: int, repeats: int = 3) -> tuple[float, float]:
    """(wall, CPU) seconds per step of the compiled stepper alone."""
    from sharpfront.stepper import StepperState

    shift = front.L * front.winding.astype(float)
    h = float(np.median(front.perimeters() / front.curve_sizes()))
    # the cost per step does not depend on dt; the simulated time stays short (<= 0.5) so that
    # no loop comes near vanishing during the timing
    dt = min(0.1 * h * h, 0.5 / (n_steps + 2))
    kw = dict(
        target=float(np.sum(front.signed_areas())), lin=0.0, h_lo=0.0, h_hi=np.inf, area_min=0.0
    )
    st = StepperState(front.points, front.offsets, shift, np.zeros(0), np.zeros(0))
    st.advance(dt, 2, **kw)  # warm-up (cache load) and BDF2 history

    def go():
        s2 = st.copy()
        steps, flag, *_ = s2.advance(dt, n_steps, **kw)
        if steps != n_steps or flag != 0:
            raise RuntimeError(f"stepper stopped early: steps {steps}, flag {flag}")

    w, c = _best(go, repeats)
    return w / n_steps, c / n_steps


def detect_cost(front: FrontState, repeats: int = 3) -> tuple[float, float, bool]:
    """(wall, CPU) seconds of one ``Topology.needs_surgery`` call, and its answer."""
    from sharpfront.topology import Topology

    topo = Topology()
    ans = topo.needs_surgery(front, H)  # warm-up
    w, c = _best(lambda: topo.needs_surgery(front, H), repeats)
    return w, c, bool(ans)


def simulation_cost(front: FrontState, n_steps: int) -> dict:
    """A full ``Simulation.run`` with the topology hook, area closure, default step rule."""
    from sharpfront.topology import Topology

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=front.L)
    sim = Simulation(front, p, closure="area", spacing=H, topology=Topology())
    dt = sim.dt
    sim.run(2 * dt)  # warm-up
    s0 = sim.step_count
    t_end = sim.t + n_steps * dt
    t0, c0 = time.perf_counter(), time.thread_time()
    res = sim.run(t_end)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    steps = sim.step_count - s0
    m = sim.front.n_markers
    return {
        "status": res.status,
        "steps": steps,
        "dt": dt,
        "wall_s_per_step": wall / max(steps, 1),
        "cpu_s_per_step": cpu / max(steps, 1),
        "marker_steps_per_wall_s": m * steps / wall,
        "marker_steps_per_cpu_s": m * steps / cpu,
        "events": len(sim.event_log),
    }


_STARTUP = textwrap.dedent(
    """
    import time
    t0 = time.perf_counter()
    import numpy as np
    import sharpfront
    from sharpfront import Params, Simulation, scenes
    from sharpfront.topology import Topology
    t_import = time.perf_counter() - t0
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=60.0)
    fr = scenes.two_circles(60.0, 10.0, 4.0, 6.0, spacing=0.5)
    sim = Simulation(fr, p, closure="area", spacing=0.5, topology=Topology())
    res = sim.run(12.0)
    kinds = sorted({r[1] for r in sim.event_log.rows()})
    print("RESULT", time.perf_counter() - t0, t_import, res.status, ",".join(kinds))
    """
)


def startup_times(repeats: int) -> dict:
    """Fresh-process times: first run with an empty numba cache, then runs with it filled."""
    out = {"first_s": [], "second_s": [], "import_s": [], "events": ""}
    with tempfile.TemporaryDirectory(prefix="sf_numba_cache_") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        for k in range(1 + repeats):
            r = subprocess.run(
                [sys.executable, "-c", _STARTUP], env=env, capture_output=True, text=True,
                timeout=900,
            )  # fmt: skip
            line = [s for s in r.stdout.splitlines() if s.startswith("RESULT")]
            if r.returncode != 0 or not line:
                raise RuntimeError(f"start-up run failed: {r.stderr[-2000:]}")
            _, tot, timp, status, kinds = line[0].split(" ")
            (out["first_s"] if k == 0 else out["second_s"]).append(float(tot))
            out["events"] = kinds
            out["status"] = status
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "import sharpfront"], env=env, check=True)
            out["import_s"].append(time.perf_counter() - t0)
    return out


def _fit(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    load0 = os.getloadavg()
    budget = 1e6 if quick else 5e6  # marker-steps per stepper timing
    rng = np.random.default_rng(8)
    Ms = [1000, 10_000, 100_000] if quick else [1000, 10_000, 100_000, 1_000_000]
    Ns = [10, 100, 1000] if quick else [10, 100, 1000, 10_000]
    rows = []
    for m in Ms:
        fr = one_curve(m)
        n = max(3, int(budget / m))
        sw, sc = stepper_cost(fr, n)
        dw, dc, _ = detect_cost(fr)
        rows.append({"case": f"1 curve x {m}", "sweep": "markers", "markers": fr.n_markers,
                     "curves": 1, "steps": n, "stepper_cpu_s_per_step": sc,
                     "stepper_wall_s_per_step": sw, "detect_cpu_s": dc, "detect_wall_s": dw,
                     "stepper_marker_steps_per_cpu_s": fr.n_markers / sc})  # fmt: skip
        print(f"M = {m:8d}: stepper {sc * 1e3:9.3f} ms/step (CPU), "
              f"{fr.n_markers / sc / 1e6:6.2f} M marker-steps/CPU s; detect {dc * 1e3:8.3f} ms",
              flush=True)  # fmt: skip
    for k in Ns:
        fr = many_clusters(k, rng)
        n = max(3, int(budget / fr.n_markers))
        sw, sc = stepper_cost(fr, n)
        dw, dc, ans = detect_cost(fr)
        sim = simulation_cost(fr, 10 if quick else 20)
        rows.append({"case": f"{k} clusters", "sweep": "clusters", "markers": fr.n_markers,
                     "curves": k, "steps": n, "stepper_cpu_s_per_step": sc,
                     "stepper_wall_s_per_step": sw, "detect_cpu_s": dc, "detect_wall_s": dw,
                     "stepper_marker_steps_per_cpu_s": fr.n_markers / sc,
                     "sim_status": sim["status"], "sim_steps": sim["steps"],
                     "sim_cpu_s_per_step": sim["cpu_s_per_step"],
                     "sim_wall_s_per_step": sim["wall_s_per_step"],
                     "sim_marker_steps_per_cpu_s": sim["marker_steps_per_cpu_s"],
                     "sim_marker_steps_per_wall_s": sim["marker_steps_per_wall_s"],
                     "sim_events": sim["events"]})  # fmt: skip
        print(f"N = {k:6d} ({fr.n_markers} markers): stepper {sc * 1e3:8.3f} ms/step, "
              f"detect {dc * 1e3:8.3f} ms, Simulation.run {sim['cpu_s_per_step'] * 1e3:8.3f} "
              f"ms/step (CPU; {sim['marker_steps_per_cpu_s'] / 1e6:.2f} M marker-steps/CPU s, "
              f"{sim['marker_steps_per_wall_s'] / 1e6:.2f} M per wall s)", flush=True)  # fmt: skip
    expo = {}
    for sweep in ("markers", "clusters"):
        rr = [r for r in rows if r["sweep"] == sweep]
        M = [r["markers"] for r in rr]
        expo[f"stepper_vs_{sweep}"] = _fit(M, [r["stepper_cpu_s_per_step"] for r in rr])
        expo[f"detect_vs_{sweep}"] = _fit(M, [r["detect_cpu_s"] for r in rr])
        if sweep == "clusters":
            expo["simulation_vs_clusters"] = _fit(M, [r["sim_cpu_s_per_step"] for r in rr])
    print("fitted exponents (CPU time against markers):", expo, flush=True)
    st = startup_times(2 if quick else 3)
    print(f"start-up (fresh process, import + Simulation with topology through a vanishing): "
          f"first {st['first_s'][0]:.1f} s (empty numba cache), then "
          f"{min(st['second_s']):.2f} s (cache filled); import sharpfront "
          f"{min(st['import_s']):.2f} s", flush=True)  # fmt: skip

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for sweep, mk in (("markers", "o"), ("clusters", "s")):
        rr = [r for r in rows if r["sweep"] == sweep]
        M = np.array([r["markers"] for r in rr], float)
        ax[0].loglog(
            M,
            [r["stepper_cpu_s_per_step"] for r in rr],
            mk + "-",
            label=f"stepper, {sweep} (slope {expo[f'stepper_vs_{sweep}']:.2f})",
        )
        ax[0].loglog(
            M,
            [r["detect_cpu_s"] for r in rr],
            mk + "--",
            label=f"detection, {sweep} (slope {expo[f'detect_vs_{sweep}']:.2f})",
        )
        if sweep == "clusters":
            ax[0].loglog(
                M,
                [r["sim_cpu_s_per_step"] for r in rr],
                mk + ":",
                label=f"Simulation.run/step (slope {expo['simulation_vs_clusters']:.2f})",
            )
    Mref = np.array([1e3, 1e6])
    ax[0].loglog(Mref, Mref / 1e7, "k-", lw=0.6, label=r"$10^7$ marker-steps/s")
    ax[0].set_xlabel("total markers M")
    ax[0].set_ylabel("CPU seconds per step / per call")
    ax[0].legend(fontsize=7)
    ax[0].grid(True, which="both", alpha=0.3)
    ax[1].bar(["first run\n(compile)", "second run\n(cache)", "import\nsharpfront"],
              [st["first_s"][0], min(st["second_s"]), min(st["import_s"])],
              color=["C3", "C2", "C0"])  # fmt: skip
    ax[1].axhline(2.0, color="k", lw=0.8, ls="--", label="goal 2 s (second run)")
    ax[1].set_ylabel("wall seconds (fresh process)")
    ax[1].legend()
    ax[1].set_title(f"load average {load0[0]:.1f} on {os.cpu_count()} cores")
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "bench_scaling"), dpi=100)
    plt.close(fig)
    return {
        "rows": rows,
        "exponents": expo,
        "exponent_goal": 1.1,
        "startup": st,
        "startup_goal_s": 2.0,
        "spacing": H,
        "target_marker_steps_per_s": 1e7,
        "load_average_start": load0,
        "load_average_end": os.getloadavg(),
        "notes": "CPU = thread CPU time of this process (single thread); wall times are "
        "inflated by the other processes on the machine (see load averages).",
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
