"""Numba kernels of the run loop's bookkeeping (private; see :mod:`sharpfront.simulation`).

Contiguous float64/int64 arrays: ``points`` (M, 2), ``offsets`` (n + 1,), ``shift`` (n, 2) =
``L * winding`` (added to a curve's first marker to close it).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit


@njit
def _perimeter_total(points, offsets, shift):
    r"""Total length :math:`\sum_c \sum_i |p_{i+1} - p_i|` of all curves (closing segment
    to ``points[first] + shift[c]``), with ``sqrt`` (the observables' perimeter; the
    per-curve :func:`sharpfront._geometry_kernels._perimeters` uses ``hypot``, ~5x slower)."""
    n = offsets.size - 1
    total = 0.0
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        s = 0.0
        for i in range(o0, o1 - 1):
            dx = points[i + 1, 0] - points[i, 0]
            dy = points[i + 1, 1] - points[i, 1]
            s += math.sqrt(dx * dx + dy * dy)
        if o1 > o0:
            dx = points[o0, 0] + shift[c, 0] - points[o1 - 1, 0]
            dy = points[o0, 1] + shift[c, 1] - points[o1 - 1, 1]
            s += math.sqrt(dx * dx + dy * dy)
        total += s
    return total


def perimeter_total(points, offsets, shift) -> float:
    """Validating wrapper of :func:`_perimeter_total`: ``points`` (M, 2), ``offsets``
    (n + 1,) from 0 to M, ``shift`` (n, 2)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    sh = np.ascontiguousarray(shift, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (M, 2), got {pts.shape}")
    if off.ndim != 1 or off.size < 1 or off[0] != 0 or off[-1] != pts.shape[0]:
        raise ValueError("offsets must be 1-D, start at 0 and end at len(points)")
    if np.any(np.diff(off) < 0):
        raise ValueError("offsets must be non-decreasing")
    if sh.shape != (off.size - 1, 2):
        raise ValueError(f"shift must have shape ({off.size - 1}, 2), got {sh.shape}")
    return float(_perimeter_total(pts, off, sh))
