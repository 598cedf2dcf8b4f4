r"""Claims 3-4 with the polygon tracker: Ostwald ripening of a few hundred clusters, against the
circle ensemble on the same initial radii.

Clusters interact only through the one gas density, so round clusters stay round and the
polygon tracker (every cluster a marker polygon, small loops handed to the exact circle law,
the topology hook merging clusters that touch) must reproduce the reduced circle-ensemble ODE
:math:`dR_i/dt = \mu\delta - 1/R_i`, :math:`\mu\delta = N/\sum R_j` (area closure) — the same
initial centres and radii, coalescence on in both (contact distance = the tracker's contact
distance). Where both apply, they must agree: the cluster count N(t), the mean radius, the gas
density :math:`\mu\delta(t)`, and the vanishing time of each cluster (matched by id).

Claim 3 (ripening): every cluster that vanished was smaller at t = 0 than every cluster that
survived (checked in both models; no coalescence in the scene's time span keeps this exact).
Claim 4 (scaling) is measured on the circle ensemble with 10^4-10^6 clusters by
``validation/ensemble_scaling.py``; here the fitted exponent of N(t) over the late part of the
run is compared between the two models (they should match; with a few hundred clusters and one
decade of N the exponent itself is not yet the asymptotic -1, which the JSON records).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, front_display, script_main, write_json

N_STAR, C, EPS = 0.2, 0.3125, 0.3


def _scene(L, area_fraction, seed, min_gap):
    from sharpfront.scenes import random_circles

    rng = np.random.default_rng(seed)
    centers, radii = random_circles(
        L,
        area_fraction=area_fraction,
        radius_sampler=lambda g, n: g.uniform(4.0, 12.0, n),
        rng=rng,
        min_gap=min_gap,
        as_polygons=False,
    )
    return np.asarray(centers) % L, np.asarray(radii)


def _vanish_times(log, n):
    """Vanishing time per initial id (inf if it did not vanish), from an EventLog."""
    tv = np.full(n, np.inf)
    for t, kind, parents, *_ in log.rows():
        if kind == "vanish":
            for i in parents:
                if 0 <= i < n:
                    tv[i] = t
    return tv


def _merged_ids(log, n):
    out = set()
    for _t, kind, parents, *_ in log.rows():
        if kind in ("merge", "merge_hole", "coalesce", "initial_merge"):
            out.update(i for i in parents if 0 <= i < n)
    return out


def run(quick: bool, out_dir: Path) -> list[Claim]:
    from sharpfront import CircleEnsemble, Params, Simulation
    from sharpfront.scenes import circles
    from sharpfront.topology import Topology
    from sharpfront.trackers import SeriesTracker

    out_dir = Path(out_dir)
    L = 400.0 if quick else 800.0
    spacing = 1.0 if quick else 0.8
    t_end = 400.0 if quick else 1200.0
    p = Params(N_STAR, C, EPS, L)
    centers, radii = _scene(L, 0.1, seed=20021212, min_gap=4.0)
    n0 = radii.size
    print(f"{n0} clusters, L = {L:g}", flush=True)
    contact = spacing
    times = np.linspace(0.0, t_end, 81)

    # --- circle ensemble (reference)
    t0 = time.perf_counter()
    ens = CircleEnsemble(radii, p, closure="area", centers=centers, coalescence=True,
                         contact_distance=contact)  # fmt: skip
    ser_e = SeriesTracker(times)
    er = ens.run(t_end=t_end, trackers=[ser_e], snapshot_times=[t_end / 4, t_end])
    t_ens = time.perf_counter() - t0
    de = ser_e.as_arrays()
    tv_e = _vanish_times(ens.event_log, n0)

    # --- polygon tracker with topology
    t0 = time.perf_counter()
    front = circles(L, centers, radii, spacing=spacing)
    sim = Simulation(front, p, closure="area", spacing=spacing,
                     topology=Topology(contact_distance=contact))  # fmt: skip
    ser_p = SeriesTracker(times)
    pr = sim.run(t_end, trackers=[ser_p], snapshot_times=[0.0, t_end / 4, t_end])
    merged_p = _merged_ids(sim.event_log, n0)
    merged_e = _merged_ids(ens.event_log, n0)
    t_pol = time.perf_counter() - t0
    dp = ser_p.as_arrays()
    tv_p = _vanish_times(sim.event_log, n0)
    print(f"ensemble {t_ens:.1f} s ({er.status}), polygons {t_pol:.1f} s ({pr.status}, "
          f"{pr.n_steps} steps)", flush=True)  # fmt: skip

    # --- comparisons on the common time grid
    Np, Ne = np.asarray(dp["clusters"], float), np.asarray(de["clusters"], float)
    gp = p.mu * (np.asarray(dp["ng"]) - p.ng_eq)
    ge = p.mu * (np.asarray(de["ng"]) - p.ng_eq)
    Rp, Re = np.asarray(dp["mean_radius"]), np.asarray(de["mean_radius"])
    k = min(Np.size, Ne.size)
    # g and the mean radius jump at every vanishing (g = N / sum R loses 1 / sum R), so compare
    # them at the sample times where both models hold the same clusters
    same = np.arange(k)[(Np[:k] == Ne[:k]) & (Ne[:k] >= 10)]
    dg = float(np.max(np.abs(gp[same] / ge[same] - 1.0))) if same.size else math.nan
    dR = float(np.max(np.abs(Rp[same] / Re[same] - 1.0))) if same.size else math.nan
    # per-cluster radii at the snapshot times, matched by id
    dr_snap = []
    for ts in (t_end / 4, t_end):
        if ts not in pr.snapshots or ts not in er.snapshots:
            continue  # the run stopped early (see the status claim)
        fr, circ = pr.snapshots[ts], pr.circle_snapshots[ts]
        a = fr.signed_areas()
        rp = dict(zip(fr.ids.tolist(), np.sqrt(np.abs(a) / np.pi).tolist()))
        rp.update(zip(circ["ids"].tolist(), circ["radii"].tolist()))
        re_ = dict(zip(er.snapshot_ids[ts].tolist(), er.snapshots[ts].tolist()))
        common = [i for i in re_ if i in rp and i not in merged_p | merged_e]
        if common:
            rbar = float(np.mean([re_[i] for i in common]))
            dr_snap.append(max(abs(rp[i] - re_[i]) for i in common) / rbar)
    both = np.isfinite(tv_p) & np.isfinite(tv_e)
    both &= ~np.isin(np.arange(n0), list(merged_p | merged_e))
    dtv = np.abs(tv_p[both] / tv_e[both] - 1.0)
    fate_agree = int(np.sum(np.isfinite(tv_p) == np.isfinite(tv_e)))

    # ripening order: vanished clusters started smaller than survivors (unmerged ones)
    def ordered(tv, merged):
        ok = ~np.isin(np.arange(n0), list(merged))
        v, s = radii[ok & np.isfinite(tv)], radii[ok & ~np.isfinite(tv)]
        return bool(v.size and s.size and v.max() < s.min()), int(v.size), int(s.size)

    ord_p = ordered(tv_p, merged_p)
    ord_e = ordered(tv_e, merged_e)

    # exponent of N(t) over the last half of the run (log-log slope)
    def slope(t, N):
        m = (t >= t_end / 2) & (N > 0)
        return float(np.polyfit(np.log(t[m]), np.log(N[m]), 1)[0]) if m.sum() > 3 else math.nan

    tt = np.asarray(dp["t"])[:k]
    sp, se = slope(tt, Np[:k]), slope(tt, Ne[:k])

    # --- figures
    import matplotlib.pyplot as plt

    from sharpfront import plotting

    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    ax = axes[0, 0]
    ax.loglog(tt[1:], Ne[1:k], "k-", label="circle ensemble")
    ax.loglog(tt[1:], Np[1:k], "o", mfc="none", ms=4, label="polygon tracker")
    ax.set_xlabel("t")
    ax.set_ylabel("N(t)")
    ax.legend()
    ax.set_title(f"cluster count (slopes late: {sp:.3f} / {se:.3f})")
    ax = axes[0, 1]
    ax.plot(tt, Re[:k], "k-", label="ensemble")
    ax.plot(tt, Rp[:k], "o", mfc="none", ms=4, label="polygons")
    ax.set_xlabel("t")
    ax.set_ylabel("mean radius")
    ax.legend()
    ax = axes[0, 2]
    ax.plot(tt, ge[:k], "k-", label="ensemble")
    ax.plot(tt, gp[:k], "o", mfc="none", ms=4, label="polygons")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\mu (n_g - n_g^{eq})$")
    ax.legend()
    ax = axes[1, 0]
    m = both
    ax.plot(tv_e[m], tv_p[m], ".", ms=4)
    if m.any():
        ax.plot([0, tv_e[m].max()], [0, tv_e[m].max()], "k-", lw=0.8)
    ax.set_xlabel("vanishing time, ensemble")
    ax.set_ylabel("vanishing time, polygons")
    ax.set_title(
        f"{int(m.sum())} clusters, max rel. diff {dtv.max() if dtv.size else math.nan:.2e}"
    )
    for ax, ts in ((axes[1, 1], 0.0), (axes[1, 2], t_end)):
        if ts not in pr.snapshots:
            ts = max(pr.snapshots)
        plotting.plot_front(
            front_display(pr.snapshots[ts], pr.circle_snapshots.get(ts)), ax=ax, L=L
        )
        ax.set_title(f"polygon tracker, t = {ts:g}")
        ax.set_aspect("equal")
    fig.tight_layout()
    fpath = figure_path(out_dir, "ripening_polygons_vs_ensemble")
    fig.savefig(fpath, dpi=100)
    plt.close(fig)

    write_json(out_dir, "ripening", {
        "params": p.summary(), "n_clusters": n0, "spacing": spacing, "contact": contact,
        "t": tt, "N_polygons": Np[:k], "N_ensemble": Ne[:k], "g_polygons": gp[:k],
        "g_ensemble": ge[:k], "R_polygons": Rp[:k], "R_ensemble": Re[:k],
        "vanish_polygons": tv_p, "vanish_ensemble": tv_e, "merged_polygons": sorted(merged_p),
        "merged_ensemble": sorted(merged_e), "slope_polygons": sp, "slope_ensemble": se,
        "runtime_polygons_s": t_pol, "runtime_ensemble_s": t_ens, "status": pr.status,
        "n_steps": pr.n_steps,
    })  # fmt: skip
    figs = [fpath]
    det = (
        f"{n0} clusters (R ~ U(4, 12), area fraction 0.1, L = {L:g}), area closure, t_end = "
        f"{t_end:g}, marker spacing {spacing}, contact distance {contact}; polygons "
        f"{t_pol:.0f} s ({pr.n_steps} steps, status {pr.status}), ensemble {t_ens:.2f} s; "
        f"{len(merged_p)} / {len(merged_e)} clusters merged (polygons / ensemble)"
    )
    return [
        Claim.holds("polygon run finished (topology handled every event)", pr.status == "finished",
                    pr.status, "finished", details=pr.message),
        Claim.within("radii (matched ids) at t_end/4 and t_end: max |R_pol - R_ens| / mean R",
                     max(dr_snap) if dr_snap else math.nan, 0.0, 0.01, figures=figs,
                     details=det + "; normalised by the mean radius since a cluster close to "
                     "vanishing (R ~ sqrt(2 (t_v - t))) amplifies any time shift; N(t) itself is "
                     "fixed by the vanishing times compared below"),
        Claim.within("mean radius: max relative difference (samples with equal N >= 10)", dR,
                     0.0, 0.01, figures=figs, details=det + f"; {same.size} samples"),
        Claim.within("mu (n_g - ng_eq): max relative difference (samples with equal N >= 10)",
                     dg, 0.0, 0.01, figures=figs, details=det + f"; {same.size} samples"),
        Claim.holds("same clusters vanish by t_end in both models", fate_agree == n0,
                    f"{fate_agree}/{n0}", "all", figures=figs, details=det),
        Claim.within("vanishing times (matched ids): max relative difference",
                     float(dtv.max()) if dtv.size else math.nan, 0.0, 0.02, figures=figs,
                     details=det + f"; {dtv.size} clusters compared, median "
                     f"{float(np.median(dtv)) if dtv.size else math.nan:.2e}"),
        Claim.holds("ripening: vanished clusters all started smaller than the survivors",
                    ord_p[0] and ord_e[0],
                    f"polygons {ord_p[1]} vanished / {ord_p[2]} survived; ensemble "
                    f"{ord_e[1]} / {ord_e[2]}", "max R0(vanished) < min R0(survivors)",
                    details="unmerged clusters; interface-controlled ripening under one mean field"),
        Claim.check("late-time exponent of N(t): polygons vs ensemble", sp, se, 0.05,
                    figures=figs, details=det + "; log-log slope over t in [t_end/2, t_end]"),
    ]  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
