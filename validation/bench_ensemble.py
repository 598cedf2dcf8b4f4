"""Benchmark of the circle ensemble: speed, memory, ratio to solve_ivp, work-precision.

Usage::

    python validation/bench_ensemble.py                 # everything (several minutes)
    python validation/bench_ensemble.py --only speed    # 1e6 -> 1e4 and 1e7 -> 1e5
    python validation/bench_ensemble.py --only coalescence|ratio|precision [--quick]

Writes ``validation/out/bench_ensemble/results.json`` and ``work_precision.png``. Timings are
wall-clock after compilation (a warm-up run compiles every kernel first); memory is the
tracemalloc peak of the run (numpy buffers) divided by the initial number of clusters.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import tracemalloc
from pathlib import Path

# With threads > 1 on a shared machine, OpenMP's default spin-wait burns the waiting thread's
# time slice while its partner is descheduled (measured: 41 s instead of 3.4 s); must be set
# before numba loads its threading layer. Results do not depend on it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
OUT = ROOT / "validation" / "out" / "bench_ensemble"

from naive_ensemble import reference_vanishing_times, rk4_numpy  # noqa: E402

from sharpfront import CircleEnsemble, Params  # noqa: E402


def box_params(R, area_fraction=0.1):
    L = math.sqrt(math.pi * float(np.sum(R * R)) / area_fraction)
    return Params(n_star=0.2, C=0.3125, eps=0.3, L=L)


def warm_up():
    R = np.random.default_rng(0).uniform(5, 15, 5000)
    p = box_params(R)
    CircleEnsemble(R, p, n_event=1000).run(n_stop=10)
    CircleEnsemble(R, p, closure="reservoir", n_event=1000).run(n_stop=10)
    c = np.random.default_rng(0).uniform(0, p.L, (5000, 2))
    CircleEnsemble(R, p, centers=c, coalescence=True).run(n_stop=500)


def timed_run(make, **run_kw):
    tracemalloc.start()
    e = make()
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = e.run(**run_kw)
    wall = time.perf_counter() - t0
    res.stats["cpu_s"] = time.process_time() - c0  # all threads of the process
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return e, res, wall, peak


def bench_speed(results, sizes=((10**6, 10**4), (10**7, 10**5)), threads=(1,)):
    out = []
    for (n0, n1), th in [(sz, th) for sz in sizes for th in threads]:
        R = np.random.default_rng(1).uniform(5, 15, n0)
        p = box_params(R)
        load = os.getloadavg()[0]
        _, res, wall, peak = timed_run(
            lambda R=R, p=p, th=th: CircleEnsemble(R, p, threads=th), n_stop=n1
        )
        row = {
            "loadavg_1min_before": load,
            "loadavg_1min_after": os.getloadavg()[0],
            "threads": th,
            "cpu_s": res.stats["cpu_s"],
            "n0": n0,
            "n_stop": n1,
            "wall_s": wall,
            "steps": res.stats["steps"],
            "bytes_per_cluster": (peak - R.nbytes) / n0,
            "bytes_per_cluster_incl_input": peak / n0,
            "max_area_conservation_error": res.stats["max_area_conservation_error"],
            "status": res.status,
        }
        print(
            f"speed: {n0:.0e} -> {n1:.0e}, {th} thread(s): {wall:.2f} s wall, "
            f"{row['cpu_s']:.2f} s CPU, load {load:.1f}, {row['steps']} steps, "
            f"{row['bytes_per_cluster']:.1f} B/cluster (+8 input), "
            f"conservation {row['max_area_conservation_error']:.1e}"
        )
        out.append(row)
        del R
    results["speed"] = out


def bench_coalescence(results, n0=10**5, phi=0.3):
    rng = np.random.default_rng(2)
    R = rng.uniform(5, 15, n0)
    p = box_params(R, phi)
    c = rng.uniform(0, p.L, (n0, 2))
    e, res, wall, peak = timed_run(
        lambda: CircleEnsemble(R, p, centers=c, coalescence=True), n_stop=n0 // 100
    )
    row = {
        "n0": n0,
        "area_fraction": phi,
        "initial_merges": res.stats["initial_merges"],
        "merges": res.events.n_merge,
        "vanish": res.events.n_vanish,
        "wall_s": wall,
        "steps": res.stats["steps"],
        "bytes_per_cluster": peak / n0,
        "status": res.status,
    }
    print(
        f"coalescence: {n0:.0e} at phi={phi} -> {e.n}: {wall:.2f} s, merges {row['merges']} "
        f"(initial {row['initial_merges']}), vanish {row['vanish']}"
    )
    results["coalescence"] = row


def bench_ratio(results, quick=False):
    """Our run against solve_ivp(DOP853, rtol 1e-8) with a terminal event per vanishing."""
    rows = []
    for n0, n_events in ((1000, 990), (10000, 300 if quick else 1000)):
        R = np.random.default_rng(3).uniform(5, 15, n0)
        p = box_params(R)
        t0 = time.perf_counter()
        ref, nfev = reference_vanishing_times(R, p, "area", n_stop=n0 - n_events, rtol=1e-8)
        w_ivp = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = CircleEnsemble(R, p).run(n_stop=n0 - n_events)
        w_ens = time.perf_counter() - t0
        mine = np.sort(res.events.vanish_t)
        err = float(np.max(np.abs(mine - ref) / ref))
        rows.append(
            {
                "n0": n0,
                "events": n_events,
                "solve_ivp_s": w_ivp,
                "ensemble_s": w_ens,
                "ratio": w_ivp / w_ens,
                "max_rel_diff_event_times": err,
            }
        )
        print(
            f"ratio: N={n0}, {n_events} events: solve_ivp {w_ivp:.2f} s, ensemble "
            f"{w_ens:.3f} s -> {w_ivp / w_ens:.0f}x (max rel diff {err:.1e})"
        )
    results["ratio"] = rows


def bench_precision(results, quick=False):
    """Error in t(N=500,100,10) from N=1000 against wall time, per method and setting."""
    R = np.random.default_rng(1).uniform(5, 15, 1000)
    p = box_params(R)
    t0 = time.perf_counter()
    ref, _ = reference_vanishing_times(R, p, "area", n_stop=10, rtol=1e-12)
    print(f"reference DOP853 rtol 1e-12: {time.perf_counter() - t0:.1f} s")
    idx = [1000 - k - 1 for k in (500, 100, 10)]

    def err_of(times):
        times = np.sort(np.asarray(times))
        return float(max(abs(times[i] - ref[i]) / ref[i] for i in idx))

    def err_all(times):
        times = np.sort(np.asarray(times))
        return float(np.max(np.abs(times - ref) / ref))

    rows = []
    etas = (0.04, 0.02, 0.01, 0.005) if quick else (0.04, 0.02, 0.01, 0.005, 0.0025)
    for mode, n_event in (("event", 2000), ("batch", 0)):
        for eta in etas:
            t0 = time.perf_counter()
            res = CircleEnsemble(R, p, eta=eta, n_event=n_event).run(n_stop=10)
            w = time.perf_counter() - t0
            rows.append(
                {
                    "method": f"ensemble-{mode}",
                    "eta": eta,
                    "wall_s": w,
                    "err": err_of(res.events.vanish_t),
                    "err_all_events": err_all(res.events.vanish_t),
                }
            )
    for rtol in (1e-6, 1e-8) if quick else (1e-6, 1e-8, 1e-10):
        t0 = time.perf_counter()
        tv, _ = reference_vanishing_times(R, p, "area", n_stop=10, rtol=rtol)
        w = time.perf_counter() - t0
        rows.append({"method": "solve_ivp-DOP853", "rtol": rtol, "wall_s": w, "err": err_of(tv)})
    for hf in (0.01, 0.003, 0.001) if quick else (0.01, 0.003, 0.001, 0.0003):
        t0 = time.perf_counter()
        tv = rk4_numpy(R, p, "area", hf, 10)
        w = time.perf_counter() - t0
        rows.append({"method": "numpy-RK4-S", "h_frac": hf, "wall_s": w, "err": err_of(tv)})
    for r in rows:
        print(f"precision: {r}")
    results["work_precision"] = rows
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4.5))
        for m in sorted({r["method"] for r in rows}):
            rr = [r for r in rows if r["method"] == m]
            ax.loglog([r["wall_s"] for r in rr], [max(r["err"], 1e-16) for r in rr], "o-", label=m)
        ax.axhline(1e-6, color="k", lw=0.5, ls="--")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("max rel. error of t(N = 500, 100, 10)")
        ax.set_title("N = 1000, area closure")
        ax.legend()
        fig.tight_layout()
        fig.savefig(OUT / "work_precision.png", dpi=120)
        plt.close(fig)
    except Exception as exc:  # plotting is optional
        print("plot failed:", exc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--only", choices=["speed", "coalescence", "ratio", "precision"])
    ap.add_argument("--quick", action="store_true", help="smaller sweeps")
    ap.add_argument("--no-1e7", action="store_true", help="skip the 1e7 -> 1e5 run")
    ap.add_argument(
        "--threads", default="1", help="comma-separated thread counts for the speed runs"
    )
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "results.json"
    results = json.loads(path.read_text()) if path.exists() else {}
    t0 = time.perf_counter()
    warm_up()
    print(f"warm-up (compilation or cache load): {time.perf_counter() - t0:.1f} s")
    if args.only in (None, "speed"):
        sizes = ((10**6, 10**4),) if args.no_1e7 else ((10**6, 10**4), (10**7, 10**5))
        bench_speed(results, sizes, tuple(int(x) for x in args.threads.split(",")))
    if args.only in (None, "coalescence"):
        bench_coalescence(results)
    if args.only in (None, "ratio"):
        bench_ratio(results, args.quick)
    if args.only in (None, "precision"):
        bench_precision(results, args.quick)
    results["machine"] = {"cpus": os.cpu_count(), "loadavg": os.getloadavg()}
    path.write_text(json.dumps(results, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
