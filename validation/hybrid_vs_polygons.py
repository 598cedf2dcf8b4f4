"""Hybrid ("auto") against all-polygons on a ripening scene with coalescence (issue #10).

Scene: random non-overlapping circular clusters (radii uniform in [3, 9], rims at least 1 apart,
area fraction 0.1; n* = 0.2, C = 0.3125, eps = 0.3, area closure, marker spacing 1), run with
the topology hook (mergers happen) by

* ``model="polygons"`` — every cluster a polygon (the reference);
* ``model="auto"`` — :class:`sharpfront.hybrid.ModelSwitcher` at the default tolerance, plus a
  sweep of tolerances (the error/speed trade-off of docs/hybrid.md).

Compared on a common time grid: cluster number N(t), mean radius <R>(t), gas density
n_g(t) (as f/mu = n_g - ng_eq, its varying part), and the final size distribution (two-sample
Kolmogorov-Smirnov distance). Error measures, over the window in which the reference still has
at least ``N_floor`` clusters: for N the relative L1 distance of the exact step functions,
int |N_auto - N_poly| dt / int N_poly dt (pointwise, one vanishing straddling a grid time is
1/N); for <R> and n_g - ng_eq the mean relative deviation on the grid (max reported too). Wall times are those of
``Simulation.run`` (numba compiled and cached beforehand by a tiny warm-up run); the process
CPU times are recorded too (the machine is shared, so wall times carry the load).
Both models run with the same circle-vanishing mode, ``VANISH``
(env ``HYBRID_VANISH``, default ``"ode"``, the Simulation default).

Trade-off sweeps (auto only, same reference): the demotion tolerance at the default margin,
the margin (``margin_factor``, in marker spacings) and the check cadence (``safety``) at the
default tolerance. Safety
diagnostics of every auto run: the smallest raw gap between a circle and another interface
seen at any check (must stay above the contact distance d = 1) and the number of checks at
which f had left the range the speed bounds assumed.

Full: 1000 clusters (L ~ 1107) to t = 400; the speed claims (the issue's >= 10x) use the
medians of ``TIMING_PAIRS`` alternating polygons/auto runs (one reference run scatters by up to
2x on a loaded machine), the sweep's ratios that of the one reference. --quick: 300 clusters
to t = 300 (no speed claims).
``HYBRID_PROFILE=1``: also profile one default auto run (cProfile on the thread CPU clock;
``profile_auto.txt`` in the output folder). ``HYBRID_SPLIT=1``: also split the thread CPU time
of one default auto run, one all-polygons run and one ``model="circles"`` run (no coalescence:
the circle floor) by part of the run loop — compiled chunks, local contact checks (full and
partial), surgery, switcher checks, records — with counts (``cost_split.json``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, timer, write_json

from sharpfront import Params, Simulation, scenes
from sharpfront.hybrid import ModelSwitcher
from sharpfront.topology import Topology
from sharpfront.trackers import SeriesTracker, TimeList

N_STAR, C, EPS = 0.2, 0.3125, 0.3
PHI = 0.1
R_LO, R_HI = 3.0, 9.0
H = 1.0
DEFAULT_TOL = 0.2  # ModelSwitcher's default tolerance
DEFAULT_MARGIN = 1.1  # ModelSwitcher's default margin_factor
DEFAULT_SAFETY = 0.5  # ModelSwitcher's default safety (check cadence)
VANISH = __import__("os").environ.get("HYBRID_VANISH", "ode")
TIMING_PAIRS = 3  # alternating polygons/auto pairs behind the full mode's speed claims


def make_scene(n_clusters, seed):
    """Box side for ``n_clusters`` at area fraction PHI, and the polygon front."""
    mean_r2 = (R_HI**3 - R_LO**3) / (3 * (R_HI - R_LO))
    L = math.sqrt(n_clusters * math.pi * mean_r2 / PHI)
    rng = np.random.default_rng(seed)
    radii = rng.uniform(R_LO, R_HI, n_clusters)
    fr = scenes.random_circles(L, area_fraction=PHI, radii=radii, rng=rng, min_gap=1.0, spacing=H)
    return Params(n_star=N_STAR, C=C, eps=EPS, L=L), fr


def cluster_radii(sim):
    """Equivalent radii of all clusters (CCW closed loops and cluster circles)."""
    fr = sim.front
    a = fr.signed_areas() if fr.n_curves else np.zeros(0)
    closed = np.all(fr.winding == 0, axis=1) if fr.n_curves else np.zeros(0, bool)
    c = sim.circles
    return np.concatenate([np.sqrt(a[closed & (a > 0)] / np.pi), c["radii"][c["sign"] > 0]])


def run_model(
    params, front, model, t_end, times, tolerance=DEFAULT_TOL, margin=DEFAULT_MARGIN, safety=None
):
    sf = DEFAULT_SAFETY if safety is None else safety
    sw = (
        ModelSwitcher(tolerance=tolerance, margin_factor=margin, safety=sf)
        if model == "auto"
        else None
    )
    sim = Simulation(
        front, params, "area", spacing=H, topology=Topology(), model=model, switcher=sw,
        vanish=VANISH,
    )  # fmt: skip
    A0 = sim.area
    tr = SeriesTracker(TimeList(times))
    cpu0 = time.process_time()
    with timer() as el:
        res = sim.run(t_end, trackers=[tr])
    cpu = time.process_time() - cpu0
    d = tr.as_arrays()
    ev = sim.event_log
    out = {
        "model": model,
        "tolerance": tolerance if model == "auto" else None,
        "status": res.status,
        "wall_s": el(),
        "cpu_s": cpu,
        "n_steps": res.n_steps,
        "t": d["t"],
        "N": d["clusters"],
        # N(t) exactly (cluster_steps: records, with each vanishing at its logged time)
        **dict(zip(("rec_t", "rec_N"), cluster_steps(res, sim.event_log))),
        "R_mean": d["mean_radius"],
        "ng": d["ng"],
        "n_markers": d["n_markers"],
        "n_circles": d["n_circles"],
        "area_dev": float(np.max(np.abs(res.area - A0)) / A0),
        "final_radii": cluster_radii(sim),
        "events": {k: ev.count(k) for k in sorted(set(ev.kind))},
        "switch_promote": ev.count("promote"),
        "switch_demote": sum(
            k == "demote" and i.startswith("shape_error") for k, i in zip(ev.kind, ev.info)
        ),
        "checks": sw.n_checks if sw else 0,
        "check_s": sw.check_time if sw else 0.0,
        "margin_factor": margin if model == "auto" else None,
        "safety": sf if model == "auto" else None,
        "vanish": VANISH,
        # time-average number of markers on the output grid (trapezoid)
        "mean_markers": float(np.trapezoid(d["n_markers"], d["t"]) / (d["t"][-1] - d["t"][0])),
        "min_circle_gap": sw.min_circle_gap if sw else None,
        "n_f_violations": sw.n_f_violations if sw else None,
    }
    return out


def alternate_timing(params, front, t_end, times, pairs):
    """``pairs`` runs of polygons and of the default auto, alternating; the ratios of the
    median CPU (process) and wall times."""
    t = {"polygons": {"cpu_s": [], "wall_s": []}, "auto": {"cpu_s": [], "wall_s": []}}
    for _ in range(pairs):
        for m in ("polygons", "auto"):
            r = run_model(params, front, m, t_end, times)
            t[m]["cpu_s"].append(r["cpu_s"])
            t[m]["wall_s"].append(r["wall_s"])
    med = {m: {k: float(np.median(v)) for k, v in t[m].items()} for m in t}
    out = {
        "pairs": pairs,
        "runs": t,
        "median": med,
        "ratio_cpu": med["polygons"]["cpu_s"] / med["auto"]["cpu_s"],
        "ratio_wall": med["polygons"]["wall_s"] / med["auto"]["wall_s"],
    }
    out["details"] = (
        f"{pairs} alternating pairs: polygons CPU {np.round(t['polygons']['cpu_s'], 2).tolist()}"
        f" s, auto CPU {np.round(t['auto']['cpu_s'], 2).tolist()} s; wall "
        f"{np.round(t['polygons']['wall_s'], 2).tolist()} / "
        f"{np.round(t['auto']['wall_s'], 2).tolist()} s"
    )
    print(f"alternating timing: CPU ratio {out['ratio_cpu']:.2f}, wall ratio "
          f"{out['ratio_wall']:.2f}; {out['details']}")  # fmt: skip
    return out


def profile_auto(params, front, t_end, out_dir):
    """cProfile (thread CPU clock) of one default auto run: ``profile_auto.txt`` in
    ``out_dir`` (by internal and by cumulative time), the top lines printed."""
    import cProfile
    import io
    import pstats

    sim = Simulation(front, params, "area", spacing=H, topology=Topology(), vanish=VANISH)
    pr = cProfile.Profile(time.thread_time)
    c0 = time.thread_time()
    res = pr.runcall(sim.run, t_end)
    cpu = time.thread_time() - c0
    buf = io.StringIO()
    buf.write(
        f"default auto run, profiled: {cpu:.2f} s thread CPU, {res.n_steps} steps, "
        f"{sim.switcher.n_checks} checks, {len(sim.event_log)} events\n"
    )
    st = pstats.Stats(pr, stream=buf)
    st.sort_stats("tottime").print_stats(30)
    st.sort_stats("cumulative").print_stats(40)
    (Path(out_dir) / "profile_auto.txt").write_text(buf.getvalue())
    print("\n".join(buf.getvalue().splitlines()[:40]))


def _split_one(params, front, model, t_end, times):
    """One run of ``model`` with thread-CPU accumulators wrapped around the run loop's parts
    (removed afterwards)."""
    import collections

    from sharpfront import hybrid, simulation, stepper, topology

    acc = collections.defaultdict(float)
    cnt = collections.Counter()
    flags = collections.Counter()
    saved = []

    def wrap(cls, name, key, classify=None):
        fn = getattr(cls, name)
        saved.append((cls, name, fn))

        def timed(*args, **kwargs):
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                part = classify(args) if classify else key
                acc[part] += time.thread_time() - t0
                cnt[part] += 1

        setattr(cls, name, timed)

    def full_or_partial(args):
        # Topology.check_local(self, front, spacing, curves, U, lim)
        q = np.unique(np.asarray(args[3]))
        return "contact check, full" if q.size == args[1].n_curves else "contact check, partial"

    wrap(stepper.StepperState, "advance", "compiled chunks (advance)")
    timed_adv = stepper.StepperState.advance

    def adv_flag(self, *args, **kwargs):
        out = timed_adv(self, *args, **kwargs)
        flags[stepper.Flag.NAMES[out[1]]] += 1
        return out

    stepper.StepperState.advance = adv_flag
    wrap(topology.Topology, "check_local", None, full_or_partial)
    wrap(simulation.Simulation, "_apply_topology", "surgery (apply)")
    wrap(hybrid.ModelSwitcher, "check", "switcher checks")
    wrap(hybrid.ModelSwitcher, "_product_check", "switcher re-checks (event products)")
    wrap(simulation.Simulation, "observables", "records (observables)")
    try:
        c0 = time.thread_time()
        r = run_model(params, front, model, t_end, times)
        total = time.thread_time() - c0
    finally:
        for cls, name, fn in reversed(saved):
            setattr(cls, name, fn)
    parts = {p: {"cpu_s": acc[p], "calls": cnt[p]} for p in sorted(acc)}
    return {
        "total_cpu_s": total,
        "n_steps": r["n_steps"],
        "chunks": int(sum(flags.values())),
        "chunks_by_flag": dict(flags),
        "mean_markers": r["mean_markers"],
        "parts": parts,
    }


def cost_split(params, front, t_end, times, out_dir):
    """Thread-CPU split of one run per model (auto, polygons, circles) by part of the run
    loop: ``cost_split.json`` in ``out_dir``, printed."""
    rows = {}
    for model in ("auto", "polygons", "circles"):
        row = rows[model] = _split_one(params, front, model, t_end, times)
        print(f"cost split, {model}: {row['total_cpu_s']:.3f} s thread CPU, {row['n_steps']} "
              f"steps, {row['chunks']} chunks {row['chunks_by_flag']}, mean markers "
              f"{row['mean_markers']:.0f}")  # fmt: skip
        for part, v in row["parts"].items():
            ms = 1e3 * v["cpu_s"] / max(v["calls"], 1)
            print(f"    {part:28s} {v['cpu_s']:.3f} s  {v['calls']:5d} calls  {ms:.3f} ms each")
        print("    (the contact checks include the surgery they trigger)")
    write_json(out_dir, "cost_split", rows)
    return rows


def cluster_steps(res, log):
    """N(t) as a right-continuous step function ``(t, N)`` with every circle vanishing at its
    logged time.

    The run records the cluster count after every chunk that had events; with
    ``vanish="ode"`` a circle that vanishes inside a step is logged at its vanishing time but
    recorded only at the chunk's end (up to one step later). Here each ``"vanish"`` event
    between two records takes one cluster away at its own time; every other change (mergers,
    splits: done between chunks) stays at the record time, and the count at each record time
    is the recorded one.
    """
    t_rec = np.asarray(res.t, float)
    n_rec = np.asarray(res.clusters)
    ev_t = np.asarray(log.time, float)
    is_v = np.array([k == "vanish" for k in log.kind], bool)
    vt = np.sort(ev_t[is_v])
    slot = np.searchsorted(t_rec, vt, side="left")  # record index closing each vanishing
    times, vals = [t_rec[0]], [int(n_rec[0])]
    j = 0
    for i in range(1, t_rec.size):
        n = vals[-1]
        while j < vt.size and slot[j] <= i:
            if slot[j] == i and t_rec[i - 1] < vt[j] < t_rec[i]:
                n -= 1
                times.append(vt[j])
                vals.append(n)
            j += 1
        times.append(t_rec[i])
        vals.append(int(n_rec[i]))
    return np.asarray(times), np.asarray(vals)


def ks_distance(a, b):
    a = np.sort(a)
    b = np.sort(b)
    x = np.concatenate([a, b])
    fa = np.searchsorted(a, x, side="right") / a.size
    fb = np.searchsorted(b, x, side="right") / b.size
    return float(np.max(np.abs(fa - fb)))


def step_l1(ta, na, tb, nb, t_end):
    """Relative L1 distance of two right-continuous step functions on [0, t_end]:
    int |a - b| dt / int b dt."""
    grid = np.unique(np.concatenate([ta, tb, [t_end]]))
    grid = grid[(grid >= 0) & (grid <= t_end)]
    va = na[np.searchsorted(ta, grid[:-1], side="right") - 1]
    vb = nb[np.searchsorted(tb, grid[:-1], side="right") - 1]
    w = np.diff(grid)
    return float(np.sum(np.abs(va - vb) * w) / np.sum(vb * w))


def compare(ref, run, params, n_floor, t_end):
    ok = ref["N"] >= n_floor
    t_ok = float(ref["t"][ok][-1])
    dN = np.abs(run["N"][ok] / ref["N"][ok] - 1)
    dR = np.abs(run["R_mean"][ok] / ref["R_mean"][ok] - 1)
    f_ref = ref["ng"] - params.ng_eq
    f_run = run["ng"] - params.ng_eq
    dg = np.abs(f_run[ok] - f_ref[ok]) / np.abs(f_ref[ok])
    return {
        "t_window": t_ok,
        "err_N": step_l1(run["rec_t"], run["rec_N"], ref["rec_t"], ref["rec_N"], t_ok),
        "err_N_max_grid": float(dN.max()),
        "err_R": float(dR.mean()),
        "err_R_max_grid": float(dR.max()),
        "err_ng_excess": float(dg.mean()),
        "err_ng_excess_max_grid": float(dg.max()),
        "ks_final": ks_distance(ref["final_radii"], run["final_radii"]),
        "speedup": ref["wall_s"] / run["wall_s"],
        "speedup_cpu": ref["cpu_s"] / run["cpu_s"],
    }


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    n_clusters, t_end = (300, 300.0) if quick else (1000, 400.0)
    n_floor = 50 if quick else 100
    params, front = make_scene(n_clusters, seed=7)
    times = np.linspace(0.0, t_end, 41)
    # warm-up: compile/cache every kernel on a tiny scene
    pw, fw = make_scene(12, seed=1)
    for m in ("polygons", "auto"):
        run_model(pw, fw, m, 20.0, np.linspace(0, 20.0, 3))
    ref = run_model(params, front, "polygons", t_end, times)
    print(f"polygons: {ref['wall_s']:.1f} s, N {ref['N'][0]} -> {ref['N'][-1]}, {ref['events']}")
    tols = [0.02, 0.05, 0.1, 0.2, 0.3, 0.5] if not quick else [0.05, 0.2]
    margins = [1.5, 3.0] if not quick else []
    safeties = [0.25, 1.0] if not quick else []
    runs, mruns = {}, {}

    def one(tol, mf, sf=None):
        r = run_model(params, front, "auto", t_end, times, tolerance=tol, margin=mf, safety=sf)
        r["cmp"] = compare(ref, r, params, n_floor, t_end)
        print(
            f"auto tol={tol} margin={mf} safety={sf}: {r['wall_s']:.2f} s wall, "
            f"{r['cpu_s']:.2f} s CPU "
            f"(checks {r['checks']}, {r['check_s']:.2f} s), mean markers {r['mean_markers']:.0f}, "
            f"min circle gap {r['min_circle_gap']:.3f}, f violations {r['n_f_violations']}, "
            f"switches +{r['switch_promote']}/-{r['switch_demote']}, {r['cmp']}"
        )
        return r

    for tol in tols:
        runs[tol] = one(tol, DEFAULT_MARGIN)
    for mf in margins:
        mruns[mf] = one(DEFAULT_TOL, mf)
    mruns[DEFAULT_MARGIN] = runs[DEFAULT_TOL]
    sruns = {sf: one(DEFAULT_TOL, DEFAULT_MARGIN, sf) for sf in safeties}
    sruns[DEFAULT_SAFETY] = runs[DEFAULT_TOL]
    aut = runs[DEFAULT_TOL]
    c = aut["cmp"]
    # the speed claims: polygons and default auto alternating (one reference run scatters by
    # up to 2x on a loaded machine), medians of TIMING_PAIRS pairs
    timing = None if quick else alternate_timing(params, front, t_end, times, TIMING_PAIRS)

    fig, ax = plt.subplots(2, 2, figsize=(10, 8))
    for r, lab, st in ((ref, "polygons", "k-"), (aut, f"auto (tol {DEFAULT_TOL})", "r--")):
        ax[0, 0].plot(r["t"], r["N"], st, label=lab)
        ax[0, 1].plot(r["t"], r["R_mean"], st, label=lab)
        ax[1, 0].plot(r["t"], r["ng"], st, label=lab)
    ax[0, 0].set(xlabel="t", ylabel="N(t)", yscale="log")
    ax[0, 1].set(xlabel="t", ylabel="<R>(t)")
    ax[1, 0].set(xlabel="t", ylabel="n_g(t)")
    bins = np.linspace(0, 2.5, 21)
    for r, lab, st in ((ref, "polygons", "k"), (aut, "auto", "r")):
        x = r["final_radii"] / r["final_radii"].mean()
        ax[1, 1].hist(x, bins=bins, histtype="step", color=st, density=True, label=lab)
    ax[1, 1].set(xlabel="R/<R> at t_end", ylabel="density")
    for a in ax.flat:
        a.legend()
    fig.suptitle(
        f"{n_clusters} clusters, area closure: auto {c['speedup']:.1f}x faster, "
        f"L1 |dN|/N {c['err_N']:.2%}, mean |d<R>|/<R> {c['err_R']:.2%}"
    )
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "comparison"), dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    groups = ((runs, "tolerance", "o-"), (mruns, "margin_factor", "s--"), (sruns, "safety", "^:"))
    for group, lab, mk in groups:
        keys = sorted(group)
        cpu = [group[k]["cmp"]["speedup_cpu"] for k in keys]
        eN = [group[k]["cmp"]["err_N"] + 1e-5 for k in keys]
        eR = [group[k]["cmp"]["err_R"] + 1e-5 for k in keys]
        ax[0].semilogy(cpu, eN, mk, label=f"L1 |dN|/N, {lab} sweep")
        ax[0].semilogy(cpu, eR, mk, alpha=0.5, label=f"mean |d<R>|/<R>, {lab} sweep")
        for k, x, y in zip(keys, cpu, eN):
            ax[0].annotate(f"{k:g}", (x, y), fontsize=7)
        ax[1].plot(keys, cpu, mk, label=f"{lab} (CPU ratio)")
    ax[0].plot([aut["cmp"]["speedup_cpu"]], [aut["cmp"]["err_N"] + 1e-5], "r*", ms=14,
               label="default")  # fmt: skip
    ax[0].set(xlabel="CPU-time ratio polygons/auto", ylabel="error vs polygons (+1e-5)")
    ax[0].legend(fontsize=7)
    ax[1].set(xlabel="tolerance  /  margin_factor", ylabel="CPU-time ratio polygons/auto")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "tolerance_tradeoff"), dpi=110)
    plt.close(fig)

    write_json(
        out_dir,
        "hybrid_vs_polygons",
        {
            "params": {"n_star": N_STAR, "C": C, "eps": EPS, "L": params.L, "phi": PHI},
            "n_clusters": n_clusters,
            "t_end": t_end,
            "n_floor": n_floor,
            "reference": ref,
            "auto": {str(k): v for k, v in runs.items()},
            "auto_margin_sweep": {str(k): v for k, v in mruns.items()},
            "auto_safety_sweep": {str(k): v for k, v in sruns.items()},
            "default": {
                "tolerance": DEFAULT_TOL,
                "margin_factor": DEFAULT_MARGIN,
                "safety": DEFAULT_SAFETY,
            },
            "timing_alternating": timing,
        },
    )
    if __import__("os").environ.get("HYBRID_PROFILE") == "1":
        profile_auto(params, front, t_end, out_dir)
    if __import__("os").environ.get("HYBRID_SPLIT") == "1":
        cost_split(params, front, t_end, times, out_dir)
    figs = [figure_path(out_dir, "comparison"), figure_path(out_dir, "tolerance_tradeoff")]
    det = (
        f"{n_clusters} clusters, t_end {t_end}, grid of 41 times, N >= {n_floor}; "
        f"tolerance {DEFAULT_TOL}, margin {DEFAULT_MARGIN} h; polygons {ref['wall_s']:.1f} s "
        f"wall / {ref['cpu_s']:.1f} s CPU, auto {aut['wall_s']:.1f} s / {aut['cpu_s']:.1f} s; "
        f"vanish={VANISH!r}"
    )
    return [
        Claim.check("auto vs polygons: int |dN| dt / int N dt", c["err_N"], 0.0, 0.01,
                    figures=figs, details=det + f"; max on grid {c['err_N_max_grid']:.3g}"),
        Claim.check("auto vs polygons: mean |d<R>|/<R> on the grid", c["err_R"], 0.0, 0.01,
                    figures=figs, details=det + f"; max on grid {c['err_R_max_grid']:.3g}"),
        Claim.check("auto vs polygons: mean |d(n_g - ng_eq)|/(n_g - ng_eq)", c["err_ng_excess"],
                    0.0, 0.01, figures=figs,
                    details=det + f"; max on grid {c['err_ng_excess_max_grid']:.3g}"),
        Claim.check("auto vs polygons: KS distance of final radii", c["ks_final"], 0.0, 0.1,
                    figures=figs, details=det),
    ] + ([] if quick else [
        # speed is a benchmark, not a test: the quick mode (run by the test suite) reports the
        # ratios in the details only; the full run claims the goal on the medians of
        # the alternating pairs
        Claim.within("wall-time ratio polygons/auto (medians, alternating)",
                     timing["ratio_wall"], 10.0, math.inf, figures=figs,
                     details=det + "; " + timing["details"]),
        Claim.within("CPU-time ratio polygons/auto (medians, alternating)",
                     timing["ratio_cpu"], 10.0, math.inf, figures=figs,
                     details=det + "; " + timing["details"]),
    ]) + [
        Claim.within("smallest circle gap at any check (contact distance 1)",
                     aut["min_circle_gap"], 1.0, math.inf, details=det),
        Claim.check("area conservation (both models)", max(ref["area_dev"], aut["area_dev"]),
                    0.0, 1e-12, details=det),
        Claim.holds("switches in both directions happened", aut["switch_promote"] > 0
                    and aut["switch_demote"] > 0,
                    f"+{aut['switch_promote']} / -{aut['switch_demote']}", "> 0 each",
                    details=det),
    ]  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
