"""Interface mobility from the continuum model: a planar front's speed against n_g - ng_eq.

The sharp-interface law v_n = mu (n_g - ng_eq) - K with mu = nu C (1 - n*)^3 / n*^(3/2) is the
asymptotic limit of the Ginzburg-Landau model. A 1-D slab at fixed n_g = ng_eq +- d (the solver's
``fixed_ng`` option) gives the planar speed v(+-d); the planar speed is nonlinear in d, so the
mobility is measured with the symmetric difference (v(+d) - v(-d)) / (2 d) = mu (1 + O(d^2)).
d = 0.05 ng_eq for every n* (only C d matters at a given n*: the front profile at ng_eq does not
depend on C). Convergence is shown in dx (spectral grid), dt (IMEX-BDF2) and d.

Run: ``python validation/mobility.py [--quick]`` (quick: dx = 0.25 only, no dt / d scans).
"""

from __future__ import annotations

import time
from pathlib import Path

from _common import Claim, figure_path, script_main, write_json

from sharpfront import Params
from sharpfront.continuum import ContinuumSolver, planar_front_speed

N_STARS = (0.1, 0.2, 0.3, 0.5)
REL_D = 0.05


def _params(ns: float) -> Params:
    C = 1.0 if ns <= 0.3 else 4.0  # ng_eq = 1/C * (n*/(1-n*))^3 < eps
    p = Params(n_star=ns, C=C, eps=0.99, L=100.0)
    return p


def _measure(p: Params, rel: float, dx: float, dt=None):
    d = rel * p.ng_eq
    t0 = time.perf_counter()
    vp, info = planar_front_speed(p, p.ng_eq + d, dx, dt=dt)
    vm, _ = planar_front_speed(p, p.ng_eq - d, dx, dt=dt)
    wall = time.perf_counter() - t0
    return {
        "n_star": p.n_star,
        "C": p.C,
        "rel_d": rel,
        "d": d,
        "dx": dx,
        "dt": info["dt"],
        "N": info["N"],
        "L": info["L"],
        "t_end": info["t_end"],
        "v_plus": vp,
        "v_minus": vm,
        "mu_formula": p.mu,
        "mu_sym": (vp - vm) / (2 * d),
        "sym_err": (vp - vm) / (2 * d) / p.mu - 1.0,
        "plus_err": vp / (p.mu * d) - 1.0,
        "minus_err": vm / (-p.mu * d) - 1.0,
        "seconds": wall,
    }


def _plot(rows, out_dir):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for i, ns in enumerate(N_STARS):
        col = f"C{i}"
        r = [x for x in rows if x["n_star"] == ns and x["scan"] == "dx"]
        axes[0].loglog(
            [x["dx"] for x in r],
            [abs(x["sym_err"]) + 1e-12 for x in r],
            "o-",
            color=col,
            label=f"n*={ns}",
        )
        r = [x for x in rows if x["n_star"] == ns and (x["scan"] == "dt" or x["dx"] == 0.25)]
        r = [x for x in r if x["rel_d"] == REL_D and x["dx"] == 0.25]
        r.sort(key=lambda x: x["dt"])
        axes[1].loglog(
            [x["dt"] for x in r],
            [abs(x["sym_err"]) + 1e-12 for x in r],
            "o-",
            color=col,
            label=f"n*={ns}",
        )
        r = [
            x
            for x in rows
            if x["n_star"] == ns and (x["scan"] == "d" or (x["dx"] == 0.125 and x["scan"] == "dx"))
        ]
        r.sort(key=lambda x: x["rel_d"])
        if len(r) > 1:
            rel = [x["rel_d"] for x in r]
            axes[2].loglog(rel, [abs(x["sym_err"]) + 1e-12 for x in r], "o-", color=col)
            axes[2].loglog(rel, [abs(x["plus_err"]) for x in r], "s--", color=col, label=f"n*={ns}")
    axes[0].axhline(0.01, color="k", lw=0.8)
    axes[0].set(xlabel="dx", ylabel="|mu_sym / mu - 1|", title=f"grid (d = {REL_D} ng_eq)")
    axes[1].set(xlabel="dt", ylabel="|mu_sym / mu - 1|", title="time step (dx = 0.25)")
    axes[2].set(
        xlabel="d / ng_eq",
        ylabel="relative error",
        title="symmetric (o, ~d^2) vs one-sided (s, ~d)",
    )
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "mobility"), dpi=110)
    plt.close(fig)


def run(quick: bool, out_dir: Path):
    rows = []
    dxs = (0.25,) if quick else (0.5, 0.25, 0.125)
    for ns in N_STARS:
        p = _params(ns)
        for dx in dxs:
            rows.append(dict(_measure(p, REL_D, dx), scan="dx"))
            print(f"n*={ns} dx={dx}: mu_sym/mu - 1 = {rows[-1]['sym_err']:+.2e}", flush=True)
        if not quick:
            dt0 = ContinuumSolver(p, 4, dim=1, fixed_ng=p.ng_eq * (1 + REL_D)).dt
            for f in (0.5, 0.25) if ns > 0.1 else (0.5,):
                rows.append(dict(_measure(p, REL_D, 0.25, dt=f * dt0), scan="dt"))
                print(f"n*={ns} dt={f * dt0:.3g}: {rows[-1]['sym_err']:+.2e}", flush=True)
            if ns >= 0.2:
                for rel in (0.1, 0.2, 0.4):
                    rows.append(dict(_measure(p, rel, 0.125), scan="d"))
                    print(f"n*={ns} d/ng_eq={rel}: {rows[-1]['sym_err']:+.2e}", flush=True)

    # grid pinning: a front moving across the grid oscillates, and sticks below a threshold
    # speed (docs/continuum.md §2); n* = 0.3, instantaneous speed over the second half of the run
    pinning = []
    if not quick:
        import numpy as np

        p = _params(0.3)
        for rel in (0.02, 0.005):
            for dx in (1.0, 0.5, 0.25):
                d = rel * p.ng_eq
                v, info = planar_front_speed(p, p.ng_eq + d, dx, t_end=6000.0)
                t, x = info["t"], info["advance"]
                sel = t > 3000.0
                vi = np.gradient(x, t)[sel] / (p.mu * d)
                pinning.append(
                    {
                        "n_star": 0.3,
                        "rel_d": rel,
                        "v_formula": p.mu * d,
                        "dx": dx,
                        "mean_v_over_mu_d": v / (p.mu * d),
                        "min_v_over_mu_d": float(vi.min()),
                        "max_v_over_mu_d": float(vi.max()),
                    }
                )
                print(f"pinning d={rel} ng_eq dx={dx}: v/(mu d) = {v / (p.mu * d):.4f} "
                      f"[{vi.min():.3f}, {vi.max():.3f}]", flush=True)  # fmt: skip

    write_json(
        out_dir, "mobility", {"rows": rows, "pinning": pinning, "rel_d": REL_D, "quick": quick}
    )

    _plot(rows, out_dir)

    claims = []
    finest = min(dxs)
    for ns in N_STARS:
        r = [x for x in rows if x["n_star"] == ns and x["scan"] == "dx" and x["dx"] == finest][0]
        claims.append(
            Claim.check(
                f"mobility mu at n*={ns} (continuum planar front)",
                r["mu_sym"],
                r["mu_formula"],
                0.01,
                rel=True,
                figures=["mobility.png"],
                details=(
                    f"C={r['C']}, d={REL_D} ng_eq, symmetric difference, dx={finest}, "
                    f"dt={r['dt']:.3g}, L={r['L']:.0f}; rel. error {r['sym_err']:+.1e}"
                    + (" (quick: dx=0.25 only)" if quick else "")
                ),
            )
        )
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
