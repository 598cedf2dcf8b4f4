r"""Benchmark: a polygon scene of 10^4 clusters coarsens to 10^2 (target <= 10 min on 2 cores).

Scene: ``N0`` random non-overlapping circular clusters (radii uniform in [2.5, 4.5], marker
spacing h = 1, area fraction 0.2) in a periodic box, area closure, n* = 0.2, C = 0.3125, with the
:class:`~sharpfront.topology.Topology` hook (contacts merge, small loops go to the circle law).
The run advances in slices of simulated time until at most ``N0 / 100`` clusters remain (polygons
and circles counted together). Reported: wall time to the target, the time spent inside the
topology hook (detection and surgery separately), steps, events per kind, markers over time.

``--quick``: N0 = 1000 -> 10. The environment variable ``BENCH_TOPOLOGY_N0`` overrides N0;
``BENCH_TOPOLOGY_VANISH`` (``ode``, the default, ``step`` or ``exact``) picks the Simulation's
circle vanishing mode; ``BENCH_TOPOLOGY_LOCAL=0``/``1`` switches the local (per-curve)
contact checks off/on (``Topology(local_checks=...)``, default on; docs/topology.md section 2). Also reported: marker-steps computed by the compiled stepper (every
``StepperState.advance`` call, trial steps of ``exact``/``step`` included) per CPU second. The run stops at 600 s wall (the target; ``BENCH_TOPOLOGY_WALL_CAP`` overrides)
and reports how far it got if the target count is not reached by then.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
from _common import bench_main, figure_path


def _timed_topology():
    from sharpfront.topology import Topology

    class TimedTopology(Topology):
        """Topology that accumulates the wall time of its two entry points."""

        t_detect = 0.0
        t_apply = 0.0
        n_detect = 0
        n_apply = 0

        def needs_surgery(self, front, spacing):
            t0 = time.perf_counter()
            try:
                return super().needs_surgery(front, spacing)
            finally:
                self.t_detect += time.perf_counter() - t0
                self.n_detect += 1

        def check_local(self, front, spacing, curves, U, lim):
            t0 = time.perf_counter()
            try:
                return super().check_local(front, spacing, curves, U, lim)
            finally:
                self.t_detect += time.perf_counter() - t0
                self.n_detect += 1

        def apply(self, front, t, log, spacing=None, contacts=True):
            t0 = time.perf_counter()
            try:
                return super().apply(front, t, log, spacing, contacts)
            finally:
                self.t_apply += time.perf_counter() - t0
                self.n_apply += 1

    flag = os.environ.get("BENCH_TOPOLOGY_LOCAL")
    if flag is None:
        return TimedTopology()  # the library default (local checks on)
    return TimedTopology(local_checks=flag == "1")


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    from sharpfront import Params, Simulation, scenes

    N0 = int(os.environ.get("BENCH_TOPOLOGY_N0", 1000 if quick else 10_000))
    target = N0 // 100
    vanish = os.environ.get("BENCH_TOPOLOGY_VANISH", "ode")
    # the target itself: report how far the run got if it is not reached (on a loaded machine
    # BENCH_TOPOLOGY_WALL_CAP lets the run go on, so that its CPU time to the target is known)
    wall_cap = float(os.environ.get("BENCH_TOPOLOGY_WALL_CAP", 600.0))
    h = 1.0
    rng = np.random.default_rng(44)
    radii = rng.uniform(2.5, 4.5, N0)
    phi = 0.2
    L = math.sqrt(np.pi * np.sum(radii**2) / phi)
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    t0 = time.perf_counter()
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=h)
    t_scene = time.perf_counter() - t0
    top = _timed_topology()
    from sharpfront.stepper import StepperState

    marker_steps = [0]
    advance = StepperState.advance

    def counted(self, dt, n_steps, **kw):
        r = advance(self, dt, n_steps, **kw)
        marker_steps[0] += r[0] * self.X.shape[0]
        return r

    StepperState.advance = counted  # count marker-steps (restored below)
    t0 = time.perf_counter()
    sim = Simulation(
        front, p, closure="area", spacing=h, topology=top, vanish=vanish, model="polygons"
    )
    t_init = time.perf_counter() - t0
    rows = []
    load0 = os.getloadavg()
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    t_sim = 0.0
    dt_slice = 1.0
    steps = 0
    status = "finished"
    while True:
        ob = sim.observables()
        rows.append(
            {
                "t": sim.t,
                "clusters": int(ob["clusters"]),
                "holes": int(ob["holes"]),
                "markers": int(sim.front.n_markers),
                "polygons": int(sim.front.n_curves),
                "wall_s": time.perf_counter() - wall0,
                "cpu_s": time.process_time() - cpu0,
            }
        )
        print(
            f"t={sim.t:9.2f} clusters={ob['clusters']:6d} polygons={sim.front.n_curves:6d} "
            f"markers={sim.front.n_markers:7d} wall={rows[-1]['wall_s']:7.1f} s "
            f"cpu={rows[-1]['cpu_s']:7.1f} s",
            flush=True,
        )
        if ob["clusters"] <= target or rows[-1]["wall_s"] > wall_cap:
            break
        t_sim += dt_slice
        res = sim.run(t_sim)
        steps += res.n_steps
        status = res.status
        if res.status != "finished":
            break
        dt_slice = min(dt_slice * 1.25, 0.2 * sim.t + 1.0)
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    StepperState.advance = advance
    kinds = {}
    for k in sim.event_log.kind:
        kinds[k] = kinds.get(k, 0) + 1
    fig = figure_path(out_dir, "bench_topology")
    fg, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    tt = np.array([r["t"] for r in rows])
    ax[0].loglog(np.maximum(tt, 1e-2), [r["clusters"] for r in rows], label="clusters")
    ax[0].loglog(np.maximum(tt, 1e-2), [r["markers"] for r in rows], label="markers")
    ax[0].set_xlabel("t")
    ax[0].legend()
    ax[1].plot([r["wall_s"] for r in rows], [r["clusters"] for r in rows])
    ax[1].set_yscale("log")
    ax[1].set_xlabel("wall time [s]")
    ax[1].set_ylabel("clusters")
    fg.suptitle(f"{N0} -> {target} clusters: {wall:.1f} s wall", fontsize=9)
    fg.tight_layout()
    fg.savefig(fig, dpi=110)
    plt.close(fg)
    out = {
        "N0": N0,
        "vanish": vanish,
        "local_checks": top.local_checks,
        "loadavg_start": load0,
        "loadavg_end": os.getloadavg(),
        "target": target,
        "L": L,
        "spacing": h,
        "reached": rows[-1]["clusters"] <= target,
        "status": status,
        "wall_cap_s": wall_cap,
        "wall_s": wall,
        "cpu_s": cpu,
        "scene_s": t_scene,
        "init_s": t_init,
        "topology_detect_s": top.t_detect,
        "topology_detect_calls": top.n_detect,
        "topology_apply_s": top.t_apply,
        "topology_apply_calls": top.n_apply,
        "steps": steps,
        "marker_steps": marker_steps[0],
        "marker_steps_per_cpu_s": marker_steps[0] / max(cpu, 1e-300),
        "t_end": sim.t,
        "events": kinds,
        "rows": rows,
    }
    print(
        f"[vanish={vanish} local_checks={top.local_checks}] {N0} -> {rows[-1]['clusters']} clusters in {wall:.1f} s wall, {cpu:.1f} s CPU "
        f"(target <= 600 s); "
        f"topology: detect {top.t_detect:.1f} s / {top.n_detect} calls, apply {top.t_apply:.1f} s"
        f" / {top.n_apply} calls; {steps} steps; "
        f"{marker_steps[0] / max(cpu, 1e-300) / 1e6:.2f} M marker-steps per CPU s; events {kinds}"
    )
    return out


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
