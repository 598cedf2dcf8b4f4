r"""Work-precision of the front tracker on its exact cases: error against wall time, sweeping
the marker spacing h and the time step dt, with convergence orders and the defaults marked.

Cases (n* = 0.2, C = 0.3125; each with its natural error):

* ``circle_reservoir``: one cluster R0 = 20, L = 100, eps = 0.3, grows towards its stable radius
  (reservoir closure); error at t = 100: area of the symmetric difference with the exact circle
  of the ODE (:func:`sharpfront.reference.single_circle`) divided by the exact perimeter (a mean
  normal distance, insensitive to tangential marker motion);
* ``hole_area``: a cluster R0 = 12 with a concentric hole r0 = 6, area closure, exact
  :math:`R^2 = R_0^2 - 2t`, :math:`r^2 = r_0^2 - 2t`; the same distance at t = 10;
* ``two_circles``: R = 14 and 8 (gap 10, L = 60), area closure; relative error of the vanishing
  time of the smaller one against the ODE (:func:`sharpfront.reference.two_circles`); the loop
  is handed to the exact circle law below 1.5 h (``small_loops="demote"``);
* ``fourier_mode``: circle R = 20 with mode k = 4 of amplitude 0.02 (area closure): relative
  error of the decay rate (least-squares slope of log amplitude over a decay by e^2) against the
  linear theory (k^2 - 1)/R^2 (R the measured mean radius);
* ``hole_escape``: off-centre hole (reservoir closure, L = 200, eps = 0.1, R0 = 70, hole offset
  20, r0 = 1.3 x the critical radius), topology hook with a fixed contact distance 1: relative
  error of the escape time against the ODE time at which the rim-to-rim gap reaches 1
  (:func:`sharpfront.reference.hole_in_cluster`).

Per case a grid of h and dt (``None`` = the default step rule) is run; every run is timed (wall
and thread CPU, the Simulation construction included). Orders: *spatial* = slope of log(error)
against log(h) at the smallest fixed dt; *time* = slope of log|Q(h_min, dt) - Q(h_min, dt_min)|
against log(dt) (Q the case's signed scalar: equivalent radius, vanishing time, rate, escape
time), so that the spatial floor does not enter. The scenes' default spacing h = 1 with the
default step rule is marked on each curve. A separate time-order study
(:func:`time_order_study`, JSON key ``time_order_study``) gives local orders from successive
differences at each spacing, for fixed dt = 2 ... 2/128.

Usage: ``python validation/workprecision_tracker.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import bench_main, figure_path  # noqa: E402

from sharpfront import Params, Simulation, reference, scenes  # noqa: E402

DEFAULT_H = 1.0  # the scenes' default marker spacing
#: Interval of the run loop of the event cases. Events are found between chunks at the hook's
#: displacement budget, and also at every chunk end, so the chunks must not be commensurate with
#: the reference time (a chunk ending at exactly t_ref would "detect" the event at t_ref).
CHUNK = 7.0
#: Each setting is run this many times when a run takes < 0.5 s; the best wall time is kept.
REPEATS = 3


def _sym_diff(front, radii, centers):
    """Sum over curves of area(polygon XOR exact circle) / total exact perimeter."""
    from shapely.geometry import Point, Polygon

    tot = 0.0
    for c in range(front.n_curves):
        circ = Point(*centers[c]).buffer(radii[c], quad_segs=4096)
        tot += Polygon(front.curve(c)).symmetric_difference(circ).area
    return tot / (2 * math.pi * float(np.sum(radii)))


def _timed(build):
    """Run ``build()`` (construct and run); returns its result and the best (wall, CPU) seconds
    over up to :data:`REPEATS` runs (repeated only while a run takes < 0.5 s)."""
    bw = bc = math.inf
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter(), time.thread_time()
        out = build()
        w, c = time.perf_counter() - t0, time.thread_time() - c0
        bw, bc = min(bw, w), min(bc, c)
        if w > 0.5:
            break
    return out, bw, bc


# ------------------------------------------------------------------------------------ cases
def case_circle_reservoir(h, dt):
    P = Params(0.2, 0.3125, 0.3, 100.0)
    t_end, R0, c0 = 100.0, 20.0, (50.0, 50.0)

    def go():
        fr = scenes.circle(P.L, R0, center=c0, spacing=h)
        sim = Simulation(fr, P, closure="reservoir", spacing=h, dt=dt, model="polygons")
        res = sim.run(t_end, snapshot_times=[t_end])
        return sim, res

    (sim, res), wall, cpu = _timed(go)
    R_ex = float(np.atleast_1d(reference.single_circle(P, R0, t_end, "reservoir").radii(t_end))[0])
    fr = res.snapshots[t_end]
    R_eq = math.sqrt(abs(float(fr.signed_areas()[0])) / math.pi)
    return {"error": _sym_diff(fr, [R_ex], [c0]), "Q": R_eq, "Q_exact": R_ex, "wall_s": wall,
            "cpu_s": cpu, "steps": sim.step_count, "markers": fr.n_markers,
            "status": res.status}  # fmt: skip


def case_hole_area(h, dt):
    P = Params(0.2, 0.3125, 0.3, 100.0)
    t_end, c0 = 10.0, (50.0, 50.0)

    def go():
        fr = scenes.cluster_with_hole(P.L, 12.0, 6.0, center=c0, spacing=h)
        sim = Simulation(fr, P, closure="area", spacing=h, dt=dt, model="polygons")
        res = sim.run(t_end, snapshot_times=[t_end])
        return sim, res

    (sim, res), wall, cpu = _timed(go)
    radii = np.sqrt(np.array([144.0, 36.0]) - 2 * t_end)
    fr = res.snapshots[t_end]
    r_eq = math.sqrt(abs(float(fr.signed_areas()[1])) / math.pi)
    return {"error": _sym_diff(fr, radii, [c0, c0]), "Q": r_eq, "Q_exact": float(radii[1]),
            "wall_s": wall, "cpu_s": cpu, "steps": sim.step_count, "markers": fr.n_markers,
            "status": res.status}  # fmt: skip


def case_two_circles(h, dt):
    P = Params(0.2, 0.3125, 0.3, 60.0)
    R1, R2 = 14.0, 8.0
    t_ref = float(np.min(reference.two_circles(P, R1, R2, 500.0, closure="area").vanish_times))

    def go():
        fr = scenes.two_circles(P.L, R1, R2, 10.0, spacing=h)
        small = int(fr.ids[1])
        sim = Simulation(
            fr, P, closure="area", spacing=h, dt=dt, small_loops="demote", model="polygons"
        )
        t, tv = 0.0, math.nan
        while t < 2 * t_ref and not math.isfinite(tv):
            t += CHUNK
            res = sim.run(t)
            for tm, kind, parents, *_ in sim.event_log.rows():
                if kind == "vanish" and small in parents:
                    tv = float(tm)
            if res.status != "finished":
                break
        return sim, res, tv

    (sim, res, tv), wall, cpu = _timed(go)
    return {"error": abs(tv / t_ref - 1.0), "Q": tv, "Q_exact": t_ref, "wall_s": wall,
            "cpu_s": cpu, "steps": sim.step_count, "markers": int(2 * math.pi * (R1 + R2) / h),
            "status": res.status}  # fmt: skip


def case_fourier_mode(h, dt):
    P = Params(0.2, 0.3125, 0.3, 100.0)
    k, R = 4, 20.0
    lam0 = (k * k - 1) / R**2
    t_end = 2.0 / lam0
    ts = np.linspace(0.0, t_end, 21)

    def go():
        fr = scenes.circle_mode(P.L, R, k, 1e-3 * R, center=(50.0, 50.0), spacing=h)
        sim = Simulation(fr, P, closure="area", spacing=h, dt=dt, model="polygons")
        res = sim.run(t_end, snapshot_times=ts)
        return sim, res

    (sim, res), wall, cpu = _timed(go)
    c0, amp = [], []
    for t in ts:
        p = res.snapshots[t].curve(0)
        d = p - p.mean(axis=0)
        th = np.arctan2(d[:, 1], d[:, 0])
        A = np.c_[np.ones_like(th), np.cos(k * th), np.sin(k * th)]
        coef = np.linalg.lstsq(A, np.hypot(d[:, 0], d[:, 1]), rcond=None)[0]
        c0.append(coef[0])
        amp.append(math.hypot(coef[1], coef[2]))
    rate = float(-np.polyfit(ts, np.log(amp), 1)[0])
    theory = reference.circle_mode_rate(k, float(np.mean(c0)), closure="area")
    return {"error": abs(rate / theory - 1.0), "Q": rate, "Q_exact": theory, "wall_s": wall,
            "cpu_s": cpu, "steps": sim.step_count, "markers": sim.front.n_markers,
            "status": res.status}  # fmt: skip


_HOLE = {"n_star": 0.2, "C": 0.3125, "eps": 0.1, "L": 200.0, "R0": 70.0, "d": 20.0, "contact": 1.0}


def _hole_r0(P):
    """1.3 x the ODE critical hole radius (fate boundary) at the contact gap, by bisection."""
    H = _HOLE
    lo, hi = 1.0, 0.95 * (H["R0"] - H["d"] - H["contact"])

    def fate(r0):
        s = reference.hole_in_cluster(P, H["R0"], r0, 5000.0, offset=H["d"] + H["contact"])
        return s.fate

    while hi - lo > 1e-6 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fate(mid) == "shrinks" else (lo, mid)
    return 1.3 * 0.5 * (lo + hi)


def case_hole_escape(h, dt, check_fraction=0.25):
    from sharpfront.topology import Topology

    H = _HOLE
    P = Params(H["n_star"], H["C"], H["eps"], H["L"])
    r0 = _hole_r0(P)
    ode = reference.hole_in_cluster(P, H["R0"], r0, 5000.0, offset=H["d"] + H["contact"])
    t_ref = float(ode.t_event)

    def go():
        fr = scenes.cluster_with_hole(P.L, H["R0"], r0, offset=(H["d"], 0.0), spacing=h)
        hole = int(fr.ids[1])
        topo = Topology(contact_distance=H["contact"], check_fraction=check_fraction)
        sim = Simulation(
            fr, P, closure="reservoir", spacing=h, dt=dt, topology=topo, model="polygons"
        )
        t, te = 0.0, math.nan
        while t < 2 * t_ref and not math.isfinite(te):
            t += CHUNK
            res = sim.run(t)
            for tm, kind, parents, *_ in sim.event_log.rows():
                if hole in parents and kind in ("hole_escape", "merge", "merge_hole"):
                    te = float(tm)
                    break
            if res.status != "finished":
                break
        return sim, res, te

    (sim, res, te), wall, cpu = _timed(go)
    return {"error": abs(te / t_ref - 1.0), "Q": te, "Q_exact": t_ref, "wall_s": wall,
            "cpu_s": cpu, "steps": sim.step_count,
            "markers": int(2 * math.pi * (H["R0"] + r0) / h), "status": res.status,
            "r0": r0, "ode_fate": ode.fate, "check_fraction": check_fraction}  # fmt: skip


#: name -> (function, h values (full), fixed dt values (full), quick h, quick dt, error label)
CASES = {
    "circle_reservoir": (case_circle_reservoir, [2.0, 1.0, 0.5, 0.25, 0.125],
                         [8.0, 4.0, 2.0, 1.0, 0.5, 0.25], [2.0, 1.0, 0.5], [8.0, 2.0, 0.5],
                         "sym. diff. area / perimeter at t = 100"),
    "hole_area": (case_hole_area, [1.0, 0.5, 0.25, 0.125, 0.0625],
                  [0.8, 0.4, 0.2, 0.1, 0.05, 0.025], [1.0, 0.5, 0.25], [0.8, 0.2, 0.05],
                  "sym. diff. area / perimeter at t = 10"),
    "two_circles": (case_two_circles, [1.0, 0.5, 0.25, 0.125], [1.0, 0.5, 0.25, 0.125, 0.0625],
                    [1.0, 0.5, 0.25], [1.0, 0.25, 0.0625], "|t_v / t_v,ODE - 1|"),
    "fourier_mode": (case_fourier_mode, [1.0, 0.5, 0.25, 0.125],
                     [8.0, 4.0, 2.0, 1.0, 0.5, 0.25], [1.0, 0.5, 0.25], [8.0, 2.0, 0.5],
                     "|rate / linear theory - 1| (k = 4)"),
    "hole_escape": (case_hole_escape, [1.0, 0.5, 0.25], [4.0, 2.0, 1.0, 0.5],
                    [1.0, 0.5], [4.0, 1.0], "|t_escape / t_ODE - 1|"),
}  # fmt: skip


def _safe(fn, *args, **kw):
    """``fn(*args, **kw)``; an exception becomes a row with NaN error and the message (a crash
    of one setting is a finding to report, not a reason to lose the sweep)."""
    try:
        return fn(*args, **kw)
    except Exception as exc:  # noqa: BLE001
        return {"error": math.nan, "Q": math.nan, "Q_exact": math.nan, "wall_s": math.nan,
                "cpu_s": math.nan, "steps": 0, "markers": 0,
                "status": f"exception: {type(exc).__name__}: {exc}"}  # fmt: skip


def _slope(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def figure(rows, summary, load0, out_dir) -> None:
    """Error against wall time per case (one line per step setting); defaults starred."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13.5, 8.0))
    axes = axes.ravel()
    axes[-1].axis("off")
    for ax, (name, (*_, lab)) in zip(axes, CASES.items()):
        rr = [r for r in rows if r["case"] == name]
        cfs = sorted(
            (r for r in rr if str(r["dt"]).startswith("rule, ")), key=lambda r: r["wall_s"]
        )
        if cfs:
            ax.loglog([r["wall_s"] for r in cfs], [r["error"] for r in cfs], "^:", color="C6",
                      label=f"step rule, h={cfs[0]['h']:g}, check_fraction")  # fmt: skip
            for r in cfs:
                ax.annotate(f"{r['check_fraction']:g}", (r["wall_s"], r["error"]), fontsize=6,
                            xytext=(3, -8), textcoords="offset points")  # fmt: skip
        rr = [r for r in rr if not str(r["dt"]).startswith("rule, ")]
        for j, dt in enumerate(
            sorted(
                {str(r["dt"]) for r in rr},
                key=lambda s: (s != "default", -float(s) if s != "default" else 0.0),
            )
        ):
            pts = sorted((r for r in rr if str(r["dt"]) == dt), key=lambda r: -r["h"])
            ax.loglog([r["wall_s"] for r in pts], [r["error"] for r in pts],
                      "o-" if dt == "default" else "s--", color=f"C{j}",
                      label="step rule" if dt == "default" else f"dt = {dt}")  # fmt: skip
            if dt == "default":
                for r in pts:
                    ax.annotate(f"h={r['h']:g}", (r["wall_s"], r["error"]), fontsize=6,
                                xytext=(3, 3), textcoords="offset points")  # fmt: skip
        d = [r for r in rr if r["h"] == DEFAULT_H and r["dt"] == "default"]
        if d:
            ax.loglog([d[0]["wall_s"]], [d[0]["error"]], "k*", ms=14, label="defaults", zorder=5)
        s = summary[name]
        ax.set_title(f"{name}\norders: h {s['spatial_order']:.2f}, dt {s['time_order']:.2f}",
                     fontsize=9)  # fmt: skip
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(lab, fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"front tracker work-precision (load average {load0[0]:.1f} on "
                 f"{os.cpu_count()} cores)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "workprecision_tracker"), dpi=90)
    plt.close(fig)


#: Time-order study: cases, spacings, and the fixed steps dt = 2 / 2^i, i = 0 .. n - 1.
ORDER_CASES = ("two_circles", "fourier_mode")
ORDER_HS = (1.0, 0.5, 0.25, 0.125)
ORDER_NDT = 8


def time_order_study(hs=ORDER_HS, ndt=ORDER_NDT) -> dict:
    r"""Local time orders from successive differences, at each spacing separately.

    For the fixed steps :math:`\Delta t_i = 2/2^i` the local order between the steps
    :math:`\Delta t_i` and :math:`\Delta t_{i+1}` is
    :math:`\log_2 |(Q_i - Q_{i+1}) / (Q_{i+1} - Q_{i+2})|`; it needs no reference run and no
    exact solution, so neither the spatial error nor the choice of the finest step enters.

    Returns
    -------
    dict
        ``{"<case> h=<h>": {"dt": [...], "Q": [...], "local_orders": [...]}}``; the orders
        are listed at the middle step of each triple.
    """
    out = {}
    for name in ORDER_CASES:
        fn = CASES[name][0]
        for h in hs:
            dts = [2.0 / 2**i for i in range(ndt)]
            qs = [fn(h, dt)["Q"] for dt in dts]
            d = np.diff(qs)
            orders = [
                float(math.log2(abs(d[i] / d[i + 1]))) if d[i + 1] != 0 else math.nan
                for i in range(len(d) - 1)
            ]
            out[f"{name} h={h:g}"] = {"dt": dts, "Q": qs, "local_orders": orders}
            print(f"time order {name:13s} h = {h:5.3f}: "
                  + " ".join(f"dt {dt:g}: {o:.2f}" for dt, o in zip(dts[1:], orders)),
                  flush=True)  # fmt: skip
    return out


def bench(quick: bool, out_dir: Path) -> dict:
    load0 = os.getloadavg()
    rows, summary = [], {}
    for name, (fn, hs, dts, hq, dq, _lab) in CASES.items():
        hs, dts = (hq, dq) if quick else (hs, dts)
        fn(hs[0], None)  # warm-up: numba cache load outside the timings
        for h in hs:
            for dt in [None] + dts:
                r = _safe(fn, h, dt)
                rows.append({"case": name, "h": h, "dt": "default" if dt is None else dt, **r})
                print(f"{name:17s} h = {h:6.3f} dt = {str(dt):8s}: error {r['error']:.3e}, "
                      f"{r['wall_s']:.3f} s wall, {r['cpu_s']:.3f} s CPU, {r['steps']} steps "
                      f"({r['status']})", flush=True)  # fmt: skip
        if name == "hole_escape":
            # the escape is seen at a proximity check; checks come every check_fraction * d of
            # marker displacement, which bounds the time resolution whatever h and dt are
            for cf in [0.1, 0.04] if quick else [0.1, 0.04, 0.016]:
                r = _safe(fn, hs[-1], None, check_fraction=cf)
                rows.append({"case": name, "h": hs[-1], "dt": f"rule, check {cf:g}", **r})
                print(f"{name:17s} h = {hs[-1]:6.3f} check_fraction {cf:g}: error "
                      f"{r['error']:.3e}, {r['wall_s']:.3f} s wall", flush=True)  # fmt: skip
        rr = [r for r in rows if r["case"] == name and not str(r["dt"]).startswith("rule, ")]
        dmin = min(dts)
        hmin = min(hs)
        sp = [r for r in rr if r["dt"] == dmin]
        o_h = _slope([r["h"] for r in sp], [r["error"] for r in sp])
        sd = [r for r in rr if r["dt"] == "default"]
        o_hd = _slope([r["h"] for r in sd], [r["error"] for r in sd])
        q_ref = next(r["Q"] for r in rr if r["h"] == hmin and r["dt"] == dmin)
        tm = [r for r in rr if r["h"] == hmin and r["dt"] not in ("default", dmin)]
        o_t = _slope([r["dt"] for r in tm], [abs(r["Q"] - q_ref) for r in tm])
        dflt = [r for r in rr if r["h"] == DEFAULT_H and r["dt"] == "default"]
        dflt = dflt[0] if dflt else None
        best = min((r for r in rr if np.isfinite(r["error"])), key=lambda r: r["error"])
        failed = [f"h={r['h']:g} dt={r['dt']}: {r['status']}" for r in rows
                  if r["case"] == name and r["status"] != "finished"]  # fmt: skip
        summary[name] = {
            "spatial_order": o_h,
            "spatial_order_step_rule": o_hd,
            "time_order": o_t,
            "default_error": dflt["error"] if dflt else math.nan,
            "default_wall_s": dflt["wall_s"] if dflt else math.nan,
            "default_cpu_s": dflt["cpu_s"] if dflt else math.nan,
            "best_error": best["error"],
            "best_wall_s": best["wall_s"],
            "best_setting": {"h": best["h"], "dt": best["dt"]},
            "failed_runs": failed,
            "default_errors_vs_h": {str(r["h"]): r["error"] for r in rr if r["dt"] == "default"},
        }
        print(f"{name}: spatial order {o_h:.2f} (dt = {dmin}; {o_hd:.2f} with the step rule), "
              f"time order {o_t:.2f} "
              f"(h = {hmin}); default (h = 1, step rule): error "
              f"{summary[name]['default_error']:.2e} in {summary[name]['default_wall_s']:.2f} s",
              flush=True)  # fmt: skip

    orders = time_order_study(ORDER_HS[:2], 6) if quick else time_order_study()
    figure(rows, summary, load0, out_dir)
    return {
        "rows": rows,
        "summary": summary,
        "time_order_study": orders,
        "default_spacing": DEFAULT_H,
        "hole_escape_scene": _HOLE,
        "load_average_start": load0,
        "load_average_end": os.getloadavg(),
        "notes": "wall time includes Simulation construction; CPU = thread CPU time; orders: "
        "spatial at the smallest fixed dt against the exact reference, time at the smallest h "
        "against the run with the smallest dt",
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
