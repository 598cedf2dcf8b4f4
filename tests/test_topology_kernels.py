"""Compiled per-event kernels (sharpfront._events_kernels) against their numpy references
(tests/naive_topology.py): the reconnection move's area restoration and junction test, bit for
bit, on hand-built cases (random pieces) and on the calls real surgeries make (two touching
circles, a neck, a pair across the periodic boundary, a band breaking, a hole escaping)."""

import copy
import math

import naive_local_checks as naive_lc
import naive_topology as naive
import numpy as np
import pytest

import sharpfront.topology as topology
from sharpfront import _events_kernels as ek
from sharpfront._spatial import crossing_segment_pairs
from sharpfront.events import EventLog
from sharpfront.front import FrontState
from sharpfront.topology import Topology

L = 100.0


def _blas_dot_is_fma() -> bool:
    """Whether numpy's 2-vector ``c @ c`` (the reference's) is fma(c1, c1, c0^2) here."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        c = rng.standard_normal(2)
        if float(c @ c) != ek._fma(c[1], c[1], c[0] * c[0]):
            return False
    return True


BITWISE = _blas_dot_is_fma()


def assert_same(a, b):
    """Bit for bit where the reference's BLAS dot is the fused one (this machine); within
    round-off otherwise (another BLAS kernel rounds the exact moves' step differently)."""
    if BITWISE:
        assert np.array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, float(np.abs(b).max())))


def circle(c, r, n=None, cw=False):
    n = n or max(8, int(round(2 * np.pi * r)))
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def test_pairwise_sum_is_numpys(rng):
    for n in [*range(0, 300), 517, 1000, 4097]:
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 6, n)
        assert ek._pairwise_sum(a, 0, n) == float(np.sum(a))
        if n > 3:
            assert ek._pairwise_sum(a, 2, n - 3) == float(np.sum(a[2:-1]))
    # a plain left-to-right sum rounds differently: the test can tell the orders apart
    arrays = [rng.standard_normal(1000) * 10.0 ** rng.uniform(-6, 6, 1000) for _ in range(20)]
    assert any(sum(a.tolist()) != float(np.sum(a)) for a in arrays)


def test_py_hypot_is_cpythons(rng):
    x = rng.standard_normal((20000, 2)) * 10.0 ** rng.uniform(-8, 8, (20000, 2))
    x[:200] = rng.integers(-4, 5, (200, 2)) * 0.5  # zeros, equal magnitudes, small integers
    x[200:210] = [[5e-324, 0.0], [0.0, -0.0], [1e-310, 3e-310], [1e308, 1e308], [3.0, 4.0]] * 2
    got = np.array([ek._py_hypot(a, b) for a, b in x])
    want = np.array([math.hypot(a, b) for a, b in x])
    assert np.array_equal(got, want)
    # and the C library's hypot (numba's math.hypot, np.hypot) is not always the same
    assert np.any(np.hypot(x[:, 0], x[:, 1]) != want)
    assert math.isinf(ek._py_hypot(math.inf, math.nan)) and math.isnan(ek._py_hypot(1.0, math.nan))


@pytest.mark.skipif(not BITWISE, reason="no fused multiply-add in this BLAS")
def test_fma_rounds_once():
    a = 1.0 + 2.0**-30
    # a*a = 1 + 2^-29 + 2^-60: the product alone rounds the last term away
    assert ek._fma(a, a, -1.0) == 2.0**-29 + 2.0**-60
    assert a * a - 1.0 == 2.0**-29


def random_pieces(rng, n_pieces=None):
    """Closed, possibly wrapping pieces with junctions: (p, w, junction) lists."""
    out = []
    for _ in range(n_pieces or int(rng.integers(1, 3))):
        m = int(rng.choice([3, 4, 5, 6, 7, 9, 15, 40, 130, 300]))
        r = rng.uniform(2.0, 20.0)
        t = np.sort(rng.uniform(0, 2 * np.pi, m))
        rad = r * (1 + 0.2 * rng.standard_normal(m).clip(-2, 2))
        p = np.c_[50 + rad * np.cos(t), 50 + rad * np.sin(t)]
        if rng.random() < 0.2:
            p = p[::-1].copy()
        w = np.zeros(2, np.int64)
        if rng.random() < 0.2:  # a wrapping strand along x
            x = np.sort(rng.uniform(0, L, m))
            p = np.c_[x, 50 + rng.uniform(-1, 1, m)]
            w = np.array([1, 0], np.int64)
        kind = rng.integers(0, 3)
        if kind == 0:
            jn = [m - 1, 0]
        elif kind == 1 and m >= 4:
            k = int(rng.integers(1, m - 2))
            jn = [k, k + 1, m - 1, 0]
        else:
            jn = []
        out.append((p, w, jn))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_compensate_matches_reference_on_random_pieces(seed):
    rng = np.random.default_rng(1000 + seed)
    n_moved = 0
    for _ in range(60):
        pieces = random_pieces(rng)
        total = sum(abs(topology._curve_area(p, L * w)) for p, w, _ in pieces)
        target = float(rng.choice([1e-3, 0.3, 3.0, 30.0])) * rng.choice([-1, 1])
        target = float(np.clip(target, -0.3 * total, 0.3 * total))
        radius = float(rng.choice([0.5, 4.0, 30.0, 1e300]))
        ref = copy.deepcopy(pieces)
        naive.compensate(ref, target, radius, L)
        got = copy.deepcopy(pieces)
        ek.compensate(got, target, radius, L)
        for (p, _, _), (q, _, _) in zip(got, ref):
            assert_same(p, q)
        moved = any(np.any(p != q) for (p, _, _), (q, _, _) in zip(got, pieces))
        if moved:  # (no candidate marker near a junction: nothing is moved, as before)
            before = sum(topology._curve_area(p, L * w) for p, w, _ in pieces)
            after = sum(topology._curve_area(p, L * w) for p, w, _ in got)
            assert abs(after - before - target) <= 1e-12 * max(1.0, abs(before))
        n_moved += moved
    assert n_moved >= 45


def test_compensate_validates():
    p = circle((50, 50), 5)
    with pytest.raises(ValueError, match="target"):
        ek.compensate([(p, (0, 0), [0])], math.nan, 1.0, L)
    with pytest.raises(ValueError, match="radius"):
        ek.compensate([(p, (0, 0), [0])], 1.0, -1.0, L)
    with pytest.raises(ValueError, match="pieces"):
        ek.compensate([], 1.0, 1.0, L)
    with pytest.raises(ValueError, match="junction"):
        ek.compensate([(p, (0, 0), [p.shape[0]])], 1.0, 1.0, L)
    with pytest.raises(ValueError, match="window"):
        ek.junction_crosses(p, (0.0, 0.0), [0, 1], window=-1)
    with pytest.raises(ValueError, match="shape"):
        ek.junction_crosses(p[:, 0], (0.0, 0.0), [0, 1])


def test_junction_crosses_matches_reference(rng):
    seen = set()
    for _ in range(3000):
        m = int(rng.integers(3, 40))
        p = rng.uniform(0, 10, (m, 2))
        if rng.random() < 0.5:  # a smooth loop with a kink or two (False mostly)
            t = np.linspace(0, 2 * np.pi, m, endpoint=False)
            p = np.c_[5 + 4 * np.cos(t), 5 + 4 * np.sin(t)] + rng.normal(0, 0.5, (m, 2))
        lw = np.array([L, 0.0]) * rng.integers(0, 2)
        jn = list(rng.integers(0, m, 2 * int(rng.integers(1, 3))))
        window = int(rng.integers(0, 10))
        want = naive.junction_crosses(p, lw, jn, window)
        assert ek.junction_crosses(p, lw, jn, window) == want
        seen.add(want)
    assert seen == {True, False}


@pytest.mark.parametrize("seed", range(4))
def test_pieces_cross_matches_reference_on_random_pieces(seed):
    """``_pieces_cross`` (one compiled query from the new segments) against the reference
    (every crossing pair of the pieces, then filtered for new segments): random pieces, some
    markers moved (new segments), some moved across the curve (crossings), some crossings
    between untouched segments only (which do not count)."""
    rng = np.random.default_rng(3000 + seed)
    seen = {True: 0, False: 0}
    n_old_only = 0
    for _ in range(80):
        pieces = random_pieces(rng, int(rng.integers(1, 4)))
        before = [p.copy() for p, _, _ in pieces]
        for p, _, _ in pieces:
            m = p.shape[0]
            for k in rng.choice(m, size=min(m, int(rng.integers(0, 4))), replace=False):
                scale = float(rng.choice([0.01, 0.3, 3.0, 20.0]))
                p[k] += scale * rng.standard_normal(2)
        if rng.random() < 0.3:  # a crossing of untouched segments, in the markers "before"
            q = int(rng.integers(0, len(pieces)))
            p = pieces[q][0]
            k = int(rng.integers(0, p.shape[0]))
            p[k] += 15.0 * rng.standard_normal(2)
            before[q][k] = p[k]
        try:
            want = naive_lc.naive_pieces_cross(pieces, before, L)
        except ValueError:  # segments too long for the hash: both refuse
            with pytest.raises(ValueError, match="too small for the spatial hash"):
                topology._pieces_cross(pieces, before, L)
            continue
        got = topology._pieces_cross(pieces, before, L)
        assert got == want
        seen[got] += 1
        if not got:
            pts = np.concatenate([p for p, _, _ in pieces])
            off = np.r_[0, np.cumsum([p.shape[0] for p, _, _ in pieces])]
            w = np.array([w for _, w, _ in pieces], np.int64).reshape(-1, 2)
            f = FrontState._trusted(pts, off, L, w, np.arange(len(pieces)), 0, 0)
            n_old_only += crossing_segment_pairs(f)[0].size > 0
    assert seen[True] >= 10 and seen[False] >= 10
    assert n_old_only >= 1  # crossings of untouched segments were there and did not count


def _scenes():
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    x = 30 * np.cos(t)
    neck = FrontState.from_curves([np.c_[50 + x, 50 + np.sin(t) * (0.4 + 12 * (x / 30) ** 2)]], L)
    xs = np.linspace(0, L, 200, endpoint=False)
    wd = 10 - 9.6 * np.exp(-(((xs - 50) / 8) ** 2))
    band = FrontState.from_curves(
        [np.c_[xs, 50 - wd / 2], np.c_[L - xs, (50 + wd / 2)[::-1]]],
        L,
        winding=[[1, 0], [-1, 0]],
    )
    return {
        "two touching circles": FrontState.from_curves(
            [circle((30, 50), 20), circle((70.6, 50), 20)], L
        ),
        "across the periodic boundary": FrontState.from_curves(
            [circle((3, 3), 6), circle((L - 5.5, L - 5.5), 6.2)], L
        ),
        "a neck": neck,
        "a band breaking": band,
        "a hole escaping": FrontState.from_curves(
            [circle((50, 50), 30), circle((50, 70.4), 9.2, cw=True)], L
        ),
        "fine spacing": FrontState.from_curves(
            [circle((30, 50), 20, n=630), circle((70.1, 50), 20, n=630)], L
        ),
    }


@pytest.mark.parametrize("name", list(_scenes()))
def test_surgery_calls_match_reference(name, monkeypatch):
    """Every call the reconnection move makes, recorded: the compiled result equals the
    reference's on the same input (and the surgery still conserves the area)."""
    front = _scenes()[name]
    calls = {"compensate": 0, "junction": 0}
    real_comp, real_jc = topology._compensate, topology._junction_crosses

    def comp(pieces, target, radius, L_):
        ref = copy.deepcopy(pieces)
        naive.compensate(ref, target, radius, L_)
        real_comp(pieces, target, radius, L_)
        for (p, _, _), (q, _, _) in zip(pieces, ref):
            assert_same(p, q)
        calls["compensate"] += 1

    def jc(p, lw, jn, window=8):
        got = real_jc(p, lw, jn, window)
        assert got == naive.junction_crosses(p, lw, jn, window)
        calls["junction"] += 1
        return got

    real_pc = topology._pieces_cross

    def pc(pieces, before, L_):
        got = real_pc(pieces, before, L_)
        assert got == naive_lc.naive_pieces_cross(pieces, before, L_)
        calls["cross"] = calls.get("cross", 0) + 1
        return got

    monkeypatch.setattr(topology, "_compensate", comp)
    monkeypatch.setattr(topology, "_junction_crosses", jc)
    monkeypatch.setattr(topology, "_pieces_cross", pc)
    top = Topology()
    h = 2 * np.pi * 20 / 630 if name == "fine spacing" else 1.0
    assert top.needs_surgery(front, h)
    A0 = front.precipitate_area()
    g, circ = top.apply(front, 0.0, EventLog())
    A1 = g.precipitate_area() + float(np.sum(circ["sign"] * np.pi * circ["radii"] ** 2))
    assert abs(A1 - A0) <= 1e-12 * A0
    assert calls["compensate"] >= 1 and calls["junction"] >= 1 and calls["cross"] >= 1


def test_loop_centroids_match_reference(rng):
    curves = [
        circle(rng.uniform(0, L, 2), rng.uniform(0.5, 30), cw=bool(k % 3 == 0)) for k in range(40)
    ]
    curves += [c + rng.normal(0, 0.3, c.shape) for c in curves[:10]]  # rough loops
    curves.append(np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]))  # zero area: marker mean
    curves.append(circle((L - 0.5, L - 0.5), 3.0))  # centroid wraps into the box
    f = FrontState.from_curves(curves, L)
    idx = np.array([0, 5, 7, 49, len(curves) - 2, len(curves) - 1, 3])
    got = ek.loop_centroids(f.points, f.offsets, idx, L)
    assert np.array_equal(got, naive.loop_centroids(f, idx))
    assert np.all((got >= 0) & (got < L))
    assert ek.loop_centroids(f.points, f.offsets, [], L).shape == (0, 2)
    with pytest.raises(ValueError, match="idx"):
        ek.loop_centroids(f.points, f.offsets, [len(curves)], L)
    with pytest.raises(ValueError, match="L ="):
        ek.loop_centroids(f.points, f.offsets, [0], -1.0)


def test_shoelace_matches_reference(rng):
    for K in [*range(1, 40), 127, 128, 129, 300, 1000, 2049]:
        p = rng.uniform(-50, 150, (K, 2))
        close = p[0] + L * rng.integers(-1, 2, 2)
        assert ek.shoelace(p, close) == naive.shoelace(p, close)
        assert topology._shoelace(p, close) == naive.shoelace(p, close)
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert ek.shoelace(sq, sq[0]) == 1.0  # the unit square, counter-clockwise
    with pytest.raises(ValueError, match="close_to"):
        ek.shoelace(sq, [0.0])
    with pytest.raises(ValueError, match="p must"):
        ek.shoelace(np.zeros((0, 2)), [0.0, 0.0])


def test_compact_matches_reference(rng):
    curves = [circle(rng.uniform(0, L, 2), rng.uniform(1, 10)) for _ in range(30)]
    w = np.zeros((30, 2), np.int64)
    w[3], w[7] = (1, 0), (-1, 0)
    f = FrontState._trusted(
        np.concatenate(curves),
        np.concatenate([[0], np.cumsum([c.shape[0] for c in curves])]).astype(np.int64),
        L,
        w,
        rng.permutation(100)[:30].astype(np.int64),
        0,
        100,
    )
    for keep in [rng.random(30) < 0.7, np.ones(30, bool), np.zeros(30, bool)]:
        got = ek._compact_kernel(f.points, f.offsets, f.winding, f.ids, keep.astype(np.uint8), 5, 2)
        want = naive.compact(f.points, f.offsets, f.winding, f.ids, keep)
        nk = int(keep.sum())
        K = int(want[1][-1])
        assert got[0].shape == (K + 5, 2) and got[2].shape == (nk + 2, 2)
        assert np.array_equal(got[0][:K], want[0]) and np.array_equal(got[1], want[1])
        assert np.array_equal(got[2][:nk], want[2]) and np.array_equal(got[3][:nk], want[3])
        assert np.array_equal(got[4], want[4]) and got[5] == want[5]


def test_copy_kernel_wrappers_validate_and_match(rng):
    sizes = rng.integers(3, 20, 12)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    pts = rng.normal(size=(int(off[-1]), 2))
    w = np.zeros((12, 2), np.int64)
    ids = np.arange(12, dtype=np.int64)
    keep = rng.random(12) < 0.6
    got = ek.compact_curves(pts, off, w, ids, keep)
    want = naive.compact(pts, off, w, ids, keep)
    for g, x in zip(got[:5], want[:5]):
        assert np.array_equal(g, x)
    assert got[5] == want[5]
    with pytest.raises(ValueError, match="rows"):
        ek.compact_curves(pts, off, w, ids, keep[:-1])
    with pytest.raises(ValueError, match="extra"):
        ek.compact_curves(pts, off, w, ids, keep, extra_markers=-1)
