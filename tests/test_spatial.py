"""Periodic spatial hash and segment-distance kernels against brute-force references."""

import naive_topology as naive
import numpy as np
import pytest

from sharpfront import _spatial
from sharpfront.front import FrontState


def circle(c, r, n, cw=False, phase=0.0):
    t = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def wobbly(rng, c, r, n, amp):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    rr = r * (1.0 + amp * np.sin(3 * t + rng.uniform(0, 6)) + amp * rng.uniform(-0.3, 0.3, n))
    return np.c_[c[0] + rr * np.cos(t), c[1] + rr * np.sin(t)]


def test_segment_distance_matches_shapely(rng):
    k = 400
    pts = [rng.uniform(-1, 1, (k, 2)) for _ in range(4)]
    # include collinear, touching and degenerate cases
    pts[2][:50] = pts[0][:50] + 0.5 * (pts[1][:50] - pts[0][:50])
    pts[3][50:80] = pts[2][50:80]
    d = _spatial.segment_distance(*pts)
    ref = np.array([naive.seg_dist(*(p[q] for p in pts)) for q in range(k)])
    np.testing.assert_allclose(d, ref, rtol=1e-12, atol=1e-14)


def test_segment_distance_rejects_bad_shapes():
    with pytest.raises(ValueError, match="same shape"):
        _spatial.segment_distance(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)), 0)


def test_segment_table_matches_reference(rng):
    L = 50.0
    f = FrontState.from_curves([wobbly(rng, (10, 10), 5, 40, 0.1), circle((30, 30), 4, 25)], L)
    t = _spatial.segment_table(f)
    a, b, curve, s0, s1, perim = naive.segments(f)
    np.testing.assert_allclose(t["a"], a)
    np.testing.assert_allclose(t["b"], b)
    np.testing.assert_array_equal(t["curve"], curve)
    np.testing.assert_allclose(t["s0"], s0, atol=1e-12)
    np.testing.assert_allclose(t["s1"], s1, atol=1e-12)
    np.testing.assert_allclose(t["perimeter"], f.perimeters())


def _random_front(rng, L, k):
    curves = []
    for _ in range(k):
        c = rng.uniform(0, L, 2)
        r = rng.uniform(2.0, 6.0)
        n = int(2 * np.pi * r / rng.uniform(0.6, 1.2)) + 3
        curves.append(wobbly(rng, c, r, n, 0.15))
    return FrontState.from_curves(curves, L)


@pytest.mark.parametrize("seed", range(4))
def test_close_pairs_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    L = 30.0
    f = _random_front(rng, L, 4)  # circles overlap each other and the box edges
    for dist, anti in ((0.7, False), (1.3, True)):
        i, j, s, d = _spatial.close_segment_pairs(f, dist, antiparallel_only=anti)
        got = {(int(i[k]), int(j[k]), int(s[k, 0]), int(s[k, 1])): d[k] for k in range(i.size)}
        ref = naive.close_pairs(f, dist, antiparallel_only=anti)
        assert set(got) == set(ref)
        for key, val in ref.items():
            assert got[key] == pytest.approx(val, rel=1e-10, abs=1e-12)


def test_close_pairs_across_boundary_and_self_image():
    L = 40.0
    # two circles touching across x = 0 / x = L
    f = FrontState.from_curves([circle((2.0, 20), 3.0, 40), circle((L - 3.1, 20), 1.8, 20)], L)
    i, j, s, d = _spatial.close_segment_pairs(f, 0.5)
    assert i.size > 0
    assert set(map(tuple, s.tolist())) == {(1, 0)} or set(map(tuple, s.tolist())) == {(-1, 0)}
    ref = naive.close_pairs(f, 0.5)
    assert {(int(a), int(b), *map(int, c)) for a, b, c in zip(i, j, s)} == set(ref)
    # a loop longer than the box in x nearly meets its own image
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    ell = np.c_[20 + 19.8 * np.cos(t), 20 + 5 * np.sin(t)]
    g = FrontState.from_curves([ell], L)
    i, j, s, d = _spatial.close_segment_pairs(g, 1.0)
    assert i.size > 0 and np.all(np.abs(s[:, 0]) == 1) and np.all(s[:, 1] == 0)
    assert {(int(a), int(b), *map(int, c)) for a, b, c in zip(i, j, s)} == set(
        naive.close_pairs(g, 1.0)
    )


def test_round_loop_has_no_self_contact():
    L = 20.0
    for r in (0.3, 0.6, 1.0, 3.0):
        f = FrontState.from_curves([circle((10, 10), r, 12)], L)
        i, _, _, _ = _spatial.close_segment_pairs(f, 1.0)
        assert i.size == 0


def test_neck_is_found_and_stripe_pairs_respect_lift():
    L = 40.0
    # dumbbell with a neck of width 0.6
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    x = 15 * np.cos(t)
    y = np.sin(t) * (0.3 + 6 * (x / 15) ** 2)
    f = FrontState.from_curves([np.c_[20 + x, 20 + y]], L)
    i, j, s, d = _spatial.close_segment_pairs(f, 1.0)
    assert i.size > 0 and np.all(s == 0)
    mids = 0.5 * (f.points[i] + f.points[j])
    assert np.all(np.abs(mids[:, 0] - 20) < 3)
    # a stripe rim (winding 1) is never close to itself on its own lift
    xs = np.linspace(0, L, 60, endpoint=False)
    bot = np.c_[xs, 10 + 0.5 * np.sin(2 * np.pi * xs / L)]
    top = np.c_[L - xs, 30 + 0 * xs]
    g = FrontState.from_curves([bot, top], L, winding=[[1, 0], [-1, 0]])
    i, _, _, _ = _spatial.close_segment_pairs(g, 1.0)
    assert i.size == 0


def test_crossings_match_brute_force(rng):
    L = 30.0
    for seed in range(3):
        f = _random_front(np.random.default_rng(100 + seed), L, 4)
        i, j, s = _spatial.crossing_segment_pairs(f)
        got = {(int(a), int(b), *map(int, c)) for a, b, c in zip(i, j, s)}
        assert got == naive.crossing_pairs(f)


def test_hash_rejects_bad_input():
    f = FrontState.from_curves([circle((5, 5), 2, 20)], 10.0)
    with pytest.raises(ValueError, match="distance"):
        _spatial.close_segment_pairs(f, -1.0)
    with pytest.raises(ValueError, match="arc_min"):
        _spatial.close_segment_pairs(f, 0.5, arc_min=np.nan)
    with pytest.raises(ValueError, match="too small"):
        _spatial.close_segment_pairs(f, 4.0)


def test_close_pairs_buffer_overflow_path():
    """More pairs than the first-pass buffer (max(256, M/16)): the second pass returns them
    all, equal to the brute force."""
    L = 40.0
    t = np.linspace(0.0, L, 300, endpoint=False)
    lo = np.c_[t, np.full_like(t, 10.0)]
    hi = np.c_[t[::-1], np.full_like(t, 10.6)]
    f = FrontState.from_curves([lo, hi], L, winding=[[1, 0], [-1, 0]])
    i, j, s, d = _spatial.close_segment_pairs(f, 1.0)
    assert i.size > 256
    got = {(int(i[k]), int(j[k]), int(s[k, 0]), int(s[k, 1])): d[k] for k in range(i.size)}
    ref = naive.close_pairs(f, 1.0, antiparallel_only=False)
    assert set(got) == set(ref)
    for key, val in ref.items():
        assert got[key] == pytest.approx(val, rel=1e-10, abs=1e-12)


def test_compiled_segment_table_matches_numpy_reference(rng):
    """The compiled table equals the vectorised numpy one (naive_speed), wrapping curves and
    many curves included: ends bit for bit, lengths and arc positions to round-off."""
    import naive_speed

    L = 40.0
    x = np.linspace(0.0, L, 33)[:-1]
    lower = np.c_[x, 10.0 + 0.5 * np.sin(2 * np.pi * x / L)]
    upper = np.c_[x[::-1], 25.0 + 0.3 * np.cos(4 * np.pi * x[::-1] / L)]
    wrap = FrontState.from_curves(
        [lower, upper, circle((20, 18), 3, 19)], L, winding=[[1, 0], [-1, 0], [0, 0]]
    )
    for f in (wrap, _random_front(rng, 120.0, 60)):
        t = _spatial.segment_table(f)
        r = naive_speed.segment_table(f)
        assert set(t) == set(r)
        for k in ("a", "b", "curve"):
            np.testing.assert_array_equal(t[k], r[k])
        # sqrt(dx^2 + dy^2) against numpy's hypot: one rounding apart
        np.testing.assert_allclose(t["length"], r["length"], rtol=4e-16, atol=0)
        for k in ("s0", "s1", "perimeter"):
            np.testing.assert_allclose(t[k], r[k], rtol=0, atol=1e-12 * L)
        np.testing.assert_allclose(t["perimeter"], f.perimeters(), rtol=1e-13)
