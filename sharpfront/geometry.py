r"""Geometry of polygon fronts (compiled kernels behind validating wrappers).

Every function takes a :class:`~sharpfront.front.FrontState` and returns plain arrays. The
kernels live in :mod:`sharpfront._geometry_kernels` and are checked against the numpy reference
implementations of ``tests/naive_geometry.py``.

Conventions: precipitate on the left of each curve; the outward normal of the precipitate is the
right-hand normal of the curve direction; the curvature is positive on a convex cluster (CCW
loop) and negative on the rim of a round hole (CW loop).
"""

from __future__ import annotations

import numpy as np

from .front import FrontState

__all__ = [
    "signed_areas",
    "precipitate_area",
    "perimeters",
    "equivalent_radii",
    "vertex_geometry",
    "segment_intersections",
    "centroids",
]


def _check_front(front) -> FrontState:
    if not isinstance(front, FrontState):
        raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
    return front


def _shift(front: FrontState) -> np.ndarray:
    return np.ascontiguousarray(front.L * front.winding.astype(np.float64))


def signed_areas(front: FrontState) -> np.ndarray:
    r"""Signed area of every curve.

    .. math:: a_c = \tfrac12 \sum_i p_i \times p_{i+1} + \tfrac12\, p_0 \times W_c,
              \qquad p_m = p_0 + W_c,\ W_c = L w_c

    Returns
    -------
    areas : ndarray, shape (n,)
        Positive for a CCW loop (cluster), negative for a CW loop (hole).
    """
    from ._geometry_kernels import _signed_areas

    front = _check_front(front)
    return _signed_areas(front.points, front.offsets, _shift(front))


def precipitate_area(front: FrontState) -> float:
    r"""Total precipitate area :math:`A` (same rule as :meth:`FrontState.precipitate_area`)."""
    s = float(np.sum(signed_areas(front)))
    L2 = front.L * front.L
    if front.wraps:
        return s % L2
    return s + L2 * front.background


def perimeters(front: FrontState) -> np.ndarray:
    """Length of every curve, shape (n,)."""
    from ._geometry_kernels import _perimeters

    front = _check_front(front)
    return _perimeters(front.points, front.offsets, _shift(front))


def equivalent_radii(front: FrontState) -> np.ndarray:
    r"""Equivalent radius :math:`\sqrt{|a_c|/\pi}` of every curve, shape (n,) (NaN for wrapping
    curves, which enclose no finite region)."""
    a = signed_areas(front)
    r = np.sqrt(np.abs(a) / np.pi)
    r[np.any(front.winding != 0, axis=1)] = np.nan
    return r


def centroids(front: FrontState) -> np.ndarray:
    """Area centroid of every closed loop (unwrapped coordinates), shape (n, 2); NaN for
    wrapping curves."""
    front = _check_front(front)
    out = np.full((front.n_curves, 2), np.nan)
    for c in range(front.n_curves):
        if np.any(front.winding[c] != 0):
            continue
        p = front.curve(c)
        q = np.roll(p, -1, axis=0)
        cr = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
        a = 0.5 * cr.sum()
        out[c] = ((p + q) * cr[:, None]).sum(axis=0) / (6.0 * a)
    return out


def vertex_geometry(front: FrontState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Unit outward normals, discrete curvature and lumped arc-length weights at every marker.

    With :math:`h_{j+1/2} = |X_{j+1}-X_j|`, :math:`n_j = \tfrac12 (X_{j+1}-X_{j-1})^\perp`
    (:math:`(x, y)^\perp = (y, -x)`) and
    :math:`D_j = (X_{j+1}-X_j)/h_{j+1/2} - (X_j-X_{j-1})/h_{j-1/2}`:

    .. math:: \nu_j = n_j/|n_j|,\qquad K_j = -\frac{n_j\cdot D_j}{|n_j|^2},\qquad
              \ell_j = \tfrac12 (h_{j-1/2} + h_{j+1/2}).

    :math:`K_j` is the curvature of the Barrett–Garcke–Nürnberg discretisation
    (:math:`K_j n_j + D_j = 0` in the normal direction); it is second-order accurate on smooth
    curves with equidistributed markers and equals :math:`1/(r\cos(\pi/m))` on a regular
    m-gon of circumradius r.

    Returns
    -------
    normals : ndarray, shape (M, 2)
    curvature : ndarray, shape (M,)
    weights : ndarray, shape (M,)
    """
    from ._geometry_kernels import _vertex_geometry

    front = _check_front(front)
    M = front.n_markers
    nrm = np.empty((M, 2))
    curv = np.empty(M)
    w = np.empty(M)
    _vertex_geometry(front.points, front.offsets, _shift(front), nrm, curv, w)
    return nrm, curv, w


def segment_intersections(front: FrontState, max_pairs: int = 1000) -> np.ndarray:
    """Intersecting segment pairs on the torus (uniform-grid hash, O(M) expected cost).

    Segment ``i`` joins marker ``i`` to the next marker of its curve; the two segments sharing a
    marker are never reported. A valid front has none.

    Parameters
    ----------
    front : FrontState
    max_pairs : int
        At most this many pairs are returned (``>= 1``).

    Returns
    -------
    pairs : ndarray, shape (k, 2), int64
        Segment indices ``i < j``.
    """
    from ._geometry_kernels import _segment_intersections

    front = _check_front(front)
    if not isinstance(max_pairs, (int, np.integer)) or max_pairs < 1:
        raise ValueError(f"max_pairs = {max_pairs!r}; allowed range: integer >= 1")
    return _segment_intersections(
        front.points, front.offsets, _shift(front), float(front.L), int(max_pairs)
    )
