r"""Fig. 1 and Fig. 2 of the paper: the up-quench, continuum model and front tracker side by side.

Scene (paper, DESIGN.md §5): box 500 x 500, n* = 0.2, ng_eq = 0.05 (C = 0.3125), eps = 0.3,
n(0) = 0.23 + 0.05 xi with xi white noise smoothed over 2 units. The continuum model
(:class:`sharpfront.continuum.ContinuumSolver`, dx = 1, IMEX-BDF2) runs from t = 0 to t_end =
6000; once clusters are well developed (t_h = 300) its n = 1/2 contour
(:func:`sharpfront.contour.front_from_field`) starts the front tracker (reservoir closure,
topology hook), which runs to t_end and then on (it is cheap) to t_long = 40000, by which time
one cluster is left and has relaxed.

Handoff: the sharp model's grain budget is ``eps_sharp = A(t_h)/L^2 + n_g(t_h)`` (A the area
inside the contour), so n_g is continuous at t_h; the continuum's own budget differs from it
by the mass deficit of its wide interfaces (reported in the JSON).

Figures: Fig.-2-style snapshots at t = 100, 160, 300, 600, 4000, 6000 (continuum field on top,
tracker below from t_h on), n_g(t) of both with the cluster disappearances marked (Fig. 1), the
cluster counts against time, and the tracker's continued run to t_long. Claims:

* the tracker's n_g decreases from t_h, lies above the single-cluster coexistence value
  :math:`n_g^{(1)} = n_g^{eq} + 1/(\mu R_s)` at t_end (R_s: the stable radius of one cluster
  holding all the precipitate) and, once one cluster is left and round (t_long), equals it;
* the continuum's n_g decreases from t_h to t_end, and it obeys the sharp-interface law summed
  over its contour curves in the quasi-static regime, :math:`g P = 2\pi(N - H) + dA/dt`,
  :math:`dA/dt = -L^2 dn_g/dt`, :math:`g = \mu(n_g - n_g^{eq})` (P the total contour
  perimeter, N clusters, H holes: :math:`\oint K ds = 2\pi` per cluster rim, :math:`-2\pi` per
  hole rim), to 10 % at the last snapshot. An earlier version used :math:`2\pi\sum R` for P,
  which holds for round clusters only; at t = 6000 the continuum's last two clusters are joined
  by a bridge (its interface width ~25 merges clusters whose rims come that close, the sharp
  model does not), so that form failed there (|1 - x| = 0.28) by testing what the physics says
  should not hold; it is kept in the details as information;
* the slope of the tracker's n_g drops at every cluster disappearance (the "small peaks" of
  Fig. 1): a vanishing removes a sink of the gas, so dn_g/dt falls by :math:`2\pi/L^2`;
* the tracker and the continuum agree on mu (n_g - ng_eq) to 15 % at the last time they hold
  the same number of clusters (g jumps at each vanishing), and the continuum never holds more
  clusters than the tracker after t_h: its wide interfaces merge clusters that come within ~25
  of each other and make small clusters vanish early (claim8: a cluster of R = 20 vanishes
  ~20 % early), both of which lower its count; the counts themselves are reported (at t_end the
  continuum has merged its last pair while the sharp clusters are still apart).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, front_display, script_main, write_json

N_STAR, C, EPS = 0.2, 0.3125, 0.3
MASS_DEFICIT = 2.3  # grains per unit rim length missing against a step at n = 1/2 (n* = 0.2)


def run(quick: bool, out_dir: Path) -> list[Claim]:
    from sharpfront import Params, Simulation
    from sharpfront.continuum import ContinuumSolver, initial_upquench
    from sharpfront.contour import front_from_field
    from sharpfront.topology import Topology
    from sharpfront.trackers import CallbackTracker, FixedInterval, SeriesTracker

    out_dir = Path(out_dir)
    if quick:
        L, t_end, times = 400.0, 900.0, [100.0, 160.0, 300.0, 500.0, 700.0, 900.0]
        t_long = 30000.0
    else:
        L, t_end, times = 500.0, 6000.0, [100.0, 160.0, 300.0, 600.0, 4000.0, 6000.0]
        t_long = 40000.0
    N = int(L)  # dx = 1
    t_h = 300.0
    spacing = 1.0
    p = Params(N_STAR, C, EPS, L)

    # ------------------------------------------------------------ continuum from t = 0
    t0 = time.perf_counter()
    solver = ContinuumSolver(p, N)
    n0 = initial_upquench(p, N, np.random.default_rng(1))
    cont_obs = []
    tr = CallbackTracker(lambda m, t: cont_obs.append(m.observables()), FixedInterval(20.0))
    res_c = solver.run(n0, t_end=t_end, snapshot_times=times + [t_h], trackers=[tr])
    t_cont = time.perf_counter() - t0
    print(f"continuum {N}^2 to t = {t_end:g}: {t_cont:.0f} s, {res_c.n_steps} steps, "
          f"status {res_c.status}", flush=True)  # fmt: skip
    tc = np.array([o["t"] for o in cont_obs])
    Nc = np.array([o["clusters"] for o in cont_obs])
    Rc = np.array([o["mean_radius"] for o in cont_obs])
    gc = p.mu * (np.array([o["ng"] for o in cont_obs]) - p.ng_eq)

    # ------------------------------------------------------------ tracker from t_h
    field = res_c.snapshots[t_h]
    front = front_from_field(field, L, level=0.5, spacing=spacing)
    ng_h = p.eps - float(np.mean(field))
    A_h = front.precipitate_area()
    eps_sharp = A_h / p.box_area + ng_h
    ps = p.replace(eps=eps_sharp)
    t0 = time.perf_counter()
    sim = Simulation(front, ps, closure="reservoir", spacing=spacing, topology=Topology())
    ser = SeriesTracker(FixedInterval(2.0))
    later = [t - t_h for t in times if t >= t_h]
    res_s = sim.run(t_end - t_h, trackers=[ser], snapshot_times=later)
    t_sharp = time.perf_counter() - t0
    print(f"tracker from t = {t_h:g}: {t_sharp:.0f} s, {res_s.n_steps} steps, status "
          f"{res_s.status}", flush=True)  # fmt: skip
    # continued (cheap) tracker run until one cluster is left and has relaxed
    t0 = time.perf_counter()
    ser_long = SeriesTracker(FixedInterval(20.0))
    res_l = sim.run(t_long - t_h, trackers=[ser_long], snapshot_times=[t_long - t_h])
    t_sharp_long = time.perf_counter() - t0
    dl = ser_long.as_arrays()
    tl = np.asarray(dl["t"]) + t_h
    gl = ps.mu * (np.asarray(dl["ng"]) - ps.ng_eq)
    Nl = np.asarray(dl["clusters"])
    print(f"tracker continued to t = {t_long:g}: {t_sharp_long:.0f} s, status {res_l.status}, "
          f"{int(Nl[-1])} cluster(s) left", flush=True)  # fmt: skip
    ds = ser.as_arrays()
    ts = np.asarray(ds["t"]) + t_h
    gs = ps.mu * (np.asarray(ds["ng"]) - ps.ng_eq)
    Ns = np.asarray(ds["clusters"])
    vanish_all = np.array(sim.event_log.times("vanish")) + t_h
    vanish_t = vanish_all[vanish_all <= t_end]
    merge_all = np.array(sim.event_log.times("merge")) + t_h
    kinds = {k: sim.event_log.count(k) for k in set(sim.event_log.kind)}
    one_at = float(tl[np.flatnonzero(Nl > 1)[-1] + 1]) if np.any(Nl > 1) and Nl[-1] == 1 else None

    # ------------------------------------------------------------ reference values
    # single-cluster coexistence value mu (n_g^(1) - ng_eq) = 1 / R_s, each model with its own
    # grain budget in sharp terms (continuum: contour area + n_g at the end)
    Ac_end = float(cont_obs[-1]["area"])
    eps_c_end = Ac_end / p.box_area + float(cont_obs[-1]["ng"])
    g1c = 1.0 / p.replace(eps=eps_c_end).equilibrium_radii()[-1]
    g1s = 1.0 / ps.equilibrium_radii()[-1]
    g1 = 1.0 / p.equilibrium_radii()[-1]  # with the nominal eps (for the figure)
    gc_h = float(gc[np.argmin(abs(tc - t_h))])
    approach_s = bool(gs[0] > gs[-1] > g1s)
    g_long = float(gl[-1])
    # quasi-static mean field in the continuum: the sharp-interface law summed over the contour
    # curves (reservoir), g P - 2 pi (N - H) = dA/dt = -L^2 dn_g/dt, i.e.
    # x_P = g P / (2 pi (N - H) - L^2 n_g') = 1 for any shapes; the round-cluster form with
    # P = 2 pi sum R (x_R) is kept as information
    dng = np.gradient(res_c.ng, res_c.t)
    Pc = np.array([o["perimeter"] for o in cont_obs])
    Hc = np.array([o["holes"] for o in cont_obs])
    gt, gt_round, gt_mass = [], [], []
    dP = np.gradient(Pc, tc)
    for t in times:
        if t >= 2 * t_h:
            i = int(np.argmin(abs(tc - t)))
            n_cl = Nc[i]
            rate = float(np.interp(t, res_c.t, dng))
            gt.append(gc[i] * Pc[i] / (2 * np.pi * (n_cl - Hc[i]) - p.box_area * rate))
            gt_round.append(gc[i] * Rc[i] * n_cl / (n_cl - p.box_area * rate / (2 * np.pi)))
            # information: the contour area differs from the mass by the rim's mass deficit
            # (~2.3 per unit length, DESIGN.md section 5): dA/dt = -L^2 n_g' + 2.3 dP/dt
            dA = -p.box_area * rate + MASS_DEFICIT * float(dP[i])
            gt_mass.append(gc[i] * Pc[i] / (2 * np.pi * (n_cl - Hc[i]) + dA))
    # the continuum's single-cluster value for its actual contour shape at t_end (one cluster)
    shape_excess = float(Pc[-1] / (2 * np.pi * np.sqrt(Ac_end / np.pi))) if Nc[-1] == 1 else None
    # n_g at the tracker's vanishings: the slope of n_g drops by 2 pi / L^2 (N falls by one
    # while g and sum R are continuous); measured from the samples either side
    jumps, n_peak = [], 0
    for tv in vanish_t:
        i = int(np.searchsorted(ts, tv))
        if 2 <= i <= ts.size - 3:
            ng_s = ps.ng_eq + gs / ps.mu
            s_before = (ng_s[i - 1] - ng_s[i - 2]) / (ts[i - 1] - ts[i - 2])
            s_after = (ng_s[i + 2] - ng_s[i + 1]) / (ts[i + 2] - ts[i + 1])
            jumps.append((s_before - s_after) * p.box_area / (2 * np.pi))
            n_peak += bool(s_before > 0 > s_after)
    n_v = len(jumps)
    n_kink = int(sum(j > 0 for j in jumps))
    g_end_c, g_end_s = float(gc[-1]), float(gs[-1])
    N_end_c, N_end_s = int(Nc[-1]), int(Ns[-1])
    # g jumps whenever a cluster vanishes, so compare the two models at the latest sample where
    # they hold the same number of clusters
    Ns_at_c = np.interp(tc, ts, Ns, left=np.nan)
    same = np.flatnonzero((tc >= t_h) & (Ns_at_c == Nc))
    t_cmp = float(tc[same[-1]]) if same.size else float("nan")
    g_cmp_c = float(gc[same[-1]]) if same.size else float("nan")
    g_cmp_s = float(np.interp(t_cmp, ts, gs)) if same.size else float("nan")
    after = tc >= t_h
    n_excess = int(np.sum(Nc[after] > Ns_at_c[after]))

    # ------------------------------------------------------------ figures
    import matplotlib.pyplot as plt

    from sharpfront import plotting

    fig, axes = plt.subplots(2, len(times), figsize=(2.6 * len(times), 5.6))
    for j, t in enumerate(times):
        ax = axes[0, j]
        ax.imshow(res_c.snapshots[t].T, origin="lower", cmap="gray", vmin=0, vmax=1,
                  extent=(0, L, 0, L))  # fmt: skip
        ax.set_title(f"continuum t = {t:g}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax = axes[1, j]
        if t >= t_h:
            k = t - t_h
            plotting.plot_front(front_display(res_s.snapshots[k], res_s.circle_snapshots.get(k)),
                                ax=ax, L=L)  # fmt: skip
            ax.set_title(f"tracker t = {t:g}", fontsize=9)
        else:
            ax.axis("off")
            ax.text(0.5, 0.5, f"tracker starts\nat t = {t_h:g}", ha="center", va="center",
                    transform=ax.transAxes)  # fmt: skip
    fig.tight_layout()
    f2 = figure_path(out_dir, "fig2_snapshots")
    fig.savefig(f2, dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(19, 4.6))
    ax = axes[0]
    ax.plot(res_c.t, res_c.ng, "k-", lw=1, label="continuum")
    ax.plot(ts, ps.ng_eq + gs / ps.mu, "C1-", lw=1, label=f"front tracker (from t = {t_h:g})")
    drops = tc[1:][np.diff(Nc) < 0]
    ax.plot(drops, np.interp(drops, res_c.t, res_c.ng), "kv", ms=5,
            label="continuum: cluster count drops")  # fmt: skip
    ax.plot(vanish_t, np.interp(vanish_t, ts, ps.ng_eq + gs / ps.mu), "C1^", ms=5,
            label="tracker: vanish events")  # fmt: skip
    ax.axhline(p.ng_eq + g1 / p.mu, color="C2", ls="--", lw=1,
               label=r"single-cluster coexistence $n_g^{(1)}$")  # fmt: skip
    ax.axhline(p.ng_eq, color="gray", ls=":", lw=1, label=r"$n_g^{eq}$")
    ax.set_xscale("log")
    ax.set_xlim(10, t_end)
    ax.set_xlabel("t")
    ax.set_ylabel(r"$n_g$")
    ax.set_title("Fig. 1: gas density")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(tc, Nc, "k-", label="continuum (n = 1/2 contour)")
    ax.plot(ts, Ns, "C1-", label="front tracker")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel("clusters")
    ax.legend()
    ax = axes[2]
    tt_all = np.concatenate([ts, tl])
    gg_all = np.concatenate([gs, gl])
    ax.plot(tt_all, gg_all / g1s, "C1-", lw=1, label=r"tracker $g / g^{(1)}$")
    ax.plot(tc, gc / g1c, "k-", lw=1, label=r"continuum $g / g^{(1)}$ (own budget)")
    for tv in vanish_all:
        ax.axvline(tv, color="C1", lw=0.5, ls=":")
    for tm in merge_all:
        ax.axvline(tm, color="C3", lw=0.8, ls="--")
    ax.axhline(1.0, color="C2", ls="--", lw=1, label="single-cluster coexistence")
    ax.set_xscale("log")
    ax.set_xlim(t_h, t_long)
    ax.set_ylim(0.0, 1.1 * max(float(np.max(gg_all / g1s)), float(np.max(gc[tc >= t_h] / g1c))))
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\mu (n_g - n_g^{eq}) / g^{(1)}$")
    ax.set_title(f"tracker continued to t = {t_long:g} (dotted: vanish, dashed: merge)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    f1 = figure_path(out_dir, "fig1_ng")
    fig.savefig(f1, dpi=110)
    plt.close(fig)

    write_json(out_dir, "upquench", {
        "params": p.summary(), "N": N, "t_handoff": t_h, "eps_sharp": eps_sharp,
        "continuum_budget_minus_sharp": p.eps - eps_sharp, "runtime_continuum_s": t_cont,
        "runtime_tracker_s": t_sharp, "continuum": {"t": tc, "clusters": Nc, "mean_radius": Rc,
        "g": gc}, "continuum_ng_all_steps": {"t": res_c.t[::10], "ng": res_c.ng[::10]},
        "tracker": {"t": ts, "g": gs, "clusters": Ns}, "tracker_events": kinds,
        "vanish_times": vanish_all, "merge_times": merge_all.tolist(), "g_single_cluster": g1,
        "g_single_cluster_tracker": g1s, "g_single_cluster_continuum": g1c,
        "tracker_long": {"t": tl, "g": gl, "clusters": Nl, "runtime_s": t_sharp_long,
        "status": res_l.status, "one_cluster_from": one_at},
        "continuum_perimeter": Pc, "continuum_holes": Hc, "mean_field_x_perimeter": gt,
        "mean_field_x_round": gt_round, "mean_field_x_mass_deficit": gt_mass, "continuum_shape_excess_t_end": shape_excess,
        "peaks": {"vanishings": n_v, "slope_drop_ratios": jumps, "local_maxima": int(n_peak)},
        "status_tracker": res_s.status, "message_tracker": res_s.message,
    })  # fmt: skip
    figs = [f1, f2]
    det = (
        f"L = {L:g}, N = {N} (dx = 1), t_end = {t_end:g}, handoff at t = {t_h:g}, eps_sharp = "
        f"{eps_sharp:.5f}; continuum {t_cont:.0f} s, tracker {t_sharp:.0f} s "
        f"({res_s.n_steps} steps; events to t_long {kinds})"
    )
    xr = [round(float(x), 4) for x in gt_round]
    xp = [round(float(x), 4) for x in gt]
    xm = [round(float(x), 4) for x in gt_mass]
    return [
        Claim.holds("tracker run from the continuum contour finished", res_s.status == "finished",
                    res_s.status, "finished", details=res_s.message),
        Claim.holds("tracker: n_g decreases from t_h and stays above the single-cluster value "
                    "at t_end", approach_s,
                    f"mu(n_g-ng_eq) {gs[0]:.5f} -> {g_end_s:.5f} (single cluster {g1s:.5f})",
                    "g(t_h) > g(t_end) > g1", figures=figs,
                    details=det + f"; {N_end_s} clusters at t_end (quasi-static round clusters: "
                    "g ~ N / sum R >= 1/R_s)"),
        Claim.holds("tracker continued: one cluster left", res_l.status == "finished"
                    and int(Nl[-1]) == 1, f"{int(Nl[-1])} at t = {t_long:g} (one from t = "
                    f"{one_at if one_at is None else round(one_at, 1)})", "1", figures=figs,
                    details=det + f"; continued run {t_sharp_long:.0f} s, status {res_l.status}"
                    f"; vanishings at {[round(float(x), 1) for x in vanish_all]}, mergers at "
                    f"{[round(float(x), 1) for x in merge_all]}"),
        Claim.check("tracker: late-time n_g equals the single-cluster coexistence value",
                    g_long, g1s, 1e-4, rel=True, figures=figs,
                    details=det + f"; mu (n_g - ng_eq) at t = {t_long:g} against 1/R_s of the "
                    "sharp budget (reservoir closure, the stable root of mu (eps - ng_eq - pi "
                    "R^2/L^2) = 1/R); tolerance: the relaxation to R_s is exponential (rate "
                    "~2 pi mu R_s / L^2 ~ 0.01) and the circle's discretisation error is "
                    "O(h^2 / R^2) ~ 1e-5"),
        Claim.holds("continuum: n_g decreases from t_h to t_end", gc_h > g_end_c,
                    f"mu(n_g-ng_eq) {gc_h:.5f} -> {g_end_c:.5f} (round single cluster "
                    f"{g1c:.5f} with the continuum's contour budget)",
                    "g(t_h) > g(t_end)", figures=figs,
                    details=det + f"; {N_end_c} contour cluster(s) at t_end"
                    + (f"; its perimeter is {shape_excess:.3f} x that of the round cluster of "
                       "the same area, and the quasi-static single-cluster value is "
                       "(2 pi - L^2 n_g') / P, below 1/R_s by about that factor; rounding up "
                       "takes ~R^2/3 time units more (not run: 500^2 costs ~0.05 s per time "
                       "unit)" if shape_excess is not None else "")),
        Claim.within("continuum quasi-static law g P / (2 pi (N - H) - L^2 n_g'): |1 - x| at the "
                     "last snapshot", abs(1.0 - gt[-1]) if gt else float("nan"), 0.0, 0.10,
                     figures=figs, details=det + f"; x at the snapshots t >= {2 * t_h:g}: {xp}; "
                     f"information: the round-cluster form g sum R / (N - L^2 n_g'/2pi) gives "
                     f"{xr} (it assumes P = 2 pi sum R, false for the continuum's non-round and "
                     "bridged clusters); the remaining deviation is a finite-width effect "
                     "(interface width ~25); with the rim's mass deficit in dA/dt "
                     f"(dA/dt = -L^2 n_g' + 2.3 dP/dt, 2.3 per unit length) x = {xm}"),
        Claim.holds("the slope of the tracker's n_g drops at every cluster disappearance",
                    n_v > 0 and n_kink == n_v, f"{n_kink}/{n_v}", "all", figures=figs,
                    details=det + f"; drop in units of 2 pi / L^2 (theory: 1 - g R over the "
                    f"sampling window, i.e. a little below 1): {[round(float(x), 3) for x in jumps]}"
                    f"; {n_peak} of {n_v} are local maxima of n_g (the Fig. 1 peaks)"),
        Claim.check("mu (n_g - ng_eq): tracker vs continuum at the last time with equal N",
                    g_cmp_s, g_cmp_c, 0.15, rel=True, figures=figs,
                    details=det + f"; t = {t_cmp:g}, N = {int(Nc[same[-1]]) if same.size else -1}"),
        Claim.holds("the continuum never holds more clusters than the tracker after t_h",
                    n_excess == 0, f"{n_excess} of {int(after.sum())} samples with more",
                    "0", figures=figs,
                    details=det + f"; wide interfaces merge close clusters and dissolve small ones "
                    f"early (an earlier pinch-off of a neck in the continuum would act the other way; "
                    f"none shows in this count); information: clusters at t_end: tracker {N_end_s}, continuum "
                    f"{N_end_c}"),
    ]  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
