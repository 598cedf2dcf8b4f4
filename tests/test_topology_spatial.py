"""The spatial hash with a hashed (compact) cell table: sparse fronts in large boxes, forced
slot collisions, and the dense/hashed switch, against brute force (tests/naive_topology.py)."""

import naive_topology as naive
import numpy as np
import pytest

from sharpfront import _spatial
from sharpfront.front import FrontState


def wobbly(rng, c, r, n, amp):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    rr = r * (1.0 + amp * np.sin(3 * t + rng.uniform(0, 6)) + amp * rng.uniform(-0.3, 0.3, n))
    return np.c_[c[0] + rr * np.cos(t), c[1] + rr * np.sin(t)]


def sparse_front(rng, L, k, near_edge=True):
    """k small wobbly loops in a box much larger than the front (hashed table), some snapped
    next to each other and across the periodic boundary."""
    curves = []
    for q in range(k):
        if q % 2 and curves:
            c = curves[-1].mean(axis=0) + rng.uniform(4.6, 5.4) * np.array([1.0, 0.3])
        elif near_edge and q % 3 == 0:
            c = np.array([rng.uniform(0, 1.5), rng.uniform(0, L)])
        else:
            c = rng.uniform(0, L, 2)
        curves.append(wobbly(rng, c, rng.uniform(1.8, 2.6), int(rng.integers(12, 30)), 0.15))
    return FrontState.from_curves(curves, L)


def test_table_slots_dense_then_hashed():
    assert _spatial.table_slots(10, 100) == 100  # 100 <= 264: dense
    assert _spatial.table_slots(1000, 100) == 256  # hashed: power of two >= 2 m
    assert _spatial.table_slots(1000, 129) == 512
    # no cap on the cells per side any more (was 2**11): cells stay at the contact size
    assert _spatial.grid_size(1e5, 1.5) == int(1e5 / 1.5)


@pytest.mark.parametrize("seed", range(3))
def test_hashed_table_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    L = 400.0  # ~ 200 segments in (400 / 1.5)^2 ~ 7e4 cells: hashed table
    f = sparse_front(rng, L, 10)
    t = _spatial.segment_table(f)
    cell_min = float(t["length"].max()) + 1.3
    n = _spatial.grid_size(L, cell_min)
    assert _spatial.table_slots(n, f.n_markers) < n * n
    for dist, anti in ((0.7, False), (1.3, True)):
        i, j, s, d = _spatial.close_segment_pairs(f, dist, antiparallel_only=anti)
        got = {(int(i[k]), int(j[k]), int(s[k, 0]), int(s[k, 1])): d[k] for k in range(i.size)}
        ref = naive.close_pairs(f, dist, antiparallel_only=anti)
        assert set(got) == set(ref)
        assert len(ref) > 0
        for key, val in ref.items():
            assert got[key] == pytest.approx(val, rel=1e-10, abs=1e-12)
        # canonical order: by i, then j
        assert np.all(np.diff(i) >= 0)
    ci, cj, cs = _spatial.crossing_segment_pairs(f)
    assert {(int(a), int(b), *map(int, c)) for a, b, c in zip(ci, cj, cs)} == naive.crossing_pairs(
        f
    )


@pytest.mark.parametrize("slots", [1, 4, 64])
def test_slot_collisions_do_not_change_results(rng, slots):
    """A tiny table (every cell shares a slot with many others) gives the same pairs as the
    dense table: the kernels compare the true cell of each candidate."""
    L = 60.0
    f = sparse_front(rng, L, 8)
    t = _spatial.segment_table(f)
    dist = 1.2
    cell_min = float(t["length"].max()) + dist
    n = _spatial.grid_size(L, cell_min)
    assert n >= 3 and n * n != slots
    a, b = t["a"], t["b"]
    res = {}
    for T in (n * n, slots):
        cell, start, order = _spatial._bin_segments_table(a, b, L, n, T)
        args = (a, b, t["curve"], t["s0"], t["s1"], t["perimeter"], f.winding, L, n, start)
        args = args + (order, cell, dist, 2.0 * dist, False)
        k = _spatial._close_pairs_kernel(*args, False, *_spatial._dummy_outputs())
        bufs = _spatial._pair_buffers(k)
        _spatial._close_pairs_kernel(*args, True, *bufs)
        res[T] = {(int(bufs[0][q]), int(bufs[1][q]), *map(int, bufs[2][q])) for q in range(k)}
        xargs = (a, b, t["curve"], f.offsets, f.winding, L, n, start, order, cell)
        kx = _spatial._crossing_kernel(*xargs, False, *_spatial._dummy_outputs()[:3])
        res[T, "x"] = kx
    assert res[n * n] == res[slots]
    assert res[n * n] == set(naive.close_pairs(f, dist))
    assert res[n * n, "x"] == res[slots, "x"] == len(naive.crossing_pairs(f))


@pytest.mark.parametrize("seed", range(3))
def test_subset_query_equals_filtered_full_query(seed):
    """``close_segment_pairs(..., curves=S)`` = the full result restricted to pairs with a
    segment on a curve of S (dense table at L = 60, hashed at L = 400)."""
    rng = np.random.default_rng(50 + seed)
    for L in (60.0, 400.0):
        f = sparse_front(rng, L, 10)
        t = _spatial.segment_table(f)
        full = _spatial.close_segment_pairs(f, 1.3, antiparallel_only=False, table=t)
        key = {(int(a), int(b), *map(int, c)) for a, b, c in zip(full[0], full[1], full[2])}
        assert key
        for S in ([0], [1, 3], list(range(f.n_curves)), []):
            got = _spatial.close_segment_pairs(f, 1.3, table=t, curves=S)
            gk = {(int(a), int(b), *map(int, c)) for a, b, c in zip(got[0], got[1], got[2])}
            want = {k for k in key if t["curve"][k[0]] in S or t["curve"][k[1]] in S}
            assert gk == want
            assert np.all(np.diff(got[0]) >= 0)
    with pytest.raises(ValueError, match="curves"):
        _spatial.close_segment_pairs(f, 1.3, curves=[f.n_curves])


@pytest.mark.parametrize("seed", range(2))
def test_local_subset_query_equals_filtered_full_query(seed):
    """The subset query on the segments near the subset only (``_local_subset_query``, used
    for a few curves of a large front, e.g. the re-detection after a surgery) returns the
    pairs of the full query that touch the subset: dense (L = 60) and sparse (L = 400) boxes,
    loops across the periodic boundary, both direction modes."""
    rng = np.random.default_rng(70 + seed)
    for L, k in ((60.0, 40), (400.0, 60)):
        f = sparse_front(rng, L, k)
        t = _spatial.segment_table(f)
        cell_min = float(t["length"].max()) + 1.3
        for anti in (False, True):
            full = _spatial.close_segment_pairs(f, 1.3, antiparallel_only=anti, table=t)
            key = {(int(a), int(b), *map(int, c)) for a, b, c in zip(full[0], full[1], full[2])}
            assert key
            hits = 0
            for S in ([0], [1, 3], [k - 1], list(rng.choice(k, 4, replace=False))):
                got = _spatial._local_subset_query(f, t, S, cell_min, 1.3, 2.6, anti)
                assert got is not None  # the local path was taken
                gk = {(int(a), int(b), *map(int, c)) for a, b, c in zip(*got[:3])}
                want = {q for q in key if t["curve"][q[0]] in S or t["curve"][q[1]] in S}
                assert gk == want
                hits += len(want)
                assert np.all(np.diff(got[0]) >= 0)
                same = _spatial.close_segment_pairs(
                    f, 1.3, antiparallel_only=anti, table=t, curves=S
                )
                for x, y in zip(got, same):
                    np.testing.assert_array_equal(x, y)
            assert hits > 0  # some subsets do touch others
