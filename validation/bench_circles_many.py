r"""Benchmark: the Simulation's circle integration (``vanish="ode"``) with many circles.

Two parts (circles only, no polygon; radii uniform in [2, 6], seed 3, box L = 15 sqrt(k),
n* = 0.2, C = 0.3125, spacing 0.5, the default step):

* **cost** — 10^4 circles, area closure, t = 0.5 -> 100 (~7500 vanishings): process CPU
  seconds of ``Simulation.run`` (best of ``BENCH_CIRCLES_REPEAT``, default 2).
* **accuracy** — every vanishing time against scipy DOP853 (rtol 1e-12, restarted at each
  vanishing, one terminal event on ``min S``: ``tests/naive_topology_circles.py``) for k = 100,
  600, 1000 (area closure; reservoir with every fifth circle a hole), t = 30 / 20 / 20, and
  k = 1000 with dt = 2 (tens of vanishings inside one step); the largest relative error and the
  closure's largest deviation over the run.

* **split** — the circles' share of the compiled chunk in a coarsening run (the N0 = 1000
  polygon scene of docs/performance.md section 5, t = 5 -> 65): every ``_run_chunk`` call's
  inputs are recorded, then replayed with and without the circles (best of 6), and
  ``_circles_coupled`` alone is timed on each chunk's starting circle state (one step each).

``--quick``: cost at 2000 circles to t = 50, accuracy at k = 100 only, no split. Writes
``bench_circles_many.json`` and ``accuracy.png`` (error of each vanishing time against its
time) into the output folder. See docs/topology.md section 4 ("Many circles").
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from _common import SUITE_DIR, bench_main, figure_path

sys.path.insert(0, str(SUITE_DIR.parent / "tests"))


def _sim(k, closure, dt=None):
    from naive_topology_circles import many_circles_scene

    from sharpfront.front import FrontState
    from sharpfront.simulation import Simulation

    R0, sign, p, circ, Lb = many_circles_scene(k, closure)
    kw = {} if dt is None else {"dt": dt}
    sim = Simulation(
        FrontState.empty(Lb), p, closure=closure, spacing=0.5, circles=circ, model="polygons", **kw
    )
    return sim, R0, sign, p


def _cost(k, t_end, repeat):
    best = math.inf
    for _ in range(repeat):
        sim, *_ = _sim(k, "area")
        sim.run(0.5)  # compile / warm
        c0 = time.process_time()
        sim.run(t_end)
        best = min(best, time.process_time() - c0)
    nv = sum(kd == "vanish" for kd in sim.event_log.kind)
    return {"k": k, "t_end": t_end, "cpu_s": best, "vanishings": nv, "steps": sim.step_count}


def _accuracy(k, closure, t_end, dt=None):
    from naive_topology_circles import vanish_times_min_event

    sim, R0, sign, p = _sim(k, closure, dt)
    target, lin = p.box_area * (p.eps - p.ng_eq), p.box_area / p.mu
    c0 = time.process_time()
    ref = vanish_times_min_event(R0**2, sign, t_end, closure, target, lin)
    t_ref = time.process_time() - c0
    c0 = time.process_time()
    res = sim.run(t_end)
    t_sim = time.process_time() - c0
    log = sim.event_log
    kinds = ("vanish", "hole_vanish")
    tv = {int(pa[0]): t for t, pa, kd in zip(log.time, log.parents, log.kind) if kd in kinds}
    same = set(tv) == set(ref)
    errs = {i: abs(tv[i] / ref[i] - 1.0) for i in tv if i in ref}
    if closure == "area":
        cons = float(np.max(np.abs(res.area / res.area[0] - 1.0)))
    else:
        cons = float(np.max(np.abs((res.area / p.box_area + res.ng) / p.eps - 1.0)))
    per_step = 0
    if dt is not None and tv:
        per_step = int(
            np.max(np.unique(np.floor(np.array(list(tv.values())) / dt), return_counts=True)[1])
        )
    return {
        "k": k, "closure": closure, "t_end": t_end, "dt": dt, "vanishings": len(tv),
        "same_set": same, "max_rel_err": max(errs.values()) if errs else float("nan"),
        "closure_dev": cons, "max_vanish_per_step": per_step, "sim_cpu_s": t_sim,
        "ref_cpu_s": t_ref, "times": [ref[i] for i in errs], "errs": list(errs.values()),
    }  # fmt: skip


def _split(repeat=6):
    from sharpfront import Params, Simulation, scenes
    from sharpfront import _stepper_kernels as K
    from sharpfront.topology import Topology

    rec = []
    real = K._run_chunk

    def wrap(*a):
        rec.append(tuple(x.copy() for x in a))
        return real(*a)

    rng = np.random.default_rng(44)
    radii = rng.uniform(2.5, 4.5, 1000)
    L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
    sim = Simulation(front, Params(0.2, 0.3125, 0.3, L), closure="area", spacing=1.0,
                     topology=Topology(), model="polygons")  # fmt: skip
    sim.run(5.0)
    K._run_chunk = wrap
    try:
        c0 = time.thread_time()
        sim.run(sim.t + 60.0)
        run_cpu = time.thread_time() - c0
    finally:
        K._run_chunk = real

    def replay(strip):
        t = 0.0
        mk = 0
        for a in rec:
            a = [x.copy() for x in a]
            if strip:  # no circles: S, Sp, csign, chas_prev, cvan empty
                for i in (5, 6, 7, 8, 11):
                    a[i] = a[i][:0].copy()
            c0 = time.thread_time()
            real(*a)
            t += time.thread_time() - c0
            mk += int(a[10][K.O_STEPS]) * a[0].shape[0]
        return t, mk

    with_c = min(replay(False)[0] for _ in range(repeat))
    poly, mk = min(replay(True) for _ in range(repeat))
    alone = math.inf
    calls = 0
    for _ in range(repeat):
        t = 0.0
        calls = 0
        for (
            a
        ) in rec:  # (X, Xp, offsets, shift, has_prev, S, Sp, csign, chas_prev, cfg, out, cvan, ...)
            X, Xp, off, sh, hp, S, cs, cfg, cvan = (a[q] for q in (0, 1, 2, 3, 4, 5, 7, 9, 11))
            if S.size == 0:
                continue
            P0, Pm, Kp, Ap0 = K._polygon_len_turn_area(X, Xp, off, sh, hp)
            dtp = cfg[K.C_DT_PREV]
            P1 = (P0 - Pm) / dtp if dtp > 0 else 0.0
            S1, cv = S.copy(), cvan.copy()
            c0 = time.thread_time()
            K._circles_coupled(S1, cs, cv, cfg[K.C_DT], 0.0, cfg[K.C_TARGET], cfg[K.C_LIN],
                               P0, P1, Kp, Ap0)  # fmt: skip
            t += time.thread_time() - c0
            calls += 1
        alone = min(alone, t)
    n_circ = [int((a[11] < 0).sum()) for a in rec]
    return {
        "run_cpu_s": run_cpu, "chunks": len(rec), "marker_steps": mk,
        "circles_per_chunk_mean": float(np.mean(n_circ)), "circles_per_chunk_max": max(n_circ),
        "run_chunk_with_circles_s": with_c, "run_chunk_polygons_only_s": poly,
        "circle_share_s": with_c - poly, "polygon_marker_steps_per_s": mk / poly,
        "circles_coupled_one_step_per_chunk_s": alone, "circles_coupled_calls": calls,
    }  # fmt: skip


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    repeat = int(os.environ.get("BENCH_CIRCLES_REPEAT", "2"))
    cost = _cost(2000, 50.0, repeat) if quick else _cost(10_000, 100.0, repeat)
    print(f"cost: {cost['k']} circles to t = {cost['t_end']}: {cost['cpu_s']:.2f} s CPU, "
          f"{cost['vanishings']} vanishings, {cost['steps']} steps")  # fmt: skip
    cases = [(100, "area", 30.0, None), (100, "reservoir", 30.0, None)]
    if not quick:
        cases += [(600, "area", 20.0, None), (600, "reservoir", 20.0, None),
                  (1000, "area", 20.0, None), (1000, "reservoir", 20.0, None),
                  (1000, "area", 20.0, 2.0)]  # fmt: skip
    rows = []
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, closure, t_end, dt in cases:
        r = _accuracy(k, closure, t_end, dt)
        rows.append(r)
        print(f"accuracy: k={k} {closure} t={t_end} dt={dt}: {r['vanishings']} vanishings "
              f"(same set {r['same_set']}), max rel err {r['max_rel_err']:.2e}, closure "
              f"{r['closure_dev']:.1e}, max per step {r['max_vanish_per_step']}")  # fmt: skip
        ax.semilogy(r["times"], np.maximum(r["errs"], 1e-17), ".", ms=3,
                    label=f"k={k} {closure}" + (f" dt={dt}" if dt else ""))  # fmt: skip
    ax.axhline(1e-6, color="k", lw=0.8, ls="--")
    ax.set_xlabel("vanishing time")
    ax.set_ylabel("relative error vs DOP853")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "accuracy"), dpi=110)
    plt.close(fig)
    for r in rows:
        r.pop("times")
        r.pop("errs")
    out = {"cost": cost, "accuracy": rows}
    if not quick:
        sp = _split()
        print(f"split (N0 = 1000 coarsening, t = 5 -> 65, {sp['chunks']} chunks, "
              f"{sp['circles_per_chunk_mean']:.1f} circles per chunk, max "
              f"{sp['circles_per_chunk_max']}): _run_chunk replay {sp['run_chunk_with_circles_s']:.3f}"
              f" s with circles, {sp['run_chunk_polygons_only_s']:.3f} s without "
              f"({sp['polygon_marker_steps_per_s'] / 1e6:.1f} M marker-steps/s); "
              f"_circles_coupled alone {sp['circles_coupled_one_step_per_chunk_s'] * 1e3:.1f} ms "
              f"over {sp['circles_coupled_calls']} calls")  # fmt: skip
        out["split"] = sp
    return out


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
