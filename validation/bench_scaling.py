r"""Scaling of the polygon tracker: cost per step against markers and against clusters, with
topology detection, and the numba compile / cache-load time of a fresh process.

Measured (one core, ``NUMBA_NUM_THREADS=1``; both wall time and the thread's CPU time, the CPU
time being the fair single-core figure on a shared, loaded machine):

* **markers**: one round curve of M markers (M = 10^3 ... 10^6, spacing 0.5): the compiled
  stepper alone (``StepperState.advance``: geometry, assembly, cyclic solve, closure) per step,
  and one topology detection call (``Topology.needs_surgery``: segment table, loop areas,
  spatial hash on the torus) per call;
* **clusters**: N = 10 ... 10^4 round clusters of random radius (R uniform in [4, 6], spacing
  0.5, ~63 markers each, on a jittered grid) under the area closure, so small ones shrink
  and large ones grow: the same two timings plus a full ``Simulation.run`` with the topology
  hook (chunks, remesh checks, detection at the hook's displacement budget, Python between
  chunks), reported per step and per marker-step;
* fitted exponents: least-squares slope of log(cost) against log(M) (goal <= 1.1);
* **compile time**: a fresh Python process with an empty ``NUMBA_CACHE_DIR`` imports the
  package, builds two circles and runs a Simulation with the topology hook through a
  vanishing (first run: every kernel is compiled); a second fresh process with the same cache
  folder does the same (cache load only; goal <= 2 s). Also ``import sharpfront`` alone.

* **detection study** (:func:`detection_study`; owner: topology): one ``needs_surgery`` call and
  ``close_segment_pairs`` alone on one curve of 10^3 ... 10^6 markers and on 10 ... 10^4
  clusters, and one local check of 8 due curves (``Topology.check_local``) next to the third
  session's path for the same query (segment table + subset query), best of 5 CPU times,
  fitted exponents, ``detection_scaling.json`` / ``.png``.
  ``BENCH_SCALING_PART=detection`` runs only this part (it then updates the ``detection`` key of
  an existing ``bench_scaling.json`` instead of replacing the file); ``BENCH_SCALING_PART=ensemble``
  likewise runs only the circle-ensemble study.

Usage: ``python validation/bench_scaling.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import bench_main, figure_path  # noqa: E402

from sharpfront import Params, Simulation  # noqa: E402
from sharpfront.front import FrontState  # noqa: E402

H = 0.5  # marker spacing of every scene here
LOCAL_Q = 8  # due curves of the timed local check (detection study)


def _loop(c, R, m):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    return np.c_[c[0] + R * np.cos(th), c[1] + R * np.sin(th)]


def one_curve(m: int, spacing: float = H) -> FrontState:
    """One round curve of ``m`` markers in a box 3 radii wide."""
    R = spacing * m / (2 * np.pi)
    L = 3.0 * R
    return FrontState.from_curves([_loop((L / 2, L / 2), R, m)], L)


def many_clusters(n: int, rng: np.random.Generator, spacing: float = H) -> FrontState:
    """``n`` round clusters, R uniform in [4, 6], on a jittered square grid of pitch 16."""
    g = int(math.ceil(math.sqrt(n)))
    pitch = 16.0
    L = g * pitch
    radii = rng.uniform(4.0, 6.0, n)
    jit = rng.uniform(-1.5, 1.5, (n, 2))
    curves = []
    for i in range(n):
        c = ((i % g + 0.5) * pitch + jit[i, 0], (i // g + 0.5) * pitch + jit[i, 1])
        m = max(8, int(round(2 * np.pi * radii[i] / spacing)))
        curves.append(_loop(c, radii[i], m))
    return FrontState.from_curves(curves, L)


def _best(fn, repeats: int) -> tuple[float, float]:
    """Best wall and best thread-CPU seconds of ``fn()`` over ``repeats`` calls."""
    bw = bc = math.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        bw = min(bw, time.perf_counter() - t0)
        bc = min(bc, time.thread_time() - c0)
    return bw, bc


def stepper_cost(front: FrontState, n_steps: int, repeats: int = 3) -> tuple[float, float]:
    """(wall, CPU) seconds per step of the compiled stepper alone."""
    from sharpfront.stepper import StepperState

    shift = front.L * front.winding.astype(float)
    h = float(np.median(front.perimeters() / front.curve_sizes()))
    # the cost per step does not depend on dt; the simulated time stays short (<= 0.5) so that
    # no loop comes near vanishing during the timing
    dt = min(0.1 * h * h, 0.5 / (n_steps + 2))
    kw = dict(
        target=float(np.sum(front.signed_areas())), lin=0.0, h_lo=0.0, h_hi=np.inf, area_min=0.0
    )
    st = StepperState(front.points, front.offsets, shift, np.zeros(0), np.zeros(0))
    st.advance(dt, 2, **kw)  # warm-up (cache load) and BDF2 history

    def go():
        s2 = st.copy()
        steps, flag, *_ = s2.advance(dt, n_steps, **kw)
        if steps != n_steps or flag != 0:
            raise RuntimeError(f"stepper stopped early: steps {steps}, flag {flag}")

    w, c = _best(go, repeats)
    return w / n_steps, c / n_steps


def detect_cost(front: FrontState, repeats: int = 3) -> tuple[float, float, bool]:
    """(wall, CPU) seconds of one ``Topology.needs_surgery`` call, and its answer."""
    from sharpfront.topology import Topology

    topo = Topology()
    ans = topo.needs_surgery(front, H)  # warm-up
    w, c = _best(lambda: topo.needs_surgery(front, H), repeats)
    return w, c, bool(ans)


def detection_study(quick: bool, out_dir: Path) -> dict:
    """Detection cost (one ``Topology.needs_surgery`` call, and ``close_segment_pairs``
    alone) against markers: one curve of M markers, and N clusters; best of 5 CPU times."""
    import json

    import matplotlib.pyplot as plt

    from sharpfront import _spatial
    from sharpfront.topology import Topology

    rng = np.random.default_rng(8)
    Ms = [1000, 10_000, 100_000] if quick else [1000, 10_000, 100_000, 1_000_000]
    Ns = [10, 100, 1000] if quick else [10, 100, 1000, 10_000]
    rows = []
    scenes_ = [("markers", m, one_curve(m)) for m in Ms]
    scenes_ += [("clusters", k, many_clusters(k, rng)) for k in Ns]
    for sweep, size, fr in scenes_:
        topo = Topology()
        topo.needs_surgery(fr, H)  # warm-up (cache load)
        w, c = _best(lambda topo=topo, fr=fr: topo.needs_surgery(fr, H), 5)
        tb = _spatial.segment_table(fr)
        pw, pc = _best(
            lambda fr=fr, tb=tb: _spatial.close_segment_pairs(
                fr, H, 2 * H, antiparallel_only=True, table=tb
            ),
            5,
        )
        n = _spatial.grid_size(fr.L, float(tb["length"].max()) + H)
        # the local (per-curve) check of a few due curves (Topology.check_local, fourth
        # session: no table of all segments) against the third session's path for the same
        # query (segment table + subset query of all pairs within R = 3d)
        Q = np.sort(rng.choice(fr.n_curves, min(LOCAL_Q, fr.n_curves), replace=False))
        U = np.zeros(fr.n_curves)
        lim = np.full(fr.n_curves, 10.0)
        lw, lc = _best(
            lambda topo=topo, fr=fr, Q=Q, U=U, lim=lim: topo.check_local(fr, H, Q, U, lim.copy()),
            5,
        )
        R = topo.local_radius * H

        def old_path(fr=fr, Q=Q, R=R):
            t = _spatial.segment_table(fr)
            _spatial.close_segment_pairs(fr, R, 2 * H, table=t, curves=Q)

        ow, oc = _best(old_path, 5)
        rows.append({"sweep": sweep, "size": size, "markers": fr.n_markers, "L": fr.L,
                     "cells_per_side": n, "table_slots": _spatial.table_slots(n, fr.n_markers),
                     "detect_cpu_s": c, "detect_wall_s": w, "pairs_cpu_s": pc,
                     "pairs_wall_s": pw, "local_q": int(Q.size), "local_cpu_s": lc,
                     "local_wall_s": lw, "local_old_path_cpu_s": oc})  # fmt: skip
        print(f"detection, {sweep} {size:8d} ({fr.n_markers} markers, {n}^2 cells, "
              f"{rows[-1]['table_slots']} slots): needs_surgery {c * 1e3:9.3f} ms, "
              f"close_segment_pairs {pc * 1e3:9.3f} ms, check_local of {Q.size} curves "
              f"{lc * 1e3:8.3f} ms (third session's path {oc * 1e3:8.3f} ms) (CPU)",
              flush=True)  # fmt: skip
    expo = {}
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for sweep, mk in (("markers", "o"), ("clusters", "s")):
        rr = [r for r in rows if r["sweep"] == sweep]
        M = [r["markers"] for r in rr]
        expo[f"detect_vs_{sweep}"] = _fit(M, [r["detect_cpu_s"] for r in rr])
        expo[f"pairs_vs_{sweep}"] = _fit(M, [r["pairs_cpu_s"] for r in rr])
        expo[f"local_vs_{sweep}"] = _fit(M, [r["local_cpu_s"] for r in rr])
        lab = "one curve" if sweep == "markers" else "clusters"
        if sweep == "clusters":
            ax.loglog(
                M,
                [r["local_cpu_s"] for r in rr],
                mk + ":",
                label=f"check_local of {LOCAL_Q} curves (slope {expo['local_vs_clusters']:.2f})",
            )
            ax.loglog(
                M,
                [r["local_old_path_cpu_s"] for r in rr],
                "x:",
                label="same query, third session's path",
            )
        ax.loglog(
            M,
            [r["detect_cpu_s"] for r in rr],
            mk + "-",
            label=f"needs_surgery, {lab} (slope {expo[f'detect_vs_{sweep}']:.2f})",
        )
        ax.loglog(
            M,
            [r["pairs_cpu_s"] for r in rr],
            mk + "--",
            label=f"close_segment_pairs, {lab} (slope {expo[f'pairs_vs_{sweep}']:.2f})",
        )
    # fmt: skip
    Mref = np.array([1e3, 1e6])
    ax.loglog(Mref, Mref / 1e7, "k-", lw=0.6, label="1e7 segments/s")
    ax.set_xlabel("markers M")
    ax.set_ylabel("CPU seconds per call")
    ax.set_title(f"topology detection, h = {H}, d = h (load {os.getloadavg()[0]:.1f})", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "detection_scaling"), dpi=100)
    plt.close(fig)
    print("detection exponents:", expo, flush=True)
    out = {"rows": rows, "exponents": expo, "exponent_goal": 1.1, "spacing": H,
           "load_average": os.getloadavg()}  # fmt: skip
    (out_dir / "detection_scaling.json").write_text(json.dumps(out, indent=2, default=float))
    return out


def simulation_cost(front: FrontState, n_steps: int) -> dict:
    """A full ``Simulation.run`` with the topology hook, area closure, default step rule."""
    from sharpfront.topology import Topology

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=front.L)
    sim = Simulation(front, p, closure="area", spacing=H, topology=Topology(), model="polygons")
    dt = sim.dt
    sim.run(2 * dt)  # warm-up
    s0 = sim.step_count
    t_end = sim.t + n_steps * dt
    t0, c0 = time.perf_counter(), time.thread_time()
    res = sim.run(t_end)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    steps = sim.step_count - s0
    m = sim.front.n_markers
    return {
        "status": res.status,
        "steps": steps,
        "dt": dt,
        "wall_s_per_step": wall / max(steps, 1),
        "cpu_s_per_step": cpu / max(steps, 1),
        "marker_steps_per_wall_s": m * steps / wall,
        "marker_steps_per_cpu_s": m * steps / cpu,
        "events": len(sim.event_log),
    }


_STARTUP = textwrap.dedent(
    """
    import time
    t0 = time.perf_counter()
    import numpy as np
    import sharpfront
    from sharpfront import Params, Simulation, scenes
    from sharpfront.topology import Topology
    t_import = time.perf_counter() - t0
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=60.0)
    fr = scenes.two_circles(60.0, 10.0, 4.0, 6.0, spacing=0.5)
    sim = Simulation(fr, p, closure="area", spacing=0.5, topology=Topology(), model="polygons")
    res = sim.run(20.0)  # the small circle vanishes at t = 13.9 (ODE)
    kinds = sorted({r[1] for r in sim.event_log.rows()})
    print("RESULT", time.perf_counter() - t0, t_import, res.status, ",".join(kinds))
    """
)


def startup_times(repeats: int) -> dict:
    """Fresh-process times: first run with an empty numba cache, then runs with it filled."""
    out = {"first_s": [], "second_s": [], "import_s": [], "events": ""}
    with tempfile.TemporaryDirectory(prefix="sf_numba_cache_") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        for k in range(1 + repeats):
            r = subprocess.run(
                [sys.executable, "-c", _STARTUP], env=env, capture_output=True, text=True,
                timeout=900,
            )  # fmt: skip
            line = [s for s in r.stdout.splitlines() if s.startswith("RESULT")]
            if r.returncode != 0 or not line:
                raise RuntimeError(f"start-up run failed: {r.stderr[-2000:]}")
            _, tot, timp, status, kinds = line[0].split(" ")
            (out["first_s"] if k == 0 else out["second_s"]).append(float(tot))
            out["events"] = kinds
            out["status"] = status
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "import sharpfront"], env=env, check=True)
            out["import_s"].append(time.perf_counter() - t0)
    return out


# ------------------------------------------------------------------------- circle ensemble
def _ens_radii(n: int) -> np.ndarray:
    return np.random.default_rng(2002).uniform(0.5, 1.5, n)


def ensemble_t(n: int, **settings) -> tuple[float, float, float, float]:
    """t(N/10) of :class:`sharpfront.ensemble.CircleEnsemble` (area closure): (t, wall, CPU,
    t_series). ``t`` is the (N - N/10)-th vanishing time of the event log (located inside the
    step); ``t_series`` is ``EnsembleResult.time_of_count``, which reads the step-end series and
    is therefore quantised to the macro step."""
    from sharpfront.ensemble import CircleEnsemble

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=1e4)
    R = _ens_radii(n)
    t0, c0 = time.perf_counter(), time.thread_time()
    res = CircleEnsemble(R, p, closure="area", **settings).run(n_stop=n // 10)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    k = n - n // 10  # vanishings needed (no coalescence)
    vt = np.sort(np.asarray(res.events.vanish_t))
    t = float(vt[k - 1]) if vt.size >= k else math.nan
    return t, wall, cpu, res.time_of_count(n // 10)


def ivp_events_t(n: int, rtol: float, method: str = "RK45") -> tuple[float, float, float]:
    """The theorist's solve_ivp: S_i = R_i^2, dS_i/dt = 2 (f R_i - 1), f = N / sum R (area
    closure); a terminal event min(S) = 0, remove that cluster, restart; until N/10 are left."""
    from scipy.integrate import solve_ivp

    S = _ens_radii(n) ** 2
    t = 0.0
    t0, c0 = time.perf_counter(), time.thread_time()

    def rhs(_t, y):
        r = np.sqrt(np.maximum(y, 0.0))
        return 2.0 * (y.size / r.sum() * r - 1.0)

    def vanish(_t, y):
        return y.min()

    vanish.terminal = True
    vanish.direction = -1
    while S.size > n // 10:
        sol = solve_ivp(rhs, (t, t + 1e3), S, method=method, rtol=rtol, atol=rtol * 1e-3,
                        events=vanish)  # fmt: skip
        if sol.status != 1:
            raise RuntimeError(f"solve_ivp did not reach a vanishing: {sol.message}")
        t = float(sol.t_events[0][0])
        y = sol.y_events[0][0]
        S = np.delete(y, int(np.argmin(y)))
    return t, time.perf_counter() - t0, time.thread_time() - c0


def rk4_t(n: int, dt: float) -> tuple[float, float, float]:
    """The theorist's numpy RK4 in S = R^2 with a fixed step; clusters with S <= 0 after a step
    are removed; t(N/10) is the first step end with at most N/10 clusters."""
    S = _ens_radii(n) ** 2
    t = 0.0
    t0, c0 = time.perf_counter(), time.thread_time()

    def rhs(y):
        r = np.sqrt(np.maximum(y, 0.0))
        return 2.0 * (y.size / r.sum() * r - 1.0)

    while S.size > n // 10:
        k1 = rhs(S)
        k2 = rhs(S + 0.5 * dt * k1)
        k3 = rhs(S + 0.5 * dt * k2)
        k4 = rhs(S + dt * k3)
        S = S + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        S = S[S > 0.0]
        t += dt
    return t, time.perf_counter() - t0, time.thread_time() - c0


def ensemble_study(quick: bool) -> dict:
    """Error in t(N/10) against cost: the ensemble's settings, solve_ivp, numpy RK4."""
    Ns = [1000, 10_000] if quick else [1000, 10_000, 100_000, 1_000_000]
    rows = []
    ensemble_t(200)  # warm-up (numba cache load)
    # settings: eta as swept; the ensemble's own defaults are used for everything else
    exact = {}
    # independent reference at N = 1000: solve_ivp DOP853, rtol 1e-12, event by event
    t_ex, w, c = ivp_events_t(1000, 1e-12, "DOP853")
    exact[1000] = t_ex
    rows.append({"method": "solve_ivp DOP853 (reference)", "N": 1000, "setting": "rtol=1e-12",
                 "t": t_ex, "wall_s": w, "cpu_s": c})  # fmt: skip
    for n in Ns:
        etas = [0.05, 0.02, 0.0125, 0.005] if n <= 100_000 else [0.05, 0.02, 0.0125]
        eta_ref = 0.001 if n <= 100_000 else 0.002
        t_ref, w, c, ts = ensemble_t(n, eta=eta_ref, n_sub=4, n_sub_vanish=16)
        ref = exact.get(n, t_ref)
        rows.append({"method": "ensemble (tight reference)", "N": n, "setting": f"eta={eta_ref}",
                     "t": t_ref, "wall_s": w, "cpu_s": c, "error": abs(t_ref / ref - 1),
                     "t_series": ts, "error_series": abs(ts / ref - 1)})  # fmt: skip
        for eta in etas:
            t, w, c, ts = ensemble_t(n, eta=eta)
            rows.append({"method": "ensemble", "N": n, "setting": f"eta={eta}", "t": t,
                         "wall_s": w, "cpu_s": c, "error": abs(t / ref - 1), "t_series": ts,
                         "error_series": abs(ts / ref - 1)})  # fmt: skip
        if n <= (1000 if quick else 3000):
            for rtol in (1e-3, 1e-6, 1e-9):
                t, w, c = ivp_events_t(n, rtol)
                rows.append({"method": "solve_ivp RK45 + events", "N": n,
                             "setting": f"rtol={rtol:g}", "t": t, "wall_s": w, "cpu_s": c,
                             "error": abs(t / ref - 1)})  # fmt: skip
        dts = [0.1, 0.03, 0.01] if n <= 100_000 else [0.1, 0.03]
        for dt in dts:
            t, w, c = rk4_t(n, dt)
            rows.append({"method": "numpy RK4 (fixed dt)", "N": n, "setting": f"dt={dt}",
                         "t": t, "wall_s": w, "cpu_s": c, "error": abs(t / ref - 1)})  # fmt: skip
        for r in rows:
            if r["N"] == n:
                print(f"ensemble study N = {n:8d} {r['method']:28s} {r['setting']:11s}: "
                      f"t(N/10) = {r['t']:.10g}, error {r.get('error', 0.0):.2e} "
                      f"(step-end series: {r.get('error_series', math.nan):.1e}), "
                      f"{r['cpu_s']:.3f} s CPU", flush=True)  # fmt: skip
    if not quick:  # one more solve_ivp size for its cost exponent
        t, w, c = ivp_events_t(3000, 1e-6)
        rows.append({"method": "solve_ivp RK45 + events", "N": 3000, "setting": "rtol=1e-06",
                     "t": t, "wall_s": w, "cpu_s": c, "error": math.nan})  # fmt: skip
    expo = {}
    for meth, setting in (("ensemble", "eta=0.0125"), ("numpy RK4 (fixed dt)", "dt=0.03"),
                          ("solve_ivp RK45 + events", "rtol=1e-06")):  # fmt: skip
        rr = [r for r in rows if r["method"] == meth and r["setting"] == setting]
        if meth == "ensemble" and sum(r["N"] >= 100_000 for r in rr) >= 2:
            # below n_event (2000) clusters the ensemble steps event by event (~1 ms per
            # vanishing), which dominates runs that end there: fit the batch-mode sizes only
            rr = [r for r in rr if r["N"] >= 100_000]
        if len(rr) >= 2:
            expo[f"{meth} {setting}"] = _fit([r["N"] for r in rr], [r["cpu_s"] for r in rr])
    print("ensemble study: CPU cost exponents in N:", expo, flush=True)
    return {"rows": rows, "cost_exponents": expo,
            "notes": "t(N/10): time at which N/10 clusters are left, area closure, R0 uniform "
            "in [0.5, 1.5]; error against solve_ivp DOP853 rtol 1e-12 (event by event) at "
            "N = 1000, against the ensemble's tight setting (eta 1e-3 or 2e-3, n_sub 4, "
            "n_sub_vanish 16) above; the ensemble's t is its (N - N/10)-th logged vanishing "
            "time; error_series is that of EnsembleResult.time_of_count (step ends)"}  # fmt: skip


def _ensemble_figure(ens: dict, out_dir: Path) -> None:
    import matplotlib.pyplot as plt

    rows = [r for r in ens["rows"] if np.isfinite(r.get("error", math.nan))]
    Ns = sorted({r["N"] for r in rows})
    fig, axes = plt.subplots(1, len(Ns), figsize=(3.6 * len(Ns), 3.6), squeeze=False)
    style = {"ensemble": ("o-", "C0"), "solve_ivp RK45 + events": ("s--", "C1"),
             "numpy RK4 (fixed dt)": ("^:", "C2")}  # fmt: skip
    for ax, n in zip(axes[0], Ns):
        for m, (mk, col) in style.items():
            rr = sorted((r for r in rows if r["N"] == n and r["method"] == m),
                        key=lambda r: r["cpu_s"])  # fmt: skip
            if not rr:
                continue
            err = np.maximum([r["error"] for r in rr], 1e-16)
            ax.loglog([r["cpu_s"] for r in rr], err, mk, color=col, label=m)
            for r, e in zip(rr, err):
                ax.annotate(r["setting"], (r["cpu_s"], e), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")  # fmt: skip
        ax.set_title(f"N = {n}", fontsize=9)
        ax.set_xlabel("CPU seconds")
        ax.set_ylabel("|t(N/10) / reference - 1|", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "ensemble_workprecision"), dpi=90)
    plt.close(fig)


def _fit(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def bench(quick: bool, out_dir: Path) -> dict:
    import matplotlib.pyplot as plt

    if os.environ.get("BENCH_SCALING_PART") == "detection":
        import json

        prev = out_dir / "bench_scaling.json"
        data = json.loads(prev.read_text()) if prev.exists() else {}
        data["detection"] = detection_study(quick, out_dir)
        return data
    if os.environ.get("BENCH_SCALING_PART") == "ensemble":
        import json

        prev = out_dir / "bench_scaling.json"
        data = json.loads(prev.read_text()) if prev.exists() else {}
        data["ensemble"] = ensemble_study(quick)
        _ensemble_figure(data["ensemble"], out_dir)
        return data
    load0 = os.getloadavg()
    budget = 1e6 if quick else 5e6  # marker-steps per stepper timing
    rng = np.random.default_rng(8)
    Ms = [1000, 10_000, 100_000] if quick else [1000, 10_000, 100_000, 1_000_000]
    Ns = [10, 100, 1000] if quick else [10, 100, 1000, 10_000]
    rows = []
    for m in Ms:
        fr = one_curve(m)
        n = max(3, int(budget / m))
        sw, sc = stepper_cost(fr, n)
        dw, dc, _ = detect_cost(fr)
        rows.append({"case": f"1 curve x {m}", "sweep": "markers", "markers": fr.n_markers,
                     "curves": 1, "steps": n, "stepper_cpu_s_per_step": sc,
                     "stepper_wall_s_per_step": sw, "detect_cpu_s": dc, "detect_wall_s": dw,
                     "stepper_marker_steps_per_cpu_s": fr.n_markers / sc})  # fmt: skip
        print(f"M = {m:8d}: stepper {sc * 1e3:9.3f} ms/step (CPU), "
              f"{fr.n_markers / sc / 1e6:6.2f} M marker-steps/CPU s; detect {dc * 1e3:8.3f} ms",
              flush=True)  # fmt: skip
    for k in Ns:
        fr = many_clusters(k, rng)
        n = max(3, int(budget / fr.n_markers))
        sw, sc = stepper_cost(fr, n)
        dw, dc, ans = detect_cost(fr)
        sim = simulation_cost(fr, 10 if quick else 20)
        rows.append({"case": f"{k} clusters", "sweep": "clusters", "markers": fr.n_markers,
                     "curves": k, "steps": n, "stepper_cpu_s_per_step": sc,
                     "stepper_wall_s_per_step": sw, "detect_cpu_s": dc, "detect_wall_s": dw,
                     "stepper_marker_steps_per_cpu_s": fr.n_markers / sc,
                     "sim_status": sim["status"], "sim_steps": sim["steps"],
                     "sim_cpu_s_per_step": sim["cpu_s_per_step"],
                     "sim_wall_s_per_step": sim["wall_s_per_step"],
                     "sim_marker_steps_per_cpu_s": sim["marker_steps_per_cpu_s"],
                     "sim_marker_steps_per_wall_s": sim["marker_steps_per_wall_s"],
                     "sim_events": sim["events"]})  # fmt: skip
        print(f"N = {k:6d} ({fr.n_markers} markers): stepper {sc * 1e3:8.3f} ms/step, "
              f"detect {dc * 1e3:8.3f} ms, Simulation.run {sim['cpu_s_per_step'] * 1e3:8.3f} "
              f"ms/step (CPU; {sim['marker_steps_per_cpu_s'] / 1e6:.2f} M marker-steps/CPU s, "
              f"{sim['marker_steps_per_wall_s'] / 1e6:.2f} M per wall s)", flush=True)  # fmt: skip
    expo = {}
    for sweep in ("markers", "clusters"):
        rr = [r for r in rows if r["sweep"] == sweep]
        M = [r["markers"] for r in rr]
        expo[f"stepper_vs_{sweep}"] = _fit(M, [r["stepper_cpu_s_per_step"] for r in rr])
        expo[f"detect_vs_{sweep}"] = _fit(M, [r["detect_cpu_s"] for r in rr])
        if sweep == "clusters":
            expo["simulation_vs_clusters"] = _fit(M, [r["sim_cpu_s_per_step"] for r in rr])
    print("fitted exponents (CPU time against markers):", expo, flush=True)
    ens = ensemble_study(quick)
    st = startup_times(2 if quick else 3)
    print(f"start-up (fresh process, import + Simulation with topology through a vanishing): "
          f"first {st['first_s'][0]:.1f} s (empty numba cache), then "
          f"{min(st['second_s']):.2f} s (cache filled); import sharpfront "
          f"{min(st['import_s']):.2f} s", flush=True)  # fmt: skip

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for sweep, mk in (("markers", "o"), ("clusters", "s")):
        rr = [r for r in rows if r["sweep"] == sweep]
        M = np.array([r["markers"] for r in rr], float)
        ax[0].loglog(
            M,
            [r["stepper_cpu_s_per_step"] for r in rr],
            mk + "-",
            label=f"stepper, {sweep} (slope {expo[f'stepper_vs_{sweep}']:.2f})",
        )
        ax[0].loglog(
            M,
            [r["detect_cpu_s"] for r in rr],
            mk + "--",
            label=f"detection, {sweep} (slope {expo[f'detect_vs_{sweep}']:.2f})",
        )
        if sweep == "clusters":
            ax[0].loglog(
                M,
                [r["sim_cpu_s_per_step"] for r in rr],
                mk + ":",
                label=f"Simulation.run/step (slope {expo['simulation_vs_clusters']:.2f})",
            )
    Mref = np.array([1e3, 1e6])
    ax[0].loglog(Mref, Mref / 1e7, "k-", lw=0.6, label=r"$10^7$ marker-steps/s")
    ax[0].set_xlabel("total markers M")
    ax[0].set_ylabel("CPU seconds per step / per call")
    ax[0].legend(fontsize=7)
    ax[0].grid(True, which="both", alpha=0.3)
    ax[1].bar(["first run\n(compile)", "second run\n(cache)", "import\nsharpfront"],
              [st["first_s"][0], min(st["second_s"]), min(st["import_s"])],
              color=["C3", "C2", "C0"])  # fmt: skip
    ax[1].axhline(2.0, color="k", lw=0.8, ls="--", label="goal 2 s (second run)")
    ax[1].set_ylabel("wall seconds (fresh process)")
    ax[1].legend()
    ax[1].set_title(f"load average {load0[0]:.1f} on {os.cpu_count()} cores")
    fig.tight_layout()
    fig.savefig(figure_path(out_dir, "bench_scaling"), dpi=100)
    plt.close(fig)
    _ensemble_figure(ens, out_dir)
    det = detection_study(quick, out_dir)
    return {
        "detection": det,
        "rows": rows,
        "exponents": expo,
        "exponent_goal": 1.1,
        "startup": st,
        "ensemble": ens,
        "startup_goal_s": 2.0,
        "spacing": H,
        "target_marker_steps_per_s": 1e7,
        "load_average_start": load0,
        "load_average_end": os.getloadavg(),
        "notes": "CPU = thread CPU time of this process (single thread); wall times are "
        "inflated by the other processes on the machine (see load averages).",
    }


if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
