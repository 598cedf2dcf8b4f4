"""Dynamic scaling of circle-ensemble coarsening (paper claim 4), with and without coalescence.

* N(t) ~ t^-1 and <R>(t) ~ t^(1/2): fitted exponents over the late range, and the growth-rate
  constant d<R>^2/dt against the theory value 1/2 (docs/ensemble.md).
* The scaled size distribution P(rho), rho = R/<R>, at late times against the self-similar
  solution of 2-D interface-controlled ripening under area conservation,
  P(rho) ∝ rho (2 - rho)^-4 exp(-2 rho / (2 - rho)), 0 <= rho < 2 (derived in docs/ensemble.md).
* Two initial distributions (uniform and narrow Gaussian) to show the approach depends on it.
* With coalescence at area fractions 0.05-0.3: the departure of the distribution and the rate.

Usage: ``python validation/ensemble_scaling.py [--quick]``. Writes JSON + PNG into
``validation/out/ensemble_scaling/``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from sharpfront import CircleEnsemble, Params

OUT = Path(__file__).resolve().parents[1] / "validation" / "out" / "ensemble_scaling"


def theory_pdf(rho):
    """Normalised self-similar distribution of rho = R/<R> (area closure, 2-D, Wagner type)."""
    rho = np.asarray(rho, float)
    out = np.zeros_like(rho)
    m = (rho > 0) & (rho < 2)
    r = rho[m]
    out[m] = r * (2 - r) ** -4 * np.exp(-2 * r / (2 - r))
    x = np.linspace(0, 2, 200001)[1:-1]
    norm = np.trapezoid(x * (2 - x) ** -4 * np.exp(-2 * x / (2 - x)), x)
    return out / norm


def theory_moments():
    x = np.linspace(0, 2, 400001)[1:-1]
    p = theory_pdf(x)
    return {
        "mean_rho": float(np.trapezoid(x * p, x)),
        "mean_rho2": float(np.trapezoid(x * x * p, x)),
        "dR2dt": 0.5,
    }


def box_params(R, phi):
    L = math.sqrt(math.pi * float(np.sum(R * R)) / phi)
    return Params(n_star=0.2, C=0.3125, eps=0.3, L=L)


def run_case(R, phi, coalescence, rng, n_stop, n_snap=30):
    p = box_params(R, phi)
    centers = rng.uniform(0, p.L, (R.size, 2)) if coalescence else None
    e = CircleEnsemble(R, p, centers=centers, coalescence=coalescence)
    # log-spaced snapshots; t grows ~ N0/N * <R0>^2
    t_guess = 2.0 * np.mean(R * R) * (R.size / n_stop)
    times = np.geomspace(0.05 * np.mean(R * R), t_guess, n_snap)
    t0 = time.perf_counter()
    res = e.run(n_stop=n_stop, snapshot_times=times)
    wall = time.perf_counter() - t0
    return p, res, wall


def fit_late(res, n_hi, n_lo):
    m = (res.n <= n_hi) & (res.n >= n_lo) & (res.t > 0)
    t, n, r = res.t[m], res.n[m], res.mean_radius[m]
    a_n = np.polyfit(np.log(t), np.log(n), 1)[0]
    a_r = np.polyfit(np.log(t), np.log(r), 1)[0]
    k = np.polyfit(t, r * r, 1)[0]  # d<R>^2/dt
    return {"exp_N": float(a_n), "exp_R": float(a_r), "dR2dt": float(k)}


def late_hist(res, n_min=2000):
    ts = [t for t in sorted(res.snapshots) if res.snapshots[t].size >= n_min]
    rhos = []
    for t in ts[-3:]:
        r = res.snapshots[t]
        rhos.append(r / r.mean())
    rho = np.concatenate(rhos) if rhos else np.zeros(0)
    hist, edges = np.histogram(rho, bins=40, range=(0, 2.5), density=True)
    return hist, edges, (ts[-3:] if ts else [])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(5)
    n0 = 200_000 if args.quick else 1_000_000
    nc0 = 20_000 if args.quick else 100_000
    theory = theory_moments()
    print("theory:", theory)
    results = {"theory": theory, "cases": []}
    cases = [
        ("uniform[5,15]", rng.uniform(5, 15, n0), 0.1, False, n0 // 200),
        ("gauss(10,0.5)", np.abs(rng.normal(10, 0.5, n0)) + 0.1, 0.1, False, n0 // 200),
    ]
    for phi in (0.05, 0.1, 0.2, 0.3):
        cases.append((f"coalescence phi={phi}", rng.uniform(5, 15, nc0), phi, True, nc0 // 100))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    x = np.linspace(0, 2.5, 400)
    axes[2].plot(x, theory_pdf(x), "k-", lw=2, label="self-similar theory")
    for name, R, phi, coal, n_stop in cases:
        init = {
            "mean": float(R.mean()),
            "std": float(R.std()),
            "min": float(R.min()),
            "max": float(R.max()),
        }
        p, res, wall = run_case(R, phi, coal, rng, n_stop)
        n_start = res.n[0]
        fit = fit_late(res, n_start / 10, n_stop)
        hist, edges, ts = late_hist(res, n_min=min(2000, n_stop))
        centres = 0.5 * (edges[1:] + edges[:-1])
        l1 = float(np.sum(np.abs(hist - theory_pdf(centres))) * (edges[1] - edges[0]))
        row = {
            "name": name,
            "area_fraction": phi,
            "coalescence": coal,
            "n0": int(R.size),
            "n_after_initial_merge": int(n_start),
            "n_stop": n_stop,
            "initial_distribution": init,
            "record": res.initial,
            "wall_s": wall,
            "fit": fit,
            "late_hist_times": ts,
            "L1_distance_to_theory": l1,
            "merges": res.events.n_merge,
            "status": res.status,
        }
        results["cases"].append(row)
        print(
            f"{name}: N {R.size} -> {res.n[-1]} in {wall:.1f} s; exponents N {fit['exp_N']:.3f} "
            f"<R> {fit['exp_R']:.3f}; d<R>^2/dt {fit['dR2dt']:.4f} (theory 0.5); "
            f"L1(P, theory) {l1:.3f}; merges {res.events.n_merge}"
        )
        axes[0].loglog(res.t[1:], res.n[1:] / res.n[0], label=name)
        axes[1].loglog(res.t[1:], res.mean_radius[1:], label=name)
        axes[2].plot(centres, hist, drawstyle="steps-mid", label=name)
    tt = np.geomspace(10, 1e6, 10)
    axes[0].loglog(tt, 30 / tt, "k--", lw=0.8, label="t^-1")
    axes[1].loglog(tt, np.sqrt(tt / 2), "k--", lw=0.8, label="sqrt(t/2)")
    axes[0].set(xlabel="t", ylabel="N / N0")
    axes[1].set(xlabel="t", ylabel="<R>")
    axes[2].set(xlabel="rho = R/<R>", ylabel="P(rho)", xlim=(0, 2.5))
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "scaling.png", dpi=120)
    (OUT / "results.json").write_text(json.dumps(results, indent=2))
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
