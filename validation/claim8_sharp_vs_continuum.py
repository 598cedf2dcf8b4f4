r"""Sharp interface against continuum on the same scenes, as the interface width shrinks.

The continuum solver has the option ``width_scale = e``: it integrates
:math:`\partial_t n = \nabla^2 n + \phi(n, n_g^{eq} + e (n_g - n_g^{eq}))/e^2`, whose
interface width is proportional to e while the sharp-interface limit
:math:`v_n = \mu(n_g - n_g^{eq}) - K` (same mu) and the conservation law are unchanged
(docs/continuum.md). e = 1 is the paper's model (10-90 % width ~25 at n* = 0.2). The grid
follows the width, dx = 0.78 e, and the step rule follows the reaction stiffness (~1/e^2).

Scenes (reservoir closure, n* = 0.2, C = 0.3125, L = 100), each started from the exact planar
profile around circles:

* a single cluster R0 = 20 at eps = 0.12, below the unstable radius: it shrinks and vanishes;
* two clusters R1 = 18, R2 = 12 (centres 50 apart) at eps = 0.2: ripening, the smaller vanishes.

Measured: the vanishing time t_v (contour area of the cluster extrapolated linearly to 0) in the
continuum for each e; the sharp-interface reference is the exact ODE
(:mod:`sharpfront.reference`) and the polygon front tracker on the same scene. Claims: the
relative difference |t_v(e) - t_v,sharp| / t_v,sharp decreases monotonically as e decreases,
at least linearly (fitted order p >= 0.7 over e <= 0.5; measured orders are about 1.5-2 here),
and is below 10 % at the smallest e; the front tracker agrees with the ODE to 0.5 %.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, write_json

N_STAR, C, L = 0.2, 0.3125, 100.0
SCENES = {
    "single": {"eps": 0.12, "radii": [20.0], "centers": [(50.0, 50.0)]},
    "pair": {"eps": 0.2, "radii": [18.0, 12.0], "centers": [(25.0, 50.0), (75.0, 50.0)]},
}


def sharp_reference(p, scene):
    from sharpfront import reference

    sol = reference.circles(p, scene["radii"], 5000.0, closure="reservoir")
    return float(np.min(sol.vanish_times)), sol


def tracker_vanish(p, scene, spacing=0.4):
    from sharpfront import Simulation
    from sharpfront.scenes import circles

    front = circles(L, np.asarray(scene["centers"]), np.asarray(scene["radii"]), spacing=spacing)
    sim = Simulation(
        front, p, closure="reservoir", spacing=spacing, small_loops="demote", model="polygons"
    )
    target = int(front.ids[np.argmin(scene["radii"])])
    t = 0.0
    while t < 5000.0:
        t += 10.0
        res = sim.run(t)
        for tm, kind, parents, *_ in sim.event_log.rows():
            if kind == "vanish" and target in parents:
                return tm
        if res.status != "finished":
            return math.nan
    return math.nan


def continuum_vanish(p, scene, e, t_guess):
    """Vanishing time of the smallest cluster in the continuum with width_scale ``e``."""
    from sharpfront.continuum import ContinuumSolver, circle_field
    from sharpfront.contour import front_from_field
    from sharpfront.trackers import CallbackTracker, FixedInterval

    N = int(2 * round(128 / e / 2))
    solver = ContinuumSolver(p, N, width_scale=e)
    fields = [circle_field(p, N, R, center=c, width_scale=e)
              for R, c in zip(scene["radii"], scene["centers"])]  # fmt: skip
    n0 = np.maximum.reduce(fields)
    small = int(np.argmin(scene["radii"]))
    c_small = np.asarray(scene["centers"][small])
    rec_t, rec_a = [], []

    def area_of_small(m, t):
        fr = front_from_field(m.n, L, level=0.5)
        a_small = 0.0
        if fr.n_curves:
            a = fr.signed_areas()
            for k in range(fr.n_curves):
                q = fr.curve(k)
                cen = q.mean(axis=0) % L
                d = np.hypot(*((cen - c_small + L / 2) % L - L / 2))
                if a[k] > 0 and d < 0.5 * min(scene["radii"]) + 5.0:
                    a_small += a[k]
        rec_t.append(t)
        rec_a.append(a_small)

    dt_rec = t_guess / 150.0
    tr = CallbackTracker(area_of_small, FixedInterval(dt_rec))
    t_end = 1.6 * t_guess
    solver.set_state(n0)
    t0 = time.perf_counter()
    while solver.t < t_end - 1e-9:
        solver.run(t_end=min(solver.t + 0.2 * t_guess, t_end), trackers=[tr])
        if len(rec_a) > 3 and rec_a[-1] == 0.0 and rec_a[-2] == 0.0:
            break
    wall = time.perf_counter() - t0
    ta, aa = np.asarray(rec_t), np.asarray(rec_a)
    pos = np.flatnonzero(aa > 0)
    if pos.size < 4 or pos[-1] == aa.size - 1:
        return math.nan, {"N": N, "wall_s": wall, "t": ta, "area": aa}
    k = pos[-4:]  # area is nearly linear in t just before vanishing (dA/dt -> -2 pi)
    slope, icpt = np.polyfit(ta[k], aa[k], 1)
    tv = -icpt / slope
    return float(tv), {"N": N, "wall_s": wall, "t": ta, "area": aa, "dAdt_end": slope}


def run(quick: bool, out_dir: Path) -> list[Claim]:
    from sharpfront import Params

    out_dir = Path(out_dir)
    es = [1.0, 0.5] if quick else [1.0, 0.7, 0.5, 0.35]
    rows = {}
    t0 = time.perf_counter()
    for name, scene in SCENES.items():
        p = Params(N_STAR, C, scene["eps"], L)
        tv_ode, _ = sharp_reference(p, scene)
        tv_tr = tracker_vanish(p, scene)
        conts = []
        for e in es:
            tv, info = continuum_vanish(p, scene, e, tv_ode)
            conts.append({"e": e, "t_v": tv, **info})
            print(f"{name}: e = {e:g}: t_v = {tv:.3f} vs sharp {tv_ode:.3f} "
                  f"({info['wall_s']:.0f} s, N = {info['N']})", flush=True)  # fmt: skip
        rows[name] = {"eps": scene["eps"], "t_v_ode": tv_ode, "t_v_tracker": tv_tr,
                      "continuum": conts}  # fmt: skip
    elapsed = time.perf_counter() - t0

    claims_data = {}
    for name, r in rows.items():
        err = np.array([abs(c["t_v"] / r["t_v_ode"] - 1.0) for c in r["continuum"]])
        ev = np.array([c["e"] for c in r["continuum"]])
        fit = ev <= 0.5 if np.sum(ev <= 0.5) >= 2 else np.ones(ev.size, bool)
        order = (
            float(np.polyfit(np.log(ev[fit]), np.log(err[fit]), 1)[0])
            if np.all(err > 0)
            else math.nan
        )
        mono = bool(np.all(np.diff(err) < 0))
        claims_data[name] = (err, order, mono)
        r["rel_diff"] = err
        r["order"] = order

    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for j, (name, r) in enumerate(rows.items()):
        ax = axes[j]
        for c in r["continuum"]:
            ax.plot(
                c["t"], np.sqrt(np.maximum(c["area"], 0) / np.pi), label=f"continuum e={c['e']:g}"
            )
        _, sol = sharp_reference(Params(N_STAR, C, r["eps"], L), SCENES[name])
        tt = np.linspace(0, r["t_v_ode"], 300)
        small = int(np.argmin(SCENES[name]["radii"]))
        ax.plot(tt, sol.radii(tt)[:, small], "k--", label="sharp interface (ODE)")
        ax.axvline(r["t_v_tracker"], color="gray", lw=0.8, label="front tracker t_v")
        ax.set_xlabel("t")
        ax.set_ylabel("radius of the vanishing cluster")
        ax.set_title(f"{name}: eps = {r['eps']}")
        ax.legend(fontsize=8)
    ax = axes[2]
    for name, (err, order, _) in claims_data.items():
        ax.loglog(
            [c["e"] for c in rows[name]["continuum"]], err, "o-", label=f"{name}, order {order:.2f}"
        )
    ax.set_xlabel("width_scale e")
    ax.set_ylabel(r"$|t_v - t_v^{sharp}| / t_v^{sharp}$")
    ax.legend()
    ax.set_title("continuum -> sharp interface as the width shrinks")
    fig.tight_layout()
    fpath = figure_path(out_dir, "sharp_vs_continuum")
    fig.savefig(fpath, dpi=110)
    plt.close(fig)
    write_json(out_dir, "sharp_vs_continuum", {"n_star": N_STAR, "C": C, "L": L,
                                               "scenes": SCENES, "rows": rows, "runtime_s": elapsed})  # fmt: skip

    figs = [fpath]
    out = []
    for name, (err, order, mono) in claims_data.items():
        r = rows[name]
        det = (f"{name}: continuum e = {es}, dx = 0.78 e, t_v {[round(c['t_v'], 2) for c in r['continuum']]}"
               f" vs ODE {r['t_v_ode']:.3f}; rel. differences {[round(float(x), 4) for x in err]}; "
               f"{elapsed:.0f} s in all")  # fmt: skip
        out += [
            Claim.holds(f"{name}: continuum -> sharp difference shrinks monotonically with e", mono,
                        str([round(float(x), 4) for x in err]), "decreasing", figures=figs,
                        details=det),
            Claim.within(f"{name}: order p of the difference ~ e^p (at least linear)", order, 0.7,
                         math.inf, figures=figs,
                         details=det + "; fitted on the points e <= 0.5 when there are two (e = 1 "
                         "is outside the asymptotic range: width ~25 vs R ~ 20)"),
            Claim.within(f"{name}: relative difference at the smallest e", float(err[-1]), 0.0,
                         0.10, figures=figs, details=det),
            Claim.check(f"{name}: front tracker vanishing time vs ODE", r["t_v_tracker"],
                        r["t_v_ode"], 0.005, rel=True, figures=figs,
                        details="polygon tracker, spacing 0.4, reservoir closure"),
        ]  # fmt: skip
    return out


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
