r"""Sharp-interface front tracker against the continuum route, on the same scenes: error
against wall time, wall time at equal error, and each method's error floor.

Scenes (reservoir closure, n* = 0.2, C = 0.3125, L = 100; those of
``validation/claim8_sharp_vs_continuum.py``):

* ``single``: one cluster R0 = 20 at eps = 0.12 (below the unstable radius): it shrinks and
  vanishes;
* ``pair``: clusters R = 18 and 12, centres 50 apart, eps = 0.2: ripening, the smaller vanishes.

The error of every method is the relative error of the vanishing time of the (smaller) cluster
against the sharp-interface ODE (:mod:`sharpfront.reference`, solve_ivp with rtol 1e-12): the
quantity both routes are used for, and one that needs no matching of shapes.

Methods:

* **front tracker** (:class:`sharpfront.Simulation`, default step rule, marker spacing
  h = 2 ... 0.125, loops below 1.5 h handed to the exact circle law);
* **sharpfront continuum** (:class:`sharpfront.continuum.ContinuumSolver`, pseudo-spectral
  IMEX-BDF2, automatic step) with ``width_scale = e``:
  :math:`\partial_t n = \nabla^2 n + \phi(n, n_g^{eq} + e(n_g - n_g^{eq}))/e^2`, whose
  interface width (and the interface's excess mass, ~2.3 e per unit length at n* = 0.2) scales
  with e while the sharp limit (same mu) and the conservation law are unchanged; dx = 0.78 e;
  e = 1 is the paper's model;
* **py-pde** (optional: ``pip install py-pde``, the ``[bench]`` extra), the same rescaled model
  written as a theorist would: a ``PDEBase`` subclass whose ``evolution_rate`` is
  ``laplace(n) + phi/e^2`` with :math:`n_g = \varepsilon - \bar n`, on a periodic
  ``CartesianGrid`` of the same dx, adaptive explicit Runge-Kutta (py-pde's default tolerance
  1e-4, numpy backend). Skipped with a message when py-pde is not installed.

For the continuum runs the vanishing time is measured the same way for both solvers: the area
inside the n = 1/2 contour of the vanishing cluster (:func:`sharpfront.contour.front_from_field`)
is recorded at 150 times and extrapolated linearly to zero from its last four positive values
(dA/dt tends to -2 pi). Every wall time is measured in this one run, side by side, on the same
machine (load recorded). "Equal error": for each continuum run, the wall time the front tracker
needs to reach the same error is interpolated (log-log) on its own error-cost curve; the ratio
is reported.

Usage: ``python validation/workprecision_continuum.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import bench_main, figure_path  # noqa: E402

from sharpfront import Params  # noqa: E402

N_STAR, C, L = 0.2, 0.3125, 100.0
SCENES = {
    "single": {"eps": 0.12, "radii": [20.0], "centers": [(50.0, 50.0)]},
    "pair": {"eps": 0.2, "radii": [18.0, 12.0], "centers": [(25.0, 50.0), (75.0, 50.0)]},
}
CHUNK = 7.0  # run-loop interval of the tracker (not commensurate with the reference times)


def sharp_reference(p, scene) -> float:
    from sharpfront import reference

    return float(np.min(reference.circles(p, scene["radii"], 5000.0, "reservoir").vanish_times))


def tracker_vanish(p, scene, spacing, t_ref):
    """Vanishing time of the smallest cluster with the front tracker, and wall/CPU seconds."""
    from sharpfront import Simulation
    from sharpfront.scenes import circles

    t0, c0 = time.perf_counter(), time.thread_time()
    front = circles(L, np.asarray(scene["centers"]), np.asarray(scene["radii"]), spacing=spacing)
    sim = Simulation(
        front, p, closure="reservoir", spacing=spacing, small_loops="demote", model="polygons"
    )
    target = int(front.ids[int(np.argmin(scene["radii"]))])
    t, tv = 0.0, math.nan
    while t < 2 * t_ref and not math.isfinite(tv):
        t += CHUNK
        res = sim.run(t)
        for tm, kind, parents, *_ in sim.event_log.rows():
            if kind == "vanish" and target in parents:
                tv = float(tm)
        if res.status != "finished":
            break
    return tv, time.perf_counter() - t0, time.thread_time() - c0, sim.step_count


def _small_area_recorder(scene, dx_shift=0.0):
    """A function ``(field, t)`` recording the area of the smallest cluster's n = 1/2 contour."""
    from sharpfront.contour import front_from_field

    small = int(np.argmin(scene["radii"]))
    c_small = np.asarray(scene["centers"][small]) + dx_shift
    rec_t, rec_a = [], []

    def record(n, t):
        fr = front_from_field(n, L, level=0.5)
        a_small = 0.0
        if fr.n_curves:
            a = fr.signed_areas()
            for k in range(fr.n_curves):
                cen = fr.curve(k).mean(axis=0) % L
                d = np.hypot(*((cen - c_small + L / 2) % L - L / 2))
                if a[k] > 0 and d < 0.5 * min(scene["radii"]) + 5.0:
                    a_small += a[k]
        rec_t.append(float(t))
        rec_a.append(a_small)

    return record, rec_t, rec_a


def _extrapolate(rec_t, rec_a) -> float:
    ta, aa = np.asarray(rec_t), np.asarray(rec_a)
    pos = np.flatnonzero(aa > 0)
    if pos.size < 4 or pos[-1] == aa.size - 1:
        return math.nan
    k = pos[-4:]
    slope, icpt = np.polyfit(ta[k], aa[k], 1)
    return float(-icpt / slope)


def _initial_field(p, scene, N, e):
    from sharpfront.continuum import circle_field

    fields = [circle_field(p, N, R, center=c, width_scale=e)
              for R, c in zip(scene["radii"], scene["centers"])]  # fmt: skip
    return np.maximum.reduce(fields)


def continuum_vanish(p, scene, e, t_ref):
    """sharpfront's continuum solver with width_scale ``e`` (dx = 0.78 e)."""
    from sharpfront.continuum import ContinuumSolver
    from sharpfront.trackers import CallbackTracker, FixedInterval

    N = int(2 * round(128 / e / 2))
    t0, c0 = time.perf_counter(), time.thread_time()
    solver = ContinuumSolver(p, N, width_scale=e)
    solver.set_state(_initial_field(p, scene, N, e))
    record, rec_t, rec_a = _small_area_recorder(scene)
    tr = CallbackTracker(lambda m, t: record(m.n, t), FixedInterval(t_ref / 150.0))
    t_end = 1.6 * t_ref
    while solver.t < t_end - 1e-9:
        solver.run(t_end=min(solver.t + 0.2 * t_ref, t_end), trackers=[tr])
        if len(rec_a) > 3 and rec_a[-1] == 0.0 and rec_a[-2] == 0.0:
            break
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return _extrapolate(rec_t, rec_a), wall, cpu, N


def pypde_available() -> bool:
    try:
        import pde  # noqa: F401
    except ImportError:
        return False
    return True


def pypde_vanish(p, scene, e, t_ref):
    """The same rescaled model written with py-pde (explicit adaptive RK, numpy backend)."""
    import pde
    from pde.trackers.base import FinishedSimulation

    N = int(2 * round(128 / e / 2))
    ns, Cc, eps, ngeq = p.n_star, p.C, p.eps, p.ng_eq

    class ConservedGL(pde.PDEBase):
        """dn/dt = laplace(n) + phi(n, ng_eq + e (n_g - ng_eq)) / e^2, n_g = eps - mean(n)."""

        def evolution_rate(self, state, t=0):
            n = state.data
            g = ngeq + e * ((eps - n.mean()) - ngeq)
            phi = np.where(n <= ns, (n - ns) * n, (n - ns) * Cc * g * (1.0 - n)) / (e * e)
            return state.laplace("periodic") + phi

    grid = pde.CartesianGrid([[0.0, L], [0.0, L]], [N, N], periodic=True)
    # sharpfront's grid is at x_i = i dx, py-pde's at cell centres (i + 1/2) dx: shift the
    # contour centre accordingly (the dynamics is translation invariant)
    dxs = 0.5 * L / N
    eq = ConservedGL()
    record, rec_t, rec_a = _small_area_recorder(scene, dx_shift=-dxs)

    def cb(state, t):
        record(state.data, t)
        if len(rec_a) > 3 and rec_a[-1] == 0.0 and rec_a[-2] == 0.0:
            raise FinishedSimulation("vanished")

    t0, c0 = time.perf_counter(), time.thread_time()
    state = pde.ScalarField(grid, _initial_field(p, scene, N, e))
    eq.solve(state, t_range=1.6 * t_ref, dt=1e-3 * e * e, solver="runge-kutta",
             adaptive=True, backend="numpy",
             tracker=[pde.CallbackTracker(cb, interrupts=t_ref / 150.0)])  # fmt: skip
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return _extrapolate(rec_t, rec_a), wall, cpu, N


def _interp_cost(err_curve, cost_curve, target):
    """Cost at which a method's error-cost curve (its lower envelope) reaches ``target``
    (log-log interpolation). When even its cheapest run is more accurate than ``target``, that
    run's cost is returned (an upper bound, so a ratio against it is a lower bound); NaN when
    the method never reaches ``target``."""
    e = np.asarray(err_curve, float)
    c = np.asarray(cost_curve, float)
    ok = np.isfinite(e) & (e > 0) & np.isfinite(c)
    e, c = e[ok], c[ok]
    order = np.argsort(c)
    e, c = e[order], c[order]
    # keep the lower envelope: the cheapest run reaching each error
    env_e, env_c = [], []
    for ei, ci in zip(e, c):
        if not env_e or ei < env_e[-1]:
            env_e.append(ei)
            env_c.append(ci)
    env_e, env_c = np.array(env_e), np.array(env_c)
    if env_e.size == 0:
        return math.nan
    if target >= env_e[0]:
        return float(env_c[0])
    if target < env_e[-1]:
        return math.nan
    return float(np.exp(np.interp(-np.log(target), -np.log(env_e), np.log(env_c))))


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    load0 = os.getloadavg()
    hs = [2.0, 1.0, 0.5] if quick else [2.0, 1.0, 0.5, 0.25, 0.125]
    es = [1.0, 0.5] if quick else [1.0, 0.7, 0.5, 0.35]
    # py-pde's CPU cost grew as ~e^-3.5 (e = 1 -> 0.7); e = 0.5 is left out to keep the full
    # run within a few wall minutes on a loaded machine
    es_pde = [1.0] if quick else [1.0, 0.7]
    have_pde = pypde_available()
    if not have_pde:
        print("py-pde is not installed (pip install py-pde, or the [bench] extra): its runs are "
              "skipped", flush=True)  # fmt: skip
    rows, summary = [], {}
    for name, scene in SCENES.items():
        p = Params(N_STAR, C, scene["eps"], L)
        t_ref = sharp_reference(p, scene)
        tracker_vanish(p, scene, hs[0], t_ref)  # warm-up (numba cache load)
        for h in hs:
            tv, w, c, steps = tracker_vanish(p, scene, h, t_ref)
            rows.append({"scene": name, "method": "front tracker", "setting": f"h={h:g}",
                         "h": h, "t_v": tv, "t_ref": t_ref, "error": abs(tv / t_ref - 1.0),
                         "wall_s": w, "cpu_s": c, "steps": steps})  # fmt: skip
            print(f"{name}: tracker h = {h:g}: t_v {tv:.4f} (ref {t_ref:.4f}), error "
                  f"{rows[-1]['error']:.2e}, {w:.3f} s", flush=True)  # fmt: skip
        for e in es:
            tv, w, c, N = continuum_vanish(p, scene, e, t_ref)
            rows.append({"scene": name, "method": "sharpfront continuum", "setting": f"e={e:g}",
                         "e": e, "N": N, "t_v": tv, "t_ref": t_ref,
                         "error": abs(tv / t_ref - 1.0), "wall_s": w, "cpu_s": c})  # fmt: skip
            print(f"{name}: continuum e = {e:g} (N = {N}): t_v {tv:.3f}, error "
                  f"{rows[-1]['error']:.2e}, {w:.1f} s", flush=True)  # fmt: skip
        if have_pde:
            pypde_vanish(p, scene, 1.0, 0.05 * t_ref)  # warm-up: py-pde's operator compile
            for e in es_pde:
                tv, w, c, N = pypde_vanish(p, scene, e, t_ref)
                rows.append({"scene": name, "method": "py-pde", "setting": f"e={e:g}", "e": e,
                             "N": N, "t_v": tv, "t_ref": t_ref, "error": abs(tv / t_ref - 1.0),
                             "wall_s": w, "cpu_s": c})  # fmt: skip
                print(f"{name}: py-pde e = {e:g} (N = {N}): t_v {tv:.3f}, error "
                      f"{rows[-1]['error']:.2e}, {w:.1f} s", flush=True)  # fmt: skip
        tr = [r for r in rows if r["scene"] == name and r["method"] == "front tracker"]
        ratios = []
        for r in rows:
            if r["scene"] != name or r["method"] == "front tracker":
                continue
            w_tr = _interp_cost([x["error"] for x in tr], [x["wall_s"] for x in tr], r["error"])
            r["tracker_wall_s_at_equal_error"] = w_tr
            r["wall_ratio_at_equal_error"] = r["wall_s"] / w_tr if w_tr > 0 else math.nan
            c_tr = _interp_cost([x["error"] for x in tr], [x["cpu_s"] for x in tr], r["error"])
            r["cpu_ratio_at_equal_error"] = r["cpu_s"] / c_tr if c_tr > 0 else math.nan
            ratios.append({"method": r["method"], "setting": r["setting"], "error": r["error"],
                           "wall_s": r["wall_s"], "tracker_wall_s": w_tr,
                           "ratio": r["wall_ratio_at_equal_error"],
                           "cpu_ratio": r["cpu_ratio_at_equal_error"],
                           "tracker_reaches_it": bool(
                               min(x["error"] for x in tr) <= r["error"])})  # fmt: skip
        floors = {}
        for m in ("front tracker", "sharpfront continuum", "py-pde"):
            mm = [r for r in rows if r["scene"] == name and r["method"] == m
                  and np.isfinite(r["error"])]  # fmt: skip
            if mm:
                b = min(mm, key=lambda r: r["error"])
                floors[m] = {"error": b["error"], "setting": b["setting"], "wall_s": b["wall_s"]}
        summary[name] = {"t_ref": t_ref, "equal_error": ratios, "error_floor": floors}
        for q in ratios:
            print(f"{name}: {q['method']} {q['setting']}: error {q['error']:.2e} in "
                  f"{q['wall_s']:.1f} s; tracker {q['tracker_wall_s']:.4f} s -> ratio "
                  f"{q['ratio']:.0f}x (CPU time: {q['cpu_ratio']:.0f}x)", flush=True)  # fmt: skip

    fig, axes = plt.subplots(1, len(SCENES), figsize=(6 * len(SCENES), 4.5))
    style = {"front tracker": ("o-", "C0"), "sharpfront continuum": ("s-", "C3"),
             "py-pde": ("^--", "C2")}  # fmt: skip
    for ax, name in zip(axes, SCENES):
        for m, (mk, col) in style.items():
            mm = [r for r in rows if r["scene"] == name and r["method"] == m]
            if not mm:
                continue
            ax.loglog([r["wall_s"] for r in mm], [r["error"] for r in mm], mk, color=col, label=m)
            for r in mm:
                ax.annotate(r["setting"], (r["wall_s"], r["error"]), fontsize=7,
                            xytext=(3, 3), textcoords="offset points")  # fmt: skip
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(r"$|t_v / t_v^{ODE} - 1|$")
        ax.set_title(f"{name} (eps = {SCENES[name]['eps']}, t_v = {summary[name]['t_ref']:.1f})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"vanishing time: sharp tracker vs continuum (load average {load0[0]:.1f} on "
                 f"{os.cpu_count()} cores)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "workprecision_continuum"), dpi=90)
    plt.close(fig)
    return {
        "rows": rows,
        "summary": summary,
        "scenes": SCENES,
        "n_star": N_STAR,
        "C": C,
        "L": L,
        "pypde": "installed" if have_pde else "not installed: skipped",
        "load_average_start": load0,
        "load_average_end": os.getloadavg(),
        "notes": "error = relative error of the vanishing time against the sharp-interface "
        "ODE; wall times measured side by side in this run; the continuum error is the model "
        "error of the finite interface width (it falls ~e^2) plus discretisation",
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
