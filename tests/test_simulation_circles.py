"""Circle integration of the Simulation (``vanish="ode"``, the default): accuracy against the
circle ODE (scipy DOP853, rtol 1e-12) at default settings, exact closure through every step and
vanishing, the compiled circle kernels against plain references, restart bit for bit."""

from __future__ import annotations

import math

import naive_simulation as naive
import numpy as np
import pytest

from sharpfront import Params
from sharpfront.events import EventLog
from sharpfront.front import FrontState
from sharpfront.simulation import Simulation
from sharpfront.trackers import CallbackTracker

L = 100.0
KW = dict(h_lo=0.5, h_hi=2.0, area_min=0.0)


def circle(c, r, n):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def _vanish_times(log, kinds=("vanish", "hole_vanish")):
    return {int(pa[0]): t for t, pa, kd in zip(log.time, log.parents, log.kind) if kd in kinds}


def _reservoir(p):
    return p.box_area * (p.eps - p.ng_eq), p.box_area / p.mu


def test_single_circle_after_handoff_reservoir_default_settings():
    """Issue #5: after the hand-off of a small loop the vanishing time agrees with the circle ODE
    started from the hand-off state to <= 1e-6 relative at default settings (measured 1.2e-9;
    the old linearised circle step: 1.5e-3)."""
    from sharpfront import reference
    from sharpfront.topology import Topology

    p = Params(n_star=0.2, C=0.3125, eps=0.1, L=L)
    f = FrontState.from_curves([circle((50, 50), 1.9, 12)], L)
    top, log = Topology(), EventLog()
    g, circ = top.apply(f, 0.0, log, spacing=1.0)
    assert g.n_curves == 0 and log.kind == ["demote"]
    target, lin = _reservoir(p)
    ref, _ = naive.circle_ode_vanish_times(circ["radii"] ** 2, [1], 10.0, "reservoir", target, lin)
    t_ode = reference.single_circle_vanish_time(p, float(circ["radii"][0]))
    assert ref[0] == pytest.approx(t_ode, rel=1e-9)  # the two references agree
    sim = Simulation(
        g, p, closure="reservoir", spacing=1.0, topology=top, circles=circ, model="polygons"
    )
    res = sim.run(1.5 * ref[0])
    tv = _vanish_times(res.events)
    assert list(tv) == [int(circ["ids"][0])]
    assert abs(tv[int(circ["ids"][0])] / ref[0] - 1.0) <= 1e-6
    cons = res.area / p.box_area + res.ng
    assert np.max(np.abs(cons / p.eps - 1.0)) <= 1e-12


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_forty_circles_default_settings(closure):
    """40 circles (clusters and, for the reservoir, holes too): every vanishing time within
    1e-6 of DOP853 at the default step (measured 7.8e-9 area, 3.2e-10 reservoir; the old
    vanish="exact": 4.7e-4, 1.5e-4); closure exact throughout."""
    rng = np.random.default_rng(3)
    k = 40
    R0 = rng.uniform(2.0, 6.0, k)
    sign = np.ones(k, np.int64)
    eps = 0.3
    if closure == "reservoir":
        sign[::5] = -1  # hole circles in the precipitate (vanish too)
        eps = 0.02 + np.pi * np.sum(sign * R0**2) / L**2
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=L)
    circ = {"centers": rng.uniform(0, L, (k, 2)), "radii": R0, "ids": np.arange(k), "sign": sign}
    target, lin = _reservoir(p)
    ref, _ = naive.circle_ode_vanish_times(R0**2, sign, 80.0, closure, target, lin)
    sim = Simulation(
        FrontState.empty(L), p, closure=closure, spacing=0.5, circles=circ, model="polygons"
    )
    res = sim.run(80.0)
    assert res.success
    tv = _vanish_times(sim.event_log)
    assert set(tv) == set(ref) and len(tv) >= 15
    err = max(abs(tv[i] / ref[i] - 1.0) for i in tv)
    assert err <= 1e-6, err
    if closure == "area":
        assert np.max(np.abs(res.area / res.area[0] - 1.0)) <= 1e-13
    else:
        assert np.max(np.abs((res.area / p.box_area + res.ng) / p.eps - 1.0)) <= 1e-12


def _beside_polygon(h, closure):
    R, r0 = 20.0, 1.4
    fr = FrontState.from_curves([circle((50, 50), R, int(round(2 * np.pi * R / h)))], L)
    A = fr.precipitate_area()
    p = Params(n_star=0.2, C=0.3125, eps=(A + np.pi * r0**2) / L**2 + 0.002, L=L)
    circ = {"centers": [[10.0, 10.0]], "radii": [r0], "ids": [7], "sign": [1]}
    return fr, p, circ


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_circle_beside_polygon_cluster(closure):
    """One circle beside a polygon cluster of radius 20 at default settings, against the
    two-circle ODE. Reservoir: within 1e-6 (measured 5e-8). Area closure: limited by the
    polygon's own perimeter, O(h^2) above the circle's (1.0e-4 at h = 1), which enters through
    n_g: 8.7e-6 against the two-circle ODE at h = 1, 2.4e-6 at h = 0.5; with the polygon's
    measured perimeter ratio in the reference the error falls to 1.1e-6 (h = 1) and 1.1e-7."""
    from sharpfront.geometry import perimeters

    errs = {}
    for h in (1.0, 0.5):
        fr, p, circ = _beside_polygon(h, closure)
        Rb = math.sqrt(fr.precipitate_area() / np.pi)
        kap = float(perimeters(fr)[0]) / (2 * np.pi * Rb)
        S0 = np.array([Rb**2, circ["radii"][0] ** 2])
        target, lin = _reservoir(p)
        ref, _ = naive.circle_ode_vanish_times(S0, [1, 1], 20.0, closure, target, lin)
        if closure == "area":
            # the polygon as a circle of its own perimeter: P = kap 2 pi R, same total turning
            ref_k = _two_circle_area_ref(S0, kap)
        sim = Simulation(fr, p, closure=closure, spacing=h, circles=circ, model="polygons")
        res = sim.run(1.3 * ref[1])
        tv = _vanish_times(res.events)[7]
        errs[h] = abs(tv / ref[1] - 1.0)
        if closure == "area":
            errs[h, "kap"] = abs(tv / ref_k - 1.0)
            assert np.max(np.abs(res.area / res.area[0] - 1.0)) <= 1e-13
        else:
            cons = res.area / p.box_area + res.ng
            assert np.max(np.abs(cons / p.eps - 1.0)) <= 1e-12
    if closure == "reservoir":
        assert errs[1.0] <= 1e-6 and errs[0.5] <= 1e-6
    else:
        assert errs[1.0] <= 2e-5 and errs[0.5] <= 5e-6
        assert errs[1.0] / errs[0.5] >= 3.0  # O(h^2): the polygon's spatial error
        assert errs[1.0, "kap"] <= 2e-6 and errs[0.5, "kap"] <= 3e-7


def _two_circle_area_ref(S0, kap):
    from scipy.integrate import solve_ivp

    def rhs(_, y):
        r = np.sqrt(np.maximum(y, 0.0))
        g = 4 * np.pi / (2 * np.pi * (kap * r[0] + r[1]))
        return 2 * (r * g - 1)

    def ev(_, y):
        return y[1]

    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(rhs, (0, 20), S0, method="DOP853", rtol=1e-12, atol=1e-14, events=ev)
    return float(sol.t_events[0][0])


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_closure_exact_every_step_with_polygons_and_vanishings(closure):
    """Polygons, hand-offs and many vanishings (topology hook): the closure holds to 1e-12
    relative at every step end (checked by a tracker at every step) and after every event."""
    from sharpfront.topology import Topology

    rng = np.random.default_rng(5)
    loops = [
        circle((12.5 + 25 * cx, 12.5 + 25 * cy), rng.uniform(2.5, 6.0), 24)
        for cx in range(4)
        for cy in range(4)
    ]
    f = FrontState.from_curves(loops, L)
    p = Params(n_star=0.2, C=0.3125, eps=f.precipitate_area() / L**2 + 0.03, L=L)
    sim = Simulation(f, p, closure=closure, spacing=1.0, topology=Topology(), model="polygons")
    vals = []

    def cons(m):
        return m.area + (m.ng * L**2 if closure == "reservoir" else 0.0)

    tr = CallbackTracker(lambda m, t: vals.append(cons(m)), 0.5)  # the default step (h^2/2)
    res = sim.run(60.0, trackers=[tr])
    assert res.success, res.message
    assert sum(k in ("vanish", "hole_vanish") for k in sim.event_log.kind) >= 4
    c = np.concatenate([vals, res.area + (res.ng * L**2 if closure == "reservoir" else 0.0)])
    assert np.max(np.abs(c / c[0] - 1.0)) <= 1e-12


def test_circle_kernel_one_chunk_against_dop853():
    """The compiled circles-alone integration (circle scheme 1, no curves) over a chunk of 4
    steps through 3 vanishings: end values and vanishing times against DOP853 (measured
    1.2e-8 and 3.9e-8 relative, set by the RK4 substep 0.1 S/|dS/dt| and the 16 r-form steps)."""
    from sharpfront.stepper import StepperState

    S0 = np.array([1.0, 2.25, 4.0, 30.0, 3.0])
    sign = np.array([1.0, 1.0, 1.0, 1.0, -1.0])
    st = StepperState(np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros((0, 2)), S0, sign)
    steps, _, f, _, _ = st.advance(0.6, 4, target=0.0, lin=0.0, circle_scheme=1, **KW)
    assert steps == 4
    ref, S_ref = naive.circle_ode_vanish_times(S0, sign, 2.4, "area")
    got = {j: t for j, t in enumerate(st.vanished_at) if t >= 0}
    assert set(got) == set(ref) and len(got) == 3
    for j in got:
        assert got[j] == pytest.approx(ref[j], rel=5e-8)
    np.testing.assert_allclose(st.S, S_ref, rtol=1e-7, atol=1e-12)
    alive = st.vanished_at < 0
    assert f == pytest.approx(np.sum(sign[alive]) / np.sum(np.sqrt(st.S[alive])), rel=1e-12)
    assert np.sum(sign * st.S) == pytest.approx(np.sum(sign * S0), rel=1e-14)


def test_polygon_length_turning_area_kernel(rng):
    from sharpfront._stepper_kernels import _polygon_len_turn_area

    curves = [circle((30, 30), 8.0, 40), circle((30, 30), 3.0, 16)[::-1], circle((70, 60), 5, 30)]
    xs = np.linspace(0.0, L, 50, endpoint=False)
    curves.append(np.c_[xs, 80 + np.sin(xs / 7)])  # a band between two interfaces wrapping
    curves.append(np.c_[xs[::-1], 90 + np.cos(xs[::-1] / 5)])  # in x (no turning)
    fr = FrontState.from_curves(curves, L, winding=[(0, 0), (0, 0), (0, 0), (1, 0), (-1, 0)])
    shift = L * fr.winding.astype(float)
    prev = fr.points + rng.normal(0, 0.05, fr.points.shape)
    has_prev = np.array([1, 0, 1, 1, 0], np.int64)
    got = _polygon_len_turn_area(fr.points, prev, fr.offsets, shift, has_prev)
    want = naive.length_turning_area(fr.points, fr.offsets, shift, prev, has_prev)
    np.testing.assert_allclose(got, want, rtol=1e-13)
    assert want[2] == pytest.approx(2 * np.pi)  # two clusters, one hole, a band (no turning)


def test_restart_bit_for_bit_through_vanishings():
    """A run with polygons and circles restarted from a snapshot taken between vanishings ends
    in the same state bit for bit."""
    from sharpfront.topology import Topology

    fr, p, circ = _beside_polygon(1.0, "area")
    circ = {"centers": [[10.0, 10.0], [80.0, 20.0], [20.0, 80.0]], "radii": [1.4, 2.0, 2.5],
            "ids": [7, 8, 9], "sign": [1, 1, 1]}  # fmt: skip
    opts = dict(closure="area", spacing=1.0, model="polygons")
    sim = Simulation(fr, p, topology=Topology(), circles=circ, **opts)
    saved = {}
    grab = CallbackTracker(lambda m, t: saved.update(m.snapshot_arrays()), [1.5])
    sim.run(6.0, trackers=[grab])
    assert 0 < len(saved["circle_S"]) < 3 and len(_vanish_times(sim.event_log)) == 3
    sim2 = Simulation.from_snapshot_arrays(saved, p, topology=Topology(), **opts)
    sim2.run(6.0)
    np.testing.assert_array_equal(sim2.front.points, sim.front.points)
    assert sim2.ng == sim.ng and sim2.step_count == sim.step_count
    late = [t for t in sim.event_log.time if t > 1.5]
    assert sim2.event_log.time == late


def test_circle_scheme_validated():
    from sharpfront.stepper import StepperState

    st = StepperState(np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros((0, 2)), [1.0], [1.0])
    with pytest.raises(ValueError, match="circle_scheme"):
        st.advance(0.1, 1, target=0.0, lin=0.0, circle_scheme=2, **KW)


@pytest.mark.parametrize(
    "closure, k, t_end, dt",
    [("area", 100, 30.0, None), ("reservoir", 100, 30.0, None),
     ("area", 600, 20.0, None), ("reservoir", 600, 20.0, None), ("area", 600, 20.0, 2.0)],
)  # fmt: skip
def test_many_circles_final_approach(closure, k, t_end, dt):
    """Above K_COUPLED (64) living circles a final approach carries only the fast circles
    (time scale < Q_FAST times the vanishing one's) and the slow rest by moments (third order
    in their displacement): every vanishing time against DOP853 within 1e-6 at default
    settings (measured at 100 circles 7.5e-9 area / 4.9e-9 reservoir, at 1000 1.8e-8 /
    8.4e-9; the second session's decoupled final approaches: 1.4e-5 / 1.5e-7), and with
    dt = 2 (tens of vanishings in one step); closure exact throughout."""
    from naive_topology_circles import many_circles_scene, vanish_times_min_event

    from sharpfront._stepper_kernels import K_COUPLED

    R0, sign, p, circ, Lb = many_circles_scene(k, closure)
    assert k > K_COUPLED
    target, lin = _reservoir(p)
    ref = vanish_times_min_event(R0**2, sign, t_end, closure, target, lin)
    kw = {} if dt is None else {"dt": dt}
    sim = Simulation(
        FrontState.empty(Lb), p, closure=closure, spacing=0.5, circles=circ, model="polygons", **kw
    )
    res = sim.run(t_end)
    tv = _vanish_times(sim.event_log)
    assert set(tv) == set(ref) and len(tv) >= 0.4 * k
    if dt is not None:  # many vanishings inside one step
        steps = np.floor(np.array(list(tv.values())) / dt)
        assert np.max(np.unique(steps, return_counts=True)[1]) >= 20
    err = max(abs(tv[i] / ref[i] - 1.0) for i in tv)
    assert err <= 1e-6, err
    if closure == "area":
        assert np.max(np.abs(res.area / res.area[0] - 1.0)) <= 1e-13
    else:
        assert np.max(np.abs((res.area / p.box_area + res.ng) / p.eps - 1.0)) <= 1e-12


@pytest.mark.parametrize("sg", [1.0, -1.0])
def test_slow_circle_expansion_against_dop853(sg):
    """``_slow_dr`` (a slow circle's displacement over a final approach, third order) against
    DOP853 under a varying g(t): the error falls as tau^4 (relative 2.9e-9 / 4.4e-8 for a
    cluster / hole of radius 2 at tau = 0.05, i.e. tau |v| / r ~ 1/160 / 1/50), and its sum
    over circles (``_slow_sum_r``) is the sum of the parts."""
    from naive_topology_circles import radius_under_g

    from sharpfront._stepper_kernels import _slow_dr, _slow_sum_r

    def g(t):
        return 0.25 + 0.3 * np.sin(3.0 * t)

    errs = []
    for tau in (0.2, 0.1, 0.05):
        r, G, G1, G2, H, J = radius_under_g(2.0, sg, g, tau)
        dr = _slow_dr(2.0, sg, tau, G, G1, G2, H, J)
        errs.append(abs(2.0 + dr - r) / 2.0)
    assert errs[2] <= (6e-9 if sg > 0 else 1e-7)
    assert errs[0] / errs[1] >= 10.0 and errs[1] / errs[2] >= 10.0  # ~ 16: fourth order
    rs = np.array([1.5, 3.0, 7.0])
    sgs = np.array([1.0, -1.0, 1.0])
    ints = (0.3, 0.04, 0.003, 0.02, 0.001)
    mom = np.array([sgs.sum(), rs.sum(), np.sum(1 / rs), np.sum(sgs / rs**2), np.sum(rs**-3.0),
                    np.sum(sgs / rs**4), np.sum(rs**-5.0), np.pi * np.sum(sgs * rs**2)])  # fmt: skip
    want = sum(r0 + _slow_dr(r0, s0, 0.2, *ints) for r0, s0 in zip(rs, sgs))
    assert _slow_sum_r(mom, 0.2, *ints) == pytest.approx(want, rel=1e-14)
