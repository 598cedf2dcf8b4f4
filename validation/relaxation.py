"""Hard shapes at large steps: an ellipse 4:1 and a flower k = 6, a = 0.4 relax to the circle of
the same area (area closure), with the step 100x and 1000x the explicit limit h^2/2.

Both time schemes: BDF2 (default) and backward Euler (``bdf2=False``, the energy-stable BGN
step). Checked: the run finishes (no instability stop), the area is conserved to round-off, the
perimeter decreases monotonically for BE (every recorded value below the previous, up to 1e-12
relative; for BDF2 the largest increase is reported and bounded), the marker spacing ratio max/min stays <= 3 at every record, and the final shape is
the circle of the same area: every marker within 1e-4 (relative) of the mean distance to the
centroid, with the area unchanged (the symmetric-difference distance to the equal-area circle is
reported next to that of the regular polygon with as many markers, which depends on how evenly
the markers are spread). A remesh resamples
the curve, which changes its perimeter by O(h^2) (reported); monotonicity is checked between
remeshes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from _common import Claim, figure_path, script_main, timer, write_json

from sharpfront import Params, Simulation, scenes
from sharpfront.geometry import centroids, perimeters
from sharpfront.trackers import CallbackTracker

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)


def _spacing_ratio(front):
    p = front.curve(0)
    q = np.roll(p, -1, axis=0)
    s = np.hypot(*(q - p).T)
    return float(s.max() / s.min())


def _circle_distance(front):
    """(distance of the polygon to the circle of equal area about its centroid, the same for
    the regular polygon with as many markers and the same area -- the best any polygon can do)."""
    from shapely.geometry import Point, Polygon

    a = front.signed_areas()[0]
    c = centroids(front)[0]
    R = math.sqrt(a / math.pi)
    circ = Point(*c).buffer(R, quad_segs=4096)
    d = Polygon(front.curve(0)).symmetric_difference(circ).area
    m = front.n_markers
    r = math.sqrt(2 * a / (m * math.sin(2 * math.pi / m)))
    th = 2 * math.pi * np.arange(m) / m
    reg = Polygon(np.c_[c[0] + r * np.cos(th), c[1] + r * np.sin(th)])
    d_reg = reg.symmetric_difference(circ).area
    return d / (2 * math.pi * R), d_reg / (2 * math.pi * R)


def relax(shape, factor, h, t_end, bdf2=True, n_rec=200):
    if shape == "ellipse":
        fr = scenes.ellipse(P.L, 20.0, 5.0, spacing=h)
    else:
        fr = scenes.flower(P.L, 12.0, 0.4, 6, spacing=h)
    dt = factor * h * h / 2
    sim = Simulation(fr, P, closure="area", spacing=h, dt=dt, bdf2=bdf2, model="polygons")
    rec = {"t": [], "perimeter": [], "ratio": [], "area": [], "n_remesh": []}

    def cb(m, t):
        f = m.front
        rec["t"].append(t)
        rec["n_remesh"].append(m.n_remesh)
        rec["perimeter"].append(float(perimeters(f)[0]))
        rec["ratio"].append(_spacing_ratio(f))
        rec["area"].append(float(f.signed_areas()[0]))

    # record at every step for the first 50 steps, then on a log grid
    times = np.unique(
        np.r_[np.arange(0, 50) * dt, np.geomspace(50 * dt, t_end, n_rec)].clip(0, t_end)
    )
    with timer() as el:
        res = sim.run(t_end, trackers=[CallbackTracker(cb, times)], snapshot_times=[0.0, t_end])
    P_ = np.array(rec["perimeter"])
    A_ = np.array(rec["area"])
    dP = np.diff(P_) / P_[:-1]
    remeshed = np.diff(rec["n_remesh"]) > 0
    dist, dist_reg = _circle_distance(res.snapshots[t_end])
    fin = res.snapshots[t_end]
    rr = np.hypot(*(fin.curve(0) - centroids(fin)[0]).T)
    R_eq = math.sqrt(fin.signed_areas()[0] / math.pi)
    return {
        "shape": shape,
        "factor": factor,
        "scheme": "BDF2" if bdf2 else "BE",
        "h": h,
        "dt": dt,
        "t_end": t_end,
        "status": res.status,
        "steps": res.n_steps,
        "wall_s": el(),
        "max_ratio": float(np.max(rec["ratio"])),
        "perimeter_increase_max": float(np.max(dP[~remeshed])) if np.any(~remeshed) else -1.0,
        "perimeter_change_at_remesh": float(np.max(np.abs(dP[remeshed])))
        if np.any(remeshed)
        else 0.0,
        "n_remesh": int(sim.n_remesh),
        "area_drift": float(np.max(np.abs(A_ / A_[0] - 1))),
        "final_circle_distance": dist,
        "final_radial_deviation": float(np.max(np.abs(rr / rr.mean() - 1))),
        "final_mean_radius_over_R_eq": float(rr.mean() / R_eq),
        "regular_polygon_distance": dist_reg,
        "final_iso": float(4 * math.pi * A_[-1] / P_[-1] ** 2),
        "rec": rec,
        "fronts": (res.snapshots[0.0], res.snapshots[t_end]),
    }


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    h = 0.5 if quick else 0.25
    cases = [("ellipse", 100, 600.0, True), ("flower", 100, 100.0, True)]
    cases += [("ellipse", 100, 600.0, False), ("flower", 100, 100.0, False)]
    if not quick:
        cases += [("ellipse", 1000, 600.0, True), ("flower", 1000, 100.0, True)]
        cases += [("ellipse", 1000, 600.0, False), ("flower", 1000, 100.0, False)]
    rows = [relax(s, f, h, T, b) for s, f, T, b in cases]
    claims = []
    fig, axs = plt.subplots(1, 3, figsize=(14, 4))
    for r in rows:
        tag = f"{r['shape']}, dt = {r['factor']} h^2/2, {r['scheme']}"
        det = (
            f"h={h}, dt={r['dt']:.3g}, t_end={r['t_end']}, {r['steps']} steps, {r['wall_s']:.1f} s"
        )
        claims += [
            Claim.holds(f"{tag}: run finishes", r["status"] == "finished", r["status"], "finished"),
            Claim.within(f"{tag}: area drift", r["area_drift"], 0.0, 1e-12, details=det),
            Claim.within(
                f"{tag}: perimeter monotone between remeshes (max relative increase)"
                if r["scheme"] == "BE"
                else f"{tag}: perimeter increase between remeshes (BDF2 is not energy-stable)",
                r["perimeter_increase_max"],
                -np.inf,
                1e-12 if r["scheme"] == "BE" else 1e-5,
                details=det + f"; {r['n_remesh']} remeshes, each changing P by at most "
                f"{r['perimeter_change_at_remesh']:.1e} (relative)"
                + (
                    ""
                    if r["scheme"] == "BE"
                    else "; BDF2 decays stiff modes (lambda dt > 1/2) with alternating sign, "
                    "so P can rise by O(amplitude^2) once the shape is nearly round"
                ),
            ),
            Claim.within(f"{tag}: spacing ratio max/min", r["max_ratio"], 1.0, 3.0, details=det),
            Claim.within(
                f"{tag}: final shape round (max |r_j / mean r - 1| of the markers)",
                r["final_radial_deviation"],
                0.0,
                1e-4,
                details=det + "; linear theory leaves < 1e-7 of the slowest mode at t_end; "
                f"symmetric-difference distance to the equal-area circle "
                f"{r['final_circle_distance']:.3e} (regular polygon with as many markers "
                f"{r['regular_polygon_distance']:.3e}); isoperimetric ratio {r['final_iso']:.8f}",
                figures=[figure_path(out_dir, "relaxation")],
            ),
        ]
        rec = r["rec"]
        axs[0].semilogx(np.array(rec["t"])[1:], np.array(rec["perimeter"])[1:], label=tag)
        axs[1].semilogx(np.array(rec["t"])[1:], np.array(rec["ratio"])[1:], label=tag)
    for r in rows[:2]:  # the BDF2 runs at 100 x h^2/2
        for f, ls in zip(r["fronts"], ("-", "--")):
            p = np.vstack([f.curve(0), f.curve(0)[:1]])
            axs[2].plot(p[:, 0], p[:, 1], ls, lw=0.8)
    axs[0].set_ylabel("perimeter")
    axs[1].set_ylabel("max/min segment length")
    axs[1].axhline(3.0, color="k", lw=0.5)
    axs[2].set_aspect("equal")
    axs[2].set_title("initial (solid) and final (dashed)")
    for ax in axs[:2]:
        ax.set_xlabel("t")
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "relaxation"), dpi=120)
    plt.close(fig)
    for r in rows:
        r.pop("fronts")
        print(
            f"{r['shape']:7s} x{r['factor']:<5} {r['scheme']:4s} {r['status']} steps={r['steps']} "
            f"ratio={r['max_ratio']:.3f} dP+={r['perimeter_increase_max']:.2e} "
            f"dA={r['area_drift']:.1e} dr={r['final_radial_deviation']:.1e} "
            f"dist={r['final_circle_distance']:.3e} "
            f"(regular {r['regular_polygon_distance']:.3e}) remesh={r['n_remesh']} "
            f"{r['wall_s']:.1f}s"
        )
    write_json(out_dir, "relaxation", {"params": P.summary(), "rows": rows})
    return claims


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
