"""Geometry kernels against the numpy references of tests/naive_geometry.py and exact values."""

import math

import naive_geometry as naive
import numpy as np
import pytest

from sharpfront.front import FrontState
from sharpfront.geometry import (
    centroids,
    equivalent_radii,
    perimeters,
    precipitate_area,
    segment_intersections,
    signed_areas,
    vertex_geometry,
)


def _mixed_front(rng, L=50.0):
    """A cluster straddling the corner of the box, a cluster with a hole, and a perturbed loop."""
    c1 = naive.loop((1.0, 2.0), 6.0, 40, modes=[(3, 0.1, 0.3)])  # straddles x=0 and y=0
    c2 = naive.loop((30.0, 30.0), 10.0, 64, modes=[(2, 0.2, 0.0), (5, 0.05, 1.0)])
    hole = naive.loop((30.0, 30.0), 4.0, 32, cw=True)
    c3 = naive.loop((15.0, 40.0), 3.0, 17) + rng.normal(0, 0.05, (17, 2))
    return FrontState.from_curves([c1, c2, hole, c3], L)


def _stripe_front(L=40.0):
    curves, w = naive.stripe_rims(L, 10.0, 25.0, 50, amp_lo=1.0, q=2, amp_hi=0.5)
    curves[0] = curves[0] + np.array([3.0, 0.0])  # start markers anywhere
    return FrontState.from_curves(curves, L, winding=w)


@pytest.mark.parametrize("kind", ["mixed", "stripe"])
def test_areas_perimeters_match_reference(kind, rng):
    fr = _mixed_front(rng) if kind == "mixed" else _stripe_front()
    np.testing.assert_allclose(signed_areas(fr), naive.signed_areas(fr), rtol=1e-13, atol=1e-10)
    np.testing.assert_allclose(perimeters(fr), naive.perimeters(fr), rtol=1e-13)
    assert precipitate_area(fr) == pytest.approx(fr.precipitate_area(), rel=1e-13)


def test_stripe_area_is_band_area():
    L = 40.0
    curves, w = naive.stripe_rims(L, 10.0, 25.0, 50)
    fr = FrontState.from_curves(curves, L, winding=w)
    assert precipitate_area(fr) == pytest.approx(15.0 * L, rel=1e-13)
    # the complementary band (rims reversed) fills the rest of the box
    rev = FrontState.from_curves(
        [c[::-1].copy() for c in curves[::-1]], L, winding=[[1, 0], [-1, 0]]
    )
    assert precipitate_area(rev) == pytest.approx(L * L - 15.0 * L, rel=1e-12)


def test_vertex_geometry_matches_reference(rng):
    for fr in (_mixed_front(rng), _stripe_front()):
        N, K, w = vertex_geometry(fr)
        N0, K0, w0 = naive.vertex_geometry(fr)
        np.testing.assert_allclose(N, N0, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(K, K0, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(w, w0, rtol=1e-13)


@pytest.mark.parametrize("m", [6, 16, 101])
def test_regular_polygon_curvature_exact(m):
    r = 3.7
    fr = FrontState.from_curves([naive.loop((10.0, 10.0), r, m)], 40.0)
    N, K, w = vertex_geometry(fr)
    np.testing.assert_allclose(K, 1.0 / (r * math.cos(math.pi / m)), rtol=1e-12)
    radial = (fr.points - 10.0) / r
    np.testing.assert_allclose(N, radial, atol=1e-12)
    # a CW loop (hole rim seen from the precipitate) has negative curvature, inward normals
    hole = FrontState.from_curves([naive.loop((10.0, 10.0), r, m, cw=True)], 40.0, background=1)
    _, Kh, _ = vertex_geometry(hole)
    np.testing.assert_allclose(Kh, -1.0 / (r * math.cos(math.pi / m)), rtol=1e-12)


def test_ellipse_curvature_second_order():
    """Max error of K on an ellipse (uniform parameter spacing) falls ~4x per doubling."""
    a, b = 4.0, 1.5
    errs = []
    for m in (64, 128, 256):
        fr = FrontState.from_curves([naive.ellipse((0.0, 0.0), a, b, m)], 40.0)
        _, K, _ = vertex_geometry(fr)
        th = np.linspace(0, 2 * np.pi, m, endpoint=False)
        exact = a * b / (a * a * np.sin(th) ** 2 + b * b * np.cos(th) ** 2) ** 1.5
        errs.append(np.max(np.abs(K - exact)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8), (errs, orders)


def test_equivalent_radii_and_centroids():
    fr = _stripe_front()
    r = equivalent_radii(fr)
    assert np.all(np.isnan(r))
    fr2 = FrontState.from_curves([naive.loop((3.0, 4.0), 2.0, 400)], 20.0)
    assert equivalent_radii(fr2)[0] == pytest.approx(2.0, rel=1e-4)
    np.testing.assert_allclose(centroids(fr2)[0], [3.0, 4.0], atol=1e-12)


def test_intersections_none_on_valid_front(rng):
    assert segment_intersections(_mixed_front(rng)).shape == (0, 2)
    assert segment_intersections(_stripe_front()).shape == (0, 2)


def test_intersections_figure_eight():
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    eight = np.c_[10 + 5 * np.sin(2 * t), 10 + 5 * np.sin(t)]
    fr = FrontState.from_curves([eight], 40.0)
    got = {tuple(p) for p in segment_intersections(fr).tolist()}
    assert got == naive.segment_intersections(fr) and len(got) >= 1


@pytest.mark.parametrize("shift", [0.0, 1.0])
def test_intersections_across_periodic_boundary(shift):
    """Two circles overlapping only through the periodic boundary (x = 0 == x = L)."""
    L = 30.0
    a = naive.loop((2.0 + shift, 15.0), 4.0, 40)
    b = naive.loop((L - 3.0 + shift, 15.0), 4.0, 40)
    fr = FrontState.from_curves([a, b], L)
    got = {tuple(p) for p in segment_intersections(fr).tolist()}
    ref = naive.segment_intersections(fr)
    assert got == ref and len(ref) == 2
    far = FrontState.from_curves([a, naive.loop((L - 10.0, 15.0), 4.0, 40)], L)
    assert segment_intersections(far).shape[0] == 0


def test_intersections_random_against_brute_force(rng):
    """Random small loops in a small box: hash result equals the O(M^2) reference."""
    L = 20.0
    n_hit = 0
    for _ in range(5):
        curves = [
            naive.loop(rng.uniform(0, L, 2), rng.uniform(1.0, 3.0), int(rng.integers(5, 20)))
            for _ in range(6)
        ]
        fr = FrontState.from_curves(curves, L)
        got = {tuple(p) for p in segment_intersections(fr, 100000).tolist()}
        ref = naive.segment_intersections(fr)
        assert got == ref
        n_hit += len(ref)
    assert n_hit > 0  # the random scenes do contain overlaps


def test_bad_inputs():
    with pytest.raises(TypeError, match="front"):
        signed_areas(np.zeros((3, 2)))
    fr = FrontState.from_curves([naive.loop((0, 0), 1.0, 8)], 10.0)
    with pytest.raises(ValueError, match="max_pairs"):
        segment_intersections(fr, 0)
