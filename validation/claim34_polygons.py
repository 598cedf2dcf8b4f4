r"""Claims 3-4 with the polygon tracker: Ostwald ripening and dynamic scaling of many clusters,
against the circle ensemble on the same initial centres and radii (issue #6, item 4).

Clusters interact only through the one gas density, so a round cluster stays round and the polygon
tracker (every cluster a marker polygon, small loops handed to the exact circle law, the topology
hook merging clusters that touch) must reproduce the reduced circle-ensemble ODE
:math:`dR_i/dt = \mu\delta - 1/R_i`, :math:`\mu\delta = N/\sum R_j` (area closure) -- as long as
no two clusters touch. Two scenes:

**Dilute scene (where both models apply).** Area fraction 0.01 and a minimum rim-to-rim gap of
80 at t = 0, so that no two clusters come within the contact distance during the run (at area
fraction 0.025 and gap 10, 1000 clusters gave 6 mergers in both models by t = 2000: the largest
clusters grow by tens of units); the claims
check that no merger happened in either model and then require agreement: the same clusters
vanish, their vanishing times (matched by id), N(t), the mean radius, :math:`\mu(n_g - n_g^{eq})`
and the radii at two snapshot times. The initial radii are drawn from the self-similar
distribution of 2-D interface-controlled ripening under area conservation
(:func:`sharpfront.plotting.wagner_2d`, mean 8, radii below 1.5 redrawn), so the run is in the
scaling regime from the start (from the uniform U(4, 12) start the local exponent of N(t) is
still -0.8 after N fell tenfold: measured on 2 x 10^5 ensemble clusters, see the JSON notes).

Dynamic scaling (claim 4) is fitted on the late window t in [t_end/4, t_end] with the origin
at t_1 = t_end/8 so that the initial offset does not bias the exponent: in the scaling regime
:math:`\langle R\rangle^2 = \langle R\rangle^2(t_1) + k (t - t_1)` and
:math:`1/N - 1/N(t_1) \propto t - t_1`, so the fitted log-log slopes of
:math:`\langle R\rangle^2 - \langle R\rangle^2(t_1)` and :math:`1/N - 1/N(t_1)` against
:math:`t - t_1` give the exponents of :math:`\langle R\rangle \sim t^{\beta}` (:math:`\beta`
= half the slope, theory 1/2) and :math:`N \sim t^{\alpha}` (:math:`\alpha` = minus the slope,
theory -1). With a few hundred to a thousand clusters the fitted exponent of one realisation
scatters; the tolerance is three standard deviations of the same fit over independent circle-
ensemble realisations of the same size (measured in the script), and the mean over those
realisations is checked against theory at three standard errors. The plain log-log slopes over
the same window (biased by the offset) are reported in the details.

**Merger scene.** Area fraction 0.1, gap 4: clusters grow into each other and merge. A merged
polygon pair stays non-round for a long time (the neck fills, then the elongated cluster rounds
on the time scale of its k = 2 mode, R^2/3), while the ensemble's merger is a round circle of
the same area at once. A non-round cluster has a longer perimeter, which lowers
:math:`\mu\delta = 2\pi N / P` for everyone, so after the first mergers the two models part by
construction. The claims state what the physics predicts here: the same pairs of clusters merge
in both models, and the models agree (N(t), vanishing times) up to the first merger. The later
difference in N(t) and the fitted exponents are reported as information (details and JSON), not
as a pass/fail at 1 %.

Claim 3 (ripening): every unmerged cluster that vanished was smaller at t = 0 than every
unmerged cluster that survived (exact for the ensemble ODE, whose radii never cross).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, front_display, script_main, write_json

N_STAR, C, EPS = 0.2, 0.3125, 0.3
MERGE_KINDS = ("merge", "merge_hole", "coalesce", "initial_merge")


# ------------------------------------------------------------------------------------ scenes
def _wagner_radii(rng, n, mean, r_min):
    """``n`` radii from the self-similar distribution (mean ``mean``), redrawn below ``r_min``."""
    from sharpfront.plotting import wagner_2d

    u = np.linspace(0.0, 2.0, 20001)
    pdf = wagner_2d(u)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(u))])
    cdf /= cdf[-1]
    out = np.empty(0)
    while out.size < n:
        r = mean * np.interp(rng.uniform(size=n), cdf, u)
        out = np.concatenate([out, r[r >= r_min]])
    return out[:n]


def _dilute_scene(n, seed, phi=0.01, min_gap=80.0, mean=8.0, r_min=1.5):
    from sharpfront.scenes import random_circles

    rng = np.random.default_rng(seed)
    radii = _wagner_radii(rng, n, mean, r_min)
    L = math.sqrt(math.pi * float(np.sum(radii**2)) / phi)
    centers, radii = random_circles(L, radii=radii, rng=rng, min_gap=min_gap, as_polygons=False)
    return L, np.asarray(centers) % L, np.asarray(radii)


def _merger_scene(L, seed, phi=0.1, min_gap=4.0):
    from sharpfront.scenes import random_circles

    rng = np.random.default_rng(seed)
    centers, radii = random_circles(
        L,
        area_fraction=phi,
        radius_sampler=lambda g, n: g.uniform(4.0, 12.0, n),
        rng=rng,
        min_gap=min_gap,
        as_polygons=False,
    )
    return np.asarray(centers) % L, np.asarray(radii)


# --------------------------------------------------------------------------------- analysis
def _vanish_times(log, n):
    """Vanishing time per initial id (inf if it did not vanish), from an EventLog."""
    tv = np.full(n, np.inf)
    for t, kind, parents, *_ in log.rows():
        if kind == "vanish":
            for i in parents:
                if 0 <= i < n:
                    tv[i] = t
    return tv


def _mergers(log, n):
    """(merged initial ids, set of merged pairs of initial ids, time of the first merger)."""
    ids, pairs, first = set(), set(), math.inf
    for t, kind, parents, *_ in log.rows():
        if kind in MERGE_KINDS:
            first = min(first, float(t))
            ps = [int(i) for i in parents]
            ids.update(i for i in ps if 0 <= i < n)
            if len(ps) == 2 and all(0 <= i < n for i in ps):
                pairs.add(tuple(sorted(ps)))
    return ids, pairs, first


def scaling_exponents(t, N, R, t_end):
    r"""Exponents of N(t) and <R>(t) on the window [t_end/4, t_end], origin at t_1 = t_end/8.

    Returns ``(alpha, beta, alpha_plain, beta_plain)``: ``alpha`` = -slope of
    log(1/N - 1/N(t_1)) against log(t - t_1) (theory -1), ``beta`` = slope of
    log(<R>^2 - <R>^2(t_1)) / 2 (theory 1/2); the ``_plain`` values are the log-log slopes of N
    and <R> against t over the same window.
    """
    t, N, R = (np.asarray(x, float) for x in (t, N, R))
    i1 = int(np.searchsorted(t, t_end / 8))
    m = (t >= t_end / 4) & (N > 0)
    if m.sum() < 4 or i1 >= t.size:
        return (math.nan,) * 4
    x = np.log(t[m] - t[i1])
    dn, dr = 1.0 / N[m] - 1.0 / N[i1], R[m] ** 2 - R[i1] ** 2
    if np.any(dn <= 0) or np.any(dr <= 0):
        return (math.nan,) * 4
    alpha = -float(np.polyfit(x, np.log(dn), 1)[0])
    beta = float(np.polyfit(x, np.log(dr), 1)[0]) / 2.0
    alpha_p = float(np.polyfit(np.log(t[m]), np.log(N[m]), 1)[0])
    beta_p = float(np.polyfit(np.log(t[m]), np.log(R[m]), 1)[0])
    return alpha, beta, alpha_p, beta_p


def _exponent_scatter(n0, n_real, t_end, times, seed):
    """Fitted exponents over ``n_real`` independent circle-ensemble realisations (no contact)."""
    import numba

    # a few hundred clusters per run: worker threads only add overhead (on a loaded 2-core machine
    # 2-3 s per run instead of 0.1 s), so the realisations run single-threaded
    n_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _exponent_scatter_runs(n0, n_real, t_end, times, seed)
    finally:
        numba.set_num_threads(n_threads)


def _exponent_scatter_runs(n0, n_real, t_end, times, seed):
    from sharpfront import CircleEnsemble, Params
    from sharpfront.trackers import SeriesTracker

    out = []
    for k in range(n_real):
        rng = np.random.default_rng(seed + k)
        r = _wagner_radii(rng, n0, 8.0, 1.5)
        e = CircleEnsemble(r, Params(N_STAR, C, EPS, 1000.0), closure="area")
        ser = SeriesTracker(times)
        e.run(t_end=t_end, trackers=[ser])
        d = ser.as_arrays()
        out.append(scaling_exponents(d["t"], d["clusters"], d["mean_radius"], t_end)[:2])
    return np.asarray(out)


def _run_pair(L, centers, radii, spacing, t_end, times):
    """Circle ensemble and polygon tracker on the same scene; the series and logs of both."""
    from sharpfront import CircleEnsemble, Params, Simulation
    from sharpfront.scenes import circles
    from sharpfront.topology import Topology
    from sharpfront.trackers import SeriesTracker

    p = Params(N_STAR, C, EPS, L)
    n0 = radii.size
    snaps = [t_end / 4, t_end]
    t0 = time.perf_counter()
    ens = CircleEnsemble(radii, p, closure="area", centers=centers, coalescence=True,
                         contact_distance=spacing)  # fmt: skip
    ser_e = SeriesTracker(times)
    er = ens.run(t_end=t_end, trackers=[ser_e], snapshot_times=snaps)
    t_ens = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim = Simulation(circles(L, centers, radii, spacing=spacing), p, closure="area",
                     spacing=spacing, topology=Topology(contact_distance=spacing),
                     model="polygons")  # fmt: skip
    ser_p = SeriesTracker(times)
    pr = sim.run(t_end, trackers=[ser_p], snapshot_times=[0.0] + snaps)
    t_pol = time.perf_counter() - t0
    de, dp = ser_e.as_arrays(), ser_p.as_arrays()
    k = min(len(de["t"]), len(dp["t"]))
    r = {
        "p": p, "L": L, "n0": n0, "spacing": spacing, "t_end": t_end, "radii0": radii,
        "ens": ens, "er": er, "sim": sim, "pr": pr, "t_ens": t_ens, "t_pol": t_pol,
        "t": np.asarray(dp["t"], float)[:k],
        "Np": np.asarray(dp["clusters"], float)[:k], "Ne": np.asarray(de["clusters"], float)[:k],
        "Rp": np.asarray(dp["mean_radius"], float)[:k],
        "Re": np.asarray(de["mean_radius"], float)[:k],
        "gp": p.mu * (np.asarray(dp["ng"])[:k] - p.ng_eq),
        "ge": p.mu * (np.asarray(de["ng"])[:k] - p.ng_eq),
        "tv_p": _vanish_times(sim.event_log, n0), "tv_e": _vanish_times(ens.event_log, n0),
        "merge_p": _mergers(sim.event_log, n0), "merge_e": _mergers(ens.event_log, n0),
    }  # fmt: skip
    print(f"  {n0} clusters, L = {L:.0f}: ensemble {t_ens:.1f} s ({er.status}), polygons "
          f"{t_pol:.1f} s ({pr.status}, {pr.n_steps} steps)", flush=True)  # fmt: skip
    return r


def _compare(r, t_max=math.inf):
    """Agreement measures of a pair run, restricted to t < t_max (vanishings) / samples."""
    n0, t = r["n0"], r["t"]
    merged = r["merge_p"][0] | r["merge_e"][0]
    unmerged = ~np.isin(np.arange(n0), sorted(merged))
    tv_p, tv_e = r["tv_p"], r["tv_e"]
    early = (tv_e < t_max) | (tv_p < t_max)
    both = np.isfinite(tv_p) & np.isfinite(tv_e) & unmerged & early
    dtv = np.abs(tv_p[both] / tv_e[both] - 1.0)
    w = t <= min(t_max, t[-1])
    Np, Ne = r["Np"][w], r["Ne"][w]
    dN = (
        float(np.trapezoid(np.abs(Np - Ne), t[w]) / np.trapezoid(Ne, t[w]))
        if w.sum() > 1
        else math.nan
    )
    # g and the mean radius jump at every vanishing (g = N / sum R loses 1 / sum R): compare them
    # at the samples where both models hold the same clusters
    same = np.flatnonzero(w & (r["Np"] == r["Ne"]) & (r["Ne"] >= 10))
    dg = float(np.max(np.abs(r["gp"][same] / r["ge"][same] - 1.0))) if same.size else math.nan
    dR = float(np.max(np.abs(r["Rp"][same] / r["Re"][same] - 1.0))) if same.size else math.nan
    fate = unmerged & (early | np.isinf(t_max))
    fate_agree = int(np.sum((np.isfinite(tv_p) == np.isfinite(tv_e))[fate]))
    return {
        "dtv": dtv, "dN": dN, "dg": dg, "dR": dR, "n_same": int(same.size),
        "fate_agree": fate_agree, "fate_n": int(fate.sum()), "unmerged": unmerged,
    }  # fmt: skip


def _snapshot_radii(r):
    """(max |R_pol^2 - R_ens^2| / <R>^2, max |R_pol - R_ens| / <R>) over unmerged ids present
    in both models at the snapshot times t_end/4 and t_end."""
    pr, er = r["pr"], r["er"]
    merged = r["merge_p"][0] | r["merge_e"][0]
    out, out_r = [], []
    for ts in (r["t_end"] / 4, r["t_end"]):
        if ts not in pr.snapshots or ts not in er.snapshots:
            continue  # the run stopped early (see the status claim)
        fr, circ = pr.snapshots[ts], pr.circle_snapshots[ts]
        a = fr.signed_areas()
        rp = dict(zip(fr.ids.tolist(), np.sqrt(np.abs(a) / np.pi).tolist()))
        rp.update(zip(circ["ids"].tolist(), circ["radii"].tolist()))
        re_ = dict(zip(er.snapshot_ids[ts].tolist(), er.snapshots[ts].tolist()))
        common = [i for i in re_ if i in rp and i not in merged]
        if common:
            rbar = float(np.mean([re_[i] for i in common]))
            out.append(max(abs(rp[i] ** 2 - re_[i] ** 2) for i in common) / rbar**2)
            out_r.append(max(abs(rp[i] - re_[i]) for i in common) / rbar)
    return (max(out), max(out_r)) if out else (math.nan, math.nan)


def _ordered(r, model):
    """Ripening order: unmerged vanished clusters all started smaller than unmerged survivors."""
    tv = r["tv_p"] if model == "p" else r["tv_e"]
    ok = ~np.isin(np.arange(r["n0"]), sorted(r["merge_p"][0] | r["merge_e"][0]))
    v, s = r["radii0"][ok & np.isfinite(tv)], r["radii0"][ok & ~np.isfinite(tv)]
    return bool(v.size and s.size and v.max() < s.min()), int(v.size), int(s.size)


# ------------------------------------------------------------------------------------ figure
def _figure(r, title, path, fits=None):
    import matplotlib.pyplot as plt

    from sharpfront import plotting

    t, L, t_end = r["t"], r["L"], r["t_end"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    ax = axes[0, 0]
    ax.loglog(t[1:], r["Ne"][1:], "k-", label="circle ensemble")
    ax.loglog(t[1:], r["Np"][1:], "o", mfc="none", ms=4, label="polygon tracker")
    ax.axvspan(t_end / 4, t_end, color="C2", alpha=0.1, label="fit window")
    ax.set_xlabel("t")
    ax.set_ylabel("N(t)")
    ax.legend()
    if fits:
        ax.set_title(f"N ~ t^a: a = {fits['p'][0]:.3f} (pol) / {fits['e'][0]:.3f} (ens)")
    ax = axes[0, 1]
    ax.loglog(t[1:], r["Re"][1:], "k-", label="ensemble")
    ax.loglog(t[1:], r["Rp"][1:], "o", mfc="none", ms=4, label="polygons")
    ax.set_xlabel("t")
    ax.set_ylabel("mean radius")
    ax.legend()
    if fits:
        ax.set_title(f"<R> ~ t^b: b = {fits['p'][1]:.3f} (pol) / {fits['e'][1]:.3f} (ens)")
    ax = axes[0, 2]
    ax.plot(t, r["ge"], "k-", label="ensemble")
    ax.plot(t, r["gp"], "o", mfc="none", ms=4, label="polygons")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\mu (n_g - n_g^{eq})$")
    ax.legend()
    ax = axes[1, 0]
    m = np.isfinite(r["tv_p"]) & np.isfinite(r["tv_e"])
    ax.plot(r["tv_e"][m], r["tv_p"][m], ".", ms=4)
    if m.any():
        ax.plot([0, r["tv_e"][m].max()], [0, r["tv_e"][m].max()], "k-", lw=0.8)
    ax.set_xlabel("vanishing time, ensemble")
    ax.set_ylabel("vanishing time, polygons")
    ax.set_title(f"{int(m.sum())} clusters vanished in both")
    pr = r["pr"]
    for ax, ts in ((axes[1, 1], 0.0), (axes[1, 2], t_end)):
        if ts not in pr.snapshots:
            ts = max(pr.snapshots)
        plotting.plot_front(
            front_display(pr.snapshots[ts], pr.circle_snapshots.get(ts)), ax=ax, L=L
        )
        ax.set_title(f"polygon tracker, t = {ts:g}")
        ax.set_aspect("equal")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _series_json(r):
    return {
        "n_clusters": r["n0"], "L": r["L"], "spacing": r["spacing"], "contact": r["spacing"],
        "t_end": r["t_end"], "t": r["t"], "N_polygons": r["Np"], "N_ensemble": r["Ne"],
        "g_polygons": r["gp"], "g_ensemble": r["ge"], "R_polygons": r["Rp"],
        "R_ensemble": r["Re"], "vanish_polygons": r["tv_p"], "vanish_ensemble": r["tv_e"],
        "merged_polygons": sorted(r["merge_p"][0]), "merged_ensemble": sorted(r["merge_e"][0]),
        "merge_pairs_polygons": sorted(r["merge_p"][1]),
        "merge_pairs_ensemble": sorted(r["merge_e"][1]),
        "runtime_polygons_s": r["t_pol"], "runtime_ensemble_s": r["t_ens"],
        "status": r["pr"].status, "n_steps": r["pr"].n_steps,
    }  # fmt: skip


# ----------------------------------------------------------------------------------------- run
def run(quick: bool, out_dir: Path) -> list[Claim]:
    out_dir = Path(out_dir)
    claims = []

    # ================================================================== dilute: both apply
    n_dil = 200 if quick else 500  # 1000 clusters: 11 min of polygon tracking under load 7-10
    t_end_d = 1000.0 if quick else 2000.0
    spacing_d = (
        0.8  # the radii claim is an O(h^2) discretisation error: 1.3 % at h = 1, 0.8 % at 0.8
    )
    n_real = 40 if quick else 100
    times_d = np.linspace(0.0, t_end_d, 161)
    L_d, c_d, r_d = _dilute_scene(n_dil, seed=20021212)
    print("dilute scene:", flush=True)
    d = _run_pair(L_d, c_d, r_d, spacing_d, t_end_d, times_d)
    cd = _compare(d)
    snap_d = _snapshot_radii(d)
    fit_p = scaling_exponents(d["t"], d["Np"], d["Rp"], t_end_d)
    fit_e = scaling_exponents(d["t"], d["Ne"], d["Re"], t_end_d)
    t0 = time.perf_counter()
    scat = _exponent_scatter(n_dil, n_real, t_end_d, times_d, seed=7000)
    scat = scat[np.all(np.isfinite(scat), axis=1)]
    t_scat = time.perf_counter() - t0
    sd_a, sd_b = (float(np.std(scat[:, j], ddof=1)) for j in (0, 1))
    mean_a, mean_b = (float(np.mean(scat[:, j])) for j in (0, 1))
    n_ok = scat.shape[0]
    fig_d = figure_path(out_dir, "dilute_polygons_vs_ensemble")
    _figure(d, f"dilute scene (no mergers): {n_dil} clusters, area fraction 0.01", fig_d,
            fits={"p": fit_p, "e": fit_e})  # fmt: skip
    n_merge_p = sum(d["sim"].event_log.count(k) for k in MERGE_KINDS)
    n_merge_e = sum(d["ens"].event_log.count(k) for k in MERGE_KINDS)
    det_d = (
        f"dilute scene: {n_dil} clusters, radii from the self-similar distribution (mean 8, "
        f"redrawn below 1.5), area fraction 0.01, min gap 80, L = {L_d:.0f}, area closure, "
        f"t_end = {t_end_d:g}, marker spacing {spacing_d}, contact distance {spacing_d}; "
        f"polygons {d['t_pol']:.0f} s ({d['pr'].n_steps} steps, status {d['pr'].status}), "
        f"ensemble {d['t_ens']:.2f} s"
    )
    win = (
        f"fit window t in [{t_end_d / 4:g}, {t_end_d:g}] (N {int(d['Ne'][d['t'] >= t_end_d / 4][0])}"
        f" -> {int(d['Ne'][-1])}), origin t_1 = {t_end_d / 8:g}"
    )
    tol_a, tol_b = 3 * sd_a, 3 * sd_b
    scat_det = (
        f"tolerance = 3 x the standard deviation of the same fit over {n_ok} independent "
        f"circle-ensemble realisations of {n_dil} clusters ({t_scat:.0f} s): sd(alpha) = "
        f"{sd_a:.3f}, sd(beta) = {sd_b:.3f}"
    )
    plain = f"plain log-log slopes over the window (biased by the offset): polygons N {fit_p[2]:.3f}, <R> {fit_p[3]:.3f}; ensemble N {fit_e[2]:.3f}, <R> {fit_e[3]:.3f}"  # noqa: E501
    dtv = cd["dtv"]
    claims += [
        Claim.holds("dilute: polygon run finished", d["pr"].status == "finished",
                    d["pr"].status, "finished", details=d["pr"].message),
        Claim.holds("dilute: no merger in either model (both models apply)",
                    n_merge_p == 0 and n_merge_e == 0,
                    f"{n_merge_p} polygon / {n_merge_e} ensemble merge events", "0 / 0",
                    figures=[fig_d], details=det_d),
        Claim.holds("dilute: same clusters vanish by t_end in both models",
                    cd["fate_agree"] == n_dil, f"{cd['fate_agree']}/{n_dil}", "all",
                    figures=[fig_d], details=det_d + f"; {int(np.isfinite(d['tv_e']).sum())} "
                    "vanished in the ensemble"),
        Claim.within("dilute: vanishing times (matched ids): max relative difference",
                     float(dtv.max()) if dtv.size else math.nan, 0.0, 0.02, figures=[fig_d],
                     details=det_d + f"; {dtv.size} clusters compared, median "
                     f"{float(np.median(dtv)) if dtv.size else math.nan:.2e}; the largest "
                     "relative differences are those of the smallest, earliest-vanishing "
                     "clusters (fewest markers)"),
        Claim.within("dilute: N(t): int |N_pol - N_ens| dt / int N_ens dt", cd["dN"], 0.0, 0.01,
                     figures=[fig_d], details=det_d + f"; {d['t'].size} samples"),
        Claim.within("dilute: mean radius: max relative difference (samples with equal N >= 10)",
                     cd["dR"], 0.0, 0.01, figures=[fig_d],
                     details=det_d + f"; {cd['n_same']} samples"),
        Claim.within("dilute: mu (n_g - ng_eq): max relative difference (samples with equal N "
                     ">= 10)", cd["dg"], 0.0, 0.01, figures=[fig_d],
                     details=det_d + f"; {cd['n_same']} samples"),
        Claim.within("dilute: radii (matched ids) at t_end/4 and t_end: max |R_pol^2 - R_ens^2| "
                     "/ <R>^2", snap_d[0], 0.0, 0.02, figures=[fig_d],
                     details=det_d + "; compared in R^2, which is smooth through vanishing "
                     "(d R^2/dt = 2 (g R - 1)), normalised by <R>^2: 2 % is 1 % in R at the mean "
                     "radius. Information: the earlier form max |R_pol - R_ens| / <R> is "
                     f"{snap_d[1]:.4f}; it is ill-conditioned near vanishing (dR/dt = g - 1/R "
                     "diverges, so a vanishing-time shift dt_v gives dR ~ dt_v / R), which made it "
                     "fail at 1 % on the smallest survivor (1.6 % at 1000 clusters, h = 0.8; 1.3 % "
                     "at h = 1 and 0.8 % at h = 0.8 on 300 clusters: an O(h^2) discretisation "
                     "error, not a tracker bug); the vanishing times themselves are compared "
                     "above"),
        Claim.holds("dilute: ripening: vanished clusters all started smaller than the survivors",
                    _ordered(d, "p")[0] and _ordered(d, "e")[0],
                    f"polygons {_ordered(d, 'p')[1]} vanished / {_ordered(d, 'p')[2]} survived; "
                    f"ensemble {_ordered(d, 'e')[1]} / {_ordered(d, 'e')[2]}",
                    "max R0(vanished) < min R0(survivors)", details=det_d),
        Claim.check("dilute: exponent alpha of N ~ t^alpha, polygon tracker", fit_p[0], -1.0,
                    tol_a, figures=[fig_d], details=f"{det_d}; {win}; {scat_det}; {plain}"),
        Claim.check("dilute: exponent alpha of N ~ t^alpha, circle ensemble", fit_e[0], -1.0,
                    tol_a, figures=[fig_d], details=f"{det_d}; {win}; {scat_det}"),
        Claim.check("dilute: exponent beta of <R> ~ t^beta, polygon tracker", fit_p[1], 0.5,
                    tol_b, figures=[fig_d], details=f"{det_d}; {win}; {scat_det}; {plain}"),
        Claim.check("dilute: exponent beta of <R> ~ t^beta, circle ensemble", fit_e[1], 0.5,
                    tol_b, figures=[fig_d], details=f"{det_d}; {win}; {scat_det}"),
        Claim.check("dilute: exponents, polygons minus ensemble (max over alpha, beta)",
                    max(abs(fit_p[0] - fit_e[0]), abs(fit_p[1] - fit_e[1])), 0.0, 0.05,
                    figures=[fig_d], details=f"{det_d}; {win}; same scene, so the sampling "
                    "scatter is common to both and only tracker errors remain"),
        Claim.check(f"ensemble exponent alpha, mean over {n_ok} realisations", mean_a, -1.0,
                    3 * sd_a / math.sqrt(max(n_ok, 1)),
                    details=f"{win}; tolerance 3 standard errors of the mean ({scat_det})"),
        Claim.check(f"ensemble exponent beta, mean over {n_ok} realisations", mean_b, 0.5,
                    3 * sd_b / math.sqrt(max(n_ok, 1)),
                    details=f"{win}; tolerance 3 standard errors of the mean ({scat_det})"),
    ]  # fmt: skip

    # ================================================================== mergers
    L_m = 600.0 if quick else 800.0  # L = 400 holds too few clusters to merge
    spacing_m = 1.0 if quick else 0.8
    t_end_m = 400.0 if quick else 1200.0
    times_m = np.linspace(0.0, t_end_m, 81)
    c_m, r_m = _merger_scene(L_m, seed=20021212)
    print("merger scene:", flush=True)
    m = _run_pair(L_m, c_m, r_m, spacing_m, t_end_m, times_m)
    t_first = min(m["merge_p"][2], m["merge_e"][2])
    cm_early = _compare(m, t_max=t_first)
    cm_all = _compare(m)
    fit_mp = scaling_exponents(m["t"], m["Np"], m["Rp"], t_end_m)
    fit_me = scaling_exponents(m["t"], m["Ne"], m["Re"], t_end_m)
    fig_m = figure_path(out_dir, "ripening_polygons_vs_ensemble")
    _figure(m, f"merger scene: {m['n0']} clusters, area fraction 0.1 (non-round mergers in the "
            "polygon tracker, round at once in the ensemble)", fig_m,
            fits={"p": fit_mp, "e": fit_me})  # fmt: skip
    pairs_p, pairs_e = m["merge_p"][1], m["merge_e"][1]
    det_m = (
        f"merger scene: {m['n0']} clusters (R ~ U(4, 12), area fraction 0.1, min gap 4, L = "
        f"{L_m:g}), area closure, t_end = {t_end_m:g}, marker spacing {spacing_m}, contact "
        f"distance {spacing_m}; polygons {m['t_pol']:.0f} s ({m['pr'].n_steps} steps, status "
        f"{m['pr'].status}), ensemble {m['t_ens']:.2f} s; {len(m['merge_p'][0])} / "
        f"{len(m['merge_e'][0])} clusters merged (polygons / ensemble), first merger at t = "
        f"{t_first:.4g}"
    )
    info = (
        f"information (not a pass/fail: the models differ by construction after the mergers): "
        f"N(t_end) polygons {int(m['Np'][-1])}, ensemble {int(m['Ne'][-1])}; int |dN| dt / int "
        f"N dt over the run {cm_all['dN']:.3f}; vanishing times of unmerged clusters over the "
        f"run: max rel. difference {float(cm_all['dtv'].max()) if cm_all['dtv'].size else 0:.3f}"
        f"; fitted exponents on [{t_end_m / 4:g}, {t_end_m:g}] (U(4, 12) start, not yet in the "
        f"scaling regime): alpha {fit_mp[0]:.3f} / {fit_me[0]:.3f}, beta {fit_mp[1]:.3f} / "
        f"{fit_me[1]:.3f} (polygons / ensemble)"
    )
    dtv_m = cm_early["dtv"]
    claims += [
        Claim.holds("mergers: polygon run finished (topology handled every event)",
                    m["pr"].status == "finished", m["pr"].status, "finished",
                    details=m["pr"].message),
        Claim.holds("mergers: the same pairs of clusters merge in both models",
                    bool(pairs_p) and pairs_p == pairs_e,
                    f"{len(pairs_p & pairs_e)} common pairs; {len(pairs_p - pairs_e)} only in "
                    f"polygons, {len(pairs_e - pairs_p)} only in the ensemble",
                    "identical non-empty sets", figures=[fig_m], details=f"{det_m}; {info}"),
        Claim.holds("mergers: same clusters vanish before the first merger",
                    cm_early["fate_agree"] == cm_early["fate_n"],
                    f"{cm_early['fate_agree']}/{cm_early['fate_n']}", "all", figures=[fig_m],
                    details=det_m),
        Claim.within("mergers: vanishing times before the first merger: max relative difference",
                     float(dtv_m.max()) if dtv_m.size else math.nan, 0.0, 0.02,
                     figures=[fig_m], details=f"{det_m}; {dtv_m.size} clusters compared"),
        Claim.within("mergers: N(t) before the first merger: int |dN| dt / int N dt",
                     cm_early["dN"], 0.0, 0.01, figures=[fig_m], details=f"{det_m}; {info}"),
        Claim.holds("mergers: ripening: unmerged vanished clusters all started smaller than the "
                    "unmerged survivors", _ordered(m, "p")[0] and _ordered(m, "e")[0],
                    f"polygons {_ordered(m, 'p')[1]} vanished / {_ordered(m, 'p')[2]} survived; "
                    f"ensemble {_ordered(m, 'e')[1]} / {_ordered(m, 'e')[2]}",
                    "max R0(vanished) < min R0(survivors)",
                    details="unmerged clusters; interface-controlled ripening under one mean "
                    "field"),
    ]  # fmt: skip

    write_json(out_dir, "ripening", {
        "params": d["p"].summary(), "dilute": _series_json(d), "mergers": _series_json(m),
        "dilute_exponents": {"polygons": fit_p, "ensemble": fit_e, "window": [t_end_d / 4, t_end_d],
                             "origin": t_end_d / 8, "realisations": scat, "sd": [sd_a, sd_b],
                             "mean": [mean_a, mean_b]},
        "merger_exponents": {"polygons": fit_mp, "ensemble": fit_me},
        "merger_first_time": t_first,
        "notes": "exponents: (alpha, beta, plain log-log slope of N, of <R>). From a U(4, 12) "
                 "start (2e5 ensemble clusters, no contact) the local exponent of N(t) is -0.44 "
                 "at t = 100, -0.79 at t = 1000, -0.93 at t = 5000 (N fell 30x): the scaling "
                 "regime is reached late, hence the self-similar start of the dilute scene.",
    })  # fmt: skip
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
