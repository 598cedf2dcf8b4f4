"""Claim 7: the coexistence window in F0/mg, measured with the continuum model.

The paper predicts precipitate and gas coexist for 1 < F0/mg < [1 - b (1 + (C eps)^(-1/3))^(-1)]^(-1)
(about 1.52 for eps = 0.25, C = 1, b = 8/9) instead of the "naive" 1 < F0/mg < 1/(1 - b) = 9. The
prediction is the sharp-interface condition eps > ng_eq in an infinite box. Below F0/mg = 1 there is
no model (n* <= 0), so the lower edge is not testable; the upper edge is measured twice:

A. Infinite box (1-D, planar front): a planar front held at n_g = eps (the largest gas density the
   grains allow) advances iff a precipitate can grow out of the gas, i.e. iff a two-phase state
   exists in a large box. Its speed v(F0/mg) is measured at several F0/mg with the continuum
   solver and the zero located by a quadratic fit; expected: the predicted edge.
B. Finite L x L box (2-D): a two-phase state "survives" when a cluster relaxes to a stationary,
   non-uniform state instead of evaporating into the uniform gas n = 0, n_g = eps. One cluster
   alone in the box needs eps > eps_min(L) = ng_eq + (3/(2 mu L))^(2/3) (3 pi)^(1/3) (the
   saddle-node of dR/dt = mu (eps - pi R^2/L^2 - ng_eq) - 1/R; Params.eps_min_single_cluster),
   which moves the edge below the infinite-box value by an amount ~ L^(-2/3). The start is a
   cluster holding 80 % of the grains: it lies above the stable radius whenever one exists, so it
   ends there, or evaporates. The edge is bracketed by bisection in F0/mg and compared with the
   finite-box sharp prediction (solving eps_min(L) = eps), the infinite-box and the naive edge.

Run: ``python validation/coexistence_window.py [--quick]``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json

from sharpfront import coexistence_window, naive_coexistence_window
from sharpfront.continuum import ContinuumSolver, ModelParams, circle_field, planar_front_speed
from sharpfront.params import NU

B, C, EPS = 8.0 / 9.0, 1.0, 0.25


def _n_star(r):
    return (1.0 - 1.0 / r) / B


def _ng_eq(r):
    ns = _n_star(r)
    return ns**3 / (C * (1 - ns) ** 3)


def _eps_min(r, L):
    """Sharp-interface single-cluster threshold eps_min(L) at force ratio r (Params formula)."""
    ns = _n_star(r)
    ng_eq = ns**3 / (C * (1 - ns) ** 3)
    mu = NU * C * (1 - ns) ** 3 / ns**1.5
    return ng_eq + (1.5 / (mu * L)) ** (2.0 / 3.0) * (3.0 * math.pi) ** (1.0 / 3.0)


def finite_box_edge(L):
    """F0/mg at which eps_min(L) = EPS (sharp interface, one cluster in an L x L box)."""
    from scipy.optimize import brentq

    hi = coexistence_window(B, C, EPS)[1]
    return brentq(lambda r: _eps_min(r, L) - EPS, 1.0 + 1e-6, hi)


def planar_speed_at_eps(r, dx):
    p = ModelParams.from_physical(r, B, C, EPS, 100.0)
    v, info = planar_front_speed(p, EPS, dx)
    return v, p.mu * (EPS - p.ng_eq), info


def cluster_fate(r, L, dx, t_max, chunk=500.0, tol=2e-6):
    """Run one cluster at force ratio r; return (fate, t, mass, ng, final field).

    fate: "two-phase" (stationary, non-uniform: mass change < tol per chunk and max - min > 0.1),
    "gas" (max n < 0.01), or "undecided" at t_max.
    """
    p = ModelParams.from_physical(r, B, C, EPS, L)
    N = int(round(L / dx))
    N += N % 2
    R0 = L * math.sqrt(0.8 * EPS / math.pi)
    s = ContinuumSolver(p, N)
    s.set_state(circle_field(p, N, R0))
    prev = float(np.mean(s.n))
    t = 0.0
    while t < t_max:
        t = min(t + chunk, t_max)
        s.run(None, t)
        m = float(np.mean(s.n))
        if s.n.max() < 0.01:
            return "gas", t, m, s.ng, s.n
        if abs(m - prev) < tol and np.ptp(s.n) > 0.1:
            return "two-phase", t, m, s.ng, s.n
        prev = m
    return "undecided", t, m, s.ng, s.n


def bisect_edge(L, dx, lo, hi, steps, t_max, log):
    """Bisection on F0/mg between a surviving ``lo`` and an evaporating ``hi``."""
    runs = []
    for r in (lo, hi):
        fate = cluster_fate(r, L, dx, t_max)
        runs.append((r, fate[0], fate[2], fate[3]))
        log(f"  L={L} dx={dx} r={r:.4f}: {fate[0]} (t={fate[1]:.0f}, mass={fate[2]:.4f})")
    ok = runs[0][1] == "two-phase" and runs[1][1] == "gas"
    if not ok:
        return math.nan, math.nan, runs, False
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        fate = cluster_fate(mid, L, dx, t_max)
        runs.append((mid, fate[0], fate[2], fate[3]))
        log(f"  L={L} dx={dx} r={mid:.4f}: {fate[0]} (t={fate[1]:.0f}, mass={fate[2]:.4f})")
        if fate[0] == "two-phase":
            lo = mid
        elif fate[0] == "gas":
            hi = mid
        else:
            return lo, hi, runs, False
    return lo, hi, runs, True


def _plot(rows1, coef, r_pred, r_naive, edges, out_dir):
    import matplotlib.pyplot as plt

    rr = np.array([x["r"] for x in rows1])
    vv = np.array([x["v"] for x in rows1])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    ax = axes[0]
    ax.plot(rr, vv, "o", label="continuum planar front at $n_g=\\varepsilon$")
    x = np.linspace(rr.min(), rr.max(), 100)
    ax.plot(x, np.polyval(coef, x - r_pred), "-", lw=0.8, label="quadratic fit")
    ax.plot(
        rr, [q["v_linear"] for q in rows1], "s", mfc="none", label="$\\mu(\\varepsilon-n_g^{eq})$"
    )
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(r_pred, color="C3", ls="--", label=f"predicted edge {r_pred:.4f}")
    ax.set(xlabel="$F_0/mg$", ylabel="front speed", title="A: infinite box (1-D)")
    ax.legend(fontsize=8)
    ax = axes[1]
    Lgrid = np.geomspace(32, 4096, 60)
    ax.semilogx(
        Lgrid,
        [finite_box_edge(L) for L in Lgrid],
        "-",
        label="sharp: $\\varepsilon_{min}(L)=\\varepsilon$",
    )
    for e in edges:
        ax.errorbar(
            e["L"] * (1.03 if e["dx"] < 1 else 1.0),
            e["edge"],
            yerr=0.5 * (e["hi"] - e["lo"]),
            fmt="o",
            color="C1" if e["dx"] == 1.0 else "C2",
            capsize=3,
            label=f"continuum, dx={e['dx']}",
        )
    ax.axhline(r_pred, color="C3", ls="--", label="infinite box")
    ax.set(
        xlabel="L",
        ylabel="upper edge of $F_0/mg$",
        title=f"B: finite box (naive edge: {r_naive:.0f})",
    )
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "coexistence_window"), dpi=110)
    plt.close(fig)


def run(quick: bool, out_dir: Path):
    t0 = time.perf_counter()
    r_pred = coexistence_window(B, C, EPS)[1]
    r_naive = naive_coexistence_window(B)[1]

    def log(msg):
        print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", flush=True)

    # ---- A: infinite box, planar front at n_g = eps
    dx1 = 0.25 if quick else 0.125
    rs1 = (1.47, 1.50, 1.55, 1.58) if quick else (1.44, 1.47, 1.50, 1.53, 1.56, 1.59)
    rows1 = []
    for r in rs1:
        v, v_lin, info = planar_speed_at_eps(r, dx1)
        rows1.append({"r": r, "v": v, "v_linear": v_lin, **info})
        log(f"planar r={r}: v={v:+.5f} (linear law {v_lin:+.5f})")
    rr = np.array([x["r"] for x in rows1])
    vv = np.array([x["v"] for x in rows1])
    coef = np.polyfit(rr - r_pred, vv, 2)
    roots = np.roots(coef).real + r_pred
    r_c1 = float(roots[np.argmin(np.abs(roots - r_pred))])
    fit_res = float(np.max(np.abs(np.polyval(coef, rr - r_pred) - vv)) / np.max(np.abs(vv)))
    log(f"planar edge {r_c1:.5f} (predicted {r_pred:.5f})")

    # ---- B: finite box, one cluster
    # (L, dx, bisection steps, half-width of the starting bracket around the sharp edge)
    if quick:
        cases = [(128.0, 1.0, 3, 0.04)]
    else:
        cases = [
            (64.0, 1.0, 5, 0.08),
            (128.0, 1.0, 5, 0.08),
            (128.0, 0.5, 2, 0.02),
            (256.0, 1.0, 2, 0.02),
        ]
    t_max = 20000.0
    rows2, edges = [], []
    for L, dx, steps, width in cases:
        r_L = finite_box_edge(L)
        lo, hi, runs, ok = bisect_edge(L, dx, r_L - width, r_L + width, steps, t_max, log)
        edges.append(
            {
                "L": L,
                "dx": dx,
                "lo": lo,
                "hi": hi,
                "edge": 0.5 * (lo + hi),
                "sharp_finite_box": r_L,
                "bracket_ok": ok,
            }
        )
        for r, fate, m, ng in runs:
            rows2.append({"L": L, "dx": dx, "r": r, "fate": fate, "mass": m, "ng": ng})
        log(f"L={L} dx={dx}: edge in [{lo:.4f}, {hi:.4f}], sharp finite-box {r_L:.4f}")

    # a coarse scan across both windows in the smallest box: nothing survives far above r_pred
    scan_rs = (1.1, 1.3, 1.45, 1.6, 2.0, 4.0, 8.5) if not quick else (1.3, 2.0, 8.5)
    Ls = 128.0
    scan = []
    for r in scan_rs:
        fate, t, m, ng, n = cluster_fate(r, Ls, 1.0, t_max)
        scan.append({"L": Ls, "r": r, "fate": fate, "mass": m, "ng": ng, "t": t})
        log(f"scan L={Ls} r={r}: {fate}")

    write_json(
        out_dir,
        "coexistence_window",
        {
            "b": B,
            "C": C,
            "eps": EPS,
            "predicted_edge": r_pred,
            "naive_edge": r_naive,
            "planar": rows1,
            "planar_edge": r_c1,
            "planar_fit_residual": fit_res,
            "finite_box_edges": edges,
            "bisection_runs": rows2,
            "scan": scan,
            "quick": quick,
        },
    )

    _plot(rows1, coef, r_pred, r_naive, edges, out_dir)

    claims = [
        Claim.check(
            "coexistence edge F0/mg, infinite box (continuum planar front at n_g = eps)",
            r_c1,
            r_pred,
            0.005,
            figures=["coexistence_window.png"],
            details=(
                f"b=8/9, C=1, eps=0.25; v(F0/mg) at {len(rs1)} points, dx={dx1}, quadratic fit "
                f"(max rel. residual {fit_res:.1e}); tolerance 0.005 covers the fit and the "
                f"~1e-3 mobility/grid error; naive edge {r_naive:.0f}"
            ),
        )
    ]
    for e in edges:
        if e["L"] < 128:
            continue  # cluster radius at the edge ~9: outside the sharp regime; see the trend claim
        # tolerance: the bracket half-width plus the continuum's finite-width shift, estimated a
        # priori from the ~10 % difference between continuum and sharp clusters of R ~ 20
        # (docs/continuum.md): 10 % of eps_min - ng_eq ~ 0.013 in eps, i.e. ~0.008 in F0/mg at
        # L = 128; 0.015 allows twice that
        claims.append(
            Claim.check(
                f"coexistence edge F0/mg, one cluster in L={e['L']:.0f} box (dx={e['dx']})",
                e["edge"],
                e["sharp_finite_box"],
                0.5 * (e["hi"] - e["lo"]) + 0.015,
                figures=["coexistence_window.png"],
                details=(
                    f"bisection bracket [{e['lo']:.4f}, {e['hi']:.4f}] (bracket ok: "
                    f"{e['bracket_ok']}); expected: sharp eps_min(L) = eps; tolerance = half "
                    f"bracket + 0.015 (finite interface width; sharp cluster radius at the "
                    f"edge {e['L'] * math.sqrt((EPS - _ng_eq(e['sharp_finite_box'])) / (3 * math.pi)):.0f})"
                ),
            )
        )
    by_L = {}
    for e in edges:
        if e["dx"] == 1.0:
            by_L[e["L"]] = e["edge"] - e["sharp_finite_box"]
    if len(by_L) >= 2:
        Ls_sorted = sorted(by_L)
        shifts = [abs(by_L[L]) for L in Ls_sorted]
        claims.append(
            Claim.holds(
                "continuum edge approaches the sharp finite-box edge as L grows",
                all(a > b for a, b in zip(shifts, shifts[1:])),
                ", ".join(f"L={L:.0f}: {by_L[L]:+.4f}" for L in Ls_sorted),
                "|continuum - sharp| decreasing in L",
            )
        )
    far = [s for s in scan if s["r"] >= 1.6]
    claims.append(
        Claim.holds(
            "no two-phase state between the predicted and the naive edge",
            all(s["fate"] == "gas" for s in far),
            ", ".join(f"{s['r']}: {s['fate']}" for s in far),
            f"gas for {r_pred:.2f} < F0/mg < {r_naive:.0f}",
        )
    )
    near = [s for s in scan if s["r"] < 1.35]
    claims.append(
        Claim.holds(
            "two-phase state well inside the predicted window",
            all(s["fate"] == "two-phase" for s in near),
            ", ".join(f"{s['r']}: {s['fate']}" for s in near),
            "two-phase",
        )
    )
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
