"""Public validity checker: known valid / invalid fronts and a randomized comparison."""

import naive_topology as naive
import numpy as np
import pytest

from sharpfront.front import FrontState
from sharpfront.validity import assert_valid_front, check_front


def circle(c, r, n, cw=False):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


L = 100.0


def stripe(y0, y1, n=50, empty_band=False):
    x = np.linspace(0, L, n, endpoint=False)
    bot = np.c_[x, y0 + 0 * x]
    top = np.c_[L - x, y1 + 0 * x]
    if empty_band:
        return FrontState.from_curves([bot[::-1], top[::-1]], L, winding=[[-1, 0], [1, 0]])
    return FrontState.from_curves([bot, top], L, winding=[[1, 0], [-1, 0]])


VALID = {
    "circle": lambda: FrontState.from_curves([circle((50, 50), 20, 100)], L),
    "across_corner": lambda: FrontState.from_curves([circle((1, 99), 20, 100)], L),
    "cluster_with_hole": lambda: FrontState.from_curves(
        [circle((50, 50), 20, 100), circle((55, 50), 10, 60, cw=True)], L
    ),
    "island_in_hole": lambda: FrontState.from_curves(
        [circle((50, 50), 20, 100), circle((50, 50), 10, 60, True), circle((50, 50), 5, 30)], L
    ),
    "hole_in_precipitate": lambda: FrontState.from_curves(
        [circle((50, 50), 20, 100, cw=True)], L, background=1
    ),
    "stripe": lambda: stripe(40, 60),
    "empty_band": lambda: stripe(40, 60, empty_band=True),
    "stripe_and_cluster": lambda: FrontState.from_curves(
        [*(stripe(40, 60).curve(c) for c in range(2)), circle((50, 85), 8, 40)],
        L,
        winding=[[1, 0], [-1, 0], [0, 0]],
    ),
    "empty": lambda: FrontState.empty(L),
}


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_fronts(name):
    f = VALID[name]()
    assert check_front(f) == []
    assert_valid_front(f)


def test_invalid_orientation_and_nesting():
    f = FrontState.from_curves([circle((50, 50), 20, 100), circle((50, 50), 10, 60)], L)
    assert any("orientation" in p for p in check_front(f))
    f = FrontState.from_curves([circle((50, 50), 20, 100, cw=True)], L)
    assert any("area" in p for p in check_front(f))
    f = FrontState.from_curves([circle((50, 50), 20, 100)], L, background=1)
    assert check_front(f)
    # a hole in empty plate next to a cluster: the scan lines see it
    f = FrontState.from_curves([circle((30, 50), 10, 60), circle((70, 50), 5, 40, True)], L)
    assert any("orientation" in p for p in check_front(f))
    # wrongly oriented stripe rims (both rims point the same way)
    s = stripe(40, 60)
    g = FrontState.from_curves([s.curve(0), s.curve(1)[::-1].copy()], L, winding=[[1, 0], [-1, 0]])
    # the reversed top rim must also flip its winding; keep it inconsistent on purpose
    assert check_front(g)
    with pytest.raises(ValueError, match="invalid front"):
        assert_valid_front(g)


def test_crossings_and_self_intersection():
    f = FrontState.from_curves([circle((40, 50), 15, 80), circle((60, 50), 15, 80)], L)
    assert any("intersect" in p for p in check_front(f))
    # figure eight
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    eight = np.c_[50 + 20 * np.sin(t), 50 + 10 * np.sin(2 * t)]
    assert any("intersect" in p for p in check_front(FrontState.from_curves([eight], L)))
    # a loop overlapping its own periodic image
    ell = np.c_[50 + 52 * np.cos(t), 50 + 5 * np.sin(t)]
    assert any("intersect" in p for p in check_front(FrontState.from_curves([ell], L)))
    # a spike (segment folding back on its neighbour)
    p = circle((50, 50), 10, 40)
    p = np.insert(p, 1, p[0] + 0.5 * (p[1] - p[0]), axis=0)
    p[2] = p[0] + 0.25 * (p[1] - p[0])
    assert check_front(FrontState.from_curves([p], L))


def test_spacing_bounds_and_degenerate():
    f = FrontState.from_curves([circle((50, 50), 20, 100)], L)
    h = 2 * np.pi * 20 / 100
    assert check_front(f, spacing_bounds=(0.5 * h, 2 * h)) == []
    assert any("spacing_bounds" in p for p in check_front(f, spacing_bounds=(0.1, 0.9 * h)))
    p = circle((50, 50), 20, 100)
    p[5] = p[4]
    assert any("zero length" in q for q in check_front(FrontState.from_curves([p], L)))
    with pytest.raises(ValueError, match="spacing_bounds"):
        check_front(f, spacing_bounds=(2.0, 1.0))
    with pytest.raises(TypeError, match="spacing_bounds"):
        check_front(f, spacing_bounds=3.0)
    with pytest.raises(TypeError, match="front"):
        check_front("not a front")


def test_windings():
    x = np.linspace(0, L, 50, endpoint=False)
    bot = np.c_[2 * x, 40 + 0 * x]
    top = np.c_[2 * (L - x), 60 + 0 * x]
    f = FrontState.from_curves([bot, top], L, winding=[[2, 0], [-2, 0]])
    assert any("winding" in p for p in check_front(f))
    v = np.c_[20 + 0 * x, L - x]
    vv = np.c_[30 + 0 * x, x]
    g = FrontState.from_curves(
        [stripe(10, 20).curve(0), stripe(10, 20).curve(1), v, vv],
        L,
        winding=[[1, 0], [-1, 0], [0, -1], [0, 1]],
    )
    assert any("parallel" in p for p in check_front(g))


def _naive_valid(front):
    """Reference: phase 1 just left and 0 just right of every loop, area in [0, L^2]."""
    for c in range(front.n_curves):
        p = front.curve(c)
        m = 0.5 * (p[0] + p[1])
        t = p[1] - p[0]
        nrm = np.array([-t[1], t[0]]) / np.hypot(*t)
        if naive.phase_at(front, *(m + 1e-6 * nrm)) != 1:
            return False
        if naive.phase_at(front, *(m - 1e-6 * nrm)) != 0:
            return False
    A = front.precipitate_area()
    return -1e-9 <= A <= front.L**2


def test_random_nested_loops_match_reference(rng):
    agree = 0
    n_valid = 0
    for _ in range(60):
        curves = []
        for k in range(rng.integers(1, 4)):
            c = np.array([25 + 50 * (k % 2), 25 + 50 * (k // 2)]) + rng.uniform(-20, 20, 2)
            radii = np.sort(rng.choice([4.0, 9.0, 14.0, 19.0], rng.integers(1, 4), replace=False))
            for r in radii:
                curves.append(circle(c, r, 40, cw=bool(rng.integers(0, 2))))
        bg = int(rng.integers(0, 2))
        # keep loop sets apart: loops of different sets never intersect in this layout unless
        # they overlap; skip layouts with crossings (tested elsewhere)
        f = FrontState.from_curves(curves, L, background=bg)
        probs = check_front(f)
        if any("intersect" in p for p in probs):
            continue
        ref = _naive_valid(f)
        n_valid += ref
        agree += (probs == []) == ref
        assert (probs == []) == ref, probs
    assert n_valid >= 3  # the sample contains valid fronts as well as invalid ones
