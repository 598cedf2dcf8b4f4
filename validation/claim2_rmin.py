r"""Claim 2: the minimum stable radius of a single cluster scales as L^(2/3), independently of eps.

Under the reservoir closure a single round cluster of radius R obeys
:math:`\dot R = f(R) = \mu(\varepsilon - n_g^{eq} - \pi R^2/L^2) - 1/R`; its equilibria are the
roots of :math:`\varepsilon(R) = n_g^{eq} + \pi R^2/L^2 + 1/(\mu R)`, unstable below and stable
above the fold :math:`R_{min} = (L^2/2\pi\mu)^{1/3}` (docs/theory.md), whatever eps.

Measurement, with the polygon front tracker only (no formula enters the measured numbers):

* for each box size L and a few eps just above the existence threshold, the **stable radius**
  R_s(eps) is the end state of a run started from a larger cluster (relaxed for many linear times,
  the remaining transient removed by fitting an exponential to the tail);
* the **unstable radius** R_u(eps) is found by bisection on the initial radius using the fate of
  each run (the cluster vanishes or grows; the fate is final once R left R0 by 2 % since the
  dynamics of a round cluster are one-dimensional and monotone);
* the measured points (R_u, eps), (R_s, eps) lie on the equilibrium curve eps(R); a cubic fit of
  eps against R through them locates its minimum, the fold, i.e. the smallest radius that is
  stable at any eps: R_min(L). (On the exact curve this estimator is biased by +0.04 %.)

Then log R_min is fitted against log L (exponent 2/3 expected, to +-0.01 as in issue #6), the
prefactor R_min / L^(2/3) is compared with (2 pi mu)^(-1/3) (Params.r_min), and at every eps the
measured unstable root lies below and the stable root above the same R_min (eps independence).
A least-squares fit of eps = a + b R^2 + c/R to the measured equilibria gives mu = 1/c and
b L^2 / pi = 1 as further independent checks.

The theory value is used only to choose the sampled eps values and bisection brackets.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json

N_STAR, C = 0.2, 0.3125
SPACING = 0.5  # marker spacing, the same for every L (so the discretisation is not scale-free)


def _radius(sim) -> float:
    obs = sim.observables()
    return math.sqrt(max(float(obs["area"]), 0.0) / math.pi)


def _make_sim(params, R0, spacing=SPACING):
    from sharpfront import Simulation
    from sharpfront.scenes import circle

    front = circle(params.L, R0, spacing=spacing)
    sim = Simulation(front, params, closure="reservoir", spacing=spacing, model="polygons")
    return sim


def _run_to(sim, t):
    res = sim.run(t)
    return res


def stable_radius(params, R0, tau, n_tau=14.0):
    """Relax from ``R0`` (above the stable root) and return the tracker's stable radius.

    Returns (R_s, info) with the tail fitted as ``R = R_s + c exp(-t/tau_fit)``.
    """
    sim = _make_sim(params, R0)
    ts, Rs = [0.0], [_radius(sim)]
    t_end = n_tau * tau
    for k in range(1, 57):
        res = _run_to(sim, t_end * k / 56)
        ts.append(sim.t)
        Rs.append(_radius(sim))
        if res.status != "finished":
            return math.nan, {"status": res.status, "message": res.message}
    ts, Rs = np.asarray(ts), np.asarray(Rs)
    # Tail fit: three equally spaced late points give the exponential exactly (Aitken).
    r0, r1, r2 = Rs[-9], Rs[-5], Rs[-1]
    den = r2 - 2.0 * r1 + r0
    R_inf = r2 - (r2 - r1) ** 2 / den if abs(den) > 1e-14 * abs(r2) else r2
    if not (min(r1, r2) - 10 * abs(r2 - r1) <= R_inf <= max(r1, r2) + 10 * abs(r2 - r1)):
        R_inf = r2
    return float(R_inf), {
        "status": "finished",
        "t": ts.tolist(),
        "R": Rs.tolist(),
        "R_last": float(Rs[-1]),
        "tail_correction": float(R_inf - Rs[-1]),
        "markers_end": int(sim.front.n_markers),
    }


def fate(params, R0, tau, max_tau=40.0, leave=0.02):
    """+1 if a cluster started at ``R0`` grows, -1 if it shrinks (vanishes); (fate, R0_eff)."""
    sim = _make_sim(params, R0)
    R_start = _radius(sim)  # the polygon's own radius (area-equivalent)
    dt_chunk = 0.5 * tau
    t = 0.0
    while t < max_tau * tau:
        t += dt_chunk
        res = _run_to(sim, t)
        if res.status != "finished":  # the loop became too small: it is vanishing
            return -1, R_start
        R = _radius(sim)
        if R > R_start * (1 + leave):
            return +1, R_start
        if R < R_start * (1 - leave):
            return -1, R_start
    return 0, R_start


def unstable_radius(params, lo, hi, tau, iters):
    """Bisection of the initial radius between a shrinking ``lo`` and a growing ``hi``."""
    f_lo, r_lo = fate(params, lo, tau)
    f_hi, r_hi = fate(params, hi, tau)
    if not (f_lo == -1 and f_hi == +1):
        return math.nan, {"bracket_fates": [f_lo, f_hi]}
    n_runs = 2
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        f, r = fate(params, mid, tau)
        n_runs += 1
        if f == 0:
            return math.nan, {"undecided_at": mid}
        if f < 0:
            lo, r_lo = mid, r
        else:
            hi, r_hi = mid, r
    return 0.5 * (r_lo + r_hi), {"bracket": [r_lo, r_hi], "runs": n_runs}


def fold_from_points(R, E, R_scale):
    """Minimum of a cubic fit eps(R) through the measured equilibria: (R_fold, eps_fold)."""
    x = np.asarray(R) / R_scale - 1.0
    c = np.polyfit(x, np.asarray(E), 3)
    roots = np.roots(np.polyder(c))
    roots = roots[np.isreal(roots)].real
    roots = roots[np.polyval(np.polyder(c, 2), roots) > 0]  # minima
    if roots.size == 0:
        return math.nan, math.nan
    r = roots[np.argmin(np.abs(roots))]
    return float(R_scale * (1 + r)), float(np.polyval(c, r))


def rmin_task(params, seed, out_dir, *, spread, iters):
    """Sweep task: one (L, eps) point. ``eps`` is set from ``spread``, the relative half-width of
    the (R_u, R_s) pair around the fold (theory used only to place the point and the brackets)."""
    base = params.replace(eps=0.3)
    mu, Rm_theory = base.mu, base.r_min
    eps = base.eps_min_single_cluster + 3.0 * spread * spread / (2.0 * mu * Rm_theory)
    p = base.replace(eps=eps)
    ru_th, rs_th = p.equilibrium_radii()
    tau = 1.0 / abs(2.0 * math.pi * mu * rs_th / p.box_area - 1.0 / rs_th**2)
    Rs, info_s = stable_radius(p, 1.15 * rs_th, tau)
    tau_u = 1.0 / abs(2.0 * math.pi * mu * ru_th / p.box_area - 1.0 / ru_th**2)
    Ru, info_u = unstable_radius(p, 0.85 * ru_th, 1.15 * ru_th, tau_u, iters)
    np.savez(Path(out_dir) / "relaxation.npz", t=info_s.get("t", []), R=info_s.get("R", []))
    return {
        "eps": eps,
        "R_u": Ru,
        "R_s": Rs,
        "R_u_theory": ru_th,
        "R_s_theory": rs_th,
        "tau": tau,
        "tail_correction": info_s.get("tail_correction"),
        "bisection_runs": info_u.get("runs"),
        "t": info_s.get("t"),
        "R": info_s.get("R"),
    }


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import shutil

    from sharpfront import Params
    from sharpfront.sweep import sweep

    out_dir = Path(out_dir)
    Ls = [100.0, 400.0, 1600.0] if quick else [100.0, 200.0, 400.0, 800.0, 1600.0]
    spreads = [0.12, 0.2, 0.28] if quick else [0.1, 0.15, 0.2, 0.25, 0.3]
    iters = 7 if quick else 11
    t0 = time.perf_counter()
    sweep_dir = out_dir / "sweep"
    if sweep_dir.exists():
        shutil.rmtree(sweep_dir)
    res = sweep(rmin_task, grid={"L": Ls, "spread": spreads}, params=Params(N_STAR, C, 0.3, 100.0),
                kwargs={"iters": iters}, out_dir=sweep_dir, executor="serial", progress=False)  # fmt: skip
    if not res.complete:
        raise RuntimeError(f"sweep tasks failed: {[(r['key'], r['error']) for r in res.failed]}")
    rows = []
    for L in Ls:
        base = Params(N_STAR, C, 0.3, L)
        mu, Rm_theory = base.mu, base.r_min
        per_eps = sorted(res.where(L=L), key=lambda r: r["eps"])
        pts_R = [x for r in per_eps for x in (r["R_u"], r["R_s"])]
        pts_E = [x for r in per_eps for x in (r["eps"], r["eps"])]
        ok = bool(np.all(np.isfinite(np.asarray(pts_R, dtype=float))))
        R_fold, eps_fold = fold_from_points(pts_R, pts_E, Rm_theory) if ok else (math.nan,) * 2
        if ok:
            A = np.c_[np.ones(len(pts_R)), np.square(pts_R), 1.0 / np.asarray(pts_R)]
            a, b, c = np.linalg.lstsq(A, np.asarray(pts_E), rcond=None)[0]
        else:
            a = b = c = math.nan
        rows.append(
            {
                "L": L,
                "R_min": R_fold,
                "eps_fold": eps_fold,
                "R_min_theory": Rm_theory,
                "eps_min_theory": base.eps_min_single_cluster,
                "fit_ng_eq": a,
                "fit_b_L2_over_pi": b * L * L / math.pi,
                "fit_mu": 1.0 / c,
                "mu": mu,
                "per_eps": per_eps,
            }
        )
        print(f"L = {L:g}: R_min measured {R_fold:.4f}, theory {Rm_theory:.4f}", flush=True)
    elapsed = time.perf_counter() - t0

    Lv = np.array([r["L"] for r in rows])
    Rv = np.array([r["R_min"] for r in rows])
    good = np.isfinite(Rv)
    if good.sum() >= 2:
        slope, icpt = np.polyfit(np.log(Lv[good]), np.log(Rv[good]), 1)
        # prefactor at the theoretical exponent: geometric mean of R_min / L^(2/3)
        pref = float(np.exp(np.mean(np.log(Rv[good] / Lv[good] ** (2.0 / 3.0)))))
    else:
        slope = pref = math.nan
    mu = rows[0]["mu"]
    pref_theory = (2.0 * math.pi * mu) ** (-1.0 / 3.0)

    # eps independence: at every eps, R_u < R_min(L) (theory) < R_s
    n_pairs = sum(len(r["per_eps"]) for r in rows)
    n_bracket = sum(
        1 for r in rows for e in r["per_eps"] if e["R_u"] < r["R_min_theory"] < e["R_s"]
    )
    rel_err = np.abs(Rv / np.array([r["R_min_theory"] for r in rows]) - 1.0)
    mu_fit = np.array([r["fit_mu"] for r in rows])

    # ---------------------------------------------------------------- figures
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    Lf = np.geomspace(Lv.min() / 1.3, Lv.max() * 1.3, 50)
    ax.loglog(Lf, pref_theory * Lf ** (2 / 3), "k-", lw=1, label=r"$(L^2/2\pi\mu)^{1/3}$")
    ax.loglog(Lv, Rv, "o", ms=8, mfc="none", label=f"tracker fold, slope {slope:.4f}")
    ax.set_xlabel("L")
    ax.set_ylabel(r"$R_{min}$")
    ax.legend()
    ax.set_title("Minimum stable radius (reservoir closure)")
    ax = axes[1]
    for r in rows:
        x = np.linspace(0.65, 1.45, 200) * r["R_min_theory"]
        epsx = (
            Params(N_STAR, C, 0.3, r["L"]).ng_eq
            + math.pi * x**2 / r["L"] ** 2
            + 1.0 / (r["mu"] * x)
        )
        (line,) = ax.plot(
            x / r["R_min_theory"], (epsx - r["eps_min_theory"]) * r["R_min_theory"], "-", lw=0.8
        )
        for e in r["per_eps"]:
            y = (e["eps"] - r["eps_min_theory"]) * r["R_min_theory"]
            ax.plot([e["R_u"] / r["R_min_theory"]], [y], "v", color=line.get_color())
            ax.plot([e["R_s"] / r["R_min_theory"]], [y], "^", color=line.get_color())
        ax.plot([r["R_min"] / r["R_min_theory"]], [(r["eps_fold"] - r["eps_min_theory"]) * r["R_min_theory"]],
                "x", color=line.get_color(), ms=10, label=f"L={r['L']:g}")  # fmt: skip
    ax.set_xlabel(r"$R / R_{min}^{theory}$")
    ax.set_ylabel(r"$(\varepsilon - \varepsilon_c) R_{min}$")
    ax.set_title("tracker: unstable (v), stable (^), fold (x); lines: theory")
    ax.legend(fontsize=8)
    ax = axes[2]
    for r in rows:
        e = r["per_eps"][0]
        if e["t"]:
            ax.plot(
                np.asarray(e["t"]) / e["tau"], np.asarray(e["R"]) / e["R_s"], label=f"L={r['L']:g}"
            )
    ax.set_xlabel(r"$t / \tau$")
    ax.set_ylabel(r"$R(t) / R_s$")
    ax.set_title("relaxation to the stable radius (smallest eps)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fpath = figure_path(out_dir, "rmin_scaling")
    fig.savefig(fpath, dpi=110)
    plt.close(fig)

    write_json(out_dir, "rmin", {"n_star": N_STAR, "C": C, "quick": quick, "runtime_s": elapsed,
                                 "slope": slope, "prefactor": pref, "rows": rows})  # fmt: skip
    figs = [fpath]
    det = (
        f"polygon tracker, reservoir closure, n*={N_STAR}, C={C}, L in {[int(x) for x in Lv]}, "
        f"{len(spreads)} eps per L, marker spacing {SPACING}, bisection "
        f"{iters} steps; {elapsed:.0f} s"
    )
    return [
        Claim.check("R_min exponent (log R_min vs log L)", slope, 2.0 / 3.0, 0.01,
                    figures=figs, details=det),
        Claim.check("R_min prefactor R_min / L^(2/3) vs (2 pi mu)^(-1/3)", pref, pref_theory,
                    0.01, rel=True, figures=figs, details=det),
        Claim.within("max relative error of R_min(L) vs (L^2/2 pi mu)^(1/3)",
                     float(np.nanmax(rel_err)) if good.all() else math.nan, 0.0, 0.01,
                     figures=figs, details=det),
        Claim.holds("eps independence: R_u(eps) < R_min(L) < R_s(eps) at every eps",
                    n_bracket == n_pairs, f"{n_bracket}/{n_pairs}", "all",
                    figures=figs, details=det),
        Claim.within("mobility from the equilibrium-curve fit 1/c, worst L, relative to mu",
                     float(np.nanmax(np.abs(mu_fit / mu - 1.0))), 0.0, 0.02,
                     details="least squares eps = a + b R^2 + c/R through the measured equilibria"),
    ]  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
