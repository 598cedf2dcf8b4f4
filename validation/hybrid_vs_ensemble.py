"""Hybrid ("auto") against the circle ensemble with coalescence (issue #10).

Scene: random non-overlapping circular clusters (radii uniform in [3, 9], rims >= 2 apart,
area fraction 0.2 so that mergers are frequent; n* = 0.2, C = 0.3125, eps = 0.3, area closure,
marker spacing 1). Both models start from the same areas and centres (the equal-area radii and
centroids of the initial polygons):

* ``Simulation(model="auto")`` with the topology hook: clusters are circles while round and
  alone, polygons when near a neighbour; two clusters merge when their rims come within the
  topology's contact distance d = 1 (one marker spacing), and the merged cluster stays a
  polygon until it is round again (shape error <= the switcher's tolerance);
* ``CircleEnsemble(coalescence=True, contact_distance=1)``: touching circles are replaced at
  once by one circle of the summed area at the area-weighted centre.

What is measured: N(t), <R>(t), n_g(t) (relative deviations as in hybrid_vs_polygons.py), the
number of mergers, the final size distribution (KS distance), and what the circle rule misses:
for every merger in the hybrid run, the time until its product is round again (demoted), and
the number of non-round (polygon) clusters over time. Before the first merger both models solve
the same equations, so N(t) must agree there (the one claim on the comparison itself).

Full mode also runs the same scene with every cluster a polygon (the reference the hybrid
stands for; 61 s CPU at 10^4) and compares merger counts and N(t).

Full: 10^4 clusters (L ~ 2475) to t = 30. --quick: 1000 clusters to t = 60.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, timer, write_json
from hybrid_vs_polygons import cluster_radii, cluster_steps, ks_distance, step_l1

from sharpfront import Params, Simulation, scenes
from sharpfront.ensemble import CircleEnsemble
from sharpfront.hybrid import ModelSwitcher
from sharpfront.topology import Topology
from sharpfront.trackers import SeriesTracker, TimeList

N_STAR, C, EPS = 0.2, 0.3125, 0.3
PHI = 0.2
R_LO, R_HI = 3.0, 9.0
H = 1.0


def make_scene(n_clusters, seed):
    mean_r2 = (R_HI**3 - R_LO**3) / (3 * (R_HI - R_LO))
    L = math.sqrt(n_clusters * math.pi * mean_r2 / PHI)
    rng = np.random.default_rng(seed)
    radii = rng.uniform(R_LO, R_HI, n_clusters)
    fr = scenes.random_circles(L, area_fraction=PHI, radii=radii, rng=rng, min_gap=2.0, spacing=H)
    return Params(n_star=N_STAR, C=C, eps=EPS, L=L), fr


class _Roundness(SeriesTracker):
    """Also records the number of polygon clusters (non-round or near a neighbour)."""

    def handle(self, model, t):
        super().handle(model, t)
        fr = model.front
        a = fr.signed_areas() if fr.n_curves else np.zeros(0)
        self.data.setdefault("n_polygon_clusters", []).append(int(np.sum(a > 0)))


def repeat_mergers(log, kinds) -> tuple[int, int]:
    """``(mergers, of which involve an earlier merger's product)``: with the circle rule a
    product is round at once; in the hybrid it stays elongated for a while and reaches (or
    misses) different neighbours."""
    products = set()
    n = n2 = 0
    for k in range(len(log)):
        if log.kind[k] in kinds:
            n += 1
            n2 += bool(products.intersection(log.parents[k]))
            products.update(log.children[k])
    return n, n2


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    n_clusters, t_end = (1000, 60.0) if quick else (10_000, 30.0)
    params, front = make_scene(n_clusters, seed=11)
    times = np.linspace(0.0, t_end, 31)
    a0 = front.signed_areas()
    from sharpfront.hybrid import shape_errors

    cen0 = shape_errors(front)["centroid"] % params.L
    r0 = np.sqrt(np.abs(a0) / np.pi)
    # warm-up (compile / load caches)
    pw, fw = make_scene(20, seed=1)
    Simulation(fw, pw, spacing=H, topology=Topology(), model="auto").run(5.0)
    CircleEnsemble(
        np.sqrt(np.abs(fw.signed_areas()) / np.pi), pw, centers=shape_errors(fw)["centroid"] % pw.L,
        coalescence=True, contact_distance=H,
    ).run(t_end=5.0)  # fmt: skip

    # ---- hybrid
    sw = ModelSwitcher()
    sim = Simulation(front, params, "area", spacing=H, topology=Topology(), model="auto",
                     switcher=sw)  # fmt: skip
    A0 = sim.area
    tr = _Roundness(TimeList(times))
    cpu0 = time.process_time()
    with timer() as el:
        res = sim.run(t_end, trackers=[tr])
    hy = {k: np.asarray(v) for k, v in tr.data.items()}
    hy_wall, hy_cpu = el(), time.process_time() - cpu0
    ev = sim.event_log
    hy_area_dev = float(np.max(np.abs(res.area - A0)) / A0)
    print(f"auto: {hy_wall:.1f} s wall ({hy_cpu:.1f} s cpu), status {res.status}, "
          f"N {hy['clusters'][0]} -> {hy['clusters'][-1]}, merges {ev.count('merge')}")  # fmt: skip
    # relaxation after mergers: merge child id -> first later demotion of that id
    merge_t = {}
    relax = []
    for k in range(len(ev)):
        kind = ev.kind[k]
        if kind in ("merge", "merge_hole", "split"):
            for pid in ev.parents[k]:
                merge_t.pop(pid, None)  # merged again (or split) before it was round
        if kind in ("merge", "merge_hole"):
            for c in ev.children[k]:
                merge_t[c] = ev.time[k]
        elif kind == "demote" and ev.info[k].startswith("shape_error"):
            cid = ev.parents[k][0]
            if cid in merge_t:
                relax.append(ev.time[k] - merge_t.pop(cid))
    relax = np.asarray(relax)
    n_unrelaxed = len(merge_t)
    # shape error of the merger products that are still polygons at t_end
    fr_end = sim.front
    se_end = shape_errors(fr_end)
    alive = np.isin(fr_end.ids, list(merge_t)) & (se_end["area"] > 0)
    merged_err = {
        "n": int(alive.sum()),
        "median": float(np.median(se_end["error"][alive])) if alive.any() else math.nan,
        "max": float(np.max(se_end["error"][alive])) if alive.any() else math.nan,
    }

    # ---- all-polygon reference (full mode only: 61 s CPU at 10^4): what the hybrid stands for
    poly = None
    if not quick:
        psim = Simulation(front, params, "area", spacing=H, topology=Topology(), model="polygons")
        cpu0 = time.process_time()
        pres = psim.run(t_end)
        pev = psim.event_log
        poly = {
            "cpu_s": time.process_time() - cpu0,
            "N_end": int(pres.clusters[-1]),
            "merges": repeat_mergers(pev, ("merge", "merge_hole"))[0],
            "repeat_mergers": repeat_mergers(pev, ("merge", "merge_hole"))[1],
            "N_L1_auto_vs_polygons": step_l1(
                *cluster_steps(res, ev), *cluster_steps(pres, pev), float(t_end)
            ),
        }
        print(f"polygons: {poly}")

    # ---- circle ensemble with coalescence
    ens = CircleEnsemble(r0, params, "area", centers=cen0, coalescence=True, contact_distance=H)
    etr = SeriesTracker(TimeList(times))
    cpu0 = time.process_time()
    with timer() as el:
        eres = ens.run(t_end=t_end, trackers=[etr])
    en = {k: np.asarray(v) for k, v in etr.data.items()}
    en_wall, en_cpu = el(), time.process_time() - cpu0
    elog = ens.event_log
    n_coal = elog.count("coalesce")
    print(f"ensemble: {en_wall:.2f} s, N {en['clusters'][0]} -> {en['clusters'][-1]}, "
          f"coalescences {n_coal}")  # fmt: skip
    en_area = en["area"]
    en_area_dev = float(np.max(np.abs(en_area - en_area[0])) / en_area[0])

    # ---- comparison
    t_first_merge = min(ev.times("merge") + elog.times("coalesce") + [t_end])
    grid_hy = cluster_steps(res, ev)  # each circle vanishing at its logged time
    grid_en = (np.asarray(eres.t), np.asarray(eres.n))
    pre = step_l1(grid_en[0], grid_en[1], grid_hy[0], grid_hy[1], t_first_merge)
    full = step_l1(grid_en[0], grid_en[1], grid_hy[0], grid_hy[1], float(sim.t))
    k = min(hy["t"].size, en["t"].size)  # grid points both runs reached
    dR = np.abs(en["mean_radius"][:k] / hy["mean_radius"][:k] - 1)
    fh = hy["ng"][:k] - params.ng_eq
    fe = en["ng"][:k] - params.ng_eq
    dg = np.abs(fe - fh) / np.abs(fh)
    ks = ks_distance(cluster_radii(sim), ens.radii)
    summary = {
        "n_clusters": n_clusters,
        "t_end": t_end,
        "L": params.L,
        "auto_wall_s": hy_wall,
        "auto_cpu_s": hy_cpu,
        "ensemble_wall_s": en_wall,
        "ensemble_cpu_s": en_cpu,
        "auto_status": res.status,
        "merges_auto": ev.count("merge") + ev.count("merge_hole"),
        "coalescences_ensemble": n_coal,
        "t_first_merge": t_first_merge,
        "N_L1_before_first_merge": pre,
        "N_L1_full": full,
        "R_mean_rel_dev_mean": float(dR.mean()),
        "R_mean_rel_dev_max": float(dR.max()),
        "ng_excess_rel_dev_mean": float(dg.mean()),
        "ng_excess_rel_dev_max": float(dg.max()),
        "ks_final": ks,
        "relax_time_median": float(np.median(relax)) if relax.size else math.nan,
        "relax_time_p90": float(np.quantile(relax, 0.9)) if relax.size else math.nan,
        "merged_still_polygon_at_end": n_unrelaxed,
        "merged_products": n_unrelaxed + int(relax.size),
        "merged_shape_error_at_end": merged_err,
        "switches": {"promote": ev.count("promote"), "demote": sw.n_demoted},
        "repeat_mergers_auto": repeat_mergers(ev, ("merge", "merge_hole"))[1],
        "repeat_mergers_ensemble": repeat_mergers(elog, ("coalesce",))[1],
        "auto_area_dev": hy_area_dev,
        "ensemble_area_dev": en_area_dev,
        "polygons_reference": poly,
    }
    print(summary)

    fig, ax = plt.subplots(2, 2, figsize=(10, 8))
    ax[0, 0].plot(hy["t"], hy["clusters"], "r-", label="auto (hybrid)")
    ax[0, 0].plot(en["t"], en["clusters"], "b--", label="circle ensemble + coalescence")
    ax[0, 0].set(xlabel="t", ylabel="N(t)", yscale="log")
    ax[0, 1].plot(hy["t"], hy["mean_radius"], "r-", en["t"], en["mean_radius"], "b--")
    ax[0, 1].set(xlabel="t", ylabel="<R>(t)")
    ax[1, 0].plot(hy["t"], hy["ng"], "r-", en["t"], en["ng"], "b--")
    ax[1, 0].set(xlabel="t", ylabel="n_g(t)")
    ax2 = ax[1, 0].twinx()
    ax2.plot(hy["t"], hy["n_polygon_clusters"], "g:", label="polygon clusters (auto)")
    ax2.set_ylabel("polygon clusters in auto")
    ax2.legend(loc="center right")
    if relax.size:
        ax[1, 1].hist(relax, bins=30, color="r", alpha=0.7)
    ax[1, 1].set(xlabel="time from merger to round again (demotion)", ylabel="mergers")
    ax[0, 0].legend()
    fig.suptitle(
        f"{n_clusters} clusters: mergers auto {summary['merges_auto']} vs ensemble {n_coal}; "
        f"median relaxation {summary['relax_time_median']:.3g}"
    )
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "comparison"), dpi=110)
    plt.close(fig)
    write_json(out_dir, "hybrid_vs_ensemble", {
        "summary": summary, "auto": hy, "ensemble": en, "relax_times": relax,
    })  # fmt: skip
    det = (
        f"{n_clusters} clusters, L {params.L:.0f}, t_end {t_end}; auto {hy_wall:.0f} s, "
        f"ensemble {en_wall:.1f} s; first merger at t = {t_first_merge:.3g}"
    )
    figs = [figure_path(out_dir, "comparison")]
    return [
        Claim.holds("auto run finished", res.status == "finished", res.status, "finished",
                    details=res.message),
        Claim.check("auto: area conservation", hy_area_dev, 0.0, 1e-12, details=det),
        Claim.check("N(t) auto vs ensemble before the first merger (L1)", pre, 0.0, 0.01,
                    figures=figs, details=det),
    ] + ([] if poly is None else [
        Claim.check("N(t) auto vs all-polygons over the run (L1)",
                    poly["N_L1_auto_vs_polygons"], 0.0, 0.01, figures=figs,
                    details=det + f"; mergers auto {summary['merges_auto']}, polygons "
                    f"{poly['merges']}, ensemble {n_coal}"),
    ])  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
