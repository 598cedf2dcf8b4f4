"""Circle/polygon hybrid: shape-error and gap kernels, switches, conservation, policy."""

from __future__ import annotations

import math

import naive_hybrid as naive
import numpy as np
import pytest

from sharpfront import Params, Simulation, scenes
from sharpfront.front import FrontState
from sharpfront.hybrid import (
    ModelSwitcher,
    attach_model,
    boundary_gaps,
    circle_polygon,
    closing_speeds,
    demote_curves,
    promote_circles,
    shape_errors,
)
from sharpfront.topology import Topology
from sharpfront.trackers import TimeList, Tracker

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)


def star(rng, center, r0, m, amp):
    th = np.sort(rng.uniform(0, 2 * np.pi, m))
    r = r0 * (1 + amp * rng.uniform(-1, 1, m))
    return np.c_[center[0] + r * np.cos(th), center[1] + r * np.sin(th)]


# ------------------------------------------------------------------------------ kernels
def test_shape_error_kernel_matches_numpy_reference(rng):
    L = 50.0
    curves = []
    for k in range(12):
        c = rng.uniform(-5, 55, 2)  # some cross the box edge (unwrapped coordinates)
        p = star(rng, c, rng.uniform(1, 8), int(rng.integers(5, 60)), rng.uniform(0, 0.4))
        curves.append(p[::-1] if k % 3 == 0 else p)  # some clockwise (holes)
    fr = FrontState.from_curves(curves, L)
    se = shape_errors(fr)
    for k, p in enumerate(curves):
        e, a, cen, r = naive.shape_error(p)
        assert se["area"][k] == pytest.approx(a, rel=1e-12)
        np.testing.assert_allclose(se["centroid"][k], cen, rtol=0, atol=1e-10)
        assert se["radius"][k] == pytest.approx(r, rel=1e-12)
        assert se["error"][k] == pytest.approx(e, rel=1e-9, abs=1e-13)
        assert 0 <= se["error"][k] <= 2


def test_shape_error_against_shapely_and_closed_form(rng):
    shapely = pytest.importorskip("shapely")
    from shapely.geometry import Point, Polygon

    for _ in range(5):
        p = star(rng, (3.0, -2.0), 5.0, 40, 0.3)
        se = shape_errors(FrontState.from_curves([p], 30.0))
        disc = Point(*se["centroid"][0]).buffer(se["radius"][0], quad_segs=4096)
        inter = Polygon(p).intersection(disc).area
        # the 16384-gon misses ~ (2 pi / 16384)^2 / 6 of the disc area: ~2.5e-8 relative
        assert se["intersection"][0] == pytest.approx(inter, rel=1e-6)
    assert shapely.__version__
    # square of side s: the equal-area disc sticks out of each side by a circular segment
    s = 2.0
    sq = np.array([[0, 0], [s, 0], [s, s], [0, s]], float)
    se = shape_errors(FrontState.from_curves([sq], 10.0))
    a = s / 2
    r = s / math.sqrt(math.pi)
    seg = r * r * math.acos(a / r) - a * math.sqrt(r * r - a * a)
    inter = math.pi * r * r - 4 * seg
    assert se["intersection"][0] == pytest.approx(inter, rel=1e-13)
    assert se["error"][0] == pytest.approx(2 * (s * s - inter) / (s * s), rel=1e-12)


def test_shape_error_floor_of_regular_polygons():
    # derived in docs/hybrid.md: e = 4 pi^2 / (9 sqrt 3 m^2) + O(m^-4) for an equal-area m-gon
    for m in (32, 64, 256):
        r = 10.0
        p = circle_polygon((0.0, 0.0), r, 2 * math.pi * r / m)
        assert len(p) == m
        e = shape_errors(FrontState.from_curves([p], 100.0))["error"][0]
        assert e == pytest.approx(4 * math.pi**2 / (9 * math.sqrt(3) * m * m), rel=3.0 / m)


def test_boundary_gap_kernel_matches_brute_force(rng):
    L = 80.0
    cc = rng.uniform(0, L, (40, 2))
    cr = rng.uniform(0.5, 4, 40)
    curves = [star(rng, rng.uniform(0, L, 2), rng.uniform(3, 6), 30, 0.2) for _ in range(4)]
    curves[1] = curves[1][::-1]
    fr = FrontState.from_curves(curves, L)
    ids = np.arange(100, 140)
    circ = {"centers": cc, "radii": cr, "ids": ids}
    segs_a, segs_b, owner = [], [], []
    for k, p in enumerate(curves):
        segs_a += list(p)
        segs_b += list(np.roll(p, -1, axis=0))
        owner += [k] * len(p)
    # circles as queries
    for cut in (math.inf, 3.0):
        g = boundary_gaps(fr, circ, cut=cut)
        ref, ins = naive.boundary_gaps(cc, cr, -1 - np.arange(40), cc, cr, segs_a, segs_b, owner, L)
        close = ref <= cut
        np.testing.assert_allclose(g["gap"][close], ref[close], rtol=0, atol=1e-12)
        assert np.all(g["gap"][~close] > cut)
        np.testing.assert_array_equal(g["inside"][close], ins[close])
    # loops' equal-area circles as queries (own segments skipped)
    se = shape_errors(fr)
    q = {"centers": se["centroid"], "radii": se["radius"], "curve": np.arange(4)}
    g = boundary_gaps(fr, circ, queries=q)
    ref, ins = naive.boundary_gaps(
        se["centroid"], se["radius"], np.arange(4), cc, cr, segs_a, segs_b, owner, L
    )
    np.testing.assert_allclose(g["gap"], ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(g["inside"], ins)
    # effective gaps g - w (u_q + u_t): random speeds, both phases, with and without a cut
    cu = rng.uniform(0, 0.5, (40, 2))
    pu = rng.uniform(0, 0.5, (4, 2))
    seg_u = [pu[o] for o in owner]
    sign = rng.choice([-1, 1], 40)
    circ_s = dict(circ, sign=sign)
    qu = cu[np.arange(40), (sign < 0).astype(int)]
    for w, cut in ((0.0, math.inf), (3.0, math.inf), (3.0, 2.0)):
        g = boundary_gaps(fr, circ_s, cut=cut, horizon=w, speeds={"circles": cu, "curves": pu})
        ref = naive.effective_gaps(
            cc, cr, -1 - np.arange(40), qu, sign < 0, cc, cr, cu, segs_a, segs_b, owner, seg_u,
            L, w,
        )  # fmt: skip
        close = ref <= cut
        assert close.sum() >= 5
        np.testing.assert_allclose(g["effective_gap"][close], ref[close], rtol=0, atol=1e-12)
        assert np.all(g["effective_gap"][~close] > cut)
    q = dict(q, sign=np.array([1, -1, 1, 1]))
    qspeed = rng.uniform(0, 0.3, 4)
    g = boundary_gaps(
        fr, circ_s, queries=q, horizon=2.0,
        speeds={"circles": cu, "curves": pu, "queries": qspeed},
    )  # fmt: skip
    ref = naive.effective_gaps(
        se["centroid"], se["radius"], np.arange(4), qspeed, q["sign"] < 0, cc, cr, cu, segs_a,
        segs_b, owner, seg_u, L, 2.0,
    )  # fmt: skip
    np.testing.assert_allclose(g["effective_gap"], ref, rtol=0, atol=1e-12)


def test_closing_speeds_match_reference(rng):
    from sharpfront.geometry import vertex_geometry

    ring = scenes.cluster_with_hole(P.L, 15.0, 5.0, center=(65.0, 50.0), spacing=1.0)
    curves = [star(rng, (25.0, 50.0), 8.0, 40, 0.1), ring.curve(0), ring.curve(1)]
    fr = FrontState.from_curves(curves, P.L)  # a wavy cluster, a rim, a hole rim (clockwise)
    circ = {"centers": [[20.0, 15.0], [20.0, 85.0]], "radii": [3.0, 7.0], "ids": [10, 11],
            "sign": [1, -1]}  # fmt: skip
    sim = Simulation(fr, P, spacing=1.0, circles=circ)
    _, K, _ = vertex_geometry(sim.front)
    off = sim.front.offsets
    for fs in (0.0, 0.5):
        sp = closing_speeds(sim, fs)
        rc, rp = naive.closing_speeds(
            sim._f, fs, [1, -1], [3.0, 7.0], [K[off[i] : off[i + 1]] for i in range(3)]
        )
        np.testing.assert_allclose(sp["circles"], rc, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(sp["curves"], rp, rtol=1e-14, atol=1e-15)
        assert sp["f_hi"] >= sim._f >= sp["f_lo"]


def test_boundary_gaps_periodic_and_nested():
    L = 40.0
    circ = {
        "centers": np.array([[1.0, 20.0], [38.0, 20.0], [20.0, 20.0], [21.0, 20.0]]),
        "radii": np.array([0.5, 1.0, 6.0, 2.0]),
        "ids": np.array([1, 2, 3, 4]),
    }
    g = boundary_gaps(FrontState.empty(L), circ)
    # 0 and 1 face each other across x = 0: centres 3 apart, gap 3 - 1.5
    assert g["gap"][0] == pytest.approx(1.5, abs=1e-14)
    assert g["partner"][0] == 2
    # 3 lies inside 2: gap 6 - 2 - 1 = 3 to the big rim, counted as inside
    assert g["gap"][3] == pytest.approx(3.0, abs=1e-14)
    assert g["inside"][2] == 1 and g["inside"][3] == 0


# ------------------------------------------------------------------------------ switches
def test_circle_polygon_exact_area_and_centroid():
    for r, h, sign in ((0.7, 1.0, 1), (5.3, 1.0, -1), (40.0, 0.5, 1)):
        p = circle_polygon((3.0, 4.0), r, h, sign)
        fr = FrontState.from_curves([p], 200.0)
        a = fr.signed_areas()[0]
        assert a == pytest.approx(sign * math.pi * r * r, rel=1e-13)
        se = shape_errors(fr)
        np.testing.assert_allclose(se["centroid"][0], (3.0, 4.0), atol=1e-12)
        seg = np.hypot(*(np.roll(p, -1, 0) - p).T)
        assert len(p) >= 8 and (len(p) == 8 or seg.max() <= h * (1 + 1e-12))


def test_demote_promote_round_trip_keeps_area_and_centroid():
    fr = scenes.flower(P.L, 12.0, 0.05, 5, center=(98.0, 50.0), spacing=1.0)
    fr2 = scenes.circle(P.L, 6.0, center=(30.0, 30.0), spacing=1.0)
    front = FrontState.from_curves([fr.curve(0), fr2.curve(0)], P.L, ids=[5, 9])
    sim = Simulation(front, P, spacing=1.0, topology=Topology())
    A0 = sim.area
    se = shape_errors(sim.front)
    ids = demote_curves(sim, [0])
    assert ids == [5]
    c = sim.circles
    assert sim.front.n_curves == 1 and c["ids"].tolist() == [5]
    assert abs(sim.area - A0) <= 1e-13 * A0
    assert math.pi * c["radii"][0] ** 2 == pytest.approx(abs(se["area"][0]), rel=1e-14)
    np.testing.assert_allclose(c["centers"][0], se["centroid"][0] % P.L, atol=1e-12)
    assert sim.event_log.kind[-1] == "demote"
    assert sim.event_log.info[-1].startswith("shape_error=")
    e_logged = float(sim.event_log.info[-1].split("=")[1])
    assert e_logged == pytest.approx(se["error"][0], rel=1e-5)
    promote_circles(sim, [0])
    assert sim.circles["radii"].size == 0
    fr3 = sim.front
    assert sorted(fr3.ids.tolist()) == [5, 9]
    k = int(np.flatnonzero(fr3.ids == 5)[0])
    assert abs(sim.area - A0) <= 1e-13 * A0
    se3 = shape_errors(fr3)
    np.testing.assert_allclose(se3["centroid"][k] % P.L, c["centers"][0], atol=1e-11)
    assert sim.event_log.kind[-1] == "promote"
    # the new polygon runs
    res = sim.run(5.0)
    assert res.success and abs(sim.area - A0) <= 1e-12 * A0


def test_circles_model_demotes_every_loop_and_auto_default():
    fr = scenes.circles(P.L, [(20.0, 20.0), (60.0, 60.0)], [5.0, 7.0], spacing=1.0)
    sim = Simulation(fr, P, spacing=1.0, model="circles")
    assert sim.front.n_curves == 0 and sim.circles["radii"].size == 2
    assert sim.event_log.count("demote") == 2 and sim.switcher is None
    sim2 = Simulation(fr, P, spacing=1.0, model="auto")
    assert isinstance(sim2.switcher, ModelSwitcher)
    # the default: "auto" with a topology hook (or a switcher), "polygons" without
    sim3 = Simulation(fr, P, spacing=1.0)
    assert sim3.model == "polygons" and sim3.switcher is None and len(sim3.event_log) == 0
    sim4 = Simulation(fr, P, spacing=1.0, topology=Topology())
    assert sim4.model == "auto" and isinstance(sim4.switcher, ModelSwitcher)
    sw = ModelSwitcher()
    sim5 = Simulation(fr, P, spacing=1.0, switcher=sw)
    assert sim5.model == "auto" and sim5.switcher is sw
    sim6 = Simulation(fr, P, spacing=1.0, topology=Topology(), model="polygons")
    assert sim6.model == "polygons" and sim6.switcher is None


def _demotion_threshold(sw, sim):
    """Gap above which two equal round loops are demoted by ``sw`` (the rule of the class doc):
    g - hysteresis * dt * (u1 + u2) >= hysteresis * margin, dt = safety * margin / v."""
    sp = closing_speeds(sim, sw.f_slack)
    margin = sw.resolved_margin(sim.spacing)
    dt = sw.safety * margin / sw.speed_bound(sim, sp)
    return sw.hysteresis * margin + sw.hysteresis * dt * 2 * sp["curves"][:, 0].max()


def test_no_demotion_when_a_neighbour_is_within_the_margin():
    sw = ModelSwitcher(tolerance=0.02, margin=2.0, hysteresis=2.0)
    # two equal growing clusters (reservoir closure, f > 1/R): the threshold includes their
    # approach over the horizon; just below it neither is demoted, just above both are
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=300.0)
    fr = scenes.two_circles(p.L, 10.0, 10.0, 3.0, spacing=1.0)
    sim = Simulation(fr, p, "reservoir", spacing=1.0, topology=Topology())
    assert np.all(closing_speeds(sim, sw.f_slack)["curves"][:, 0] > 0.05)
    thr = _demotion_threshold(sw, sim)
    assert thr > 4.0 + 0.2  # the approach term counts
    for gap, expect in ((thr - 0.1, 0), (thr + 0.1, 2)):
        fr = scenes.two_circles(p.L, 10.0, 10.0, gap, spacing=1.0)
        sim = Simulation(fr, p, "reservoir", spacing=1.0, topology=Topology())
        assert _demotion_threshold(sw, sim) == pytest.approx(thr, rel=1e-6)
        _, demoted = sw.check(sim)
        assert len(demoted) == expect, (gap, thr)
    # two equal clusters in the area closure: f is the perimeter-weighted mean curvature, so
    # f - K = 0 to round-off at every marker (neither grows); without f_slack no approach,
    # threshold = hysteresis * margin
    for gap, expect in ((3.9, 0), (4.1, 2)):
        fr = scenes.two_circles(P.L, 8.0, 8.0, gap, spacing=1.0)
        sim = Simulation(fr, P, spacing=1.0, topology=Topology())
        sw0 = ModelSwitcher(tolerance=0.02, margin=2.0, hysteresis=2.0, f_slack=0.0)
        assert closing_speeds(sim, 0.0)["curves"][:, 0].max() <= 1e-12
        assert len(sw0.check(sim)[1]) == expect, gap
    # a circle near a polygon is promoted; far from it, it stays a circle
    for gap, expect in ((1.5, 1), (3.5, 0)):
        fr = scenes.ellipse(P.L, 12.0, 6.0, center=(50.0, 50.0), spacing=1.0)
        circ = {"centers": [[62.0 + gap + 3.0, 50.0]], "radii": [3.0], "ids": [7], "sign": [1]}
        sim = Simulation(fr, P, spacing=1.0, topology=Topology(), circles=circ)
        promoted, demoted = sw.check(sim)
        assert len(promoted) == expect and demoted == []
    # a cluster holding a hole is not demoted; the round hole, far from the rim, only with
    # demote_holes=True (by default hole rims stay polygons)
    fr = scenes.cluster_with_hole(P.L, 15.0, 4.0, spacing=1.0)
    sim = Simulation(fr, P, spacing=1.0, topology=Topology())
    assert sw.check(sim) == ([], [])
    swh = ModelSwitcher(tolerance=0.02, margin=2.0, hysteresis=2.0, demote_holes=True)
    _, demoted = swh.check(sim)
    assert len(demoted) == 1
    assert sim.circles["sign"].tolist() == [-1] and sim.front.n_curves == 1
    # the next check comes after safety * margin / v, capped by check_every
    for cap in (0.5, 100.0):
        sw2 = ModelSwitcher(margin=2.0, check_every=cap)
        sw2.check(sim)
        v = sw2.speed_bound(sim)
        assert v >= abs(sim._f) > 0
        dt = min(cap, sw2.safety * 2.0 / v)
        assert sw2._next_check - sim.t == pytest.approx(dt, rel=1e-12)
    # margin must exceed the contact distance
    with pytest.raises(ValueError, match="margin"):
        ModelSwitcher(margin=1.0).check(sim)
    # protected ids and non-round loops stay polygons
    fr = scenes.circles(P.L, [(20.0, 20.0), (70.0, 70.0)], [6.0, 6.0], spacing=1.0)
    sim = Simulation(fr, P, spacing=1.0)
    assert ModelSwitcher(protect=[0]).check(sim)[1] == [1]
    sim = Simulation(scenes.flower(P.L, 10.0, 0.2, 4, spacing=1.0), P, spacing=1.0)
    assert ModelSwitcher(tolerance=0.02).check(sim)[1] == []


def test_shrinking_neighbours_stay_circles():
    """Two small clusters 1.3 spacings apart next to a big one: both shrink, so they never
    approach — "auto" keeps them circles at a gap far below the old fixed margin (3 h), and the
    all-polygon run does not merge them either."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=120.0)
    cs = [(30.0, 60.0), (30.0 + 11.3, 60.0), (85.0, 60.0)]
    fr = scenes.circles(p.L, cs, [5.0, 5.0, 16.0], spacing=1.0)
    out = {}
    for model in ("auto", "polygons"):
        sim = Simulation(fr, p, spacing=1.0, topology=Topology(), model=model)
        watch = _GapWatch()
        res = sim.run(40.0, trackers=[watch])
        assert res.success, res.message
        out[model] = sim
    auto = out["auto"]
    assert auto.event_log.count("promote") == 0 and auto.event_log.count("merge") == 0
    assert out["polygons"].event_log.count("merge") == 0
    assert auto.switcher.n_demoted == 3 and auto.switcher.min_circle_gap > 1.3
    assert auto.event_log.count("vanish") == 2  # both small ones shrank away


class _GapWatch(Tracker):
    """Records the smallest boundary gap between any circle and any other interface."""

    def __init__(self):
        super().__init__(0.25)
        self.min_gap = math.inf
        self.n = 0

    def handle(self, model, t):
        c = model.circles
        if c["radii"].size:
            g = boundary_gaps(model.front, c)["gap"]
            self.min_gap = min(self.min_gap, float(g.min()))
            self.n += 1


def test_promotion_happens_before_contact():
    # reservoir closure, large box: every cluster grows (f > 1/R) and neighbours close in
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=150.0)
    circ = {
        "centers": [[50.0, 75.0], [50.0 + 20.0 + 8.0, 75.0], [50.0, 75.0 + 20.0 + 6.0]],
        "radii": [10.0, 10.0, 10.0],
        "ids": [1, 2, 3],
        "sign": [1, 1, 1],
    }
    sim = Simulation(
        FrontState.empty(p.L), p, "reservoir", spacing=1.0, topology=Topology(), circles=circ,
        model="auto",
    )  # fmt: skip
    watch = _GapWatch()
    res = sim.run(80.0, trackers=[watch])
    assert res.success, res.message
    ev = sim.event_log
    kinds = ev.kind
    assert kinds.count("promote") == 3
    assert kinds.count("merge") == 2
    # every circle was promoted (earlier in the log) before it took part in a merger
    promoted_at = {ev.parents[k][0]: k for k in range(len(ev)) if kinds[k] == "promote"}
    for k in (k for k in range(len(ev)) if kinds[k] == "merge"):
        for pid in set(ev.parents[k]) & {1, 2, 3}:
            assert promoted_at[pid] < k and ev.time[promoted_at[pid]] < ev.time[k]
    sw = sim.switcher
    margin = sw.resolved_margin(sim.spacing)
    d = Topology().distances(sim.spacing)[0]
    t_merge = min(ev.time[k] for k in range(len(ev)) if kinds[k] == "merge")
    for t, info in ((t, i) for t, k, i in zip(ev.time, kinds, ev.info) if k == "promote"):
        gap = float(info.split("gap=")[1])
        # promoted at an effective gap < margin: the raw gap is above the contact distance;
        # between round interfaces (before the first merger) also below margin + the pair's
        # approach over one check (each closes at most safety * margin); after a merger the
        # neck of the new polygon is fast, so circles near it are promoted earlier
        assert d < gap
        if t < t_merge:
            assert gap < margin * (1 + 2 * sw.safety)
    # circles never overlapped anything while they were circles
    assert watch.n > 10 and watch.min_gap > d
    assert sim.observables()["clusters"] == 1


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_conservation_across_switches(closure, rng):
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=200.0)
    fr = scenes.random_circles(
        p.L, area_fraction=0.12, radius_sampler=lambda r, n: r.uniform(3.0, 9.0, n), rng=rng,
        min_gap=1.0, spacing=1.0,
    )  # fmt: skip
    sw = ModelSwitcher(margin=3.0)
    sim = Simulation(fr, p, closure, spacing=1.0, topology=Topology(), model="auto", switcher=sw)
    res = sim.run(250.0)
    assert res.success, res.message
    infos = sim.event_log.info
    kinds = sim.event_log.kind
    n_dem = sum(k == "demote" and i.startswith("shape_error") for k, i in zip(kinds, infos))
    n_pro = kinds.count("promote")
    assert n_dem >= 10 and n_pro >= 1 and sw.n_demoted == n_dem and sw.n_promoted == n_pro
    if closure == "area":
        dev = np.abs(res.area - res.area[0]) / res.area[0]
    else:
        dev = np.abs(res.area / p.box_area + res.ng - p.eps) / p.eps
    assert dev.max() <= 1e-12


def test_circles_model_matches_circle_ensemble(rng):
    from sharpfront.ensemble import CircleEnsemble

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=200.0)
    centers, radii = scenes.random_circles(
        p.L, area_fraction=0.1, radius_sampler=lambda r, n: r.uniform(3.0, 9.0, n), rng=rng,
        as_polygons=False, min_gap=1.0,
    )  # fmt: skip
    fr = scenes.circles(p.L, centers, radii, spacing=1.0)
    r0 = np.sqrt(np.abs(fr.signed_areas()) / np.pi)
    ens = CircleEnsemble(r0, p)
    ens.run(t_end=200.0)
    rb = np.sort(ens.radii)
    # the tolerances date from the linearised circle step (second order in dt: 1.2e-3 at
    # 0.5, 4.8e-5 at 0.1); with circle scheme 1 (vanish="ode", the default) the error is
    # ~4e-7 at both (sixth session, another seed: 3.7e-7 at the default step, which for
    # circles alone is min(100 h^2, h/|f|): 37 steps to t = 200 instead of 403)
    for dt, rtol in ((None, 2e-3), (0.1, 1e-4)):
        sim = Simulation(fr, p, spacing=1.0, model="circles", dt=dt)
        sim.run(200.0)
        ra = np.sort(sim.circles["radii"])
        assert ra.size == rb.size and ra.size < r0.size
        np.testing.assert_allclose(ra, rb, rtol=rtol)


# ------------------------------------------------------------------------------ bad input
def test_bad_input():
    with pytest.raises(ValueError, match="tolerance"):
        ModelSwitcher(tolerance=-0.1)
    with pytest.raises(TypeError, match="tolerance"):
        ModelSwitcher(tolerance="0.1")
    with pytest.raises(ValueError, match="margin"):
        ModelSwitcher(margin=0.0)
    with pytest.raises(ValueError, match="safety"):
        ModelSwitcher(safety=0.0)
    with pytest.raises(ValueError, match="f_slack"):
        ModelSwitcher(f_slack=-0.1)
    with pytest.raises(ValueError, match="margin_factor"):
        ModelSwitcher(margin_factor=-1.0)
    with pytest.raises(ValueError, match="hysteresis"):
        ModelSwitcher(hysteresis=0.5)
    with pytest.raises(ValueError, match="check_every"):
        ModelSwitcher(check_every=-1.0)
    with pytest.raises(TypeError, match="demote"):
        ModelSwitcher(demote=1)
    with pytest.raises(TypeError, match="protect"):
        ModelSwitcher(protect=3)
    fr = scenes.circle(P.L, 5.0, spacing=1.0)
    with pytest.raises(ValueError, match="model"):
        Simulation(fr, P, model="hybrid")
    with pytest.raises(ValueError, match="switcher"):
        Simulation(fr, P, model="polygons", switcher=ModelSwitcher())
    with pytest.raises(TypeError, match="switcher"):
        attach_model(None, "auto", switcher=object())
    with pytest.raises(ValueError, match="radius"):
        circle_polygon((0, 0), -1.0, 1.0)
    with pytest.raises(ValueError, match="spacing"):
        circle_polygon((0, 0), 1.0, 0.0)
    with pytest.raises(ValueError, match="sign"):
        circle_polygon((0, 0), 1.0, 1.0, sign=0)
    with pytest.raises(ValueError, match="center"):
        circle_polygon((0, np.nan), 1.0, 1.0)
    with pytest.raises(TypeError, match="front"):
        shape_errors(np.zeros((4, 2)))
    circ = {"centers": [[1.0, 1.0]], "radii": [1.0]}
    with pytest.raises(ValueError, match="horizon"):
        boundary_gaps(FrontState.empty(P.L), circ, horizon=-1.0)
    with pytest.raises(ValueError, match="cut"):
        boundary_gaps(FrontState.empty(P.L), circ, cut=-1.0)
    with pytest.raises(ValueError, match=r"speeds\['circles'\]"):
        boundary_gaps(FrontState.empty(P.L), circ, speeds={"circles": [[-1.0, 0.0]]})
    with pytest.raises(ValueError, match=r"speeds\['circles'\]"):
        boundary_gaps(FrontState.empty(P.L), circ, speeds={"circles": [1.0, 0.0, 2.0]})
    sim = Simulation(fr, P, spacing=1.0)
    with pytest.raises(ValueError, match="curves"):
        demote_curves(sim, [3])
    with pytest.raises(ValueError, match="index"):
        promote_circles(sim, [0])


class _Snapshot(Tracker):
    """Stores ``snapshot_arrays`` at given times (what the runner's storage does)."""

    def __init__(self, times):
        super().__init__(TimeList(times))
        self.arrays = {}

    def handle(self, model, t):
        self.arrays[float(t)] = model.snapshot_arrays()


@pytest.mark.parametrize("model", ["auto", "polygons"])
@pytest.mark.parametrize("vanish", ["ode", "exact"])
def test_restart_with_switcher_is_bitwise_identical(vanish, model, rng):
    """A run with model="auto", restarted from a mid-run snapshot, ends bit for bit where the
    uninterrupted run ends: the switcher's schedule (next check time) travels in the
    snapshot; without it the restart checks at once and the switch times drift."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=150.0)
    fr = scenes.random_circles(
        p.L, area_fraction=0.15, radius_sampler=lambda r, n: r.uniform(3.0, 8.0, n), rng=rng,
        min_gap=1.0, spacing=1.0,
    )  # fmt: skip
    times = [13.7, 41.3, 80.0]
    opts = dict(spacing=1.0, model=model, vanish=vanish)
    sim = Simulation(fr, p, topology=Topology(), **opts)
    snap = _Snapshot(times)
    res = sim.run(80.0, trackers=[snap])
    assert res.success, res.message
    n_switch = sim.event_log.count("promote") + sim.event_log.count("demote")
    assert (n_switch > 10 or model == "polygons") and sim.event_log.count("merge") >= 1
    for ts in times[:2]:
        a = snap.arrays[ts]
        assert model == "polygons" or float(a["switcher_next_check"]) > ts
        opts2 = {k: v for k, v in opts.items() if k != "spacing"}
        sim2 = Simulation.from_snapshot_arrays(a, p, topology=Topology(), **opts2)
        sim2.run(80.0, trackers=[_Snapshot([t for t in times if t > ts])])
        b, c = sim.snapshot_arrays(), sim2.snapshot_arrays()
        assert b.keys() == c.keys()
        for k in b:
            np.testing.assert_array_equal(b[k], c[k], err_msg=f"{k} after restart at {ts}")
        # the events after the restart are the same, at the same times
        ev, ev2 = sim.event_log, sim2.event_log
        later = [k for k in range(len(ev)) if ev.time[k] > ts]
        assert len(later) == len(ev2) > 0
        for k2, k in enumerate(later):
            assert (ev.time[k], ev.kind[k], ev.parents[k]) == (ev2.time[k2], ev2.kind[k2],
                                                              ev2.parents[k2])  # fmt: skip


def test_scene_auto_runs_hybrid_and_resumes_bitwise(tmp_path):
    """Scene files: ``model.kind = "auto"`` on a shape-free polygon generator (the up-quench
    hand-over) runs ``Simulation(model="auto")``; a crash and ``resume`` give the same folder
    bit for bit (the switcher's schedule is in the snapshots). ``kind = "polygons"`` or a
    shape-imposing generator runs pure polygons."""
    from test_runner import Crash, assert_same_folders

    from sharpfront.runner import resume, run_scene
    from sharpfront.scenefile import simulation_model, validate_scene

    scene = {
        "scene": {"name": "cont"},
        "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 128.0},
        "initial": {"generator": "continuum", "args": {"t_start": 150.0}},
        "model": {"closure": "reservoir"},
        "run": {"t_end": 400.0, "output": "fixed", "interval": 50.0, "seed": 1},
        "output": {"plots": False},
    }
    assert simulation_model(validate_scene(scene)) == "auto"
    shaped = dict(
        scene, initial={"generator": "flower", "args": {"R0": 20.0, "amplitude": 0.2, "k": 5}}
    )
    assert simulation_model(validate_scene(shaped)) == "polygons"
    explicit = dict(scene, model={"kind": "polygons", "closure": "reservoir"})
    assert simulation_model(validate_scene(explicit)) == "polygons"
    a = run_scene(scene, out_dir=tmp_path / "a", progress=False)
    assert a.status == "finished"
    kinds = list(a.events.kind)
    assert kinds.count("demote") >= 1  # round, isolated clusters became circles
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene, out_dir=tmp_path / "b", progress=False, trackers=[Crash(270.0)])
    resume(tmp_path / "b", progress=False)
    assert_same_folders(tmp_path / "a", tmp_path / "b")


def _shaped_scene():
    """A circle carrying an imposed mode-3 perturbation (amplitude 2.5 % of R: shape error
    ~0.03, below the tolerance, ~60 floors), a plain round circle, and a cluster holding a
    round hole, all far apart."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=200.0)
    parts = [
        scenes.circle_mode(p.L, 12.0, 3, 0.3, center=(50.0, 50.0), spacing=1.0),
        scenes.circles(p.L, [(150.0, 150.0)], [10.0], spacing=1.0),
        scenes.cluster_with_hole(p.L, 15.0, 5.0, center=(50.0, 150.0), spacing=1.0),
    ]
    curves = [f.curve(c) for f in parts for c in range(f.n_curves)]
    return p, FrontState.from_curves(curves, p.L)


def test_default_auto_keeps_imposed_shapes_and_holes_as_polygons():
    """The default ("auto" with a hook): the imposed perturbation and the hole rim stay
    polygons, the round circle becomes a circle; with keep_shaped=None and demote_holes=True
    all three round-enough loops are demoted. The kept ids travel in the snapshot."""
    p, fr = _shaped_scene()
    se = shape_errors(fr)
    m = np.diff(fr.offsets)
    floor = 4 * math.pi**2 / (9 * math.sqrt(3) * m**2)
    assert 0.01 < se["error"][0] < 0.2 and se["error"][0] > 10 * floor[0]
    assert np.all(se["error"][1:] < 1.5 * floor[1:])  # the regular polygons sit at the floor
    sim = Simulation(fr, p, spacing=1.0, topology=Topology())
    assert sim.model == "auto"
    snap = _Snapshot([2.0])
    assert sim.run(4.0, trackers=[snap]).success
    ids = fr.ids
    assert sorted(sim.front.ids.tolist()) == sorted([ids[0], ids[2], ids[3]])
    assert sim.circles["ids"].tolist() == [ids[1]]
    assert snap.arrays[2.0]["switcher_shaped"].tolist() == [ids[0]]
    sim2 = Simulation.from_snapshot_arrays(snap.arrays[2.0], p, topology=Topology())
    assert sim2.model == "auto" and sim2.switcher._shaped == frozenset([int(ids[0])])
    sim2.run(4.0)
    for k, v in sim.snapshot_arrays().items():
        np.testing.assert_array_equal(v, sim2.snapshot_arrays()[k], err_msg=k)
    # a snapshot taken before the first check (no schedule yet) decides at its own first check
    ref = Simulation(fr, p, spacing=1.0, topology=Topology())
    a0 = ref.snapshot_arrays()
    assert "switcher_shaped" not in a0 and np.isnan(a0["switcher_next_check"])
    sim0 = Simulation.from_snapshot_arrays(a0, p, topology=Topology())
    ref.run(4.0)
    sim0.run(4.0)
    assert sim0.switcher._shaped == frozenset([int(ids[0])])
    for k, v in ref.snapshot_arrays().items():
        np.testing.assert_array_equal(v, sim0.snapshot_arrays()[k], err_msg=f"from t=0: {k}")
    # everything round enough demoted when asked
    sw = ModelSwitcher(keep_shaped=None, demote_holes=True)
    sim3 = Simulation(fr, p, spacing=1.0, topology=Topology(), switcher=sw)
    assert sim3.run(1.0).success
    assert sim3.front.ids.tolist() == [ids[2]]  # the rim holds the hole circle: a polygon
    assert sorted(sim3.circles["sign"].tolist()) == [-1, 1, 1]
    with pytest.raises(ValueError, match="keep_shaped"):
        ModelSwitcher(keep_shaped=0.5)
    with pytest.raises(TypeError, match="demote_holes"):
        ModelSwitcher(demote_holes=1)


def test_restart_with_the_default_model_continues_the_snapshot_model(rng):
    """``from_snapshot_arrays`` without ``model`` continues the model of the snapshot (a
    polygons run stays polygons even with a hook; an auto run stays auto), bit for bit."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=120.0)
    fr = scenes.random_circles(
        p.L, area_fraction=0.15, radius_sampler=lambda r, n: r.uniform(3.0, 8.0, n), rng=rng,
        min_gap=1.0, spacing=1.0,
    )  # fmt: skip
    for model in ("polygons", "auto"):
        sim = Simulation(fr, p, spacing=1.0, topology=Topology(), model=model)
        snap = _Snapshot([10.0])
        assert sim.run(20.0, trackers=[snap]).success
        a = snap.arrays[10.0]
        assert ("switcher_next_check" in a) == (model == "auto")
        sim2 = Simulation.from_snapshot_arrays(a, p, topology=Topology())
        assert sim2.model == model
        sim2.run(20.0)
        b, c = sim.snapshot_arrays(), sim2.snapshot_arrays()
        assert b.keys() == c.keys()
        for k in b:
            np.testing.assert_array_equal(b[k], c[k], err_msg=f"{model}: {k}")


def test_switcher_stops_do_not_force_full_contact_checks(rng, monkeypatch):
    """A chunk that stops at a switcher check runs no local contact check of every curve
    (ModelSwitcher.full_contact_check = False): full checks come only from the run start, the
    other trackers' times and t_end. With the attribute set back to True (the behaviour of
    any other tracker) every switcher stop adds one; the switches stay safe either way."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=150.0)
    fr = scenes.random_circles(
        p.L, area_fraction=0.15, radius_sampler=lambda r, n: r.uniform(3.0, 8.0, n), rng=rng,
        min_gap=1.0, spacing=1.0,
    )  # fmt: skip
    grid = [10.0, 20.0, 30.0]
    orig = Topology.check_local
    counts = {}

    def counting(self, front, spacing, curves, U, lim):
        full = np.unique(np.asarray(curves)).size == front.n_curves
        counts["full"] = counts.get("full", 0) + full
        return orig(self, front, spacing, curves, U, lim)

    monkeypatch.setattr(Topology, "check_local", counting)
    out = {}
    for flag in (False, True):
        monkeypatch.setattr(ModelSwitcher, "full_contact_check", flag)
        counts.clear()
        sim = Simulation(fr, p, "area", spacing=1.0, topology=Topology(), model="auto")
        res = sim.run(40.0, trackers=[_Snapshot(grid)])
        assert res.success, res.message
        sw = sim.switcher
        assert sw.n_checks > 2 * len(grid) and sw.n_promoted + sw.n_demoted > 10
        assert sw.min_circle_gap > Topology().distances(1.0)[0] and sw.n_f_violations == 0
        out[flag] = (counts.get("full", 0), sw.n_checks)
    n_stops = 1 + len(grid) + 1  # run start, the tracker's times, t_end
    full_off = out[False][0]
    full_on, checks_on = out[True]
    # measured (this seed): 7 full checks against 28. Besides the stops, a check of the due
    # curves covers every curve by coincidence when only one or two polygons are left (2 here)
    assert full_off <= n_stops + 2
    assert full_on >= full_off + checks_on // 2


def test_boundary_gaps_with_targets_reaching_across_the_box(rng):
    """A few fast targets whose reach (extent + horizon * speed) spans the box among many slow
    ones: the kernel's grid is coarsened instead of entering them in every cell, and the
    effective gaps still match the pair-by-pair reference."""
    L = 60.0
    cc = rng.uniform(0, L, (300, 2))
    cr = rng.uniform(0.3, 1.0, 300)
    curves = [star(rng, rng.uniform(0, L, 2), 6.0, 120, 0.1), star(rng, (30, 30), 4.0, 40, 0.2)]
    fr = FrontState.from_curves(curves, L)
    circ = {"centers": cc, "radii": cr, "ids": np.arange(300) + 10, "sign": np.ones(300, int)}
    cu = np.zeros((300, 2))
    # curve 0 "reaches" 40 w across the box: its 120 segments would fill all ~20^2 cells each
    # (48 000 entries against the kernel's limit of 64 per target, ~29 000): coarsened grid
    pu = np.array([[40.0, 40.0], [0.0, 0.0]])
    segs_a, segs_b, owner = [], [], []
    for k, p in enumerate(curves):
        segs_a += list(p)
        segs_b += list(np.roll(p, -1, axis=0))
        owner += [k] * len(p)
    seg_u = [pu[o] for o in owner]
    w, cut = 2.0, 1.5
    g = boundary_gaps(fr, circ, cut=cut, horizon=w, speeds={"circles": cu, "curves": pu})
    ref = naive.effective_gaps(
        cc, cr, -1 - np.arange(300), np.zeros(300), np.zeros(300, bool), cc, cr, cu, segs_a,
        segs_b, owner, seg_u, L, w,
    )  # fmt: skip
    close = ref <= cut
    assert close.sum() > 100  # curve 0 closes on most circles within w
    np.testing.assert_allclose(g["effective_gap"][close], ref[close], rtol=0, atol=1e-12)
    assert np.all(g["effective_gap"][~close] > cut)


# ------------------------------------------------------------------------------ sixth session
def _ring_of_circles(center, rim, gaps, radii, angles):
    """Circles outside a disc of radius ``rim`` at ``center``, boundary gaps ``gaps``."""
    c = np.asarray(center, float)
    d = rim + np.asarray(gaps, float) + np.asarray(radii, float)
    return c + d[:, None] * np.c_[np.cos(angles), np.sin(angles)]


def test_product_check_promotes_exactly_the_circles_closing_on_the_products():
    """The re-check after a topology event (``ModelSwitcher._product_check``): the circles
    whose effective gap over ``w`` to the event's products (segments of those curves only,
    speeds from ``closing_speeds``) is below the margin are promoted, against the
    pair-by-pair numpy reference; circles close to another curve, or to each other, are left
    to the scheduled check (they were covered by the last full check)."""
    L = 120.0
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    curves = [circle_polygon((40.0, 60.0), 10.0, 1.0), circle_polygon((88.0, 60.0), 8.0, 1.0)]
    fr = FrontState.from_curves(curves, L, ids=[1, 2])
    n0 = 8
    ang = np.linspace(0, 2 * np.pi, n0, endpoint=False) + 0.3
    gaps0 = np.array([0.6, 0.9, 1.2, 1.5, 1.8, 2.4, 3.5, 6.0])
    r0 = np.array([3.0, 4.0, 3.5, 5.0, 3.0, 4.5, 3.2, 4.0])
    c0 = _ring_of_circles((40.0, 60.0), 10.0, gaps0, r0, ang)
    # near the other curve (not a product), and a close pair of circles far from both
    c1 = _ring_of_circles((88.0, 60.0), 8.0, [0.5], [3.0], [0.0])
    c2 = np.array([[60.0, 15.0], [60.0 + 3.0 + 3.0 + 0.4, 15.0]])
    centers = np.vstack([c0, c1, c2])
    radii = np.r_[r0, 3.0, 3.0, 3.0]
    k = radii.size
    circ = {"centers": centers, "radii": radii, "ids": np.arange(k) + 10, "sign": np.ones(k)}
    sw = ModelSwitcher()
    sim = Simulation(
        fr, p, "area", spacing=1.0, topology=Topology(), circles=circ, model="auto", switcher=sw
    )
    w = 2.0
    sp = closing_speeds(sim, sw.f_slack)
    qu = sp["circles"][:, 0]
    a = curves[0]
    ref = naive.effective_gaps(
        centers, radii, -1 - np.arange(k), qu, np.zeros(k, bool), np.zeros((0, 2)), [], [],
        list(a), list(np.roll(a, -1, axis=0)), [0] * len(a), [sp["curves"][0]] * len(a), L, w,
    )  # fmt: skip
    margin = sw.resolved_margin(1.0)
    assert np.all(np.abs(ref - margin) > 1e-6)  # no decision within round-off
    want = sorted(int(i) for i in circ["ids"][ref < margin])
    assert 2 <= len(want) < n0  # some of the ring, not all of it
    full = boundary_gaps(sim.front, sim.circles, cut=margin, horizon=w, speeds=sp)
    # a full check would also promote the circle at the other curve and the close pair
    assert {18, 19, 20} <= set(int(i) for i in circ["ids"][full["effective_gap"] < margin])
    got = sw._product_check(sim, w, {1})
    assert sorted(got) == want
    assert sorted(sim.front.ids[2:].tolist()) == want  # appended as polygons, same ids
    assert sorted(set(circ["ids"].tolist()) - set(sim.circles["ids"].tolist())) == want
    assert sim.event_log.kind.count("promote") == len(want)
    assert sw.n_product_checks == 1 and sw.n_promoted == len(want)


def test_event_recheck_only_after_events_with_products(rng):
    """``on_event``: switches and circle vanishings trigger nothing; a merger (products
    logged as its children) triggers the product check, not a full one."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=150.0)
    circ = {
        "centers": [[50.0, 75.0], [50.0 + 20.0 + 8.0, 75.0], [50.0, 75.0 + 20.0 + 6.0]],
        "radii": [10.0, 10.0, 10.0],
        "ids": [1, 2, 3],
        "sign": [1, 1, 1],
    }
    sw = ModelSwitcher()
    calls = []
    orig_check, orig_prod = sw.check, sw._product_check
    sw.check = lambda sim, horizon=None: (
        calls.append(("check", horizon)) or orig_check(sim, horizon)
    )
    sw._product_check = lambda sim, w, ids: (
        calls.append(("product", set(ids))) or orig_prod(sim, w, ids)
    )
    sim = Simulation(
        FrontState.empty(p.L), p, "reservoir", spacing=1.0, topology=Topology(), circles=circ,
        model="auto", switcher=sw,
    )  # fmt: skip
    res = sim.run(80.0)
    assert res.success, res.message
    ev = sim.event_log
    merges = [i for i, k in enumerate(ev.kind) if k == "merge"]
    assert len(merges) == 2
    assert all(h is None for kind, h in calls if kind == "check")  # no full re-check
    prods = [ids for kind, ids in calls if kind == "product"]
    # (a merger at a scheduled check's own time needs no re-check: that check follows)
    assert len(prods) >= 1
    assert all(any(ids == set(ev.children[i]) for i in merges) for ids in prods)
    assert sw.n_product_checks == len(prods)


def test_step_rule_ignores_circles_under_the_switching_models():
    """With circle scheme 1 (``vanish="ode"``: the circles' own RK4 substeps inside the
    step) the step of ``"auto"`` and ``"circles"`` comes from the polygons alone; the
    ``"polygons"`` model, and ``vanish="exact"``, keep the smallest circle in the rule."""
    from sharpfront.stepper import default_dt

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=120.0)
    fr = FrontState.from_curves([circle_polygon((40.0, 60.0), 30.0, 1.0)], p.L)
    circ = {"centers": [[100.0, 100.0]], "radii": [2.0], "ids": [7], "sign": [1]}
    for model, vanish, rho in (
        ("polygons", "ode", 2.0),
        ("auto", "ode", 30.0),
        ("auto", "exact", 2.0),
    ):
        sim = Simulation(
            fr, p, "area", spacing=1.0, topology=Topology(), circles=circ, model=model,
            vanish=vanish,
        )  # fmt: skip
        assert sim.dt == pytest.approx(default_dt(1.0, rho, sim._f), rel=1e-9), (model, vanish)
    sim = Simulation(FrontState.empty(p.L), p, "area", spacing=1.0, circles=circ, model="circles")
    assert sim.dt == default_dt(1.0, math.inf, sim._f)  # circles alone: min(100 h^2, h/|f|)


def test_median_helper_is_numpy_median_bit_for_bit(rng):
    from sharpfront.hybrid import _median

    for n in (1, 2, 3, 4, 7, 64, 999, 1000):
        for _ in range(20):
            x = rng.standard_normal(n) * rng.uniform(0.1, 100.0)
            assert _median(x) == float(np.median(x))
