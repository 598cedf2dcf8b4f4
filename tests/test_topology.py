"""Topology surgery: every event kind, exact area conservation, validity, ids, circle hand-off,
and property-based robustness over random scenes (also through the Simulation)."""

import math

import naive_topology as naive
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sharpfront.events import EventLog
from sharpfront.front import FrontState
from sharpfront.topology import Topology
from sharpfront.validity import check_front

L = 100.0
H = 1.0


def circle(c, r, n=None, cw=False):
    n = n or max(8, int(round(2 * np.pi * r / H)))
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def total_area(front, circles):
    return front.precipitate_area() + float(np.sum(circles["sign"] * np.pi * circles["radii"] ** 2))


def surgery(front, **kw):
    """Apply the hook once; check conservation, validity and completeness; return results."""
    top = Topology(**kw)
    log = EventLog()
    assert top.needs_surgery(front, H)
    A0 = front.precipitate_area()
    g, circ = top.apply(front, 1.5, log)
    assert abs(total_area(g, circ) - A0) <= 1e-12 * max(A0, 1.0)
    assert check_front(g) == []
    assert not top.needs_surgery(g, H)
    assert np.unique(g.ids).size == g.n_curves
    assert g.next_id > max([*front.ids.tolist(), *g.ids.tolist()], default=-1)
    return g, circ, log


def region(front):
    """Shapely region of the precipitate of a non-wrapping front (for shape comparisons)."""
    out = shapely.Polygon()
    areas = front.signed_areas()
    for c in np.argsort(-np.abs(areas)):
        poly = shapely.Polygon(front.curve(c)).buffer(0)
        out = out.union(poly) if areas[c] > 0 else out.difference(poly)
    return out


def test_two_touching_clusters_merge():
    f = FrontState.from_curves([circle((30, 50), 20), circle((70.6, 50), 20)], L)
    g, circ, log = surgery(f)
    assert log.kind == ["merge"] and log.parents == [(0, 1)] and log.children == [(2,)]
    assert log.time == [1.5]
    assert log.x[0] == pytest.approx(50.3, abs=0.6) and log.y[0] == pytest.approx(50, abs=1.0)
    assert g.n_curves == 1 and g.ids.tolist() == [2] and circ["radii"].size == 0
    # the merged shape is the union up to a thin band at the neck
    ref = region(f)
    diff = region(g).symmetric_difference(ref).area
    assert diff < 10 * H * H


def test_merge_across_periodic_boundary():
    f = FrontState.from_curves([circle((10, 95), 12), circle((10 + 24.5 - L, 95), 12)], L)
    g, _, log = surgery(f)
    assert log.kind == ["merge"] and "across" in log.info[0]
    assert g.n_curves == 1 and np.all(g.winding == 0)
    f = FrontState.from_curves([circle((3, 3), 6), circle((L - 5.5, L - 5.5), 6.2)], L)
    g, _, log = surgery(f)
    assert log.kind == ["merge"]


def test_shallow_overlap_is_merged():
    f = FrontState.from_curves([circle((30, 50), 20), circle((69.7, 50), 20)], L)
    assert any("intersect" in p for p in check_front(f))
    g, _, log = surgery(f)
    assert log.kind == ["merge"] and g.n_curves == 1


def test_near_coincident_edges_merge():
    sq = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [3, 2], [3, 3], [2, 3], [1, 3], [0, 3],
                   [0, 2], [0, 1]], float)  # fmt: skip
    a = sq * 3 + 20
    b = sq * 3 + [29.0 + 1e-9, 20.0]
    g, _, log = surgery(FrontState.from_curves([a, b], L))
    assert log.kind == ["merge"]
    assert g.precipitate_area() == pytest.approx(2 * 81.0, rel=1e-13)


def dumbbell(neck):
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    x = 30 * np.cos(t)
    y = np.sin(t) * (neck / 2 + 12 * (x / 30) ** 2)
    return FrontState.from_curves([np.c_[50 + x, 50 + y]], L)


def test_dumbbell_neck_pinches():
    g, _, log = surgery(dumbbell(0.8))
    assert log.kind == ["split"] and log.parents == [(0,)] and sorted(log.children[0]) == [1, 2]
    assert g.n_curves == 2 and np.all(g.signed_areas() > 0)
    cx = [g.curve(c)[:, 0].mean() for c in range(2)]
    assert min(cx) < 50 < max(cx)


def test_hole_escapes_through_rim():
    f = FrontState.from_curves([circle((50, 50), 30), circle((50, 70.4), 9.2, cw=True)], L)
    g, _, log = surgery(f)
    assert log.kind == ["hole_escape"] and g.n_curves == 1
    assert g.signed_areas()[0] > 0


def test_merger_enclosing_empty_plate():
    th = np.linspace(0.03, 2 * np.pi - 0.03, 300)
    outer = np.c_[50 + 20 * np.cos(th), 50 + 20 * np.sin(th)]
    inner = np.c_[50 + 12 * np.cos(th[::-1]), 50 + 12 * np.sin(th[::-1])]
    g, _, log = surgery(FrontState.from_curves([np.vstack([outer, inner])], L))
    assert log.kind == ["merge_hole"]
    a = np.sort(g.signed_areas())
    assert a[0] < 0 < a[1]


def test_ring_of_clusters_encloses_a_hole():
    n, R = 8, 20.0
    r = R * np.sin(np.pi / n) + 0.3
    cs = [
        (50 + R * np.cos(2 * np.pi * k / n), 50 + R * np.sin(2 * np.pi * k / n)) for k in range(n)
    ]
    g, _, log = surgery(FrontState.from_curves([circle(c, r) for c in cs], L))
    assert log.kind.count("merge") == n - 1 and log.kind.count("merge_hole") == 1
    assert g.n_curves == 2
    assert sorted(np.sign(g.signed_areas())) == [-1, 1]


def test_cluster_grows_into_band_and_band_breaks():
    t = np.linspace(0, 2 * np.pi, 320, endpoint=False)
    g, _, log = surgery(
        FrontState.from_curves([np.c_[50 + 49.6 * np.cos(t), 50 + 20 * np.sin(t)]], L)
    )
    assert log.kind == ["wrap"]
    assert sorted(map(tuple, g.winding.tolist())) == [(-1, 0), (1, 0)]
    # a stripe with a thin neck breaks back into a closed loop (both phase assignments)
    x = np.linspace(0, L, 200, endpoint=False)
    w = 10 - 9.6 * np.exp(-(((x - 50) / 8) ** 2))
    bot = np.c_[x, 50 - w / 2]
    top = np.c_[L - x, (50 + w / 2)[::-1]]
    g, _, log = surgery(FrontState.from_curves([bot, top], L, winding=[[1, 0], [-1, 0]]))
    assert log.kind == ["unwrap"] and g.background == 0 and g.signed_areas()[0] > 0
    e = FrontState.from_curves([bot[::-1].copy(), top[::-1].copy()], L, winding=[[-1, 0], [1, 0]])
    g, _, log = surgery(e)
    assert log.kind == ["unwrap"] and g.background == 1 and g.signed_areas()[0] < 0


def test_holes_merge_and_precipitate_falls_apart():
    f = FrontState.from_curves(
        [circle((30, 50), 20, cw=True), circle((70.6, 50), 20, cw=True)], L, background=1
    )
    g, _, log = surgery(f)
    assert log.kind == ["merge"] and "holes" in log.info[0] and g.background == 1
    # a C-shaped hole closing round an island of precipitate
    th = np.linspace(0.03, 2 * np.pi - 0.03, 300)
    outer = np.c_[50 + 20 * np.cos(th), 50 + 20 * np.sin(th)]
    inner = np.c_[50 + 12 * np.cos(th[::-1]), 50 + 12 * np.sin(th[::-1])]
    c = np.vstack([outer, inner])[::-1].copy()
    g, _, log = surgery(FrontState.from_curves([c], L, background=1))
    assert log.kind == ["split"]
    assert sorted(np.sign(g.signed_areas())) == [-1, 1]
    # a hole growing into an empty band round the box
    t = np.linspace(0, 2 * np.pi, 320, endpoint=False)
    e = np.c_[50 + 20 * np.cos(-t), 50 + 49.6 * np.sin(-t)]
    g, _, log = surgery(FrontState.from_curves([e], L, background=1))
    assert log.kind == ["wrap"] and sorted(map(tuple, g.winding.tolist())) == [(0, -1), (0, 1)]


def test_untouched_curves_keep_ids_and_markers():
    far = circle((80, 20), 7)
    f = FrontState.from_curves(
        [circle((30, 50), 20), far, circle((62.6, 50), 12)], L, ids=[5, 9, 3]
    )
    g, _, log = surgery(f)
    assert log.parents == [(5, 3)] and log.children == [(10,)]
    k = int(np.flatnonzero(g.ids == 9)[0])
    assert np.array_equal(g.curve(k), far)


def test_small_round_loop_goes_to_circle_law():
    f = FrontState.from_curves([circle((50, 50), 20), circle((90, 10), 1.4, n=9, cw=False)], L)
    g, circ, log = surgery(f)
    assert log.kind == ["demote"] and log.parents == [(1,)] and log.children == [(1,)]
    a = f.signed_areas()[1]
    assert circ["radii"][0] == pytest.approx(math.sqrt(a / math.pi), rel=1e-14)
    assert circ["sign"].tolist() == [1] and circ["ids"].tolist() == [1]
    np.testing.assert_allclose(circ["centers"][0], [90, 10], atol=1e-12)
    # a small hole gives a negative circle
    f = FrontState.from_curves([circle((50, 50), 20), circle((50, 50), 1.2, n=8, cw=True)], L)
    g, circ, log = surgery(f)
    assert log.kind == ["demote"] and circ["sign"].tolist() == [-1]


def test_non_round_small_loop_waits_unless_forced():
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ell = np.c_[50 + 3.2 * np.cos(t), 50 + 0.9 * np.sin(t)]  # area ~ pi*1.7^2, iso ~ 0.75
    f = FrontState.from_curves([ell], L)
    top = Topology()
    assert not top.needs_surgery(f, H)
    # an explicit vanish radius hands off every loop below it, round or not
    g, circ, log = surgery(f, vanish_radius=2.0)
    assert g.n_curves == 0 and circ["radii"].size == 1
    # too few markers
    tri = FrontState.from_curves([circle((50, 50), 10, n=4)], L)
    g, circ, log = surgery(tri)
    assert g.n_curves == 0 and log.kind == ["demote"]


def test_arguments_are_validated():
    with pytest.raises(ValueError, match="contact_distance"):
        Topology(contact_distance=-1.0)
    with pytest.raises(TypeError, match="vanish_radius"):
        Topology(vanish_radius="big")
    with pytest.raises(ValueError, match="roundness"):
        Topology(roundness=1.5)
    with pytest.raises(ValueError, match="min_markers"):
        Topology(min_markers=2)
    with pytest.raises(ValueError, match="arc_factor"):
        Topology(arc_factor=0.5)
    with pytest.raises(ValueError, match="spacing"):
        Topology().needs_surgery(FrontState.empty(L), 0.0)
    with pytest.raises(TypeError, match="log"):
        Topology().apply(FrontState.empty(L), 0.0, [])
    top = Topology(contact_distance=0.8)
    assert top.max_step_displacement(2.0) == pytest.approx(0.2)
    assert Topology().max_step_displacement(2.0) == pytest.approx(0.5)


def test_separated_scene_needs_nothing():
    f = FrontState.from_curves([circle((30, 50), 20), circle((72, 50), 20)], L)
    top = Topology()
    assert not top.needs_surgery(f, H)
    log = EventLog()
    g, circ = top.apply(f, 0.0, log, spacing=H)
    assert len(log.kind) == 0 and g.n_curves == 2 and np.array_equal(g.points, f.points)


# ---------------------------------------------------------------------- property-based
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), overlap=st.sampled_from([0.0, 0.2, 0.4]))
def test_random_scenes_surgery(seed, overlap):
    rng = np.random.default_rng(seed)
    f, _ = naive.random_scene(rng, L=60.0, h=H, max_overlap=overlap)
    top = Topology()
    log = EventLog()
    A0 = f.precipitate_area()
    g, circ = top.apply(f, 0.0, log, spacing=H)
    assert abs(total_area(g, circ) - A0) <= 1e-12 * max(A0, 1.0)
    assert check_front(g) == []
    assert not top.needs_surgery(g, H)
    assert np.unique(np.concatenate([g.ids, circ["ids"]])).size == g.n_curves + circ["ids"].size
    assert all(k in ("merge", "hole_escape", "split", "merge_hole", "demote", "wrap", "unwrap", "other")
               for k in log.kind)  # fmt: skip


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    closure=st.sampled_from(["area", "reservoir"]),
    vanish=st.sampled_from(["ode", "exact", "step"]),
)
def test_random_scenes_through_simulation(seed, closure, vanish):
    from sharpfront import Params
    from sharpfront.simulation import Simulation

    rng = np.random.default_rng(seed)
    Lb = 60.0
    f, _ = naive.random_scene(rng, L=Lb, h=H, max_overlap=0.2)
    top = Topology(validate=True)  # check_front after every surgery
    f, circ = top.apply(f, 0.0, EventLog(), spacing=H)
    A = f.precipitate_area() + float(np.sum(circ["sign"] * np.pi * circ["radii"] ** 2))
    eps = min(0.9, A / Lb**2 + 0.05 + rng.uniform(0.0, 0.15))
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=Lb)
    sim = Simulation(
        f,
        p,
        closure=closure,
        spacing=H,
        topology=top,
        circles=circ,
        vanish=vanish,
        model="polygons",
    )
    r = sim.run(300.0)
    assert r.status == "finished", r.message
    cons = r.area + (r.ng * Lb**2 if closure == "reservoir" else 0.0)
    assert np.max(np.abs(cons - cons[0])) <= 1e-10 * cons[0]
    assert check_front(sim.front) == []


def test_vanishing_follows_circle_law():
    """Hand-off conserves the area exactly and the circle then obeys the exact circle ODE."""
    from sharpfront import Params, reference
    from sharpfront.simulation import Simulation

    p = Params(n_star=0.2, C=0.3125, eps=0.1, L=L)
    loop = circle((50, 50), 1.9, n=12)
    f = FrontState.from_curves([loop], L)
    top = Topology()
    log = EventLog()
    g, circ = top.apply(f, 0.0, log, spacing=H)
    assert g.n_curves == 0 and log.kind == ["demote"]
    a = f.precipitate_area()
    r_h = math.sqrt(a / math.pi)
    assert circ["radii"][0] == r_h  # same area, bit for bit
    assert float(log.info[0].split()[0].split("=")[1]) == a  # exact area in the log
    # default settings (vanish="ode", default step): measured 1.2e-9; the linearised circle
    # step of vanish="exact" needed dt = 1e-3 for this
    sim = Simulation(
        g, p, closure="reservoir", spacing=H, topology=top, circles=circ, model="polygons"
    )
    t_ode = reference.single_circle_vanish_time(p, r_h)
    res = sim.run(1.5 * t_ode)
    t_sim = [t for k, t in zip(res.events.kind, res.events.time) if k == "vanish"]
    assert len(t_sim) == 1
    assert abs(t_sim[0] - t_ode) <= 1e-6 * t_ode


def test_vectorised_area_matches_front(rng):
    from sharpfront.topology import _precipitate_area

    for _ in range(20):
        f, _ = naive.random_scene(rng, L=60.0, h=H)
        assert _precipitate_area(f) == pytest.approx(f.precipitate_area(), rel=1e-13, abs=1e-10)


def test_check_fraction_validated():
    with pytest.raises(ValueError, match="check_fraction"):
        Topology(check_fraction=0.0)
    assert Topology(check_fraction=0.05).max_step_displacement(1.0) == pytest.approx(0.05)


# ---------------------------------------------------------------------- run-loop performance paths
def _component_event(q):
    def e(_, y):
        return y[q]

    e.terminal, e.direction = True, -1
    return e


def _circle_ode_vanish_times(R0, t_end):
    """Reference: clusters dR/dt = f - 1/R under the area closure (f = n / sum R over the n
    living circles), integrated by solve_ivp event by event; {index: vanishing time}."""
    from scipy.integrate import solve_ivp

    alive = np.ones(R0.size, bool)
    S = np.asarray(R0, float) ** 2
    t, out = 0.0, {}
    while alive.sum() > 1 and t < t_end:
        idx = np.flatnonzero(alive)

        def rhs(_, y):
            R = np.sqrt(np.maximum(y, 0.0))
            return 2.0 * (R * (y.size / R.sum()) - 1.0)

        evs = [_component_event(q) for q in range(idx.size)]
        sol = solve_ivp(rhs, (t, t_end), S[idx], rtol=1e-12, atol=1e-13, events=evs)
        S[idx] = sol.y[:, -1]
        hit = [q for q in range(idx.size) if sol.t_events[q].size]
        if not hit:
            break
        t = sol.t[-1]
        for q in hit:
            out[int(idx[q])] = t
            alive[idx[q]] = False
            S[idx[q]] = 0.0
    return out


@pytest.mark.parametrize("vanish, tol", [("ode", 1e-6), ("exact", 1.5e-3), ("step", 2e-3)])
def test_circle_vanishing_modes_against_ode(vanish, tol):
    """40 competing circles (area closure): every vanishing time agrees with the N-circle ODE
    (measured 7.8e-9 ode, 4.7e-4 exact, 6.7e-4 step at the default step h^2/2 = 0.125); the
    closure holds to round-off; all modes find the same circles gone."""
    from sharpfront import Params
    from sharpfront.simulation import Simulation

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    rng = np.random.default_rng(3)
    k = 40
    R0 = rng.uniform(2.0, 6.0, k)
    circ = {"centers": rng.uniform(0, L, (k, 2)), "radii": R0, "ids": np.arange(k),
            "sign": np.ones(k, np.int64)}  # fmt: skip
    ref = _circle_ode_vanish_times(R0, 80.0)
    sim = Simulation(FrontState.empty(L), p, closure="area", spacing=0.5, circles=circ,
                     vanish=vanish, model="polygons")  # fmt: skip
    res = sim.run(80.0)
    assert res.success
    ev = sim.event_log
    tv = {int(pa[0]): t for t, pa, kd in zip(ev.time, ev.parents, ev.kind) if kd == "vanish"}
    assert set(tv) == {i for i, t in ref.items() if t < 80.0} and len(tv) >= 20
    err = max(abs(tv[i] / ref[i] - 1.0) for i in tv)
    assert err <= tol, err
    assert np.max(np.abs(res.area / res.area[0] - 1.0)) <= 1e-13


def test_vanish_step_mode_with_polygons_and_topology():
    """vanish='step' and 'ode' with polygons and the hook: small loops are handed off and
    vanish, the closure holds to round-off (both closures), and the vanishings match
    vanish='exact' in number, order and time (to 1e-2 relative)."""
    from sharpfront import Params
    from sharpfront.simulation import Simulation

    rng = np.random.default_rng(7)
    loops = []
    for cx in range(4):
        for cy in range(4):
            loops.append(circle((12.5 + 25 * cx, 12.5 + 25 * cy), rng.uniform(3.0, 7.0)))
    f = FrontState.from_curves(loops, L)
    for closure in ("area", "reservoir"):
        p = Params(n_star=0.2, C=0.3125, eps=f.precipitate_area() / L**2 + 0.04, L=L)
        out = {}
        for vanish in ("exact", "step", "ode"):
            sim = Simulation(
                f,
                p,
                closure=closure,
                spacing=H,
                topology=Topology(),
                vanish=vanish,
                model="polygons",
            )
            r = sim.run(150.0)
            assert r.success, r.message
            cons = r.area + (r.ng * L**2 if closure == "reservoir" else 0.0)
            assert np.max(np.abs(cons - cons[0])) <= 1e-11 * cons[0]
            ev = sim.event_log
            out[vanish] = [(pa[0], t) for t, pa, kd in zip(ev.time, ev.parents, ev.kind)
                           if kd == "vanish"]  # fmt: skip
            assert check_front(sim.front) == []
        assert len(out["exact"]) >= 3
        te = np.array([t for _, t in out["exact"]])
        for other in ("step", "ode"):
            assert [i for i, _ in out["exact"]] == [i for i, _ in out[other]]
            ts = np.array([t for _, t in out[other]])
            assert np.max(np.abs(ts / te - 1.0)) <= 1e-2


def test_unchanged_curve_mapping_matches_loop(rng):
    """The vectorised old-curve mapping of the run loop equals the per-curve comparison."""
    from sharpfront.simulation import _unchanged_curves

    for _ in range(20):
        f, _ = naive.random_scene(rng, L=60.0, h=H)
        if f.n_curves == 0:
            continue
        order = rng.permutation(f.n_curves)
        curves = [f.curve(c).copy() for c in order]
        ids = f.ids[order].copy()
        for q in range(len(curves)):
            u = rng.uniform()
            if u < 0.2:
                curves[q][rng.integers(curves[q].shape[0])] += 1e-9  # moved marker
            elif u < 0.3:
                ids[q] = f.next_id + q  # new id
            elif u < 0.4:
                curves[q] = curves[q][:-1]  # fewer markers
        g = FrontState.from_curves(curves, f.L, f.winding[order], ids, f.background)
        got = _unchanged_curves(f.points, f.offsets, f.ids, f.winding, g)
        want = np.full(g.n_curves, -1)
        for c in range(g.n_curves):
            for oc in range(f.n_curves):
                if (f.ids[oc] == g.ids[c] and np.array_equal(f.curve(oc), g.curve(c))
                        and np.array_equal(f.winding[oc], g.winding[c])):  # fmt: skip
                    want[c] = oc
        np.testing.assert_array_equal(got, want)


def test_kept_curves_of_apply_match_marker_comparison(rng):
    """``Topology.kept`` (which input curve each output curve of ``apply`` is) equals the
    bit-for-bit marker comparison of ``_unchanged_curves``, over random overlapping scenes
    (merges, splits and hand-offs) and through a Simulation, where the run loop uses it for
    the BDF2 history."""
    from sharpfront import Params
    from sharpfront.simulation import Simulation, _unchanged_curves

    n_made = n_kept = 0
    for _ in range(12):
        f, _ = naive.random_scene(rng, L=60.0, h=H, max_overlap=0.2)
        top = Topology()
        g, _ = top.apply(f, 0.0, EventLog(), spacing=H)
        want = _unchanged_curves(f.points, f.offsets, f.ids, f.winding, g)
        np.testing.assert_array_equal(top.kept, want)
        n_made += int(np.sum(want < 0))
        n_kept += int(np.sum(want >= 0))
    assert n_made > 0 and n_kept > 0  # both kinds occur
    f, _ = naive.random_scene(rng, L=60.0, h=H, max_overlap=0.0)
    top = Topology()
    seen = []
    orig = top.apply

    def apply(front, *a, **k):
        out = orig(front, *a, **k)
        want = _unchanged_curves(front.points, front.offsets, front.ids, front.winding, out[0])
        seen.append(np.array_equal(top.kept, want))
        return out

    top.apply = apply
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=60.0)
    sim = Simulation(f, p, closure="area", spacing=H, topology=top, model="polygons")
    assert sim.run(40.0).success
    assert seen and all(seen)


def test_vanish_mode_validated():
    from sharpfront import Params
    from sharpfront.simulation import Simulation

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    with pytest.raises(ValueError, match="vanish"):
        Simulation(
            FrontState.from_curves([circle((50, 50), 10)], L), p, vanish="later", model="polygons"
        )


def test_approach_fraction_locates_hole_escape():
    """Near-contact refinement: the escape fires with the gap in [(1 - 2 a) d, d) and within
    0.2 time units of the two-circle ODE time at which the gap equals d (48.203); without it
    the gap at detection may be as small as d/2 (measured 0.454 d, 0.64 late). The polygons
    (h = 0.5) run 0.0020 ahead of the ODE in the gap near t = 48 (measured: 0.5017 against
    0.5037 at t = 48.15, closing at 0.070 per unit time), so their own gap reaches d about
    0.03 before the ODE's; the detection can only follow the polygons' gap (the first
    assertion), and fires 0.017 after their crossing when every curve about to pass its
    limit is checked before the step (fourth session; 0.048 after it before)."""
    from scipy.optimize import brentq

    from sharpfront import Params, reference, scenes
    from sharpfront.simulation import Simulation

    h, af = 0.5, 0.02
    p = Params(n_star=0.2, C=0.3125, eps=0.1, L=L)
    R0, r0, off = 30.0, 15.0, 8.0
    sol = reference.hole_in_cluster(p, R0, r0, 400.0, offset=off, closure="reservoir")
    f = scenes.cluster_with_hole(p.L, R0, r0, offset=(off, 0.0), spacing=h)

    def gap(t):
        rr = sol.radii(t)
        return rr[0] - rr[1] - off

    t_d = brentq(lambda t: gap(t) - h, 0.0, sol.t_event, xtol=1e-12)
    top = Topology(approach_fraction=af)
    sim = Simulation(f, p, closure="reservoir", spacing=h, topology=top, model="polygons")
    r = sim.run(55.0)
    assert r.success
    k = sim.event_log.kind.index("hole_escape")
    g = float(sim.event_log.info[k].split("gap=")[1].split()[0])
    assert (1 - 2 * af) * h <= g < h
    assert -0.03 <= sim.event_log.time[k] - t_d <= 0.2


def test_approach_fraction_budget():
    """Two facing clusters at gap 1.2 d: no surgery, and the next displacement budget is
    (g - d)/2 (floored at approach_fraction * d); far apart: the ordinary check_fraction * d."""
    top = Topology(approach_fraction=0.05)
    with pytest.raises(ValueError, match="approach_fraction"):
        Topology(approach_fraction=0.3)
    with pytest.raises(TypeError, match="approach_fraction"):
        Topology(approach_fraction="0.1")
    r = 10.0
    for gap_d, want in ((1.2, None), (1.05, 0.05), (3.0, 0.25)):
        a = circle((30.0, 50.0), r, n=400)
        b = circle((30.0 + 2 * r + gap_d * H, 50.0), r, n=400)
        f = FrontState.from_curves([a, b], L)
        assert not top.needs_surgery(f, H)
        g = np.min(np.hypot(*(b[:, None, :] - a[None, :, :]).reshape(-1, 2).T))
        exp = 0.5 * (g - H) if want is None else want
        assert top.max_step_displacement(H) == pytest.approx(exp, rel=1e-3)


def test_growing_circle_is_promoted_and_merges():
    """A signed circle (as the hook's hand-off leaves it) grows in a supersaturated reservoir;
    when its gap to a neighbouring polygon falls below d/2 it is promoted back to a polygon (area
    exact) and merges with it at once. (Without the promotion it grows through the polygon.)"""
    from sharpfront import Params
    from sharpfront.simulation import Simulation

    f = FrontState.from_curves([circle((40.0, 50.0), 10.0)], L)
    circ = {"centers": [[53.2, 50.0]], "radii": [1.9], "ids": [7], "sign": [1]}
    p = Params(n_star=0.2, C=0.3125, eps=0.9, L=L)  # f = mu (n_g - ng_eq) ~ 0.66: f R > 1
    sim = Simulation(
        f, p, closure="reservoir", spacing=H, topology=Topology(), circles=circ, model="polygons"
    )
    r = sim.run(40.0)
    assert r.success, r.message
    kinds = sim.event_log.kind
    assert kinds[:2] == ["promote", "merge"], kinds
    gap = float(sim.event_log.info[0].split("gap=")[1])
    assert 0.0 < gap < 0.5 * H
    assert sim.event_log.parents[0] == (7,) and sim.event_log.time[1] == sim.event_log.time[0]
    assert sim.front.n_curves == 1 and sim.circles["radii"].size == 0
    cons = r.area + r.ng * L**2
    assert np.max(np.abs(cons - cons[0])) <= 1e-11 * cons[0]
    assert check_front(sim.front) == []


def _loops_near_threshold(rng, n=60):
    """Loops of radius 0.8 ... 3 (some round, some squashed, some with few markers), CCW and
    CW, scattered in the box: many close to the hand-off thresholds."""
    curves = []
    for k in range(n):
        r = rng.uniform(0.8, 3.0)
        m = int(rng.integers(4, 30))
        t = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
        ax = rng.uniform(0.4, 1.0)
        c = (10.0 + 80.0 * (k % 8) / 7.0, 10.0 + 80.0 * (k // 8) / 7.0)
        p = np.c_[c[0] + r * np.cos(t), c[1] + ax * r * np.sin(t)]
        curves.append(p[::-1] if k % 5 == 0 else p)
    return FrontState.from_curves(curves, L)


def test_vanish_due_subset_matches_the_whole_table(rng):
    """The vanishing stage's shortcut (compiled areas/perimeters select the loops that can
    be due, exact values on those only) gives the same loops, areas and perimeters, bit for
    bit, as the test on the whole front's segment table; and the same loops as a plain
    numpy evaluation (FrontState.signed_areas / perimeters) where no loop is within 1e-9 of a
    threshold."""
    from sharpfront import _spatial
    from sharpfront.topology import _curve_areas

    top = Topology()
    n_due = 0
    for _ in range(4):
        f = _loops_near_threshold(rng)
        for r_round, r_forced in ((2.0, 1.0), (2.5, 1.6), (1.2, 0.5), (3.1, 2.9)):
            tab = _spatial.segment_table(f)
            a = _curve_areas(f, tab)
            d1 = top._vanish_candidates(f, a, tab, r_round, r_forced)
            d2, a2, p2 = top._vanish_due_subset(f, r_round, r_forced)
            assert np.array_equal(d1, d2)
            assert np.array_equal(a[d1], a2[d2]) and np.array_equal(tab["perimeter"][d1], p2[d2])
            assert np.all(np.isnan(np.delete(a2, d2)))
            # the compiled path from approximate areas (the stepper's summary; 0 = unknown,
            # e.g. a curve a surgery made): the same loops and exact values, bit for bit
            approx = f.signed_areas() * (1.0 + 1e-13 * rng.standard_normal(f.n_curves))
            approx[rng.random(f.n_curves) < 0.2] = 0.0
            d3, a3, p3 = top._vanish_due_subset(f, r_round, r_forced, approx)
            assert np.array_equal(d1, d3)
            assert np.array_equal(a[d1], a3[d3]) and np.array_equal(tab["perimeter"][d1], p3[d3])
            assert np.all(np.isnan(np.delete(a3, d3)))
            # plain numpy
            A, P = np.abs(f.signed_areas()), f.perimeters()
            iso = 4 * np.pi * A / P**2
            ref = np.flatnonzero(
                (A < np.pi * r_forced**2)
                | ((A < np.pi * r_round**2) & (iso >= top.roundness))
                | (f.curve_sizes() < top.min_markers)
            )
            near = (
                np.minimum(np.abs(A - np.pi * r_forced**2), np.abs(A - np.pi * r_round**2))
                < 1e-9 * A
            )
            if not np.any(near):
                assert np.array_equal(ref, d2)
            n_due += d2.size
    assert n_due > 50  # the thresholds were exercised


def test_contacts_from_equal_the_full_query(rng):
    """The re-detection after a contact pass (local checks) takes the contacts from the
    compiled local query: the same facing pairs, shifts and distances as the hash of all
    segments restricted to the curves, and the same order once sorted by distance (as the
    pass sorts them)."""
    from sharpfront import _spatial

    top = Topology()
    d = H
    found = 0
    for _ in range(6):
        curves = []
        for _k in range(12):
            c = rng.uniform(0.0, L, 2)
            curves.append(circle(c, rng.uniform(2.0, 9.0)))
        f = FrontState.from_curves(curves, L)
        Q = np.sort(rng.choice(f.n_curves, 5, replace=False))
        tab = _spatial.segment_table(f)
        ref = _spatial.close_segment_pairs(
            f, d, top.arc_factor * d, antiparallel_only=True, table=tab, curves=Q
        )
        got = top._contacts_from(f, Q, d)
        key = lambda p: sorted(  # noqa: E731
            zip(p[0].tolist(), p[1].tolist(), map(tuple, np.asarray(p[2]).tolist()), p[3].tolist())
        )
        assert key(got) == key(ref)
        o1, o2 = np.argsort(ref[3], kind="stable"), np.argsort(got[3], kind="stable")
        assert np.array_equal(ref[3][o1], got[3][o2])
        found += got[0].size
    assert found > 0  # overlapping random circles: contacts were there to find


def test_drop_validates_only_new_pieces():
    """Topology._drop with new pieces: a valid result equals the validating constructor's
    front; invalid pieces (too few markers, NaN, a reused id, a winding that does not add up)
    are refused with the constructor's ValueError."""
    from sharpfront.topology import _Curve

    f = FrontState.from_curves([circle((30, 30), 5), circle((70, 70), 6), circle((20, 80), 4)], L)
    keep = np.array([True, False, True])
    new = [_Curve(circle((70, 70), 6.5), (0, 0), 3), _Curve(circle((80, 20), 3), (0, 0), 4)]
    g = Topology._drop(f, keep, 5, new)
    ref = FrontState(g.points, g.offsets, L, g.winding, g.ids, 0, 5)
    assert np.array_equal(g.points, ref.points) and np.array_equal(g.ids, [0, 2, 3, 4])
    assert np.array_equal(g.offsets, ref.offsets) and g.next_id == 5
    assert check_front(g) == []
    with pytest.raises(ValueError, match="fewer than 3 markers"):
        Topology._drop(f, keep, 5, [_Curve(circle((70, 70), 6)[:2], (0, 0), 3)])
    bad = circle((70, 70), 6)
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        Topology._drop(f, keep, 5, [_Curve(bad, (0, 0), 3)])
    with pytest.raises(ValueError, match="unique"):
        Topology._drop(f, keep, 5, [_Curve(circle((70, 70), 6), (0, 0), 2)])
    with pytest.raises(ValueError, match="total winding"):
        Topology._drop(f, keep, 5, [_Curve(circle((70, 70), 6), (1, 0), 3)])
