"""Periodic neighbour search by a uniform cell list (O(N) per query for bounded cutoffs).

Two public functions, both returning pairs ``(i, j)`` with ``i < j`` (rows sorted by i, then j):

* :func:`neighbour_pairs` — points closer than a fixed cutoff on the L x L torus;
* :func:`contact_pairs` — discs that touch: centre distance ``<= R_i + R_j + contact``.

The box is cut into ``m x m`` cells of side ``>= `` the largest interaction range (``cutoff``,
or ``2 max R + contact``), so every interacting pair lies in the same or in adjacent cells
(periodically). When fewer than 3 cells fit per side the search falls back to all pairs with
the minimum-image convention (still exact, O(N^2), only for tiny or very crowded boxes).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["contact_pairs", "neighbour_pairs", "periodic_delta"]


def periodic_delta(a, b, L):
    """Minimum-image displacement ``b - a`` on the L-periodic torus (arrays broadcast)."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    return d - L * np.round(d / L)


def _validate_points(points, L, name="points"):
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {pts.shape}")
    if not np.issubdtype(pts.dtype, np.number) or np.issubdtype(pts.dtype, np.complexfloating):
        raise TypeError(f"{name} must be a real numeric array, got dtype {pts.dtype}")
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} contain NaN or infinite coordinates")
    if isinstance(L, bool) or not isinstance(L, (int, float, np.floating, np.integer)):
        raise TypeError(f"L must be a real number (L > 0), got {type(L).__name__}")
    L = float(L)
    if not (math.isfinite(L) and L > 0):
        raise ValueError(f"L = {L!r} is out of range; allowed range: L > 0")
    return pts, L


def neighbour_pairs(points, L, cutoff) -> np.ndarray:
    r"""All pairs of points within ``cutoff`` of each other on the L-periodic torus.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Coordinates (any real values; wrapped into the box internally).
    L : float
        Box side, ``L > 0``.
    cutoff : float
        Interaction range, ``0 <= cutoff < L / 2``.

    Returns
    -------
    pairs : ndarray, shape (P, 2), int64
        Rows ``(i, j)``, ``i < j``, with minimum-image distance :math:`|x_j - x_i| \le` cutoff,
        sorted lexicographically.
    """
    pts, L = _validate_points(points, L)
    c = float(cutoff)
    if not (math.isfinite(c) and 0.0 <= c < 0.5 * L):
        raise ValueError(f"cutoff = {cutoff!r} is out of range; allowed range: 0 <= cutoff < L/2")
    r = np.zeros(pts.shape[0])
    return _run(pts, r, L, c)


def contact_pairs(centers, radii, L, contact_distance=0.0) -> np.ndarray:
    r"""All pairs of discs that touch or overlap on the L-periodic torus.

    Parameters
    ----------
    centers : ndarray, shape (N, 2)
        Disc centres.
    radii : ndarray, shape (N,)
        Disc radii, ``>= 0``.
    L : float
        Box side, ``L > 0``.
    contact_distance : float
        Extra gap counted as contact, ``>= 0``; ``2 max(radii) + contact_distance`` must be
        ``< L / 2`` (the minimum-image convention must be unambiguous).

    Returns
    -------
    pairs : ndarray, shape (P, 2), int64
        Rows ``(i, j)``, ``i < j``, with :math:`|c_j - c_i| \le R_i + R_j + d_c`, sorted.
    """
    pts, L = _validate_points(centers, L, "centers")
    r = np.ascontiguousarray(radii, dtype=np.float64)
    if r.shape != (pts.shape[0],):
        raise ValueError(f"radii must have shape ({pts.shape[0]},), got {r.shape}")
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ValueError("radii must be finite and >= 0")
    c = float(contact_distance)
    if not (math.isfinite(c) and c >= 0.0):
        raise ValueError(f"contact_distance = {contact_distance!r}; allowed range: >= 0")
    rmax = float(r.max()) if r.size else 0.0
    if 2.0 * rmax + c >= 0.5 * L:
        raise ValueError(
            f"2 max(radii) + contact_distance = {2 * rmax + c!r} must be < L/2 = {0.5 * L!r}"
        )
    return _run(pts, r, L, c)


def _run(pts, r, L, extra):
    from ._ensemble_kernels import _pairs_kernel

    n = pts.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    rng_max = 2.0 * (float(r.max()) if n else 0.0) + extra
    m = int(L / rng_max) if rng_max > 0 else 1 << 30
    m = max(1, min(m, int(math.sqrt(n)) + 1, 4096))
    x = np.ascontiguousarray(pts[:, 0] % L)
    y = np.ascontiguousarray(pts[:, 1] % L)
    pairs = _pairs_kernel(x, y, r, L, extra, m)
    if pairs.shape[0] > 1:
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        pairs = pairs[order]
    return pairs
