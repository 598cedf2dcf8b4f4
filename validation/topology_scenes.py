r"""Hard topology scenes through the polygon tracker with the :class:`~sharpfront.topology.Topology`
hook: a dumbbell whose neck pinches, two touching clusters, a ring of clusters merging round empty
plate, an off-centre hole that escapes and one that shrinks (both against the two-circle ODE of
:func:`sharpfront.reference.hole_in_cluster`), and the up-quench from a box-filling precipitate
with ~100 random holes to a few clusters (the paper's Fig. 2 morphology).

Every run uses ``Topology(validate=True)`` (the public validity checker runs after every surgery
and raises on a problem) and records the conserved quantity (:math:`A/L^2 + n_g` for the reservoir
closure, :math:`A` for the area closure, circles included) at every event.

Hole escape time: the tracker detects the escape when the two rims come within the contact
distance ``d``; the ODE's time at which the gap :math:`R - r - |o|` equals the gap *measured at
detection* (logged in the event's info) is the prediction compared at 1e-3, and so is the ODE's
time at gap ``d`` itself (the hook's default ``escape_fraction`` refines the checks during a hole
escape approach so that the contact is found with the gap in ``[0.99 d, d)``); the time the
circles touch is reported too.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json


def _run(front, params, closure, spacing, t_end, snaps=(), circles=None, **topo):
    from sharpfront import Simulation
    from sharpfront.topology import Topology

    top = Topology(validate=True, **topo)
    sim = Simulation(
        front,
        params,
        closure=closure,
        spacing=spacing,
        topology=top,
        circles=circles,
        model="polygons",
    )
    t0 = time.perf_counter()
    res = sim.run(t_end, snapshot_times=sorted(set(snaps) | {t_end}) if snaps else None)
    wall = time.perf_counter() - t0
    cons = res.area + (res.ng * params.box_area if closure == "reservoir" else 0.0)
    err = float(np.max(np.abs(cons - cons[0])) / abs(cons[0]))
    return sim, res, wall, err, top


def _events(res):
    return list(zip(res.events.time, res.events.kind, res.events.parents, res.events.children))


def _panel(res, L, title, path, circles=True):
    import matplotlib.pyplot as plt

    from sharpfront.plotting import plot_front

    times = sorted(res.snapshots)
    fig, axes = plt.subplots(1, len(times), figsize=(2.6 * len(times), 2.8))
    axes = np.atleast_1d(axes)
    for ax, t in zip(axes, times):
        plot_front(res.snapshots[t], ax=ax, L=L, title=f"t = {t:.4g}")
        cs = res.circle_snapshots.get(t) if circles else None
        if cs is not None and len(cs.get("radii", [])):
            for c, r, s in zip(cs["centers"], cs["radii"], cs["sign"]):
                ax.add_patch(plt.Circle(c, r, color="white" if s > 0 else "black", lw=0))
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _conservation_claim(name, err, fig, details):
    return Claim.within(
        f"{name}: conserved quantity through every event (relative drift)",
        err,
        0.0,
        1e-10,
        figures=[fig],
        details=details,
    )


def scene_dumbbell(quick, out):
    from sharpfront import Params, scenes

    h = 0.5
    p = Params(n_star=0.1, C=1.0, eps=0.0015, L=100.0)  # strong undersaturation: fast recession
    f = scenes.dumbbell(p.L, 10.0, 2.0, 40.0, spacing=h)
    sim, res, wall, err, _ = _run(f, p, "reservoir", h, 4.0, snaps=[0.0, 1.0, 1.6, 2.5])
    fig = figure_path(out, "dumbbell")
    _panel(res, p.L, "dumbbell: the neck pinches (reservoir, n*=0.1, C=1)", fig)
    ev = _events(res)
    splits = [e for e in ev if e[1] == "split"]
    rec = {"events": ev, "wall_s": wall, "conservation_err": err, "steps": res.n_steps}
    det = f"R=10, neck 2, separation 40, h={h}; events {[(round(t, 3), k) for t, k, *_ in ev]}"
    claims = [
        Claim.holds(
            "dumbbell: the neck pinches into two clusters",
            len(splits) >= 1 and res.status == "finished",
            f"{len(splits)} split(s), status {res.status}",
            ">= 1 split, run finished",
            figures=[fig],
            details=det,
        ),
        _conservation_claim("dumbbell", err, fig, det),
    ]
    return claims, rec


def scene_touching(quick, out):
    from sharpfront import Params, scenes

    h = 0.5
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)
    f = scenes.two_circles(p.L, 15.0, 12.0, gap=0.25, spacing=h)
    t_end = 40.0 if quick else 120.0
    sim, res, wall, err, _ = _run(f, p, "area", h, t_end, snaps=[0.0, 2.0, 10.0, t_end / 2])
    fig = figure_path(out, "touching")
    _panel(res, p.L, "two touching clusters merge and round up (area closure)", fig)
    fr = sim.front
    iso = float(4 * math.pi * abs(fr.signed_areas()).max() / fr.perimeters().max() ** 2)
    s2 = res.snapshots[2.0]
    iso2 = float(4 * math.pi * abs(s2.signed_areas()).max() / s2.perimeters().max() ** 2)
    ev = _events(res)
    det = f"R=15 and 12, gap 0.25 (< d = h = {h}), t_end={t_end}; events {[(round(t, 3), k) for t, k, *_ in ev]}"
    claims = [
        Claim.holds(
            "touching clusters merge at the first check",
            [k for _, k, *_ in ev][:1] == ["merge"] and fr.n_curves == 1,
            f"first event {ev[0][1] if ev else None} at t={ev[0][0] if ev else None}",
            "merge, then one curve",
            figures=[fig],
            details=det,
        ),
        Claim.holds(
            "merged cluster rounds up (isoperimetric ratio grows after the merge)",
            iso > iso2 + 0.02,
            f"{iso2:.4f} at t=2 -> {iso:.4f} at t={t_end}",
            "growth > 0.02",
            figures=[fig],
            details=det,
        ),
        _conservation_claim("touching", err, fig, det),
    ]
    return claims, {
        "events": ev,
        "iso": iso,
        "iso_t2": iso2,
        "wall_s": wall,
        "conservation_err": err,
    }


def scene_ring(quick, out):
    from sharpfront import Params, scenes

    h = 0.5
    n = 8
    p = Params(n_star=0.2, C=0.3125, eps=0.45, L=100.0)  # supersaturated: the clusters grow
    f = scenes.ring_of_clusters(p.L, n, 8.0, gap=1.0, spacing=h)
    sim, res, wall, err, _ = _run(f, p, "reservoir", h, 30.0, snaps=[0.0, 8.0, 14.0, 30.0])
    fig = figure_path(out, "ring")
    _panel(res, p.L, "a ring of clusters merges round empty plate (reservoir)", fig)
    ev = _events(res)
    kinds = [k for _, k, *_ in ev]
    fr = sim.front
    a = fr.signed_areas()
    det = f"{n} clusters R=8, gap 1.0, eps=0.45, h={h}; events {kinds}"
    claims = [
        Claim.holds(
            "ring: n-1 merges then a merger enclosing a hole",
            kinds.count("merge") == n - 1 and kinds.count("merge_hole") == 1,
            f"{kinds.count('merge')} merge, {kinds.count('merge_hole')} merge_hole",
            f"{n - 1} merge, 1 merge_hole",
            figures=[fig],
            details=det,
        ),
        Claim.holds(
            "ring: the end state is one cluster with one hole",
            fr.n_curves == 2 and int(np.sum(a > 0)) == 1 and int(np.sum(a < 0)) == 1,
            f"{int(np.sum(a > 0))} rims CCW, {int(np.sum(a < 0))} CW",
            "1 CCW + 1 CW",
            figures=[fig],
            details=det,
        ),
        _conservation_claim("ring", err, fig, det),
    ]
    return claims, {"events": ev, "wall_s": wall, "conservation_err": err}


def scene_holes(quick, out):
    from scipy.optimize import brentq

    from sharpfront import Params, reference, scenes

    h = 0.5
    p = Params(n_star=0.2, C=0.3125, eps=0.1, L=100.0)
    claims, recs = [], {}
    for name, (R0, r0, off) in {"escape": (30.0, 15.0, 8.0), "shrink": (30.0, 10.0, 10.0)}.items():
        sol = reference.hole_in_cluster(p, R0, r0, 400.0, offset=off, closure="reservoir")
        f = scenes.cluster_with_hole(p.L, R0, r0, offset=(off, 0.0), spacing=h)
        t_end = min(sol.t_event * 1.2, 400.0)
        sim, res, wall, err, top = _run(
            f, p, "reservoir", h, t_end, snaps=[0.0, sol.t_event * 0.5, sol.t_event * 0.9]
        )
        fig = figure_path(out, f"hole_{name}")
        _panel(res, p.L, f"off-centre hole ({name}): R0={R0}, r0={r0}, offset={off}", fig)
        ev = list(zip(res.events.time, res.events.kind, res.events.info))
        fate = None
        for t, k, info in ev:
            if k == "hole_escape":
                fate, t_ev, info_ev = "escapes", t, info
                break
            if k == "hole_vanish":
                fate, t_ev, info_ev = "shrinks", t, info
                break
        rec = {"ode_fate": sol.fate, "ode_time": sol.t_event, "fate": fate, "events": ev}
        det = f"R0={R0}, r0={r0}, offset={off}, h={h}, reservoir eps=0.1; ODE: {sol.fate} at {sol.t_event:.6g}"
        claims.append(
            Claim.holds(
                f"hole ({name}): fate agrees with the two-circle ODE",
                fate == sol.fate,
                str(fate),
                sol.fate,
                figures=[fig],
                details=det,
            )
        )
        if fate == "escapes" and sol.fate == "escapes":
            d = top.distances(h)[0]

            def gap(t, sol=sol, off=off):
                rr = sol.radii(t)
                return rr[0] - rr[1] - off

            g_meas = float(info_ev.split("gap=")[1].split()[0])
            t_gm = brentq(lambda t, g=g_meas: gap(t) - g, 0.0, sol.t_event, xtol=1e-12)
            t_d = brentq(lambda t, g=d: gap(t) - g, 0.0, sol.t_event, xtol=1e-12)
            rec.update(t_escape=t_ev, t_ode_measured_gap=t_gm, t_ode_gap_d=t_d, gap=g_meas)
            claims.append(
                Claim.check(
                    "hole escape time vs two-circle ODE (at the gap measured at detection)",
                    t_ev,
                    t_gm,
                    1e-3,
                    rel=True,
                    figures=[fig],
                    details=det
                    + f"; ODE time at gap d={d}: {t_d:.6g}, circles touch at {sol.t_event:.6g}",
                )
            )
            claims.append(
                Claim.check(
                    "hole escape time vs two-circle ODE at the gap d (default escape_fraction)",
                    t_ev,
                    t_d,
                    1e-3,
                    rel=True,
                    figures=[fig],
                    details=det + f"; gap at detection {g_meas:.6g}, d = {d}",
                )
            )
        elif fate == "shrinks" and sol.fate == "shrinks":
            rec.update(t_vanish=t_ev)
            claims.append(
                Claim.check(
                    "hole vanishing time vs two-circle ODE",
                    t_ev,
                    sol.t_event,
                    1e-3,
                    rel=True,
                    figures=[fig],
                    details=det,
                )
            )
        claims.append(_conservation_claim(f"hole {name}", err, fig, det))
        recs[name] = rec
    return claims, recs


def scene_upquench(quick, out):
    import matplotlib.pyplot as plt

    from sharpfront import Params, scenes

    h = 1.0
    L, n_holes = (100.0, 25) if quick else (200.0, 100)
    eps = 0.15
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=L)
    rng = np.random.default_rng(2002)
    f = scenes.holes_in_precipitate(L, n_holes, (2.0, 4.0), rng, min_gap=2.0, spacing=h)
    t_end = 300.0 if quick else 600.0
    snaps = [0.0, 10.0, 25.0, 40.0, 75.0, 150.0, t_end]
    sim, res, wall, err, _ = _run(f, p, "reservoir", h, t_end, snaps=snaps)
    fig = figure_path(out, "upquench")
    _panel(res, L, f"up-quench: {n_holes} holes in a box-filling precipitate (reservoir)", fig)
    fig2 = figure_path(out, "upquench_counts")
    fg, ax = plt.subplots(figsize=(5, 3.2))
    ax.step(res.t, res.clusters, where="post", label="clusters")
    ax.step(res.t, res.holes, where="post", label="holes")
    ax.set_xlabel("t")
    ax.set_ylabel("count")
    ax.set_xscale("symlog", linthresh=10.0)
    ax.legend()
    fg.tight_layout()
    fg.savefig(fig2, dpi=110)
    plt.close(fg)
    ev = _events(res)
    kinds = {k: [e[1] for e in ev].count(k) for k in sorted({e[1] for e in ev})}
    clusters = np.asarray(res.clusters)
    holes = np.asarray(res.holes)
    apart = clusters[holes == 0]
    n_apart = int(apart.max()) if apart.size else 0
    det = (
        f"L={L}, {n_holes} holes r in [2, 4], eps={eps}, h={h}, t_end={t_end}; {len(ev)} events "
        f"{kinds}; wall {wall:.1f} s, {res.n_steps} steps; clusters at t_end {int(clusters[-1])}"
    )
    claims = [
        Claim.holds(
            "up-quench: holes merge until the precipitate falls apart into clusters",
            res.status == "finished" and n_apart >= 2 and holes[-1] == 0,
            f"most clusters with no hole left: {n_apart}; holes at t_end {int(holes[-1])}",
            ">= 2 clusters once the last hole is gone; no hole at t_end",
            figures=[fig, fig2],
            details=det,
        ),
        _conservation_claim("up-quench", err, fig, det),
    ]
    return claims, {"events": kinds, "clusters_apart": n_apart, "t": res.t, "clusters": clusters,
                    "holes": holes, "wall_s": wall, "conservation_err": err,
                    "steps": res.n_steps}  # fmt: skip


def run(quick: bool, out_dir: Path) -> list[Claim]:
    claims, rec = [], {}
    for fn in (scene_dumbbell, scene_touching, scene_ring, scene_holes, scene_upquench):
        t0 = time.perf_counter()
        c, r = fn(quick, out_dir)
        print(f"{fn.__name__}: {time.perf_counter() - t0:.1f} s", flush=True)
        claims += c
        rec[fn.__name__] = r
    write_json(out_dir, "topology_scenes", {"quick": quick, "scenes": rec})
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
