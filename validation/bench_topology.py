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

Then the same scene once more, advanced by one uninterrupted ``run()`` to the windowed run's
end time (:func:`single_run`, ``single_run`` in the JSON; ``BENCH_TOPOLOGY_SINGLE=0`` skips it):
each ``run()`` call starts and ends with a contact check of every curve, which the 28 windows at
N0 = 10^4 pay 28 times.

``BENCH_TOPOLOGY_QUIET=1``: instead, the rate with and without topology events on one front
(:func:`quiet_window`): the N0 scene (default 1000 here) at t = 5, (a) as it is over
``t = 5 -> 5 + W`` (coarsening, ~25 events per unit time at N0 = 1000) and (b) without the
curves that have an event up to ``t = 5 + W + 5`` in (a) and without its circles, over a window
``W`` (after a 0.5 warm-up) in which nothing happens, with the hook and without one;
``BENCH_TOPOLOGY_QUIET_W`` (default 10) and ``BENCH_TOPOLOGY_QUIET_REPEATS`` (default 3,
interleaved) set the window and the repeats. Reported per case: marker-steps per thread-CPU s
of the whole ``Simulation.run`` and of the compiled chunks alone, steps, chunks, events.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
from _common import bench_main, coarsening_simulation, counting_marker_steps, figure_path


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

        def apply(self, front, t, log, spacing=None, contacts=True, **kw):
            t0 = time.perf_counter()
            try:
                return super().apply(front, t, log, spacing, contacts, **kw)
            finally:
                self.t_apply += time.perf_counter() - t0
                self.n_apply += 1

    flag = os.environ.get("BENCH_TOPOLOGY_LOCAL")
    if flag is None:
        return TimedTopology()  # the library default (local checks on)
    return TimedTopology(local_checks=flag == "1")


def quiet_window(out_dir: Path) -> dict:
    """Marker-steps per CPU s of ``Simulation.run`` on the same front with and without
    topology events (see the module docstring, ``BENCH_TOPOLOGY_QUIET=1``)."""
    import matplotlib.pyplot as plt

    from sharpfront import Params, Simulation, scenes
    from sharpfront.front import FrontState
    from sharpfront.stepper import StepperState
    from sharpfront.topology import Topology

    N0 = int(os.environ.get("BENCH_TOPOLOGY_N0", 1000))
    W = float(os.environ.get("BENCH_TOPOLOGY_QUIET_W", 10.0))
    repeats = int(os.environ.get("BENCH_TOPOLOGY_QUIET_REPEATS", 3))
    rng = np.random.default_rng(44)
    radii = rng.uniform(2.5, 4.5, N0)
    L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
    opts = dict(closure="area", spacing=1.0, model="polygons")
    sim = Simulation(front, p, topology=Topology(), **opts)
    sim.run(5.0)
    snap = sim.snapshot_arrays()
    f5 = sim.front
    probe = Simulation.from_snapshot_arrays(snap, p, topology=Topology(), **opts)
    n_ev = len(probe.event_log)
    probe.run(5.0 + W + 5.0)
    busy = set()
    for row in list(probe.event_log.rows())[n_ev:]:
        busy.update(row[2])
        busy.update(row[3])
    keep = [c for c in range(f5.n_curves) if int(f5.ids[c]) not in busy]
    quiet = FrontState.from_curves(
        [f5.curve(c) for c in keep], L, f5.winding[keep], f5.ids[keep], f5.background
    )
    acc = {"chunk_cpu": 0.0, "marker_steps": 0, "chunks": 0}
    advance = StepperState.advance

    def counted(self, *a, **kw):
        c0 = time.thread_time()
        r = advance(self, *a, **kw)
        acc["chunk_cpu"] += time.thread_time() - c0
        acc["marker_steps"] += r[0] * self.X.shape[0]
        acc["chunks"] += 1
        return r

    def case(label):
        if label == "coarsening (hook)":
            s = Simulation.from_snapshot_arrays(snap, p, topology=Topology(), **opts)
            t0, t1 = s.t, s.t + W
        else:
            topo = Topology() if label == "quiet (hook)" else None
            s = Simulation(quiet, p, topology=topo, **opts)
            s.run(0.5)  # start-up ramp and the first check of every curve
            t0, t1 = 0.5, 0.5 + W
        for k in acc:
            acc[k] = 0
        e0 = len(s.event_log)
        c0 = time.thread_time()
        r = s.run(t1)
        cpu = time.thread_time() - c0
        return {
            "case": label,
            "t0": t0,
            "t1": t1,
            "cpu_s": cpu,
            "chunk_cpu_s": acc["chunk_cpu"],
            "steps": r.n_steps,
            "chunks": acc["chunks"],
            "marker_steps": acc["marker_steps"],
            "rate_M": acc["marker_steps"] / max(cpu, 1e-300) / 1e6,
            "chunk_rate_M": acc["marker_steps"] / max(acc["chunk_cpu"], 1e-300) / 1e6,
            "events": len(s.event_log) - e0,
            "status": r.status,
        }

    labels = ("coarsening (hook)", "quiet (hook)", "quiet (no hook)")
    rows = []
    StepperState.advance = counted
    try:
        for _ in range(repeats):
            for lab in labels:
                rows.append(case(lab))
                x = rows[-1]
                print(
                    f"{lab:18s} t {x['t0']:.1f}->{x['t1']:.1f}: {x['cpu_s']:.3f} s CPU, "
                    f"{x['steps']} steps / {x['chunks']} chunks, {x['events']} events, "
                    f"{x['rate_M']:.2f} M marker-steps per CPU s "
                    f"(compiled chunks alone {x['chunk_rate_M']:.1f} M/s)",
                    flush=True,
                )
    finally:
        StepperState.advance = advance
    med = {
        lab: {
            k: float(np.median([r[k] for r in rows if r["case"] == lab]))
            for k in ("cpu_s", "rate_M", "chunk_rate_M", "events", "steps")
        }
        for lab in labels
    }
    fig = figure_path(out_dir, "bench_topology_quiet")
    fg, ax = plt.subplots(figsize=(6.5, 3.2))
    y = np.arange(len(labels))
    ax.barh(y - 0.2, [med[k]["rate_M"] for k in labels], 0.4, label="Simulation.run")
    ax.barh(y + 0.2, [med[k]["chunk_rate_M"] for k in labels], 0.4, label="compiled chunks")
    ax.set_yticks(y, labels)
    ax.axvline(10.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("M marker-steps per CPU s (median)")
    ax.legend(fontsize=8)
    fg.suptitle(f"N0 = {N0} front at t = 5, window {W:g}", fontsize=9)
    fg.tight_layout()
    fg.savefig(fig, dpi=110)
    plt.close(fg)
    return {
        "mode": "quiet_window",
        "N0": N0,
        "window": W,
        "repeats": repeats,
        "curves_t5": int(f5.n_curves),
        "markers_t5": int(f5.n_markers),
        "curves_quiet": int(quiet.n_curves),
        "markers_quiet": int(quiet.n_markers),
        "median": med,
        "rows": rows,
        "loadavg": os.getloadavg(),
    }


def single_run(N0, vanish, local_checks, t_end) -> dict:
    """The same scene advanced by ONE uninterrupted ``Simulation.run(t_end)``.

    The windowed run above calls ``run()`` once per slice (28 slices at N0 = 10^4), and every
    ``run()`` starts and ends with a contact check of every curve (a run restored from a
    snapshot and a continuing run start alike; every returned state is checked). One run to the
    windowed run's end time measures the tracker without that per-call cost. Same scene
    (:func:`_common.coarsening_simulation`), same settings; marker-steps counted as above;
    process CPU.
    """
    sim = coarsening_simulation(N0, vanish=vanish, local_checks=local_checks)
    with counting_marker_steps() as marker_steps:
        wall0, cpu0 = time.perf_counter(), time.process_time()
        res = sim.run(t_end)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    ob = sim.observables()
    out = {
        "t_end": sim.t,
        "status": res.status,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": int(res.n_steps),
        "marker_steps": marker_steps[0],
        "marker_steps_per_cpu_s": marker_steps[0] / max(cpu, 1e-300),
        "events": len(sim.event_log),
        "clusters": int(ob["clusters"]),
    }
    print(
        f"single run(t_end = {sim.t:.1f}): {wall:.1f} s wall, {cpu:.1f} s CPU, {out['steps']} steps, "
        f"{out['marker_steps_per_cpu_s'] / 1e6:.2f} M marker-steps per CPU s, "
        f"{out['events']} events, {out['clusters']} clusters"
    )
    return out


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    from sharpfront import Params, Simulation, scenes

    if os.environ.get("BENCH_TOPOLOGY_QUIET") == "1":
        return quiet_window(out_dir)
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
    if os.environ.get("BENCH_TOPOLOGY_SINGLE", "1") != "0":
        out["single_run"] = single_run(N0, vanish, top.local_checks, sim.t)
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
