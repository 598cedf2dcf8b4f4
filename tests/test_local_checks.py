"""Local (per-curve) contact checks: Topology(local_checks=True) and the Simulation's limits.

The guarantee (docs/topology.md section 2): no curve moves past its limit, so no two pieces of
front come closer than d/2 before one of their curves is checked again; a contact is found at
a gap in [d/2, d). Checked here against a brute-force reference of the limit update, on random
scenes through many events (the front after every compiled chunk: no crossing, no pair of
distant parts below 0.45 d), on scenes built so that only one of two approaching loops is due,
and against the global check's event sequence.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from naive_local_checks import naive_limits
from naive_topology import random_scene

from sharpfront import Params, Simulation, _spatial, stepper
from sharpfront.events import EventLog
from sharpfront.front import FrontState
from sharpfront.topology import Topology
from sharpfront.validity import check_front


def _monitor(monkeypatch, sim, gap_frac=0.45):
    """After every compiled chunk of ``sim``: crossings / invalid fronts and pairs of distant
    parts closer than ``gap_frac * d`` (d = the spacing here) are recorded."""
    found = {"invalid": [], "close": [], "chunks": 0}
    adv0 = stepper.StepperState.advance

    def adv(self, *a, **k):
        r = adv0(self, *a, **k)
        if r[0] and sim.state is self and self.offsets.size > 1:
            found["chunks"] += 1
            fr = FrontState._trusted(
                self.X.copy(),
                self.offsets.copy(),
                sim._L,
                sim._winding,
                sim._ids,
                sim._background,
                sim._next_id,
            )
            probs = check_front(fr)
            if probs:
                found["invalid"].append((sim.t, probs[:2]))
            d = sim.spacing
            g = _spatial.close_segment_pairs(fr, gap_frac * d, 2.0 * d)[3]
            if g.size:
                found["close"].append((sim.t, float(g.min())))
        return r

    monkeypatch.setattr(stepper.StepperState, "advance", adv)
    return found


# ---------------------------------------------------------------------------- limit update
@pytest.mark.parametrize("seed", range(6))
def test_limit_update_matches_reference(seed):
    rng = np.random.default_rng(1000 + seed)
    front, _ = random_scene(rng, L=40.0, h=1.0, n_max=6, max_overlap=0.0)
    n = front.n_curves
    top = Topology(local_checks=True, escape_fraction=None)
    d = 1.0
    U = rng.uniform(0.0, 5.0, n)
    lim0 = U + rng.uniform(0.0, 2.0, n)
    Q = np.flatnonzero(rng.uniform(size=n) < 0.5)
    if Q.size == 0:
        Q = np.array([0])
    lim = lim0.copy()
    due = top.check_local(front, 1.0, Q, U, lim)
    ref, contact = naive_limits(front, Q, U, lim0, d, 3.0 * d, 2.0 * d)
    np.testing.assert_allclose(lim, ref, rtol=0, atol=1e-12)
    # limits of curves outside Q only ever tighten; every checked curve gets slack > 0
    out = np.setdiff1d(np.arange(n), Q)
    assert np.all(lim[out] <= lim0[out])
    assert np.all(lim[Q] > U[Q])
    if contact:
        assert due
    if due and not contact:  # then only a vanishing loop can be the reason
        assert top._last[5] is None


def test_partner_limit_is_tightened():
    """Only curve 0 is due; its neighbour at gap 1.5 d (not due, large old limit) gets
    U_1 + (g - d/2)/2: a check that only reset the due curves would let both close the gap."""
    from sharpfront import scenes

    L, h = 60.0, 1.0
    a = scenes.circle(L, 8.0, center=(20.0, 30.0), spacing=h).curve(0)
    b = scenes.circle(L, 8.0, center=(37.5, 30.0), spacing=h).curve(0)
    f = FrontState.from_curves([a, b], L)
    g = _spatial.close_segment_pairs(f, 3.0, 2.0)
    top = Topology(local_checks=True, escape_fraction=None)
    U = np.array([2.0, 7.0])
    lim = np.array([2.0, 100.0])
    top.check_local(f, h, [0], U, lim)
    gab = g[3][top_curves(f, g) == 1].min()
    assert lim[1] == pytest.approx(7.0 + 0.5 * (gab - 0.5), abs=1e-12)
    assert lim[0] == pytest.approx(2.0 + 0.5 * (gab - 0.5), abs=1e-12)


def top_curves(front, pairs):
    """1 for the pairs between different curves, 0 for self pairs."""
    tab = _spatial.segment_table(front)
    return (tab["curve"][pairs[0]] != tab["curve"][pairs[1]]).astype(int)


def test_check_local_validates_input():
    from sharpfront import scenes

    f = scenes.circle(40.0, 5.0, spacing=1.0)
    top = Topology(local_checks=True)
    with pytest.raises(ValueError, match="shape"):
        top.check_local(f, 1.0, [0], np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="curve indices"):
        top.check_local(f, 1.0, [3], np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="local_radius"):
        Topology(local_radius=1.0)
    with pytest.raises(TypeError, match="local_checks"):
        Topology(local_checks=1)


def test_escape_refinement_per_pair():
    """A hole approaching its cluster's rim inside the window (1 + 2 check_fraction) d: the
    second check, at a smaller gap, limits both loops to max(escape_fraction d, (g - d)/2)."""
    from sharpfront import scenes

    L, h = 60.0, 0.5
    big = scenes.circle(L, 15.0, center=(30.0, 30.0), spacing=h).curve(0)

    def front(gap):
        r = 4.0
        c = (30.0 + 15.0 - r - gap, 30.0)
        hole = scenes.circle(L, r, center=c, spacing=h).curve(0)[::-1].copy()
        return FrontState.from_curves([big, hole], L)

    top = Topology(local_checks=True)
    d = h
    U = np.zeros(2)
    lim = np.zeros(2)
    top.check_local(front(1.4 * d), h, [0, 1], U, lim)
    g1 = _spatial.close_segment_pairs(front(1.4 * d), 3 * d, 2 * d)[3].min()
    # first sight: no approach known yet -> the plain bound
    assert lim.max() <= 0.5 * (g1 - 0.5 * d) + 1e-12
    lim2 = np.zeros(2)
    f2 = front(1.2 * d)
    top.check_local(f2, h, [0, 1], U, lim2)
    g2 = _spatial.close_segment_pairs(f2, 3 * d, 2 * d)[3]
    g2 = g2[g2 >= d].min()
    expect = max(top.escape_fraction * d, 0.5 * (g2 - d))
    np.testing.assert_allclose(lim2, expect, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- dynamics
def _sim(front, closure, eps, local, circles=None, h=1.0):
    top = Topology(local_checks=local, validate=True)
    L = front.L
    if circles is None:
        front, circles = top.apply(front, 0.0, EventLog(), spacing=h)
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=L)
    return Simulation(
        front, p, closure=closure, spacing=h, topology=top, circles=circles, model="polygons"
    )


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(seed=st.integers(0, 2**31 - 1), reservoir=st.booleans())
def test_random_scenes_through_events(monkeypatch, seed, reservoir):
    rng = np.random.default_rng(seed)
    L = 50.0
    f, _ = random_scene(rng, L=L, h=1.0, n_max=8, max_overlap=0.2)
    top = Topology(validate=True)
    f, circ = top.apply(f, 0.0, EventLog(), spacing=1.0)
    # a scene whose loops were all handed to the circle law at once has no polygon chunk to
    # monitor (e.g. seed 423077412: one circle left); the assertions below would be vacuous
    assume(f.n_curves > 0)
    A = f.precipitate_area() + float(np.sum(circ["sign"] * np.pi * circ["radii"] ** 2))
    eps = min(0.9, A / L**2 + 0.05 + rng.uniform(0.0, 0.15))
    closure = "reservoir" if reservoir else "area"
    sim = _sim(f, closure, eps, True, circles=circ)
    mon = _monitor(monkeypatch, sim)
    r = sim.run(150.0)
    assert r.status == "finished", r.message
    assert mon["chunks"] > 0
    assert mon["invalid"] == []
    assert mon["close"] == []
    cons = r.area + (r.ng * L**2 if reservoir else 0.0)
    assert np.max(np.abs(cons - cons[0])) / abs(cons[0]) <= 1e-12


def _star_scene(L=80.0, h=1.0, third=True):
    """A fast star-shaped loop (tips retract, valleys advance at ~|K|) with one valley facing
    a big circle at gap 1.6 d that grows towards it (reservoir, f > 1/R); optionally a third
    loop far away. The star is due often, the big circle seldom: its limit must be tightened
    by the star's checks."""
    from sharpfront import scenes

    th = np.linspace(0, 2 * np.pi, 28, endpoint=False)
    r = 4.0 * (1.0 + 0.15 * np.cos(5 * th))
    cx, cy = 30.0, 40.0
    star = np.c_[cx + r * np.cos(th), cy + r * np.sin(th)]
    R = 14.0
    # the big circle to the left, facing the valley at theta = pi (cos(5 pi) = -1)
    c_big = (cx - 3.4 - 1.6 * h - R, cy)
    curves = [star, scenes.circle(L, R, center=c_big, spacing=h).curve(0)]
    if third:
        curves.append(scenes.circle(L, 5.0, center=(65.0, 15.0), spacing=h).curve(0))
    return FrontState.from_curves(curves, L)


def test_fast_star_against_slow_big_loop(monkeypatch):
    f = _star_scene()
    d = 1.0
    assert _spatial.close_segment_pairs(f, d, 2 * d)[0].size == 0  # starts without contact
    res = {}
    for local in (False, True):
        sim = _sim(f, "reservoir", 0.4, local, circles=None)
        mon = _monitor(monkeypatch, sim)
        r = sim.run(6.0)
        monkeypatch.undo()
        assert r.status == "finished", r.message
        assert mon["invalid"] == [] and mon["close"] == []
        ev = r.events
        merges = [k for k in range(len(ev)) if ev.kind[k] == "merge"]
        assert merges, "the star and the big loop must merge"
        res[local] = (float(ev.time[merges[0]]), sim)
    # the merge is detected while the gap is in [d/2, d) in both modes: the times differ by
    # at most the time the gap takes to close by d/2, at least at the big loop's growth rate
    tg, sim = res[False]
    tl, _ = res[True]
    v_min = max(sim._f - 1.0 / 14.0, 1e-3)  # f varies by < 10 % over the run
    assert abs(tl - tg) <= 0.5 * d / v_min


def _events(sim):
    ev = sim.event_log
    return [(ev.kind[k], float(ev.time[k])) for k in range(len(ev))]


def _random_circles(seed, eps, t_end, local):
    from sharpfront import scenes

    rng = np.random.default_rng(seed)
    radii = rng.uniform(3.0, 5.0, 12)
    f = scenes.random_circles(50.0, radii=radii, rng=rng, min_gap=1.5, spacing=1.0)
    sim = _sim(f, "reservoir", eps, local)
    r = sim.run(t_end)
    assert r.status == "finished", r.message
    return sim


@pytest.mark.parametrize("seed", [3, 11])
def test_contacts_found_in_the_detection_window(seed):
    """Growing circles (reservoir, eps = 0.7) merge: with local checks as with the global one
    every reconnection is made at a gap in [d/2, d) (the gap is in the event's info)."""
    import re

    for local in (False, True):
        sim = _random_circles(seed, 0.7, 20.0, local)
        ev = sim.event_log
        gaps = [
            float(re.search(r"gap=([-+0-9.eE]+)", i).group(1))
            for k, i in zip(ev.kind, ev.info)
            if k in ("merge", "merge_hole", "split", "hole_escape")
        ]
        assert len(gaps) >= 3
        assert all(0.5 <= g < 1.0 for g in gaps), (local, gaps)


@pytest.mark.parametrize("seed", [3, 11])
def test_event_sequence_equals_global(seed):
    """Shrinking circles (eps = 0.45): the same hand-offs and vanishings (by id) with local
    checks as with the global check. Hand-offs differ by at most one step (the global check
    sees the round-loop test only when its budget is used up; the local one stops the chunk);
    the vanishing times then differ by the circle law's O(h^2) disagreement with the polygon
    over that step (observed <= 1.2e-2, bound asserted 2e-2)."""
    ev = {}
    for local in (False, True):
        log = _random_circles(seed, 0.45, 20.0, local).event_log
        ev[local] = sorted(zip(log.kind, log.parents, log.time))
    g, lo = ev[False], ev[True]
    assert [(k, p) for k, p, _ in g] == [(k, p) for k, p, _ in lo]
    for (k, _, tg), (_, _, tl) in zip(g, lo):
        if k == "demote":
            assert abs(tg - tl) <= 0.5 + 1e-9  # one step (dt = h^2/2 here)
        else:
            assert abs(tg - tl) <= 2e-2


def test_growing_circle_is_promoted_before_it_touches():
    """A growing circle is not part of the curves' limits: with local checks its promotion test
    runs after every step while it grows, so it is promoted at a gap in (0, d/2) and merges."""
    from sharpfront import scenes

    L, h = 100.0, 1.0
    f = scenes.circle(L, 10.0, center=(40.0, 50.0), spacing=h)
    circ = {"centers": [[53.2, 50.0]], "radii": [1.9], "ids": [7], "sign": [1]}
    p = Params(n_star=0.2, C=0.3125, eps=0.9, L=L)
    sim = Simulation(
        f,
        p,
        closure="reservoir",
        spacing=h,
        topology=Topology(local_checks=True),
        circles=circ,
        model="polygons",
    )
    r = sim.run(40.0)
    assert r.success, r.message
    assert sim.event_log.kind[:2] == ["promote", "merge"]
    gap = float(sim.event_log.info[0].split("gap=")[1])
    assert 0.0 < gap < 0.5 * h


# ---------------------------------------------------------------------------- the compiled check
# seeds of _scene's random_scene with many curves (3, 11, 14), holes (5, 11, 14) and wrapping
# stripes (19, 23, 26, 34)
SEEDS = [3, 5, 11, 14, 19, 23, 26, 34]


def _scene(seed, move=True):
    """A random scene (stripes in some), with one curve moved by whole periods (its unwrapped
    markers far outside [0, L)) so that the boxes' period shifts are exercised (``move``; the
    brute-force pairs of tests/naive_topology.py try the shifts -1, 0, 1 only)."""
    rng = np.random.default_rng(2000 + seed)
    f, _ = random_scene(rng, L=40.0, h=1.0, n_max=7, max_overlap=0.2)
    if not move:
        return f, rng
    pts = f.points.copy()
    c = int(rng.integers(0, f.n_curves))
    pts[f.offsets[c] : f.offsets[c + 1]] += f.L * np.array([2.0, -1.0])
    return FrontState(pts, f.offsets, f.L, f.winding, f.ids, f.background, f.next_id), rng


@pytest.mark.parametrize("seed", SEEDS)
def test_curve_summary_and_near_curves_match_reference(seed):
    from naive_local_checks import naive_boxes, naive_near_curves

    f, rng = _scene(seed)
    s = _spatial.curve_summary(f)
    np.testing.assert_array_equal(s["box"], naive_boxes(f))
    np.testing.assert_allclose(s["area"], f.signed_areas(), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s["perimeter"], f.perimeters(), rtol=1e-12)
    for pad in (0.5, 3.0, 12.0):
        for Q in ([0], list(rng.choice(f.n_curves, 2)), list(range(f.n_curves))):
            got = _spatial.near_curves(f, Q, pad, s)
            assert np.all(np.diff(got) > 0)
            # the kernel pads by a relative 1e-9 (never tighter): compare with both margins
            lo = naive_near_curves(f, np.unique(Q), pad)
            hi = naive_near_curves(f, np.unique(Q), pad * (1 + 1e-6) + 1e-6)
            assert lo <= set(got.tolist()) <= hi
            # every curve with a segment within pad of a curve of Q is among them (necessity)
            if pad <= 3.0:
                tab = _spatial.segment_table(f)
                ci, cj = _spatial.close_segment_pairs(f, pad, 0.0, table=tab, curves=Q)[:2]
                assert set(tab["curve"][ci]) | set(tab["curve"][cj]) <= set(got.tolist())


@pytest.mark.parametrize("seed", SEEDS)
def test_near_pairs_equal_the_full_query(seed):
    """Same pairs, shifts, distances and order as the table of all segments restricted to Q."""
    f, rng = _scene(seed)
    tab = _spatial.segment_table(f)
    for dist, anti in ((1.0, True), (3.0, False)):
        full = _spatial.close_segment_pairs(f, dist, 2.0, antiparallel_only=anti, table=tab)
        for Q in ([0], sorted(set(rng.choice(f.n_curves, 3).tolist())), range(f.n_curves)):
            Q = list(Q)
            keep = np.isin(tab["curve"][full[0]], Q) | np.isin(tab["curve"][full[1]], Q)
            got = _spatial.near_pairs(f, dist, Q, 2.0, antiparallel_only=anti)
            for w, g in zip(full, got[:4]):
                np.testing.assert_array_equal(w[keep], g)
            np.testing.assert_array_equal(got[4], tab["curve"][got[0]])
            np.testing.assert_array_equal(got[5], tab["curve"][got[1]])
            t = tab["b"] - tab["a"]
            np.testing.assert_allclose(got[6], np.sum(t[got[0]] * t[got[1]], axis=1), atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("esc_mode", [0, 1, 2])
@pytest.mark.parametrize("every", [False, True])
def test_local_check_matches_reference(seed, esc_mode, every):
    """The compiled limit update (pairs reduced inside the pair loop, pairs skipped by their
    boxes' distance; ``every``: all curves due, the half-stencil loop over the dense table)
    against the pair-by-pair formula over brute-force pairs; the facing pairs below the
    window it returns; areas and lengths."""
    from naive_local_checks import naive_local_check

    f, rng = _scene(seed, move=False)
    n = f.n_curves
    d, R = 1.0, 3.0
    window = 1.5 * d if esc_mode else d
    U = rng.uniform(0.0, 5.0, n)
    lim0 = U + rng.uniform(0.0, 2.0, n)
    Q = np.flatnonzero(rng.uniform(size=n) < 0.5)
    if Q.size == 0:
        Q = np.array([0])
    if every:
        Q = np.arange(n)
    lim = lim0.copy()
    lim[Q] = U[Q] + 0.5 * (R - 0.5 * d)
    want_lim, want = naive_local_check(f, Q, U, lim, d, R, 2.0 * d, esc_mode, window, 1e-3 * d)
    assert np.any(want_lim < lim)  # some pair tightens a limit
    pairs, area, perim = _spatial.local_check(
        f, R, Q, U, lim, d, 2.0 * d, esc_mode, window, 1e-3 * d
    )
    np.testing.assert_allclose(lim, want_lim, rtol=0, atol=1e-12)
    got = {(int(i), int(j), int(s[0]), int(s[1])): g for i, j, s, g in zip(*pairs[:4])}
    assert set(got) == set(want)
    for k, g in want.items():
        assert got[k] == pytest.approx(g, rel=1e-10, abs=1e-12)
    assert list(got) == sorted(got)  # canonical order (by i, j, shift)
    tab = _spatial.segment_table(f)
    np.testing.assert_array_equal(pairs[4], tab["curve"][pairs[0]])
    np.testing.assert_array_equal(pairs[5], tab["curve"][pairs[1]])
    np.testing.assert_allclose(area, f.signed_areas(), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(perim, f.perimeters(), rtol=1e-12)
    # a second call on the limits it left changes nothing (the overflow rerun relies on it)
    lim2 = lim.copy()
    _spatial.local_check(f, R, Q, U, lim2, d, 2.0 * d, esc_mode, window, 1e-3 * d)
    np.testing.assert_array_equal(lim2, lim)


def _rectangle(x0, y0, w, h, step, rng):
    """Counter-clockwise closed polygon around the rectangle ``[x0, x0+w] x [y0, y0+h]``,
    markers about ``step`` apart, jittered by 2 % of ``step`` (no exact alignments)."""
    out = []
    for (ax, ay), (bx, by) in zip(
        [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)],
        [(x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h), (x0, y0)],
    ):
        k = max(1, int(round(np.hypot(bx - ax, by - ay) / step)))
        t = np.arange(k) / k
        out.append(np.c_[ax + t * (bx - ax), ay + t * (by - ay)])
    p = np.vstack(out)
    return p + rng.uniform(-0.02, 0.02, p.shape) * step


def _self_path_scene(rng):
    """Thin closed loops whose long sides face each other within R = 3 (arc gap > 2; the first
    two at gaps in [d, 1.5 d), so their facing pairs come back, down to the arc criterion's
    edge at the loops' ends): one of
    <= 96 segments spanning < L/4 (its pairs with itself by the direct per-curve loop), one
    of > 96 segments spanning < L/4 (the hash with the arc test before the buffer), one
    spanning > L/4 (the hash and the general arc test), and circles 1.0 and 1.4 from the first
    two (so that a query of one loop has a neighbour: the subset loop, not the every-curve one)."""
    L = 60.0
    small = _rectangle(5.0, 5.0, 8.0, 1.3, 0.5, rng)
    big = _rectangle(5.0, 20.0, 12.0, 1.2, 0.25, rng)
    long_ = _rectangle(5.0, 35.0, 20.0, 2.6, 0.5, rng)
    th = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    circ = np.c_[9.0 + 2.0 * np.cos(th), 10.3 + 2.0 * np.sin(th)]
    circ2 = np.c_[11.0 + 2.0 * np.cos(th), 24.6 + 2.0 * np.sin(th)]
    return FrontState.from_curves([small, big, long_, circ, circ2], L)


@pytest.mark.parametrize("esc_mode", [0, 1, 2])
@pytest.mark.parametrize("every", [False, True])
def test_local_check_self_pair_paths_match_reference(esc_mode, every):
    """The three ways a curve's pairs with itself are found (direct loop over a small closed
    curve's own segments; arc test inside the hash loop for a large one; the general path
    for a curve spanning L/4 or more) against the brute-force reference: limits, returned
    pairs; and each curve takes the path meant for it."""
    from naive_local_checks import naive_local_check

    rng = np.random.default_rng(77)
    f = _self_path_scene(rng)
    n = f.n_curves
    sizes = np.diff(f.offsets)
    assert sizes[0] <= _spatial._SELF_LOOP_MAX < sizes[1]
    # the path flags of the packed segments (all curves queried)
    tab = _spatial.segment_table(f)
    a, b = tab["a"], tab["b"]
    mx, my = 0.5 * (a[:, 0] + b[:, 0]), 0.5 * (a[:, 1] + b[:, 1])
    cx = np.empty(a.shape[0], np.int64)
    cy = np.empty(a.shape[0], np.int64)
    cell = np.zeros(a.shape[0], np.int64)
    flags = _spatial._self_loop_flags(
        tab["curve"], f.winding, np.ones(a.shape[0], np.int64), mx, my, f.L, cx, cy, cell, 5
    )
    assert [int(flags[f.offsets[c]]) for c in range(n)] == [1, 2, 0, 1, 1]
    d, R = 1.0, 3.0
    window = 1.5 * d if esc_mode else d
    U = rng.uniform(0.0, 1.0, n)
    lim0 = U + 2.0
    for Q in [np.arange(n)] if every else [np.array([0]), np.array([1]), np.array([2, 3])]:
        lim = lim0.copy()
        lim[Q] = U[Q] + 0.5 * (R - 0.5 * d)
        want_lim, want = naive_local_check(f, Q, U, lim, d, R, 2.0 * d, esc_mode, window, 1e-3 * d)
        # each queried curve's own opposite sides (gap 1.2-2.6 < R) set its limit
        for q in Q[Q < 3]:
            assert want_lim[q] < U[q] + 0.5 * (R - 0.5 * d) - 0.1
        pairs, _, _ = _spatial.local_check(f, R, Q, U, lim, d, 2.0 * d, esc_mode, window, 1e-3 * d)
        np.testing.assert_allclose(lim, want_lim, rtol=0, atol=1e-12)
        got = {(int(i), int(j), int(s[0]), int(s[1])): g for i, j, s, g in zip(*pairs[:4])}
        assert set(got) == set(want)


def _marker_boxes(f):
    """(xmin, ymin, xmax, ymax) of each curve's markers (not its closing end), shape (n, 4)."""
    out = np.empty((f.n_curves, 4))
    for c in range(f.n_curves):
        p = f.curve(c)
        out[c] = (p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max())
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_local_check_with_a_given_summary(seed):
    """Boxes, areas and lengths handed in (the stepper's summary) instead of the pass over the
    markers: the same limits and pairs bit for bit (wrapping stripes included: their closing
    end is added to the given box), the given areas and lengths returned; ``valid`` False
    curves measured; a larger box changes nothing; boxes moved away lose the pairs with those
    curves (so the given boxes are used)."""
    f, rng = _scene(seed, move=False)
    n = f.n_curves
    d, R = 1.0, 3.0
    U = rng.uniform(0.0, 5.0, n)
    lim0 = U + rng.uniform(0.0, 2.0, n)
    Q = np.flatnonzero(rng.uniform(size=n) < 0.5)
    Q = Q if Q.size else np.array([0])
    lim0[Q] = U[Q] + 0.5 * (R - 0.5 * d)
    args = (d, 2.0 * d, 1, 1.5 * d, 1e-3 * d)

    def check(**kw):
        lim = lim0.copy()
        pairs, area, per = _spatial.local_check(f, R, Q, U, lim, *args, **kw)
        return lim, pairs, area, per

    lim_w, pairs_w, area_w, per_w = check()
    box = _marker_boxes(f)
    area = f.signed_areas() * (1.0 + 1e-13)  # not the kernel's own values
    per = f.perimeters()
    valid = rng.uniform(size=n) < 0.5
    for kw in (
        {"summary": (box, area, per)},
        {"summary": (box, area, per), "valid": valid},
        {"summary": (box + np.array([-1.0, -2.0, 0.5, 3.0]), area, per)},
    ):
        lim, pairs, a, p = check(**kw)
        np.testing.assert_array_equal(lim, lim_w)
        for w, g in zip(pairs_w, pairs):
            np.testing.assert_array_equal(w, g)
        v = kw.get("valid", np.ones(n, bool))
        np.testing.assert_array_equal(a[v], area[v])
        np.testing.assert_array_equal(a[~v], area_w[~v])
        np.testing.assert_array_equal(p[~v], per_w[~v])
    # the curves not due get boxes half a period away: pairs with them are lost (seed 3:
    # 34 -> 22 pairs), never gained
    far = box.copy()
    out = np.setdiff1d(np.arange(n), Q)
    far[out] += 0.5 * f.L
    lim, pairs, _, _ = check(summary=(far, area, per))
    assert pairs[0].size <= pairs_w[0].size and np.all(lim >= lim_w)
    if seed == 3:
        assert pairs[0].size < pairs_w[0].size


def test_local_check_summary_validates_input():
    f, _ = _scene(3)
    n = f.n_curves
    lim = np.ones(n)
    U = np.zeros(n)
    good = (np.zeros((n, 4)), np.zeros(n), np.zeros(n))
    bad = [
        ({"summary": (np.zeros((n, 3)), np.zeros(n), np.zeros(n))}, ValueError, "shapes"),
        ({"summary": good[:2]}, TypeError, "summary"),
        ({"summary": good, "valid": np.ones(n)}, ValueError, "valid"),
        ({"summary": good, "valid": np.ones(n + 1, bool)}, ValueError, "valid"),
        ({"valid": np.ones(n, bool)}, ValueError, "valid"),
    ]
    for kw, exc, word in bad:
        with pytest.raises(exc, match=word):
            _spatial.local_check(f, 3.0, [0], U, lim, 1.0, 2.0, 0, 1.0, 1e-3, **kw)


def test_local_check_with_the_steppers_summary():
    """The stepper's own per-curve summary (``StepperState.curve_box`` / ``curve_area`` /
    ``curve_perimeter`` after a committed chunk, ``summary_ok``), the hand-over it is meant
    for, on a running coarsening with wrapping stripes: the same limits and pairs bit for bit
    as the kernel's own pass."""
    from naive_topology import random_scene

    rng = np.random.default_rng(2019)  # _scene(19): wrapping stripes
    f, _ = random_scene(rng, L=40.0, h=1.0, n_max=7, max_overlap=0.2)
    assert np.any(f.winding != 0)
    sim = Simulation(
        f, Params(0.2, 0.3125, 0.3, f.L), spacing=1.0, topology=Topology(), model="polygons"
    )
    sim.run(2.0)
    st = sim.state
    fr = sim.front
    assert st.summary_ok and st.curve_box.shape == (fr.n_curves, 4)
    assert np.any(fr.winding != 0)
    np.testing.assert_array_equal(fr.points, st.X)
    n = fr.n_curves
    U = rng.uniform(0.0, 1.0, n)
    Q = np.arange(0, n, 2)
    for esc in (0, 1):
        runs = []
        for summ in (None, (st.curve_box, st.curve_area, st.curve_perimeter)):
            lim = U + 2.0
            lim[Q] = U[Q] + 1.25
            pairs, _, _ = _spatial.local_check(
                fr, 3.0, Q, U, lim, 1.0, 2.0, esc, 1.5, 1e-3, summary=summ
            )
            runs.append((lim, pairs))
        np.testing.assert_array_equal(runs[0][0], runs[1][0])
        for w, g in zip(runs[0][1], runs[1][1]):
            np.testing.assert_array_equal(w, g)
