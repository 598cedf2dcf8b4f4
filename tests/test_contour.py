"""Periodic marching-squares contour extraction (sharpfront.contour) against exact geometry."""

import numpy as np
import pytest

from sharpfront.contour import front_from_field, resample_curve
from sharpfront.front import FrontState

L = 10.0


def _grid(N):
    x = np.arange(N) * (L / N)
    return np.meshgrid(x, x, indexing="ij")


def _pdist(X, Y, c):
    dx = (X - c[0] + L / 2) % L - L / 2
    dy = (Y - c[1] + L / 2) % L - L / 2
    return np.hypot(dx, dy)


def _disc(N, R, c, inside=True):
    X, Y = _grid(N)
    s = np.tanh(_pdist(X, Y, c) - R)
    return 0.5 - 0.5 * s if inside else 0.5 + 0.5 * s


def _valid(front):
    from sharpfront.validity import check_front

    return check_front(front)


def _max_jump(front):
    out = 0.0
    for c in range(front.n_curves):
        p = front.curve(c)
        q = np.vstack([p[1:], p[:1] + L * front.winding[c]])
        out = max(out, float(np.max(np.hypot(*(q - p).T))))
    return out


@pytest.mark.parametrize("center", [(5.1, 4.9), (0.1, 9.8), (9.95, 5.0)])
def test_circle_area_second_order(center):
    R = 3.0
    errs = []
    for N in (32, 64, 128):
        f = front_from_field(_disc(N, R, center), L)
        assert f.n_curves == 1 and not f.wraps and f.background == 0
        assert f.signed_areas()[0] > 0  # counter-clockwise cluster
        assert _max_jump(f) <= np.sqrt(2) * L / N * (1 + 1e-9)  # unwrapped across the boundary
        assert _valid(f) == []
        errs.append(abs(f.precipitate_area() - np.pi * R**2))
    h = L / 128
    assert errs[-1] < 0.5 * h * h * 2 * np.pi * R  # O(h^2) per unit length, small constant
    assert 3.0 < errs[0] / errs[1] < 5.0 and 3.0 < errs[1] / errs[2] < 5.0


def test_hole_in_box_filling_precipitate():
    R = 2.5
    N = 96
    f = front_from_field(_disc(N, R, (0.2, 0.3), inside=False), L)
    assert f.n_curves == 1 and f.background == 1
    assert f.signed_areas()[0] < 0  # hole rim runs clockwise
    assert abs(f.precipitate_area() - (L * L - np.pi * R**2)) < 0.02
    assert _valid(f) == []


def test_cluster_with_hole_and_second_cluster():
    N = 128
    X, Y = _grid(N)
    r1 = _pdist(X, Y, (3.0, 3.0))
    ring = 0.5 - 0.5 * np.tanh(np.maximum(r1 - 2.5, 1.0 - r1))  # annulus 1 < r < 2.5
    blob = _disc(N, 1.2, (7.5, 7.5))
    f = front_from_field(np.maximum(ring, blob), L)
    a = np.sort(f.signed_areas())
    assert f.n_curves == 3 and f.background == 0
    assert a[0] < 0 < a[1] < a[2]  # one hole, two clusters
    exact = np.pi * (2.5**2 - 1.0**2) + np.pi * 1.2**2
    assert abs(f.precipitate_area() - exact) < 0.02
    assert _valid(f) == []


@pytest.mark.parametrize("axis", [0, 1])
def test_stripe_winding(axis):
    N = 64
    X, Y = _grid(N)
    u = Y if axis == 0 else X
    w = 4.0
    n = 0.5 - 0.5 * np.tanh(2 * (np.abs((u - 5.3 + L / 2) % L - L / 2) - w / 2))
    f = front_from_field(n, L)
    assert f.n_curves == 2 and f.wraps
    expect = [[1, 0], [-1, 0]] if axis == 0 else [[0, 1], [0, -1]]
    assert sorted(f.winding.tolist()) == sorted(expect)
    assert abs(f.precipitate_area() - w * L) < 0.02
    assert _valid(f) == []


def test_diagonal_stripe_winding():
    N = 128
    X, Y = _grid(N)
    w = 2.0
    u = (X - Y - 1.0 + L / 2) % L - L / 2  # period L in u = x - y; normal distance u / sqrt 2
    n = 0.5 - 0.5 * np.tanh(2 * (np.abs(u) / np.sqrt(2) - w / 2))
    f = front_from_field(n, L)
    assert sorted(f.winding.tolist()) == [[-1, -1], [1, 1]]
    assert abs(f.precipitate_area() - w * L * np.sqrt(2)) < 0.05
    assert _valid(f) == []


def test_box_filling_and_empty():
    n = np.ones((16, 16))
    f = front_from_field(n, L)
    assert f.n_curves == 0 and f.background == 1 and f.precipitate_area() == L * L
    f = front_from_field(np.zeros((16, 16)), L)
    assert f.n_curves == 0 and f.background == 0 and f.precipitate_area() == 0.0


def test_saddles_and_random_fields(rng):
    """Random smooth fields: valid fronts, every segment used, area close to the cell count."""
    N = 64
    for _ in range(5):
        w = rng.standard_normal((N, N))
        k = 2 * np.pi * np.fft.fftfreq(N, L / N)
        k2 = k[:, None] ** 2 + k[None, :] ** 2
        n = np.fft.ifft2(np.fft.fft2(w) * np.exp(-0.5 * k2 * 0.4**2)).real
        n = n / n.std()
        f = front_from_field(n, L, level=0.0)
        assert _valid(f) == []
        h = L / N
        count = np.count_nonzero(n > 0.0) * h * h
        assert abs(f.precipitate_area() - count) < f.perimeters().sum() * h
    # a checkerboard is all saddles; the centre mean (= level, so outside) isolates every inside
    # point in a diamond of area h^2 / 2: 32 counter-clockwise loops, total L^2 / 4
    cb = np.indices((8, 8)).sum(axis=0) % 2 * 1.0
    f = front_from_field(cb, L)
    assert _valid(f) == []
    assert f.n_curves == 32 and np.all(f.signed_areas() > 0)
    assert abs(f.precipitate_area() - L * L / 4) < 1e-9 * L * L


def test_resample_spacing():
    N = 64
    f = front_from_field(_disc(N, 3.0, (4.0, 6.0)), L, spacing=0.2)
    seg = np.hypot(*np.diff(np.vstack([f.points, f.points[:1]]), axis=0).T)
    assert np.all(np.abs(seg - 0.2) < 0.02)
    assert abs(f.precipitate_area() - np.pi * 9.0) < 0.05
    assert _valid(f) == []
    # the closing segment of a wrapping curve uses its period shift
    p = np.column_stack([np.linspace(0, 9, 10), np.zeros(10)])
    q = resample_curve(p, np.array([L, 0.0]), 2.5)
    assert q.shape == (4, 2) and np.allclose(q[:, 0], [0, 2.5, 5, 7.5])


def test_bad_input():
    with pytest.raises(ValueError, match="n must be"):
        front_from_field(np.zeros((4, 5)), L)
    with pytest.raises(ValueError, match="L ="):
        front_from_field(np.zeros((4, 4)), -1.0)
    with pytest.raises(ValueError, match="NaN"):
        front_from_field(np.full((4, 4), np.nan), L)
    with pytest.raises(ValueError, match="spacing"):
        front_from_field(_disc(16, 3.0, (5, 5)), L, spacing=0.0)
    assert isinstance(front_from_field(np.zeros((4, 4)), L), FrontState)
