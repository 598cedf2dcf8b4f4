"""Front tracker on exact circle solutions: accuracy and convergence orders in spacing and step.

Cases (both closures):

* reservoir: one cluster R0 = 20 in a 100 x 100 box (n* = 0.2, C = 0.3125, eps = 0.3) grows
  towards its stable radius; exact radius from the ODE
  dR/dt = mu (eps - ng_eq - pi R^2/L^2) - 1/R (sharpfront.reference.single_circle);
* area: a cluster R0 = 12 with a concentric hole r0 = 6; exact R^2 = R0^2 - 2t, r^2 = r0^2 - 2t.

Error measure: area of the symmetric difference between each polygon and its exact circle
(shapely, circle as a 2^14-gon: its own error ~1e-9 relative), summed over the curves and divided
by the exact total perimeter -- a mean normal distance, insensitive to tangential marker motion.
Orders are least-squares slopes of log(error) against log(h) or log(dt).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, timer, write_json

from sharpfront import Params, Simulation, reference, scenes

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)
C0 = (50.0, 50.0)


def sym_diff_distance(front, radii, center=C0):
    """Sum over curves of area(polygon XOR exact circle) / total exact perimeter."""
    from shapely.geometry import Point, Polygon

    tot = 0.0
    for c in range(front.n_curves):
        poly = Polygon(front.curve(c))
        circ = Point(*center).buffer(radii[c], quad_segs=4096)
        tot += poly.symmetric_difference(circ).area
    return tot / (2 * math.pi * float(np.sum(radii)))


def poly_distance(fa, fb, perimeter):
    """Sum over curves of area(polygon_a XOR polygon_b) / perimeter."""
    from shapely.geometry import Polygon

    tot = 0.0
    for c in range(fa.n_curves):
        tot += Polygon(fa.curve(c)).symmetric_difference(Polygon(fb.curve(c))).area
    return tot / perimeter


def run_case(closure, h, dt, t_end):
    if closure == "reservoir":
        fr = scenes.circle(P.L, 20.0, center=C0, spacing=h)
    else:
        fr = scenes.cluster_with_hole(P.L, 12.0, 6.0, center=C0, spacing=h)
    sim = Simulation(fr, P, closure=closure, spacing=h, dt=dt, model="polygons")
    with timer() as el:
        res = sim.run(t_end, snapshot_times=[t_end])
    front = res.snapshots[t_end]
    # exact circles from the exact initial radii (includes the O(h^2) initial sampling error)
    # and the ODE started from the polygons' own equivalent radii (the scheme's error alone)
    Req0 = np.sqrt(np.abs(fr.signed_areas()) / math.pi)
    if closure == "reservoir":
        radii = np.atleast_1d(
            reference.single_circle(P, 20.0, t_end, closure="reservoir").radii(t_end)
        ).astype(float)
        R_own = float(
            np.atleast_1d(
                reference.single_circle(P, float(Req0[0]), t_end, closure="reservoir").radii(t_end)
            )[0]
        )
    else:
        radii = np.sqrt(np.array([144.0, 36.0]) - 2 * t_end)
        R_own = math.sqrt(Req0[0] ** 2 - 2 * t_end)
    err = sym_diff_distance(front, radii)
    Req = math.sqrt(abs(front.signed_areas()[0]) / math.pi)
    return {
        "closure": closure,
        "h": h,
        "dt": dt if dt is not None else float("nan"),
        "t_end": t_end,
        "err_symdiff": err,
        "err_R_rel": abs(Req / R_own - 1),
        "steps": res.n_steps,
        "markers": sim.front.n_markers,
        "wall_s": el(),
        "perimeter": 2 * math.pi * float(np.sum(radii)),
        "conservation": float(
            np.max(np.abs(res.area / P.box_area + res.ng - P.eps))
            if closure == "reservoir"
            else np.max(np.abs(res.area / res.area[0] - 1))
        ),
    }, front


def order(xs, es):
    xs, es = np.log(np.asarray(xs)), np.log(np.asarray(es))
    return float(np.polyfit(xs, es, 1)[0])


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    T = {"reservoir": 100.0, "area": 10.0}
    hs = [0.8, 0.4, 0.2] if quick else [0.8, 0.4, 0.2, 0.1]
    dt_small = {"reservoir": 0.02, "area": 0.005}
    dts = {
        "reservoir": [8.0, 4.0, 2.0, 1.0] if quick else [8.0, 4.0, 2.0, 1.0, 0.5],
        "area": [0.4, 0.2, 0.1, 0.05] if quick else [0.4, 0.2, 0.1, 0.05, 0.025],
    }
    h_dt = 0.2 if quick else 0.1
    rows = []
    claims = []
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for closure in ("reservoir", "area"):
        sp = [run_case(closure, h, dt_small[closure], T[closure])[0] for h in hs]
        # time convergence at fixed h against a run with a 4x smaller step than the smallest
        ref_row, ref_front = run_case(closure, h_dt, dts[closure][-1] / 4, T[closure])
        tm = []
        for dt in dts[closure]:
            r, fr_dt = run_case(closure, h_dt, dt, T[closure])
            r["err_time"] = poly_distance(fr_dt, ref_front, r["perimeter"])
            tm.append(r)
        rows += [dict(r, sweep="spacing") for r in sp] + [dict(r, sweep="dt") for r in tm]
        rows.append(dict(ref_row, sweep="dt_reference"))
        p_h = order(hs, [r["err_symdiff"] for r in sp])
        p_t = order(dts[closure][1:], [r["err_time"] for r in tm[1:]])
        axs[0].loglog(hs, [r["err_symdiff"] for r in sp], "o-", label=f"{closure} (p={p_h:.2f})")
        axs[1].loglog(
            dts[closure], [r["err_time"] for r in tm], "s-", label=f"{closure} (p={p_t:.2f})"
        )
        claims.append(
            Claim.within(
                f"spatial order, {closure} closure (symmetric difference)",
                p_h,
                1.8,
                2.6,
                figures=[figure_path(out_dir, "convergence")],
                details=f"h = {hs}, dt = {dt_small[closure]}, t = {T[closure]}; target 2nd order",
            )
        )
        claims.append(
            Claim.within(
                f"time order, {closure} closure (symmetric difference to a dt/4 run)",
                p_t,
                1.7,
                2.6,
                figures=[figure_path(out_dir, "convergence")],
                details=f"dt = {dts[closure][1:]} (fit; largest dt {dts[closure][0]} shown, not "
                f"fitted), h = {h_dt}; BDF2 after a dt/8 backward-Euler start-up",
            )
        )
        claims.append(
            Claim.within(
                f"conservation, {closure} closure (max relative drift)",
                max(r["conservation"] for r in sp + tm),
                0.0,
                1e-12,
                details="A/L^2 + n_g - eps (reservoir) or A/A0 - 1 (area) over all runs",
            )
        )
    # R(t) at the default step rule, spacing 0.5 and 1 (scenes' default)
    for h in (0.5, 1.0):
        for closure in ("reservoir", "area"):
            r = run_case(closure, h, None, T[closure])[0]
            rows.append(dict(r, sweep="default"))
            claims.append(
                Claim.within(
                    f"R(t_end) relative error, {closure}, spacing {h}, default dt",
                    r["err_R_rel"],
                    0.0,
                    1e-4,
                    details=f"equivalent radius of the (outer) curve at t = {T[closure]} against "
                    f"the ODE from the polygon's own initial area; {r['steps']} steps, "
                    f"{r['wall_s']:.2f} s",
                )
            )
    for ax, xl in zip(axs, ("marker spacing h", "time step dt")):
        ax.set_xlabel(xl)
        ax.set_ylabel("symmetric-difference area / perimeter")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    axs[1].set_title("time error (vs dt/4 run, same h)")
    axs[0].set_title("error vs exact circles")
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "convergence"), dpi=120)
    plt.close(fig)
    write_json(out_dir, "front_circle", {"params": P.summary(), "rows": rows})
    for r in rows:
        print(
            f"{r['sweep']:8s} {r['closure']:9s} h={r['h']:<5} dt={r['dt']:<6} "
            f"err={r['err_symdiff']:.3e} err_t={r.get('err_time', float('nan')):.2e} errR={r['err_R_rel']:.2e} steps={r['steps']} "
            f"{r['wall_s']:.2f}s"
        )
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
