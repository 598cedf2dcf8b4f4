"""Remeshing: kernel against the python reference, exact area, spacing band, history."""

import naive_geometry as naive
import numpy as np
import pytest

from sharpfront.front import FrontState
from sharpfront.remesh import _remesh, _restore_areas, remesh, spacing_bounds


def _front(rng):
    L = 40.0
    a = naive.loop((5.0, 6.0), 4.0, 90, modes=[(2, 0.2, 0.1)])  # too fine for h = 0.5
    b = naive.loop((25.0, 25.0), 6.0, 12, modes=[(3, 0.1, 0.0)])  # too coarse
    c = naive.loop((30.0, 8.0), 3.0, 38)  # fine as is (h ~ 0.5)
    rims, w = naive.stripe_rims(L, 14.0, 20.0, 30, amp_lo=0.8, q=1)  # coarse stripe rims
    fr = FrontState.from_curves([a, b, c, *rims], L, winding=[[0, 0]] * 3 + w)
    return fr


def test_kernel_matches_reference(rng):
    fr = _front(rng)
    h = 0.5
    lo, hi = spacing_bounds(h)
    shift = fr.L * fr.winding.astype(float)
    pts, prev, off, changed = _remesh(fr.points, fr.points, fr.offsets, shift, h, lo, hi, 8, np.inf)
    np.testing.assert_array_equal(pts, prev)
    assert changed.tolist() == [1, 1, 0, 1, 1]
    for c in range(fr.n_curves):
        ref, ch = naive.remesh_curve(fr.curve(c), shift[c], h, lo, hi, 8)
        assert ch == bool(changed[c])
        np.testing.assert_allclose(pts[off[c] : off[c + 1]], ref, atol=1e-12)
    before = fr.signed_areas()
    _restore_areas(pts, off, shift, before, changed)
    for c in range(fr.n_curves):
        if changed[c]:
            ref, _ = naive.remesh_curve(fr.curve(c), shift[c], h, lo, hi, 8)
            ref = naive.restore_area(ref, shift[c], before[c])
            np.testing.assert_allclose(pts[off[c] : off[c + 1]], ref, atol=1e-10)


def test_public_remesh_keeps_areas_and_band(rng):
    fr = _front(rng)
    h = 0.5
    new, changed = remesh(fr, h)
    np.testing.assert_allclose(new.signed_areas(), fr.signed_areas(), rtol=1e-13, atol=1e-11)
    assert new.precipitate_area() == pytest.approx(fr.precipitate_area(), rel=1e-13)
    np.testing.assert_array_equal(new.ids, fr.ids)
    for c in range(new.n_curves):
        p = new.curve(c)
        nxt, _ = naive.closing_neighbours(p, new.L * new.winding[c])
        s = np.linalg.norm(nxt - p, axis=1)
        assert s.max() / s.min() < 1.2  # resampled curves are equidistributed
        assert 0.5 * h <= s.min() and s.max() <= 2 * h
    # the first marker of each remeshed curve moves only by the (small) area correction
    for c in np.flatnonzero(changed):
        d = np.linalg.norm(new.curve(c)[0] - fr.curve(c)[0])
        assert d < 0.3 * h
    # idempotent: a second pass changes nothing
    again, ch2 = remesh(new, h)
    assert not ch2.any()
    np.testing.assert_array_equal(again.points, new.points)


def test_shape_error_fourth_order():
    """Resampling a circle (before the area correction, which moves markers by O(h^2) to
    match the polygon's area): the max radial deviation falls ~16x per halving of h."""
    errs = []
    for m in (20, 40, 80):
        fr = FrontState.from_curves([naive.loop((0.0, 0.0), 5.0, m)], 40.0)
        h = 2 * np.pi * 5.0 / (2.3 * m)  # forces refinement by ~2.3x
        z = np.zeros((1, 2))
        pts, _, _, ch = _remesh(fr.points, fr.points, fr.offsets, z, h, 0.5 * h, 2 * h, 8, np.inf)
        assert ch[0] == 1 and pts.shape[0] > 2 * m
        r = np.linalg.norm(pts, axis=1)
        errs.append(np.max(np.abs(r - 5.0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), (errs, orders)


def test_bad_input():
    fr = FrontState.from_curves([naive.loop((0.0, 0.0), 5.0, 20)], 40.0)
    with pytest.raises(ValueError, match="spacing"):
        remesh(fr, 0.0)
    with pytest.raises(ValueError, match="lo"):
        remesh(fr, 1.0, lo=0.8, hi=1.2)
    with pytest.raises(ValueError, match="n_min"):
        remesh(fr, 1.0, n_min=2)
    with pytest.raises(TypeError, match="front"):
        remesh(fr.points, 1.0)


def test_ratio_trigger(rng):
    """A curve inside the band but with max/min spacing > ratio_max is resampled."""
    th = np.sort(rng.uniform(0, 2 * np.pi, 60))
    p = np.c_[10 + 5 * np.cos(th), 10 + 5 * np.sin(th)]
    fr = FrontState.from_curves([p], 40.0)
    s = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    h = float(np.median(s))
    z = np.zeros((1, 2))
    big = 1e3
    pts, _, off, ch = _remesh(fr.points, fr.points, fr.offsets, z, h, h / big, h * big, 8, 2.0)
    assert ch[0] == 1
    ref, _ = naive.remesh_curve(p, z[0], h, h / big, h * big, 8, 2.0)
    np.testing.assert_allclose(pts, ref, atol=1e-12)
    new, _ = remesh(fr, h, lo=1 / big, hi=big, ratio_max=2.0)
    q = new.curve(0)
    s2 = np.linalg.norm(np.roll(q, -1, axis=0) - q, axis=1)
    assert s2.max() / s2.min() < 1.3
    _, ch2 = remesh(fr, h, lo=1 / big, hi=big)
    assert not ch2.any()


def test_gather_curves_matches_numpy_reference(rng):
    """Whole-curve copies between marker arrays (used for the BDF2 history of curves a surgery
    kept, and for the kept curves of a surgery) equal the numpy slicing reference; a size
    mismatch is reported, not copied."""
    import naive_speed

    from sharpfront.remesh import _gather_curves

    src_sizes = rng.integers(3, 12, 40)
    src_off = np.concatenate([[0], np.cumsum(src_sizes)]).astype(np.int64)
    src = rng.normal(size=(int(src_off[-1]), 2))
    which = rng.permutation(40)[:25].astype(np.int64)
    which[rng.random(25) < 0.3] = -1  # curves that are new (not copied)
    dst_sizes = np.where(which >= 0, src_sizes[np.maximum(which, 0)], rng.integers(3, 9, 25))
    dst_off = np.concatenate([[0], np.cumsum(dst_sizes)]).astype(np.int64)
    dst = rng.normal(size=(int(dst_off[-1]), 2))
    ref = naive_speed.gather_curves(dst, dst_off, src, src_off, which)
    n = _gather_curves(dst, dst_off, src, src_off, which)
    np.testing.assert_array_equal(dst, ref)
    assert n == int(dst_sizes[which >= 0].sum()) > 0
    bad = which.copy()
    k = int(np.flatnonzero(bad >= 0)[0])
    bad[k] = int(np.flatnonzero(src_sizes != dst_sizes[k])[0])
    assert _gather_curves(dst.copy(), dst_off, src, src_off, bad) == -1
