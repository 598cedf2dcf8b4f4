r"""Claim 5: a hole inside a cluster either shrinks to nothing or grows and escapes.

Scene: one circular cluster (radius R0) with a circular hole (radius r0, centre at distance d
from the cluster's), reservoir closure, in a box where the cluster holds more precipitate than
the gas can spare (:math:`A_0/L^2 > \Delta`), so that the gas is undersaturated at first:
:math:`\delta = n_g - n_g^{eq} < 0`. The outer rim retreats (:math:`\dot R = \mu\delta - 1/R`)
and the hole rim moves with :math:`\dot r = -\mu\delta - 1/r`: a small hole closes, a large one
opens until it reaches the outer rim and escapes. Both rims stay circles while the hole is inside,
so the two-circle ODE (:func:`sharpfront.reference.hole_in_cluster`) predicts the fate and its
time; the critical initial hole radius r_c(d) separates the two fates.

Measured with the polygon front tracker **with topology**: each run ends at the first hole event
in the event log ("hole_vanish": shrinks; "hole_escape" / a merger of the two rims: escapes).

The tracker's topology hook merges the rims once their gap is below its contact distance c
(here the marker spacing), so its escape is compared with the ODE's time of reaching the gap c
(the rims' motion is independent of the offset, so that is the reference ODE with offset d + c);
the exact-touching boundary is drawn too (it differs by an O(c) resolution effect).

Claims: the tracker's fate agrees with the ODE at every point of a grid in (r0, d) (points within
2 % of the ODE boundary excluded from the grid by construction, since they test resolution, not
the claim — the boundary itself is measured next); the tracker's critical radius r_c(d) found by
bisection agrees with the ODE's to 2 %; event times agree with the ODE to 5 % (escape: the
tracker's event fires at the contact distance, slightly before the rims touch).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json

N_STAR, C, EPS, L = 0.2, 0.3125, 0.1, 200.0
R0 = 70.0


def _params():
    from sharpfront import Params

    return Params(N_STAR, C, EPS, L)


def ode_fate(p, r0, d, gap=0.0, t_end=5000.0):
    """Fate and event time from the two-circle ODE; the hole "escapes" when the rim-to-rim gap
    ``R - r - d`` falls to ``gap`` (0: exact touching; the tracker's contact distance: the
    event the tracker can see). The rims' motion does not depend on the offset, so this is the
    reference ODE with the offset ``d + gap``."""
    from sharpfront.reference import hole_in_cluster

    s = hole_in_cluster(p, R0, r0, t_end, offset=d + gap, closure="reservoir")
    return s.fate, s.t_event


def ode_critical_radius(p, d, gap=0.0, lo=1.0, hi=None, tol=1e-6):
    """Bisection on r0 of the ODE fate (shrinks below, escapes above)."""
    hi = hi if hi is not None else 0.95 * (R0 - d - gap)
    if ode_fate(p, lo, d, gap)[0] != "shrinks" or ode_fate(p, hi, d, gap)[0] != "escapes":
        return math.nan
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        if ode_fate(p, mid, d, gap)[0] == "shrinks":
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _topology(contact):
    try:
        from sharpfront.topology import Topology
    except ImportError:
        return None
    return Topology(contact_distance=contact)


def tracker_fate(p, r0, d, spacing, t_end=5000.0):
    """Run the tracker until the first hole event; returns (fate, time, info)."""
    from sharpfront import Simulation
    from sharpfront.scenes import cluster_with_hole

    front = cluster_with_hole(p.L, R0, r0, offset=(d, 0.0), spacing=spacing)
    hole_id = int(front.ids[1])
    topo = _topology(spacing)
    sim = Simulation(front, p, closure="reservoir", spacing=spacing, topology=topo,
                     model="polygons")
    t = 0.0
    chunk = max(5.0, 0.05 * r0 * r0)
    while t < t_end:
        t = min(t + chunk, t_end)
        res = sim.run(t)
        log = sim.event_log
        for tm, kind, parents, _children, *_ in log.rows():
            if hole_id in parents or kind in ("hole_escape", "hole_vanish"):
                if kind == "hole_vanish":
                    return "shrinks", tm, {"event": kind, "topology": topo is not None}
                if kind in ("hole_escape", "merge", "merge_hole"):
                    return "escapes", tm, {"event": kind, "topology": topo is not None}
        if res.status != "finished":
            # Without a topology hook the run stops at the cheap check: decide from the state.
            fr = sim.front
            a = fr.signed_areas()
            idx = np.flatnonzero(fr.ids == hole_id)
            if idx.size == 0 or abs(a[idx[0]]) < math.pi * 4.0:
                return "shrinks", sim.t, {"event": res.status, "topology": topo is not None}
            return "escapes", sim.t, {"event": res.status, "topology": topo is not None}
    return "inside", math.inf, {"event": None, "topology": topo is not None}


def run(quick: bool, out_dir: Path) -> list[Claim]:
    out_dir = Path(out_dir)
    p = _params()
    spacing = 1.0 if quick else 0.6
    offsets = [20.0, 40.0] if quick else [10.0, 20.0, 30.0, 40.0, 50.0]
    t0 = time.perf_counter()
    gap = spacing  # the topology hook's contact distance
    rc_ode = {d: ode_critical_radius(p, d, gap) for d in offsets}
    rc_touch = {d: ode_critical_radius(p, d) for d in offsets}
    # ---- grid of fates (away from the boundary by >= 2 %)
    factors = [0.6, 0.9, 1.1, 1.6] if quick else [0.5, 0.75, 0.9, 0.96, 1.04, 1.1, 1.3, 1.6]
    grid = []
    for d in offsets:
        for fct in factors:
            r0 = rc_ode[d] * fct
            if not (d + r0 < 0.9 * R0 and r0 > 2.5):
                continue
            f_ode, t_ode = ode_fate(p, r0, d, gap)
            f_touch, t_touch = ode_fate(p, r0, d)
            f_tr, t_tr, info = tracker_fate(p, r0, d, spacing)
            grid.append({"d": d, "r0": r0, "ode": f_ode, "t_ode": t_ode, "ode_touch": f_touch,
                         "t_ode_touch": t_touch, "tracker": f_tr,
                         "t_tracker": t_tr, **info})  # fmt: skip
            print(f"d={d:g} r0={r0:.3f}: ode {f_ode} {t_ode:.2f}, tracker {f_tr} {t_tr:.2f}",
                  flush=True)  # fmt: skip
    # ---- tracker critical radius by bisection
    iters = 4 if quick else 7
    rc_tr = {}
    for d in offsets[:1] if quick else offsets:
        lo, hi = 0.9 * rc_ode[d], 1.1 * rc_ode[d]
        f_lo = tracker_fate(p, lo, d, spacing)[0]
        f_hi = tracker_fate(p, hi, d, spacing)[0]
        if f_lo != "shrinks" or f_hi != "escapes":
            rc_tr[d] = math.nan
            continue
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            if tracker_fate(p, mid, d, spacing)[0] == "shrinks":
                lo = mid
            else:
                hi = mid
        rc_tr[d] = 0.5 * (lo + hi)
    elapsed = time.perf_counter() - t0

    n_agree = sum(g["ode"] == g["tracker"] for g in grid)
    t_err = [abs(g["t_tracker"] / g["t_ode"] - 1.0) for g in grid
             if g["ode"] == g["tracker"] and math.isfinite(g["t_ode"])]  # fmt: skip
    rc_err = [abs(rc_tr[d] / rc_ode[d] - 1.0) for d in rc_tr]

    # ---- figure: phase diagram
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    ax = axes[0]
    dd = np.linspace(0.0, max(offsets) * 1.1 + 1e-9, 12)
    ax.plot(dd, [ode_critical_radius(p, d) for d in dd], "k--", lw=0.8,
            label="ODE boundary, rims touch")  # fmt: skip
    ax.plot(dd, [ode_critical_radius(p, d, gap) for d in dd], "k-",
            label=f"ODE boundary, gap = contact distance {gap:g}")  # fmt: skip
    for fate, mk in (("shrinks", "o"), ("escapes", "s")):
        gg = [g for g in grid if g["tracker"] == fate]
        ax.plot([g["d"] for g in gg], [g["r0"] for g in gg], mk, mfc="none", ms=9,
                label=f"tracker: {fate}")  # fmt: skip
    bad = [g for g in grid if g["tracker"] != g["ode"]]
    if bad:
        ax.plot([g["d"] for g in bad], [g["r0"] for g in bad], "rx", ms=12, label="disagree")
    ax.plot(list(rc_tr), [rc_tr[d] for d in rc_tr], "r*", ms=12, label="tracker $r_c$ (bisection)")
    ax.set_xlabel("hole offset d")
    ax.set_ylabel("initial hole radius $r_0$")
    ax.set_title(f"hole fate, cluster R0={R0:g}, L={L:g}, eps={EPS}, reservoir")
    ax.legend(fontsize=8)
    ax = axes[1]
    for fate, mk in (("shrinks", "o"), ("escapes", "s")):
        gg = [g for g in grid if g["tracker"] == fate == g["ode"]]
        ax.plot([g["t_ode"] for g in gg], [g["t_tracker"] for g in gg], mk, mfc="none",
                label=fate)  # fmt: skip
    tt = [g["t_ode"] for g in grid if math.isfinite(g["t_ode"])]
    if tt:
        ax.plot([0, max(tt)], [0, max(tt)], "k-", lw=0.8)
    ax.set_xlabel("ODE event time")
    ax.set_ylabel("tracker event time")
    ax.legend()
    fig.tight_layout()
    fpath = figure_path(out_dir, "hole_fate")
    fig.savefig(fpath, dpi=110)
    plt.close(fig)
    write_json(out_dir, "hole_fate", {"params": p.summary(), "R0": R0, "spacing": spacing,
               "contact_distance": gap, "rc_ode": rc_ode, "rc_ode_touching": rc_touch,
               "rc_tracker": rc_tr, "rows": grid, "runtime_s": elapsed})  # fmt: skip

    topo_used = all(g.get("topology") for g in grid)
    det = (
        f"R0={R0:g}, L={L:g}, n*={N_STAR}, C={C}, eps={EPS}, reservoir closure, marker spacing "
        f"{spacing}, offsets {offsets}; ODE escape counted when the rim gap reaches the "
        f"topology contact distance {gap:g} (the event the tracker sees; exact-touch boundary "
        f"in the JSON/figure, it differs by the resolution); "
        + ("topology hook on" if topo_used else "NO topology hook (fate read from the stop)")
        + f"; {elapsed:.0f} s"
    )
    figs = [fpath]
    return [
        Claim.holds("hole fate agrees with the two-circle ODE on the (r0, d) grid",
                    n_agree == len(grid) and len(grid) > 0, f"{n_agree}/{len(grid)}", "all",
                    figures=figs, details=det),
        Claim.within("critical hole radius r_c(d): max relative difference tracker vs ODE",
                     max(rc_err) if rc_err else math.nan, 0.0, 0.02, figures=figs,
                     details=det + f"; bisection {iters} steps from +-10 %: "
                     + ", ".join(f"d={d:g}: {rc_tr[d]:.3f} vs {rc_ode[d]:.3f}" for d in rc_tr)),
        Claim.within("event time (vanish / escape): max relative difference tracker vs ODE",
                     max(t_err) if t_err else math.nan, 0.0, 0.05, figures=figs, details=det),
    ]  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
