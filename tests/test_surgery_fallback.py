"""The morphological fallback of the contact surgery (``sharpfront._surgery_boolean``) and the
checks made before a reconnection is committed (docs/topology.md sections 3 and 11).

The failing class of the third session: jittered polygons at h = d/8, d/4, d/2, loops whose two
sides are within d nearly everywhere. One ``Topology.apply`` must leave a valid front with no
contact, the precipitate area kept to 1e-12 relative, and every event logged.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sharpfront.events import EVENT_KINDS, EventLog
from sharpfront.front import FrontState
from sharpfront.topology import ContactRefusedError, Topology
from sharpfront.validity import check_front

D = 1.0


def jittered_scene(seed):
    """The recipe of the stress script's fine phase: ``random_scene`` at h = d/8, d/4, d/2."""
    import naive_topology as naive

    rng = np.random.default_rng(seed)
    h = (0.125, 0.25, 0.5)[seed % 3]
    mo = float(rng.choice([0.0, 0.2, 0.4]))
    f, _ = naive.random_scene(rng, L=60.0, h=h, d=D, max_overlap=mo)
    return f, h


def total_area(front, circ):
    return front.precipitate_area() + float(np.sum(circ["sign"] * np.pi * circ["radii"] ** 2))


def check_apply(f, h, d=D):
    """One apply with every criterion of the fine phase; returns (front, circles, log)."""
    top = Topology(contact_distance=d)
    log = EventLog()
    A0 = f.precipitate_area()
    g, circ = top.apply(f, 0.0, log, spacing=h)
    probs = check_front(g)
    assert probs == [], probs[:3]
    assert not top.needs_surgery(g, h)
    assert abs(total_area(g, circ) - A0) <= 1e-12 * max(A0, 1.0)
    ids_before = set(f.ids.tolist())
    made = set()
    for kind, par, ch, x, y in zip(log.kind, log.parents, log.children, log.x, log.y):
        assert kind in EVENT_KINDS
        assert len(par) >= 1 and (kind == "demote" or len(ch) >= 1)
        assert all(p in ids_before or p in made for p in par)
        assert math.isfinite(x) and math.isfinite(y) and 0 <= x < f.L and 0 <= y < f.L
        if kind != "demote":
            made.update(ch)
    alive = set(g.ids.tolist()) | set(circ["ids"].tolist())
    assert alive <= ids_before | made
    return g, circ, log


def jittered_loop(c, R, h, rng, jitter=0.05, cw=False):
    n = max(8, int(2 * np.pi * R / h))
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = R * (1.0 + jitter * rng.uniform(-1, 1, n))
    p = np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]
    return p[::-1].copy() if cw else p


def phases_far_from_fronts(before, after, d, n=1500, seed=0):
    """Phase (naive winding numbers) before and after at random points farther than 2 d
    from every curve of both fronts: the surgery may change the phase only near a front."""
    import naive_topology as naive
    from shapely.geometry import LineString, Point

    rng = np.random.default_rng(seed)
    lines = [
        LineString(np.vstack([c, c[:1]]))
        for fr in (before, after)
        for c in map(fr.curve, range(fr.n_curves))
    ]
    out = []
    for x, y in rng.uniform(0.0, before.L, (n, 2)):
        pt = Point(x, y)
        if min(ln.distance(pt) for ln in lines) > 2.0 * d:
            out.append((naive.phase_at(before, x, y), naive.phase_at(after, x, y)))
    return np.array(out)


# ---------------------------------------------------------------------- regressions by class
# the third-session classes of the recipe, measured on 817f793 (seeds 0-299): invalid front
# (25, 27, 33), spatial-hash ValueError from segments of hundreds of units (93, 165, 249),
# refused contact left (0, 4, 18), one apply of 35-74 s CPU (105, 153, 216, 252); 72 was
# skipped by the recipe; 207, 228, 177 needed the fallback's radius search or loops added
# to its group (one of them across the periodic boundary); 649 and 1075 (a further fresh
# range) have groups nearly as wide as the box, which a patch bound of L - 4d refused; 832
# (same range) a zigzag self-contact on a wrapping rim, which the fallback refused until the
# band path (universal cover) was added
@pytest.mark.parametrize(
    "seed",
    [25, 27, 33, 93, 165, 249, 0, 4, 18, 105, 153, 216, 252, 72, 207, 228, 177, 649, 1075, 832],
)
def test_jittered_regression_seeds(seed):
    """Seeds of every third-session failure class (and a few that exercise the fallback's
    radius search and group growth): one apply gives a valid front with no contact left, the
    area to 1e-12 and every event logged."""
    f, h = jittered_scene(seed)
    check_apply(f, h)


def test_two_jittered_loops_merge_into_one():
    """Two jittered loops at a gap of 0.5 d (h = d/8): the zones swallow most of both loops,
    the reconnection refuses, and the fallback merges them into one loop; the phase is the
    same as before wherever both fronts are farther than 2 d away."""
    rng = np.random.default_rng(5)
    h = 0.125
    a = jittered_loop((20.0, 30.0), 6.0, h, rng)
    b = jittered_loop((32.8, 30.0), 6.0, h, rng)
    f = FrontState.from_curves([a, b], 60.0)
    g, circ, log = check_apply(f, h)
    assert g.n_curves == 1 and g.signed_areas()[0] > 0
    assert "merge" in log.kind
    ph = phases_far_from_fronts(f, g, D)
    assert ph.shape[0] > 50 and np.array_equal(ph[:, 0], ph[:, 1])


def test_holes_in_precipitate_merge():
    """The inverted scene (two jittered holes in a box-filling precipitate, background 1):
    the fallback works on the empty region and gives one hole rim, clockwise."""
    rng = np.random.default_rng(6)
    h = 0.25
    a = jittered_loop((20.0, 30.0), 5.0, h, rng, cw=True)
    b = jittered_loop((30.6, 30.0), 5.0, h, rng, cw=True)
    f = FrontState.from_curves([a, b], 60.0, background=1)
    g, circ, log = check_apply(f, h)
    assert g.n_curves == 1 and g.signed_areas()[0] < 0
    ph = phases_far_from_fronts(f, g, D)
    assert ph.shape[0] > 50 and np.array_equal(ph[:, 0], ph[:, 1])


def test_resolve_directly_splits_a_thin_neck():
    """``resolve`` on one loop with a neck 0.5 d wide (a dumbbell, h = d/8): two loops, the
    signed area exact, each lobe's area close to its share (the neck, width < d, is gone)."""
    from shapely.geometry import Point, box

    from sharpfront import _spatial
    from sharpfront import _surgery_boolean as sb

    h = 0.125
    shape = Point(20, 30).buffer(5.0, 64).union(Point(34, 30).buffer(5.0, 64))
    shape = shape.union(box(24.0, 29.75, 30.0, 30.25))
    ring = sb._resample(np.asarray(shape.exterior.coords)[:-1], h)
    if sb._signed_area(ring) < 0:
        ring = ring[::-1].copy()
    f = FrontState.from_curves([ring], 60.0)
    table = _spatial.segment_table(f)
    rings, winds, group, info = sb.resolve(f, table, [0], [np.zeros(2)], D, h, 2.0)
    assert group == [0] and len(rings) == 2
    assert all(np.array_equal(w, [0, 0]) for w in winds)
    areas = [sb._signed_area(p) for p in rings]
    assert all(a > 0 for a in areas)
    assert abs(sum(areas) - f.signed_areas()[0]) <= 1e-12 * f.signed_areas()[0]
    lobe = math.pi * 25.0
    assert all(abs(a - lobe) < 0.1 * lobe for a in areas)


def test_resolve_refuses_two_wrapping_curves():
    """Two bands (winding != 0) in one group are refused with a reason naming their ids."""
    from sharpfront import _spatial
    from sharpfront import _surgery_boolean as sb

    x = np.linspace(0.0, 60.0, 240, endpoint=False)
    bot = np.c_[x, 20.0 + 0.0 * x]
    top = np.c_[60.0 - x, 20.6 + 0.0 * x]
    f = FrontState.from_curves([bot, top], 60.0, winding=np.array([[1, 0], [-1, 0]]), ids=[7, 9])
    table = _spatial.segment_table(f)
    with pytest.raises(sb.Refusal, match=r"more than one wrapping curve in the group \(ids 7, 9\)"):
        sb.resolve(f, table, [0, 1], [np.zeros(2), np.zeros(2)], D, 0.25, 2.0)


def comb_stripe(h, rng, rotate=False, teeth=10, pitch=0.8, height=3.0, L=60.0, jitter=0.01):
    """A stripe 20 < y < 40 (rims of winding (1, 0) and (-1, 0), ids 3 and 4) whose lower rim
    carries a comb of ``teeth`` precipitate fingers ``pitch / 2`` wide and ``height`` high at
    26 < x < 34 (gaps and fingers 0.4 d: a zigzag self-contact of the wrapping rim), markers
    at spacing ``h`` jittered by ``jitter``; ``rotate``: turned by 90 degrees about the box
    centre (windings (0, 1) and (0, -1)), or ``"shear"``: mapped by (x, y) -> (x, y + x), which
    maps the lattice onto itself (windings (1, 1) and (-1, -1))."""
    v = [(0.0, 20.0), (26.0, 20.0)]
    x = 26.0
    for _ in range(teeth):
        v += [(x, 20.0 + height), (x + pitch / 2, 20.0 + height)]
        v += [(x + pitch / 2, 20.0), (x + pitch, 20.0)]
        x += pitch
    v = np.array(v + [(L, 20.0)])
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(v, axis=0).T))]
    n = int(math.ceil(s[-1] / h))
    t = np.arange(n) * (s[-1] / n)
    bot = np.c_[np.interp(t, s, v[:, 0]), np.interp(t, s, v[:, 1])]
    bot += jitter * rng.uniform(-1, 1, bot.shape)
    xt = np.linspace(0.0, L, int(L / h), endpoint=False)
    top = np.c_[L - xt, 40.0 + jitter * rng.uniform(-1, 1, xt.size)]
    w = np.array([[1, 0], [-1, 0]])
    if rotate == "shear":
        bot, top = (np.c_[p[:, 0], p[:, 1] + p[:, 0]] for p in (bot, top))
        w = np.array([[1, 1], [-1, -1]])
    elif rotate:
        bot, top = (np.c_[L - p[:, 1], p[:, 0]] for p in (bot, top))
        w = np.array([[0, 1], [0, -1]])
    return FrontState.from_curves([bot, top], L, winding=w, ids=[3, 4])


@pytest.mark.parametrize(
    "h, rotate, roll",
    [(0.125, False, False), (0.25, True, False), (0.125, False, True), (0.25, "shear", False)],
)
def test_band_with_zigzag_contact(h, rotate, roll):
    """A wrapping rim with a zigzag self-contact (a comb of 0.4 d fingers and gaps, h = d/8
    and d/4; turned by 90 degrees; sheared to winding (1, 1); the band's first marker inside
    the comb): the move refuses
    it (junction edge too long) and the fallback resolves it on the universal cover: one
    apply leaves a valid front with no contact and the area to 1e-12, one morphological
    event; the comb rim comes back as one band of the same winding, the other rim untouched,
    and the phase farther than 2 d from both fronts unchanged."""
    rng = np.random.default_rng(1)
    f = comb_stripe(h, rng, rotate=rotate)
    if roll:  # the band's first marker inside the comb (the contact straddles it)
        p = f.curve(0)
        k = int(np.argmin(np.abs(p[:, 0] - 30.0) + 10.0 * (p[:, 1] > 20.5)))
        q = np.vstack([p[k:], p[:k] + [60.0, 0.0]])
        f = FrontState.from_curves([q, f.curve(1)], 60.0, winding=f.winding, ids=[3, 4])
    assert check_front(f) == []
    g, circ, log = check_apply(f, h)
    assert len(log.kind) == 1 and "morphological" in log.info[0]
    assert list(log.parents[0]) == [3]
    assert g.n_curves == 2
    k4 = int(np.flatnonzero(g.ids == 4)[0])
    kn = 1 - k4
    assert np.array_equal(g.curve(k4), f.curve(1))
    assert np.array_equal(g.winding[kn], f.winding[0])
    assert g.ids[kn] not in (3, 4)
    pts = np.random.default_rng(3).uniform(0.0, 60.0, (1500, 2))
    keep = (stripe_distance(f, pts, rotate) > 2 * D) & (stripe_distance(g, pts, rotate) > 2 * D)
    before, after = stripe_phase(f, pts[keep], rotate), stripe_phase(g, pts[keep], rotate)
    assert keep.sum() > 500 and 0 < before.sum() < keep.sum()
    assert np.array_equal(before, after)


def _unmap(p, rotate, L):
    """Points ``p`` (m, 2) mapped back to the frame of ``comb_stripe`` before its rotation or
    shear."""
    if rotate == "shear":
        return np.c_[p[:, 0], p[:, 1] - p[:, 0]]
    if rotate:
        return np.c_[p[:, 1], L - p[:, 0]]
    return np.array(p, dtype=float)


def _stripe_lines(front, rotate):
    """The curves of a stripe front (rotated back when ``rotate``), each lifted by -2 ... 2
    periods along x: a shapely MultiLineString."""
    from shapely.geometry import MultiLineString

    L = front.L
    out = []
    for c in range(front.n_curves):
        p = np.vstack([front.curve(c), front.curve(c)[:1] + L * front.winding[c]])
        p = _unmap(p, rotate, L)
        p[:, 1] -= L * np.floor(p[0, 1] / L)  # the lift with its first marker at 0 <= y < L
        for k in range(-2, 3):
            out.append(p + [k * L, 0.0])
    return MultiLineString([q.tolist() for q in out])


def stripe_distance(front, pts, rotate):
    from shapely.geometry import Point

    ml = _stripe_lines(front, rotate)
    q = _unmap(pts, rotate, 60.0)
    if rotate == "shear":
        q[:, 1] %= 60.0  # the phase is L-periodic in y in the unsheared frame too
    return np.array([ml.distance(Point(x, y)) for x, y in q])


def stripe_phase(front, pts, rotate):
    """Phase at ``pts`` of a front of bands along x (rotated back when ``rotate``): parity of
    the crossings of the vertical segment from (x, 0) to the point (no curve reaches y < 10)."""
    from shapely.geometry import LineString

    ml = _stripe_lines(front, rotate)
    q = _unmap(pts, rotate, 60.0)
    if rotate == "shear":
        q[:, 1] %= 60.0  # the phase is L-periodic in y in the unsheared frame too
    out = []
    for x, y in q:
        hit = LineString([(x, 0.0), (x, y)]).intersection(ml)
        n = 0 if hit.is_empty else len(getattr(hit, "geoms", [hit]))
        out.append(n % 2)
    return np.array(out)


def random_comb_scene(q):
    """Scene ``q`` of a family of comb stripes (``comb_stripe``: 2-13 teeth, pitch 0.5-1.6 d,
    height 0.5-6 d, h = d/8 ... d/2, jitter up to 0.08; plain, turned or sheared), half of the
    plain ones with a jittered loop (a cluster below or a hole above the comb) 0.3-0.9 d off."""
    rng = np.random.default_rng(10_000 + q)
    h = float(rng.choice([0.125, 0.25, 0.5]))
    teeth, pitch = int(rng.integers(2, 14)), float(rng.uniform(0.5, 1.6))
    height, jit = float(rng.uniform(0.5, 6.0)), float(rng.uniform(0.0, 0.08))
    rot = [False, True, "shear"][int(rng.integers(0, 3))]
    f = comb_stripe(h, rng, rotate=rot, teeth=teeth, pitch=pitch, height=height, jitter=jit)
    curves, w = [f.curve(0), f.curve(1)], [f.winding[0], f.winding[1]]
    if rot is False and rng.uniform() < 0.5:
        hole = bool(rng.uniform() < 0.5)
        gap = rng.uniform(0.3, 0.9)
        y = 20.0 + height + 2.5 + gap if hole else 20.0 - 2.0 - gap
        x = 26.0 + rng.uniform(0.0, teeth * pitch)
        curves.append(jittered_loop((x, y), 2.0, h, rng, jitter=0.03, cw=hole))
        w.append(np.zeros(2, np.int64))
    return FrontState.from_curves(curves, 60.0, winding=np.array(w)), h


# scenes of the family in which a band meets a lift of itself along its winding (3, 8, 38,
# 50, 160, 193: the pair's shift S is parallel to w, a self-contact on the universal cover)
# and in which a band touches the result of a group of closed loops and joins it (69)
@pytest.mark.parametrize("q", [3, 8, 38, 50, 69, 160, 193])
def test_random_comb_scenes(q):
    """Comb stripes of ``random_comb_scene``: one apply gives a valid front, no contact, the
    area to 1e-12 and every event logged; the windings of the stripe are kept."""
    f, h = random_comb_scene(q)
    assert check_front(f) == []
    g, circ, log = check_apply(f, h)
    w = sorted(map(tuple, g.winding[np.any(g.winding != 0, axis=1)].tolist()))
    assert w == sorted(map(tuple, f.winding[:2].tolist()))


def test_resolve_band_directly_exact_area():
    """``resolve`` on the comb rim alone: one band of winding (1, 0), its signed area (band
    formula of front.py) equal to the old one to 1e-12; the comb's empty fingers (0.4 d gaps
    on the precipitate side) are closed, so the rim comes back flat: within 0.5 d of y = 20
    everywhere (the comb reached y = 23)."""
    from sharpfront import _spatial
    from sharpfront import _surgery_boolean as sb

    f = comb_stripe(0.125, np.random.default_rng(2))
    table = _spatial.segment_table(f)
    rings, winds, group, info = sb.resolve(f, table, [0], [np.zeros(2)], D, 0.125, 2.0)
    assert group == [0] and len(rings) == 1 and np.array_equal(winds[0], [1, 0])
    a_old = f.signed_areas()[0]
    a_new = sb._curve_area(rings[0], 60.0 * np.array([1.0, 0.0]))
    assert abs(a_new - a_old) <= 1e-12 * abs(a_old)
    assert np.all(np.abs(rings[0][:, 1] - 20.0) < 0.5 * D)
    assert np.ptp(rings[0][:, 0]) < 60.0 and rings[0].shape[0] >= 60.0 / 0.125


@pytest.mark.parametrize("cx, hole", [(30.0, False), (0.2, False), (59.0, True)])
def test_resolve_band_with_a_loop(cx, hole):
    """``resolve`` on a group of a band and a closed loop 0.45 d from it (a cluster below the
    stripe, or a hole inside it; centred on the box edge or across it): one band of winding
    (1, 0), the signed area of the group exact to 1e-12 relative, and the phase farther than
    2 d from both fronts unchanged (the loop copies of the universal cover are placed once a
    period; only the middle period's are kept)."""
    from sharpfront import _spatial
    from sharpfront import _surgery_boolean as sb

    h = 0.125
    rng = np.random.default_rng(5)
    f0 = comb_stripe(h, np.random.default_rng(1), teeth=0)
    y = 20.0 + 3.45 if hole else 20.0 - 3.45
    loop = jittered_loop((cx, y), 3.0, h, rng, jitter=0.02, cw=hole)
    w = np.array([[1, 0], [-1, 0], [0, 0]])
    f = FrontState.from_curves([f0.curve(0), f0.curve(1), loop], 60.0, winding=w, ids=[3, 4, 5])
    assert check_front(f) == []
    table = _spatial.segment_table(f)
    rings, winds, group, info = sb.resolve(f, table, [0, 2], [np.zeros(2)] * 2, D, h, 2.0)
    assert sorted(group) == [0, 2] and len(rings) == 1 and np.array_equal(winds[0], [1, 0])
    old = f.signed_areas()[0] + f.signed_areas()[2]
    new = sb._curve_area(rings[0], np.array([60.0, 0.0]))
    assert abs(new - old) <= 1e-12 * abs(old)
    g = FrontState.from_curves([rings[0], f.curve(1)], 60.0, winding=w[:2])
    assert check_front(g) == []
    pts = np.random.default_rng(4).uniform(0.0, 60.0, (1500, 2))
    keep = (stripe_distance(f, pts, False) > 2 * D) & (stripe_distance(g, pts, False) > 2 * D)
    assert keep.sum() > 500
    assert np.array_equal(stripe_phase(f, pts[keep], False), stripe_phase(g, pts[keep], False))


@pytest.mark.parametrize("slant", [0.0, 20.0])
def test_resolve_loop_wider_than_the_box_minus_d(slant):
    """A capsule 59.5 long in a 60 box (h = d/8): level, its ends are 0.5 d from its own
    periodic image, which the lift does not see, and the acceptance check on the torus
    refuses; slanted by 20, no image comes near and it is resolved (area exact)."""
    from shapely.geometry import LineString

    from sharpfront import _spatial
    from sharpfront import _surgery_boolean as sb

    shape = LineString([(2.25, 30.0), (57.75, 30.0 + slant)]).buffer(2.0, 32)
    p = sb._resample(np.asarray(shape.exterior.coords)[:-1], 0.125)
    if sb._signed_area(p) < 0:
        p = p[::-1].copy()
    assert np.ptp(p[:, 0]) > 59.0
    f = FrontState.from_curves([p], 60.0)
    table = _spatial.segment_table(f)
    if slant == 0.0:
        with pytest.raises(sb.Refusal, match="free of contacts"):
            sb.resolve(f, table, [0], [np.zeros(2)], D, 0.125, 2.0)
        return
    rings, winds, group, info = sb.resolve(f, table, [0], [np.zeros(2)], D, 0.125, 2.0)
    assert len(rings) == 1 and np.array_equal(winds[0], [0, 0])
    a0 = f.signed_areas()[0]
    assert abs(sb._signed_area(rings[0]) - a0) <= 1e-12 * a0


def test_refused_contact_below_quarter_d_raises(monkeypatch):
    """A contact that neither the move nor the fallback resolves: at a gap below d/4 apply
    raises ContactRefusedError naming both curve ids and the gap; at a larger gap the front
    comes back unchanged (the contact is kept for a later check)."""
    from sharpfront import _surgery_boolean as sb

    def refuse(*a, **k):
        raise sb.Refusal("refused for the test")

    monkeypatch.setattr(Topology, "_reconnect_move", lambda self, *a, **k: "forced")
    monkeypatch.setattr(sb, "resolve", refuse)
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    c1 = np.c_[20 + 5 * np.cos(t), 30 + 5 * np.sin(t)]
    for gap, raises in ((0.1, True), (0.6, False)):
        c2 = np.c_[30 + gap + 5 * np.cos(t), 30 + 5 * np.sin(t)]
        f = FrontState.from_curves([c1, c2], 60.0, ids=[11, 12])
        top = Topology(contact_distance=1.0)
        if raises:
            with pytest.raises(ContactRefusedError, match=r"curve ids 11 and 12 .* gap 0\.1"):
                top.apply(f, 0.0, EventLog(), spacing=0.5)
        else:
            g, _ = top.apply(f, 0.0, EventLog(), spacing=0.5)
            assert np.array_equal(g.points, f.points) and top.needs_surgery(g, 0.5)


def test_pieces_cross_only_counts_new_segments():
    """``_pieces_cross``: a crossing made by a junction edge or a moved marker counts; one
    between untouched segments (overlapping parents) does not."""
    from sharpfront.topology import _pieces_cross

    sq = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    dense = np.concatenate(
        [np.linspace(sq[k], sq[(k + 1) % 4], 5, endpoint=False) for k in range(4)]
    )
    w = np.zeros(2, np.int64)
    assert not _pieces_cross([(dense, w, [19, 0])], [dense.copy()], 60.0)
    bad = dense.copy()
    bad[7] = [2.0, -1.0]  # segments 6-7 and 7-8 now cross segments 0..3
    # moved marker 7: its segments are new, so the crossing counts
    assert _pieces_cross([(bad, w, [19, 0])], [dense], 60.0)
    # the same crossing between untouched segments away from the junction does not
    assert not _pieces_cross([(bad, w, [19, 0])], [bad.copy()], 60.0)


# ---------------------------------------------------------------------- properties / CI sample
# the example: a jittered loop wider than L - d across (a long slanted cluster) with a zigzag
# self-contact, which the patch bound L - d refused (found by this property)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(seed=11789, h=0.25, jitter=0.078125, overlap=0.0, n_max=5)
@given(
    seed=st.integers(0, 2**31 - 1),
    h=st.sampled_from([0.125, 0.25, 0.5]),
    jitter=st.floats(0.02, 0.1),
    overlap=st.sampled_from([0.0, 0.2, 0.4]),
    n_max=st.integers(2, 6),
)
def test_jittered_fine_scenes_property(seed, h, jitter, overlap, n_max):
    """Random scenes of jittered polygons only (jitter 2-10 % of the radius, h = d/8 ... d/2,
    snapped next to each other with overlaps up to 0.4 d, holes, stripes, inverted): one apply
    gives a valid front, no contact, the area to 1e-12 and every event logged."""
    import naive_topology as naive

    rng = np.random.default_rng(seed)
    f, _ = naive.random_scene(
        rng, L=60.0, h=h, d=D, n_max=n_max, max_overlap=overlap, kinds=("polygon",), jitter=jitter
    )
    check_apply(f, h)


def test_hundred_fine_scenes_of_the_stress_recipe():
    """CI sample of the stress script's fine phase: seeds 300-399 of the recipe (the fresh
    range not used to tune the fallback; ~2 s), every criterion of the phase."""
    for seed in range(300, 400):
        f, h = jittered_scene(seed)
        check_apply(f, h)


def test_window_min_distances_against_numpy(rng):
    """The compiled window minima against the brute-force shapely matrix of
    ``naive_topology.window_min_distances``: random segments (every pair counts) and two
    windows of one jittered loop with lifted indices running past its end (neighbours along
    the loop masked, also once round it)."""
    import naive_topology as naive

    from sharpfront import _spatial
    from sharpfront._surgery_kernels import window_min_distances

    A0, B0 = rng.uniform(0, 5, (13, 2)), rng.uniform(0, 5, (9, 2))
    A1, B1 = A0 + rng.normal(0, 0.5, (13, 2)), B0 + rng.normal(0, 0.5, (9, 2))
    got = window_min_distances(A0, A1, B0, B1)
    ref = naive.window_min_distances(A0, A1, B0, B1)
    for g, r in zip(got, ref):
        np.testing.assert_allclose(g, r, rtol=1e-12, atol=1e-12)
    p = jittered_loop((10.0, 10.0), 3.0, 0.25, rng, jitter=0.1)
    f = FrontState.from_curves([p], 60.0)
    t = _spatial.segment_table(f)
    m, P = p.shape[0], float(t["perimeter"][0])
    for la, lb, K in ((5, 40, 8), (m - 3, m + 20, 16), (2, m // 2, m // 2)):
        ia, ib = np.arange(la - K, la + K + 1), np.arange(lb - K, lb + K + 1)
        ka, kb = np.floor_divide(ia, m), np.floor_divide(ib, m)
        ra, rb = ia - ka * m, ib - kb * m
        arcs = (
            t["s0"][ra] + ka * P,
            t["s1"][ra] + ka * P,
            t["s0"][rb] + kb * P,
            t["s1"][rb] + kb * P,
        )
        args = (p[ra], t["b"][ra], p[rb], t["b"][rb], arcs, P, 2.0 * D, True)
        got = window_min_distances(*args)
        ref = naive.window_min_distances(*args)
        for g, r in zip(got, ref):
            assert np.array_equal(np.isinf(g), np.isinf(r))
            fin = np.isfinite(r)
            np.testing.assert_allclose(g[fin], r[fin], rtol=1e-12, atol=1e-12)
        plain = window_min_distances(*args[:4])  # no mask: neighbours along the loop count
        assert np.all(got[0] >= plain[0])
        if K == m // 2:  # overlapping windows: the mask removes the zero distances
            assert np.any(got[0] > plain[0]) and np.all(plain[0] == 0.0)
    with pytest.raises(ValueError, match="arc_min"):
        window_min_distances(A0, A1, B0, B1, arc_min=-1.0)


def test_refused_contact_that_keeps_approaching_stops_the_run(monkeypatch):
    """Two growing clusters whose contact is always refused (move and fallback forced to
    refuse): the run stops with ContactRefusedError once the gap is below d/4, before any
    crossing reaches the validity checker (``validate=True`` would raise a plain
    RuntimeError then)."""
    from sharpfront import Params
    from sharpfront import _surgery_boolean as sb
    from sharpfront.simulation import Simulation

    def refuse(*a, **k):
        raise sb.Refusal("refused for the test")

    monkeypatch.setattr(Topology, "_reconnect_move", lambda self, *a, **k: "forced")
    monkeypatch.setattr(sb, "resolve", refuse)
    t = np.linspace(0, 2 * np.pi, 160, endpoint=False)
    c1 = np.c_[18 + 12 * np.cos(t), 30 + 12 * np.sin(t)]
    c2 = np.c_[44 + 12 * np.cos(t), 30 + 12 * np.sin(t)]  # gap 2 d, both growing
    f = FrontState.from_curves([c1, c2], 60.0, ids=[3, 5])
    p = Params(n_star=0.2, C=0.3125, eps=f.precipitate_area() / 3600 + 0.3, L=60.0)
    top = Topology(validate=True, contact_distance=1.0)
    sim = Simulation(f, p, closure="reservoir", spacing=0.5, topology=top, model="polygons")
    with pytest.raises(ContactRefusedError, match=r"curve ids 3 and 5 .* gap 0\.2"):
        sim.run(400.0)
    assert 0.0 < sim.t < 400.0
