"""Claim 1 of the paper: circles and planar fronts are linearly stable; decay rates of Fourier
modes against linear theory (sharpfront.reference, docs/theory.md), under both closures.

* circle, r = R + d cos k theta, k = 2..8: rate (k^2 - 1)/R^2 (the closure does not enter at
  first order: a mode k >= 1 leaves the area and n_g unchanged);
* stripe rim, y = y0 + d cos(2 pi q x/L), q = 1..4: rate (2 pi q/L)^2.

The amplitude is measured by a least-squares fit of r(theta) (about the centroid) or y(x) of the
markers to c0 + a cos + b sin of the mode, at 25 times; the rate is the slope of log|(a, b)|
against t over the decay by a factor e^2 (d(0) = 1e-3 R or 1e-2, so nonlinear corrections are
~1e-6). Theory for the circle uses the measured mean radius c0 over the fit window.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json

from sharpfront import Params, Simulation, reference, scenes

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)


def _fit_circle(front, k):
    p = front.curve(0)
    c = p.mean(axis=0)
    d = p - c
    th = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1])
    A = np.c_[np.ones_like(th), np.cos(k * th), np.sin(k * th)]
    coef = np.linalg.lstsq(A, r, rcond=None)[0]
    return coef[0], math.hypot(coef[1], coef[2])


def _fit_stripe(front, q, L):
    p = front.curve(0)
    x, y = p[:, 0], p[:, 1]
    kx = 2 * math.pi * q / L
    A = np.c_[np.ones_like(x), np.cos(kx * x), np.sin(kx * x)]
    coef = np.linalg.lstsq(A, y, rcond=None)[0]
    return coef[0], math.hypot(coef[1], coef[2])


def circle_rate(k, closure, R, h, n_t=25):
    lam0 = (k * k - 1) / R**2
    t_end = 2.0 / lam0
    dt = 0.02 / lam0
    fr = scenes.circle_mode(P.L, R, k, 1e-3 * R, center=(50.0, 50.0), spacing=h)
    sim = Simulation(fr, P, closure=closure, spacing=h, dt=dt, model="polygons")
    ts = np.linspace(0.0, t_end, n_t)
    res = sim.run(t_end, snapshot_times=ts)
    fits = [_fit_circle(res.snapshots[t], k) for t in ts]
    c0 = np.array([f[0] for f in fits])
    amp = np.array([f[1] for f in fits])
    slope = -np.polyfit(ts, np.log(amp), 1)[0]
    Rm = float(c0.mean())
    theory = reference.circle_mode_rate(k, Rm, closure=closure)
    return {
        "shape": "circle",
        "mode": k,
        "closure": closure,
        "R": R,
        "R_mean": Rm,
        "h": h,
        "dt": dt,
        "rate": float(slope),
        "theory": theory,
        "rel_err": float(slope / theory - 1),
        "t": ts,
        "amp": amp,
        "status": res.status,
    }


def stripe_rate(q, closure, h, n_t=25):
    L = P.L
    lam0 = (2 * math.pi * q / L) ** 2
    t_end = 2.0 / lam0
    dt = 0.02 / lam0
    w = L * P.supersaturation  # reservoir equilibrium width: no drift of the mean position
    fr = scenes.stripe(L, w, amplitude=0.01, q=q, amplitude_lower=0.01, spacing=h)
    sim = Simulation(fr, P, closure=closure, spacing=h, dt=dt, model="polygons")
    ts = np.linspace(0.0, t_end, n_t)
    res = sim.run(t_end, snapshot_times=ts)
    amp = np.array([_fit_stripe(res.snapshots[t], q, L)[1] for t in ts])
    slope = -np.polyfit(ts, np.log(amp), 1)[0]
    theory = reference.stripe_mode_rate(q, L, closure=closure)
    return {
        "shape": "stripe",
        "mode": q,
        "closure": closure,
        "h": h,
        "dt": dt,
        "rate": float(slope),
        "theory": theory,
        "rel_err": float(slope / theory - 1),
        "t": ts,
        "amp": amp,
        "status": res.status,
    }


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    ks = [2, 4, 8] if quick else list(range(2, 9))
    qs = [1, 4] if quick else [1, 2, 3, 4]
    R = 20.0
    h_c = 0.4 if quick else 0.2
    h_s = 1.0 if quick else 0.5
    rows = []
    claims = []
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for closure in ("area", "reservoir"):
        Rc = R if closure == "area" else P.equilibrium_radii()[1]
        cr = [circle_rate(k, closure, Rc, h_c) for k in ks]
        sr = [stripe_rate(q, closure, h_s) for q in qs]
        rows += cr + sr
        for r in cr + sr:
            name = "k" if r["shape"] == "circle" else "q"
            claims.append(
                Claim.check(
                    f"{r['shape']} mode {name}={r['mode']} decay rate, {closure} closure",
                    r["rate"],
                    r["theory"],
                    0.01,
                    rel=True,
                    figures=[figure_path(out_dir, "decay_rates")],
                    details=(
                        f"R={r.get('R_mean', float('nan')):.3f}, " if r["shape"] == "circle" else ""
                    )
                    + f"h={r['h']}, dt={r['dt']:.3g} (0.02/rate); measured/theory - 1 = "
                    f"{r['rel_err']:+.2e}",
                )
            )
        axs[0].plot(ks, [r["rate"] * Rc**2 for r in cr], "o", label=f"measured, {closure}")
        axs[1].plot(qs, [r["rate"] for r in sr], "s", label=f"measured, {closure}")
    kk = np.linspace(1.5, max(ks) + 0.5, 50)
    axs[0].plot(kk, kk**2 - 1, "k-", lw=0.8, label="(k^2 - 1)")
    qq = np.linspace(0.5, max(qs) + 0.5, 50)
    axs[1].plot(qq, (2 * np.pi * qq / P.L) ** 2, "k-", lw=0.8, label="(2 pi q / L)^2")
    axs[0].set_xlabel("k")
    axs[0].set_ylabel("rate x R^2")
    axs[0].set_title("circle modes")
    axs[1].set_xlabel("q")
    axs[1].set_ylabel("rate")
    axs[1].set_title(f"stripe modes, L = {P.L:g}")
    for ax in axs:
        ax.legend()
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "decay_rates"), dpi=120)
    plt.close(fig)
    write_json(out_dir, "fourier_modes", {"params": P.summary(), "rows": rows})
    for r in rows:
        print(
            f"{r['shape']:6s} mode {r['mode']} {r['closure']:9s} rate {r['rate']:.6e} "
            f"theory {r['theory']:.6e} rel {r['rel_err']:+.2e} {r['status']}"
        )
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
