"""Compiled kernels of the contact surgery (loaded lazily by :mod:`sharpfront.topology`).

Private kernels behind the validating wrapper :func:`window_min_distances`; the numpy
reference is ``tests/naive_topology.py::window_min_distances``.
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront._jit import njit
from sharpfront._spatial import _seg_seg_dist2

__all__ = ["window_min_distances"]


@njit
def _window_min_kernel(A0, A1, B0, B1, sa0, sa1, sb0, sb1, P, arc_min, mode, dA, dB):
    """Row and column minima of the segment distance matrix of two windows.

    ``A0, A1`` (nA, 2), ``B0, B1`` (nB, 2): segment ends; ``mode`` 0: every pair counts;
    1: pairs with arc gap ``max(sb0 - sa1, sa0 - sb1, 0) < arc_min`` are skipped (one lift
    of one curve); 2: as 1, with the arc gap also taken one perimeter ``P`` either way (a
    closed loop). ``dA`` (nA,), ``dB`` (nB,) receive the minima (inf when none)."""
    nA = A0.shape[0]
    nB = B0.shape[0]
    for q in range(nA):
        dA[q] = np.inf
    for q in range(nB):
        dB[q] = np.inf
    for p in range(nA):
        for q in range(nB):
            if mode > 0:
                g = max(max(sb0[q] - sa1[p], sa0[p] - sb1[q]), 0.0)
                if mode == 2:
                    g2 = max(max(sb0[q] - P - sa1[p], sa0[p] - sb1[q] + P), 0.0)
                    g = min(g, g2)
                    g2 = max(max(sb0[q] + P - sa1[p], sa0[p] - sb1[q] - P), 0.0)
                    g = min(g, g2)
                if g < arc_min:
                    continue
            dd = math.sqrt(
                _seg_seg_dist2(
                    A0[p, 0], A0[p, 1], A1[p, 0], A1[p, 1], B0[q, 0], B0[q, 1], B1[q, 0], B1[q, 1]
                )
            )
            if dd < dA[p]:
                dA[p] = dd
            if dd < dB[q]:
                dB[q] = dd


def window_min_distances(A0, A1, B0, B1, arcs=None, perimeter=0.0, arc_min=0.0, closed=False):
    r"""For two windows of segments, each segment's distance to the nearest one of the other.

    Parameters
    ----------
    A0, A1 : array_like, shape (nA, 2)
        Start and end of the segments of window A.
    B0, B1 : array_like, shape (nB, 2)
        Start and end of the segments of window B.
    arcs : tuple of 4 array_like, optional
        ``(sa0, sa1, sb0, sb1)``, the arc-length intervals (shapes (nA,), (nA,), (nB,), (nB,))
        when both windows lie on one lift of one curve: a pair whose arc gap
        :math:`\max(s_{b0} - s_{a1}, s_{a0} - s_{b1}, 0)` (on a closed loop also with
        :math:`\pm P`) is below ``arc_min`` is skipped (neighbours along the curve).
    perimeter : float
        :math:`P`, the loop's perimeter (``closed`` only).
    arc_min : float
        Arc gap below which a pair of one curve is skipped, ``>= 0``.
    closed : bool
        The curve is a closed loop (arc gaps also measured once round it).

    Returns
    -------
    dA : ndarray, shape (nA,)
        :math:`\min_q \mathrm{dist}(A_p, B_q)` over the pairs that count (``inf`` if none).
    dB : ndarray, shape (nB,)
        :math:`\min_p \mathrm{dist}(A_p, B_q)`.
    """
    A0, A1, B0, B1 = (np.ascontiguousarray(x, dtype=np.float64) for x in (A0, A1, B0, B1))
    for name, x, y in (("A0, A1", A0, A1), ("B0, B1", B0, B1)):
        if x.ndim != 2 or x.shape[1] != 2 or x.shape != y.shape:
            raise ValueError(f"{name} must both have shape (n, 2), got {x.shape} and {y.shape}")
    arc_min = float(arc_min)
    if not (math.isfinite(arc_min) and arc_min >= 0.0):
        raise ValueError(f"arc_min = {arc_min!r}; allowed range: finite arc_min >= 0")
    nA, nB = A0.shape[0], B0.shape[0]
    if arcs is None:
        mode = 0
        sa0 = sa1 = np.zeros(nA)
        sb0 = sb1 = np.zeros(nB)
    else:
        sa0, sa1, sb0, sb1 = (np.ascontiguousarray(x, dtype=np.float64) for x in arcs)
        if sa0.shape != (nA,) or sa1.shape != (nA,) or sb0.shape != (nB,) or sb1.shape != (nB,):
            raise ValueError(
                "arcs must be (sa0, sa1, sb0, sb1) of shapes (nA,), (nA,), (nB,), (nB,)"
            )
        mode = 2 if closed else 1
    dA = np.empty(nA)
    dB = np.empty(nB)
    _window_min_kernel(A0, A1, B0, B1, sa0, sa1, sb0, sb1, float(perimeter), arc_min, mode, dA, dB)
    return dA, dB
