"""Cell-list neighbour search (sharpfront.neighbours) against O(N^2) references."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from sharpfront.neighbours import contact_pairs, neighbour_pairs, periodic_delta

sys.path.insert(0, str(Path(__file__).parent))
from naive_ensemble import brute_contact_pairs  # noqa: E402


@pytest.mark.parametrize("n, L, rmax", [(2000, 100.0, 1.0), (300, 50.0, 3.0), (40, 10.0, 1.2)])
def test_contact_pairs_match_brute_force(rng, n, L, rmax):
    c = rng.uniform(0, L, (n, 2))
    r = rng.uniform(0.1, rmax, n)
    got = contact_pairs(c, r, L, 0.3)
    want = brute_contact_pairs(c, r, L, 0.3)
    np.testing.assert_array_equal(got, want)


def test_pairs_across_corner():
    L = 20.0
    c = np.array([[0.1, 0.1], [19.9, 19.9], [10.0, 10.0], [0.1, 19.95]])
    pairs = neighbour_pairs(c, L, 0.5)
    np.testing.assert_array_equal(pairs, [[0, 1], [0, 3], [1, 3]])


def test_neighbour_pairs_match_brute_force(rng):
    L = 30.0
    p = rng.uniform(-L, 2 * L, (500, 2))  # outside the box: wrapped
    got = neighbour_pairs(p, L, 1.5)
    want = brute_contact_pairs(p % L, np.zeros(500), L, 1.5)
    np.testing.assert_array_equal(got, want)


def test_periodic_delta():
    d = periodic_delta([0.5, 9.5], [9.5, 0.5], 10.0)
    np.testing.assert_allclose(d, [-1.0, 1.0])


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        neighbour_pairs(np.zeros((3, 3)), 1.0, 0.1)
    with pytest.raises(ValueError, match="cutoff"):
        neighbour_pairs(np.zeros((3, 2)), 1.0, 0.6)
    with pytest.raises(ValueError, match="L"):
        neighbour_pairs(np.zeros((3, 2)), -1.0, 0.1)
    with pytest.raises(ValueError, match="radii"):
        contact_pairs(np.zeros((3, 2)), [1.0, -1.0, 1.0], 10.0)
    with pytest.raises(ValueError, match="L/2"):
        contact_pairs(np.zeros((3, 2)), [3.0, 1.0, 1.0], 10.0)
    with pytest.raises(ValueError, match="NaN"):
        contact_pairs(np.full((3, 2), np.nan), [1.0, 1.0, 1.0], 10.0)
    assert contact_pairs(np.zeros((1, 2)), [1.0], 10.0).shape == (0, 2)
