"""Scenes against exact geometry, orientation and winding conventions, and invalid input."""

import math

import numpy as np
import pytest
from naive_scenes import rsa_naive, torus_min_gaps
from scipy.integrate import quad

from sharpfront import scenes
from sharpfront.front import FrontState


def polygon_area_ccw(p):
    """Plain shoelace area of a closed loop, shape (m, 2)."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - y * np.roll(x, -1)))


def radii_about(p, c):
    return np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])


# ---------------------------------------------------------------------------- circle family
@pytest.mark.parametrize("m", [3, 7, 32, 100, 1001])
def test_circle_inscribed_polygon_area_and_perimeter(m):
    R = 13.0
    f = scenes.circle(100.0, R, n_markers=m)
    assert f.n_curves == 1 and f.n_markers == m
    assert f.precipitate_area() == pytest.approx(
        0.5 * m * R * R * math.sin(2 * math.pi / m), rel=1e-13
    )
    assert f.perimeters()[0] == pytest.approx(2 * m * R * math.sin(math.pi / m), rel=1e-13)
    assert np.allclose(radii_about(f.points, (50.0, 50.0)), R, rtol=1e-14)
    assert f.signed_areas()[0] > 0  # CCW
    assert np.all(f.winding == 0) and f.background == 0


def test_circle_default_spacing_rule():
    assert scenes.circle(100.0, 2.0).n_markers == scenes.MIN_MARKERS
    assert scenes.circle(100.0, 20.0).n_markers == math.ceil(2 * math.pi * 20)
    assert scenes.circle(100.0, 20.0, spacing=0.5).n_markers == math.ceil(4 * math.pi * 20)
    f = scenes.circle(100.0, 20.0, spacing=0.5)
    seg = np.hypot(*np.diff(np.vstack([f.points, f.points[:1]]), axis=0).T)
    assert seg.max() <= 0.5 + 1e-12


def test_circle_across_periodic_boundary():
    f = scenes.circle(50.0, 8.0, center=(1.0, 49.0))
    assert f.points[:, 0].min() < 0 and f.points[:, 1].max() > 50
    m = f.n_markers
    assert f.precipitate_area() == pytest.approx(
        0.5 * m * 64 * math.sin(2 * math.pi / m), rel=1e-12
    )


def test_circles_holes_background():
    f = scenes.circles(100.0, [[20, 20], [70, 60]], [5.0, 9.0], n_markers=64, holes=True)
    assert f.background == 1
    assert np.all(f.signed_areas() < 0)
    ex = 0.5 * 64 * math.sin(2 * math.pi / 64) * (25 + 81)
    assert f.precipitate_area() == pytest.approx(1e4 - ex, rel=1e-13)


@pytest.mark.parametrize("angle", [0.0, 0.3, math.pi / 2])
def test_ellipse_area_converges_and_markers_on_curve(angle):
    a, b = 20.0, 7.0
    f = scenes.ellipse(100.0, a, b, center=(10.0, 30.0), angle=angle, spacing=0.25)
    p = f.points - np.array([10.0, 30.0])
    ca, sa = math.cos(angle), math.sin(angle)
    u = ca * p[:, 0] + sa * p[:, 1]
    v = -sa * p[:, 0] + ca * p[:, 1]
    assert np.allclose((u / a) ** 2 + (v / b) ** 2, 1.0, atol=1e-12)
    # Inscribed polygon: area deficit O(h^2 / radius of curvature); here < 1e-3 relative.
    A = f.precipitate_area()
    assert A < math.pi * a * b
    assert A == pytest.approx(math.pi * a * b, rel=1e-3)
    seg = np.hypot(*np.diff(np.vstack([f.points, f.points[:1]]), axis=0).T)
    assert seg.max() / seg.min() < 1.01  # equal arc length


def test_ellipse_area_second_order():
    errs = [
        math.pi * 20 * 7 - scenes.ellipse(100.0, 20.0, 7.0, n_markers=m).precipitate_area()
        for m in (64, 128)
    ]
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)


def test_flower_area_and_shape():
    R0, a, k = 15.0, 0.3, 5
    f = scenes.flower(100.0, R0, a, k, spacing=0.2)
    c = np.array([50.0, 50.0])
    th = np.arctan2(f.points[:, 1] - c[1], f.points[:, 0] - c[0])
    assert np.allclose(radii_about(f.points, c), R0 * (1 + a * np.cos(k * th)), atol=1e-10)
    exact = math.pi * R0**2 * (1 + a * a / 2)
    # independent quadrature of (1/2) int r^2 dtheta
    q = quad(lambda t: 0.5 * (R0 * (1 + a * math.cos(k * t))) ** 2, 0, 2 * math.pi)[0]
    assert q == pytest.approx(exact, rel=1e-12)
    assert f.precipitate_area() == pytest.approx(exact, rel=2e-3)
    assert f.signed_areas()[0] > 0


@pytest.mark.parametrize("k", [0, 1, 2, 5])
def test_circle_mode(k):
    R, d = 10.0, 0.2
    f = scenes.circle_mode(60.0, R, k, d, phase=0.1, n_markers=400)
    c = np.array([30.0, 30.0])
    th = np.arctan2(f.points[:, 1] - c[1], f.points[:, 0] - c[0])
    assert np.allclose(radii_about(f.points, c), R + d * np.cos(k * (th - 0.1)), atol=1e-12)
    exact = math.pi * (R + d) ** 2 if k == 0 else math.pi * (R * R + d * d / 2)
    assert f.precipitate_area() == pytest.approx(exact, rel=5e-4)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (6.0, -3.0)])
def test_cluster_with_hole(offset):
    f = scenes.cluster_with_hole(100.0, 20.0, 5.0, offset=offset, n_markers=256)
    sa = f.signed_areas()
    poly = 0.5 * 256 * math.sin(2 * math.pi / 256)
    assert sa[0] == pytest.approx(poly * 400, rel=1e-13)
    assert sa[1] == pytest.approx(-poly * 25, rel=1e-13)
    assert f.precipitate_area() == pytest.approx(poly * 375, rel=1e-13)
    hole_c = np.array([50.0, 50.0]) + np.asarray(offset)
    assert np.allclose(radii_about(f.curve(1), hole_c), 5.0)


# ---------------------------------------------------------------------------- stripes
@pytest.mark.parametrize("direction", ["x", "y"])
@pytest.mark.parametrize(
    "amp,amp_lo,q", [(0.0, None, 1), (2.0, None, 3), (1.5, -1.5, 2), (1.0, 0.0, 1)]
)
def test_stripe_area_winding_orientation(direction, amp, amp_lo, q):
    L, w = 80.0, 24.0
    f = scenes.stripe(
        L, w, amplitude=amp, q=q, direction=direction, amplitude_lower=amp_lo, center=30.0
    )
    assert f.wraps and f.n_curves == 2
    if direction == "x":
        assert f.winding.tolist() == [[1, 0], [-1, 0]]
    else:
        assert f.winding.tolist() == [[0, 1], [0, -1]]
    # equispaced samples of a zero-mean cosine: the polygon's area is exactly w L
    assert f.precipitate_area() == pytest.approx(w * L, rel=1e-13)
    for c in range(2):
        p = f.curve(c)
        q_ = np.roll(p, -1, axis=0)
        q_[-1] = p[0] + L * f.winding[c]
        assert np.hypot(*(q_ - p).T).max() <= scenes.DEFAULT_SPACING + 1e-12
    # the precipitate is on the left: a point inside the band, just left of a rim marker
    ax_perp = 1 if direction == "x" else 0
    for c in range(2):
        p = f.curve(c)
        t = np.roll(p, -1, axis=0) - p
        t[-1] = p[0] + L * f.winding[c] - p[-1]
        left = p + 0.01 * np.column_stack((-t[:, 1], t[:, 0])) / np.hypot(*t.T)[:, None]
        mid = 30.0
        assert np.all(np.abs(left[:, ax_perp] - mid) < np.abs(p[:, ax_perp] - mid))
    # rims are where they should be
    along = 1 - ax_perp
    kq = 2 * math.pi * q / L
    up = f.curve(1 if direction == "x" else 0)
    lo = f.curve(0 if direction == "x" else 1)
    a_lo = amp if amp_lo is None else amp_lo
    assert np.allclose(up[:, ax_perp], 30 + w / 2 + amp * np.cos(kq * up[:, along]), atol=1e-12)
    assert np.allclose(lo[:, ax_perp], 30 - w / 2 + a_lo * np.cos(kq * lo[:, along]), atol=1e-12)


def test_stripe_flat_area_exact():
    f = scenes.stripe(50.0, 10.0, n_markers=7)
    assert f.precipitate_area() == pytest.approx(500.0, rel=1e-14)


# ---------------------------------------------------------------------------- other shapes
def test_dumbbell_area():
    R, w, s = 10.0, 4.0, 30.0
    f = scenes.dumbbell(100.0, R, w, s, spacing=0.05, angle=0.7)
    half = math.sqrt(R * R - w * w / 4)
    alpha = math.asin(w / (2 * R))
    exact = 2 * math.pi * R * R + s * w - 2 * (w / 2 * half + R * R * alpha)
    assert f.precipitate_area() == pytest.approx(exact, rel=1e-5)
    assert f.precipitate_area() < exact
    assert f.signed_areas()[0] > 0
    from shapely.geometry import LinearRing

    assert LinearRing(f.points).is_simple


def test_two_circles_and_ring():
    f = scenes.two_circles(100.0, 10.0, 6.0, 3.0, angle=0.4, n_markers=64)
    c0 = f.curve(0).mean(axis=0)
    c1 = f.curve(1).mean(axis=0)
    assert np.hypot(*(c1 - c0)) == pytest.approx(19.0, rel=1e-12)
    assert np.allclose(radii_about(f.curve(0), c0), 10.0)
    g = scenes.ring_of_clusters(100.0, 6, 5.0, gap=2.0, n_markers=48)
    cs = np.array([g.curve(i).mean(axis=0) for i in range(6)])
    nb = np.hypot(*(cs - np.roll(cs, 1, axis=0)).T)
    assert np.allclose(nb, 12.0, rtol=1e-12)
    h = scenes.ring_of_clusters(100.0, 6, 5.0, ring_radius=12.0, n_markers=48)
    assert np.allclose(
        np.hypot(*(np.array([h.curve(i).mean(axis=0) for i in range(6)]) - 50).T), 12.0
    )


def test_spiral_tube_area_and_simplicity():
    from shapely.geometry import LinearRing

    turns, w, pitch, r0 = 2.5, 6.0, 14.0, 6.0
    f = scenes.spiral(200.0, turns, w, pitch, center=(10.0, 190.0), angle=1.0, spacing=0.2)
    b = pitch / (2 * math.pi)
    ell = quad(lambda t: math.hypot(r0 + b * t, b), 0, 2 * math.pi * turns, limit=200)[0]
    exact = w * ell + math.pi * w * w / 4  # Steiner tube formula + two half-disc caps
    A = f.precipitate_area()
    assert A < exact
    assert A == pytest.approx(exact, rel=2e-5)
    assert LinearRing(f.points).is_simple
    seg = np.hypot(*np.diff(np.vstack([f.points, f.points[:1]]), axis=0).T)
    assert seg.max() <= 0.2 * 1.01 and seg.min() >= 0.2 * 0.98
    g = scenes.spiral(200.0, turns, w, pitch, n_markers=500)
    assert g.n_markers == 500 and g.signed_areas()[0] > 0


def test_two_circles_touching_and_overlapping():
    f = scenes.two_circles(100.0, 10.0, 6.0, 0.0, n_markers=64)
    from shapely.geometry import Polygon

    a, b = Polygon(f.curve(0)), Polygon(f.curve(1))
    assert a.touches(b) and a.intersection(b).area == 0.0
    g = scenes.two_circles(100.0, 10.0, 6.0, -3.0, n_markers=64, allow_overlap=True)
    assert Polygon(g.curve(0)).intersects(Polygon(g.curve(1)))


def test_random_circles_overlap_option(rng):
    centers, radii = scenes.random_circles(
        50.0, 0.3, radii=np.full(30, 2.0), rng=rng, overlap=True, as_polygons=False
    )
    assert torus_min_gaps(50.0, centers, radii) < 0  # some overlap at this density
    with pytest.raises(ValueError, match="min_gap"):
        scenes.random_circles(50.0, 0.3, radii=[1.0], rng=rng, overlap=True, min_gap=1.0)


# ---------------------------------------------------------------------------- random placements
def test_rsa_kernel_matches_naive(rng):
    from sharpfront._scenes_kernels import place_rsa

    L = 60.0
    radii = np.sort(rng.uniform(1.0, 4.0, 60))[::-1].copy()
    cand = rng.uniform(0, L, (5000, 2))
    for gap in (0.0, 1.5):
        ref, i_ref, st_ref = rsa_naive(L, radii, cand, gap, 1000)
        centers = np.full((60, 2), np.nan)
        i, _, st, _ = place_rsa(L, radii, cand, gap, 1000, 0, 0, centers)
        assert (i, st) == (i_ref, st_ref)
        np.testing.assert_array_equal(centers[:i], ref[:i])
    # small box: the kernel's all-pairs branch (fewer than 3 cells)
    radii = np.array([9.0, 8.0, 3.0, 2.0])
    ref, i_ref, st_ref = rsa_naive(40.0, radii, cand * (40 / L), 0.0, 1000)
    centers = np.full((4, 2), np.nan)
    i, _, st, _ = place_rsa(40.0, radii, cand * (40 / L), 0.0, 1000, 0, 0, centers)
    assert (i, st) == (i_ref, st_ref)
    np.testing.assert_array_equal(centers[:i], ref[:i])


@pytest.mark.parametrize("gap", [0.0, 2.0])
def test_random_circles_non_overlapping_across_boundary(rng, gap):
    L = 80.0
    centers, radii = scenes.random_circles(
        L,
        0.35,
        radius_sampler=lambda g, n: g.uniform(1.5, 6.0, n),
        rng=rng,
        min_gap=gap,
        as_polygons=False,
    )
    assert centers.shape == (radii.size, 2)
    assert np.all((centers >= 0) & (centers < L))
    assert np.sum(math.pi * radii**2) / L**2 == pytest.approx(0.35, rel=1e-12)
    assert torus_min_gaps(L, centers, radii) >= gap - 1e-12
    # some circles must actually straddle an edge for the check to mean something
    assert np.any((centers < radii[:, None]) | (centers > L - radii[:, None]))


def test_random_circles_polygons_and_determinism():
    a = scenes.random_circles(100.0, 0.2, radii=np.full(40, 1.0), rng=np.random.default_rng(5))
    b = scenes.random_circles(100.0, 0.2, radii=np.full(40, 1.0), rng=np.random.default_rng(5))
    c = scenes.random_circles(100.0, 0.2, radii=np.full(40, 1.0), rng=np.random.default_rng(6))
    assert isinstance(a, FrontState) and a.n_curves == 40
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)
    r = math.sqrt(0.2 * 1e4 / (40 * math.pi))
    m = a.curve_sizes()[0]
    assert a.precipitate_area() == pytest.approx(
        40 * 0.5 * m * r * r * math.sin(2 * math.pi / m), rel=1e-12
    )
    assert np.all(a.signed_areas() > 0)


def test_random_circles_radii_order_kept(rng):
    radii = np.array([1.0, 5.0, 2.0, 3.0])
    centers, rr = scenes.random_circles(50.0, radii=radii, rng=rng, as_polygons=False)
    np.testing.assert_array_equal(rr, radii)
    assert torus_min_gaps(50.0, centers, rr) >= 0


def test_place_many_circles_fast(rng):
    L = 2000.0
    radii = rng.uniform(2.0, 4.0, 20000)
    centers = scenes.place_circles(L, radii, rng)
    # spot-check with a KD-tree on the periodic box
    from scipy.spatial import cKDTree

    tree = cKDTree(centers, boxsize=L)
    pairs = tree.query_pairs(8.0, output_type="ndarray")
    d = centers[pairs[:, 0]] - centers[pairs[:, 1]]
    d -= L * np.rint(d / L)
    assert np.all(np.hypot(*d.T) >= radii[pairs[:, 0]] + radii[pairs[:, 1]])


def test_holes_in_precipitate(rng):
    f = scenes.holes_in_precipitate(100.0, 12, (2.0, 5.0), rng, min_gap=1.0, n_markers=40)
    assert f.background == 1 and f.n_curves == 12
    assert np.all(f.signed_areas() < 0)
    assert f.precipitate_area() == pytest.approx(1e4 + f.signed_areas().sum(), rel=1e-14)
    assert 1e4 - 12 * math.pi * 25 < f.precipitate_area() < 1e4 - 12 * math.pi * 4 * 0.98
    centers = np.array([f.curve(i).mean(axis=0) for i in range(12)])
    radii = np.array([np.hypot(*(f.curve(i)[0] - centers[i])) for i in range(12)])
    assert torus_min_gaps(100.0, centers, radii) >= 1.0 - 1e-9


def test_too_dense_packing_fails_cleanly(rng):
    with pytest.raises(ValueError, match="too dense"):
        scenes.place_circles(10.0, np.full(30, 1.0), rng, max_tries=200)


# ---------------------------------------------------------------------------- polygons
SQ = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)


def test_polygons_orientation_by_nesting():
    outer = SQ * 3 + 5  # 5..35
    hole = SQ + 15  # 15..25, inside outer
    island = SQ * 0.4 + 18  # 18..22 inside hole
    other = SQ[::-1] + 50  # CW given, at depth 0
    f = scenes.polygons([outer[::-1], hole, island[::-1], other], 100.0)
    sa = f.signed_areas()
    assert sa.tolist() == pytest.approx([900.0, -100.0, 16.0, 100.0])
    assert f.precipitate_area() == pytest.approx(900 - 100 + 16 + 100)
    g = scenes.polygons([hole, island], 100.0, background=1)
    assert g.signed_areas().tolist() == pytest.approx([-100.0, 16.0])
    assert g.precipitate_area() == pytest.approx(1e4 - 100 + 16)


def test_polygons_closing_vertex_and_wrong_orientation():
    f = scenes.polygons([np.vstack([SQ, SQ[:1]])], 100.0)
    assert f.n_markers == 4
    with pytest.raises(ValueError, match="orientation"):
        scenes.polygons([SQ[::-1]], 100.0, fix_orientation=False)
    scenes.polygons([SQ], 100.0, fix_orientation=False)


def test_polygons_across_boundary_overlap_detected():
    a = SQ + np.array([95.0, 40.0])  # 95..105 in x
    b = SQ + np.array([2.0, 42.0])  # 2..12: overlaps a's image at -5..5
    with pytest.raises(ValueError, match="touch or cross"):
        scenes.polygons([a, b], 100.0)
    scenes.polygons([a, SQ + np.array([6.0, 42.0])], 100.0)  # 6..16: clear of the image


@pytest.mark.parametrize(
    "arr,match",
    [
        (np.array([[0, 0], [1, 0]], float), "at least 3"),
        (np.array([[0, 0], [10, 10], [10, 0], [0, 10]], float), "not simple"),
        (np.array([[0, 0], [1, 0], [np.nan, 1]], float), "non-finite"),
        (np.array([[0, 0], [1, 0], [2, 0]], float), "not simple|degenerate"),
        (np.array([[0, 0], [150, 0], [150, 1]], float), "extent"),
        (np.zeros((3, 3)), "shape"),
    ],
)
def test_polygons_invalid(arr, match):
    with pytest.raises(ValueError, match=match):
        scenes.polygons([arr], 100.0)


def test_polygons_overlapping_rejected():
    with pytest.raises(ValueError, match="touch or cross"):
        scenes.polygons([SQ, SQ + 5], 100.0)


# ---------------------------------------------------------------------------- invalid input
@pytest.mark.parametrize(
    "call,exc,match",
    [
        (lambda: scenes.circle(100.0, 60.0), ValueError, "extent"),
        (lambda: scenes.circle(100.0, -1.0), ValueError, "radius"),
        (lambda: scenes.circle(100.0, float("nan")), ValueError, "radius"),
        (lambda: scenes.circle(-1.0, 1.0), ValueError, "L"),
        (lambda: scenes.circle(100.0, "5"), TypeError, "radius"),
        (lambda: scenes.circle(100.0, 5.0, spacing=1.0, n_markers=10), ValueError, "not both"),
        (lambda: scenes.circle(100.0, 5.0, n_markers=2), ValueError, "n_markers"),
        (lambda: scenes.circle(100.0, 5.0, n_markers=10.0), TypeError, "n_markers"),
        (lambda: scenes.circle(100.0, 5.0, spacing=0.0), ValueError, "spacing"),
        (lambda: scenes.circle(100.0, 5.0, center=(1.0, np.inf)), ValueError, "center"),
        (lambda: scenes.ellipse(100.0, 60.0, 1.0), ValueError, "extent"),
        (lambda: scenes.ellipse(100.0, 10.0, 0.0), ValueError, "b"),
        (lambda: scenes.flower(100.0, 10.0, 1.0, 3), ValueError, "amplitude"),
        (lambda: scenes.flower(100.0, 10.0, 0.2, 0), ValueError, "k"),
        (lambda: scenes.circle_mode(100.0, 10.0, 2, 10.0), ValueError, "amplitude"),
        (lambda: scenes.circle_mode(100.0, 10.0, -1, 1.0), ValueError, "k"),
        (
            lambda: scenes.cluster_with_hole(100.0, 10.0, 5.0, offset=(6.0, 0.0)),
            ValueError,
            "inside",
        ),
        (lambda: scenes.stripe(100.0, 100.0), ValueError, "width"),
        (
            lambda: scenes.stripe(100.0, 10.0, amplitude=6.0, amplitude_lower=-6.0),
            ValueError,
            "touch",
        ),
        (lambda: scenes.stripe(100.0, 10.0, direction="z"), ValueError, "direction"),
        (lambda: scenes.stripe(100.0, 10.0, q=-1), ValueError, "q"),
        (lambda: scenes.dumbbell(100.0, 10.0, 25.0, 30.0), ValueError, "neck_width"),
        (lambda: scenes.dumbbell(100.0, 10.0, 4.0, 15.0), ValueError, "separation"),
        (lambda: scenes.two_circles(100.0, 30.0, 20.0, 1.0), ValueError, "span"),
        (lambda: scenes.two_circles(100.0, 3.0, 2.0, -0.1), ValueError, "gap"),
        (lambda: scenes.two_circles(100.0, 3.0, 2.0, -4.0, allow_overlap=True), ValueError, "gap"),
        (lambda: scenes.ring_of_clusters(100.0, 6, 5.0), ValueError, "exactly one"),
        (
            lambda: scenes.ring_of_clusters(100.0, 6, 5.0, ring_radius=6.0),
            ValueError,
            "ring_radius",
        ),
        (lambda: scenes.ring_of_clusters(100.0, 1, 5.0, gap=1.0), ValueError, "n"),
        (
            lambda: scenes.random_circles(100.0, 0.6, radii=[1.0], rng=np.random.default_rng()),
            ValueError,
            "area_fraction",
        ),
        (
            lambda: scenes.random_circles(100.0, 0.0, radii=[1.0], rng=np.random.default_rng()),
            ValueError,
            "area_fraction",
        ),
        (lambda: scenes.random_circles(100.0, 0.2, radii=[1.0], rng=42), TypeError, "rng"),
        (
            lambda: scenes.random_circles(100.0, 0.2, rng=np.random.default_rng()),
            ValueError,
            "exactly one",
        ),
        (
            lambda: scenes.random_circles(
                100.0, radius_sampler=lambda g, n: g.uniform(1, 2, n), rng=np.random.default_rng()
            ),
            ValueError,
            "area_fraction",
        ),
        (
            lambda: scenes.random_circles(
                100.0, 0.2, radius_sampler=lambda g, n: -np.ones(n), rng=np.random.default_rng()
            ),
            ValueError,
            "positive",
        ),
        (
            lambda: scenes.random_circles(
                100.0, 0.2, radii=[1.0], rng=np.random.default_rng(), min_gap=-1.0
            ),
            ValueError,
            "min_gap",
        ),
        (
            lambda: scenes.holes_in_precipitate(100.0, 3, (5.0, 2.0), np.random.default_rng()),
            ValueError,
            "radius_range",
        ),
        (
            lambda: scenes.holes_in_precipitate(100.0, 0, (1.0, 2.0), np.random.default_rng()),
            ValueError,
            "n_holes",
        ),
        (lambda: scenes.holes_in_precipitate(100.0, 3, (1.0, 2.0), None), TypeError, "rng"),
        (lambda: scenes.polygons([SQ], 100.0, background=2), ValueError, "background"),
        (lambda: scenes.spiral(100.0, 2, 6.0, 5.0), ValueError, "pitch"),
        (lambda: scenes.spiral(100.0, 2, 6.0, 14.0, inner_radius=0.5), ValueError, "inner_radius"),
        (lambda: scenes.spiral(100.0, 5, 6.0, 14.0), ValueError, "extent"),
        (lambda: scenes.circles(100.0, [[1, 2]], [1.0, 2.0]), ValueError, "radii"),
    ],
)
def test_invalid_inputs(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


# ---------------------------------------------------------------------------- property tests
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(1.0, 40.0),
    ratio=st.floats(0.05, 1.0),
    angle=st.floats(-4.0, 4.0),
    cx=st.floats(-200.0, 200.0),
    cy=st.floats(-200.0, 200.0),
    m=st.integers(3, 300),
)
def test_ellipse_property(a, ratio, angle, cx, cy, m):
    from shapely.geometry import LinearRing

    f = scenes.ellipse(100.0, a, a * ratio, center=(cx, cy), angle=angle, n_markers=m)
    assert f.n_markers == m
    assert LinearRing(f.points).is_simple
    A = f.precipitate_area()
    assert 0 < A <= math.pi * a * a * ratio * (1 + 1e-12)


@settings(max_examples=40, deadline=None)
@given(
    R0=st.floats(2.0, 25.0),  # 2 R0 (1 + amp) < L: the flower fits in the box
    amp=st.floats(0.0, 0.95),
    k=st.integers(1, 12),
    spacing=st.floats(0.05, 2.0),
)
def test_flower_property(R0, amp, k, spacing):
    from shapely.geometry import LinearRing

    f = scenes.flower(100.0, R0, amp, k, spacing=spacing)
    assert LinearRing(f.points).is_simple
    assert f.n_markers >= scenes.MIN_MARKERS
    seg = np.hypot(*np.diff(np.vstack([f.points, f.points[:1]]), axis=0).T)
    assert seg.max() <= spacing * 1.02 or f.n_markers == scenes.MIN_MARKERS
    assert 0 < f.precipitate_area() <= math.pi * R0 * R0 * (1 + amp * amp / 2) * (1 + 1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), phi=st.floats(0.01, 0.3), gap=st.floats(0.0, 0.5))
def test_random_circles_property(seed, phi, gap):
    L = 60.0
    rng = np.random.default_rng(seed)
    centers, radii = scenes.random_circles(
        L, phi, radius_sampler=lambda g, n: g.uniform(1.0, 4.0, n), rng=rng, min_gap=gap,
        as_polygons=False,
    )  # fmt: skip
    assert np.sum(math.pi * radii**2) == pytest.approx(phi * L * L, rel=1e-12)
    assert torus_min_gaps(L, centers, radii) >= gap - 1e-9
