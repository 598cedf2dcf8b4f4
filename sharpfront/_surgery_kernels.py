"""Compiled kernels of the contact surgery (loaded lazily by :mod:`sharpfront.topology`).

Private kernels behind the validating wrappers :func:`window_min_distances` and
:func:`new_segments_cross`; the references are ``tests/naive_topology.py::window_min_distances``
and ``tests/naive_local_checks.py::naive_new_segments_cross``.
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront._events_kernels import _EXACT, _pairwise_sum
from sharpfront._jit import njit
from sharpfront._spatial import (
    _bin_segments_table,
    _bucket,
    _grid_size_k,
    _period,
    _seg_seg_dist2,
    _segment_table_kernel,
    _segments_intersect,
    _table_slots_k,
)

__all__ = ["window_min_distances", "new_segments_cross", "vanish_due_from_areas"]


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


@njit
def _new_cross_kernel(pts, before, off, winding, L, junction):
    """Whether a *new* segment of the curves ``pts``/``off``/``winding`` crosses (or touches)
    another segment that is not its neighbour along the curve: the pairs and the test of
    :func:`sharpfront._spatial._crossing_kernel` (the same period shift, midpoint prefilter,
    neighbour exclusions and exact intersection), queried from the new segments only. New:
    segment ``k`` when marker ``k`` or ``k + 1`` (cyclically within its curve) differs from
    ``before``, and the junction edges (global segment indices ``junction``). Returns 1 or 0
    (-1: the box is too small for the hash, as ``crossing_segment_pairs`` raises)."""
    n_c = off.shape[0] - 1
    m = pts.shape[0]
    a = np.empty((m, 2))
    b = np.empty((m, 2))
    seg_curve = np.empty(m, np.int64)
    new = np.zeros(m, np.int64)
    lmax = 0.0
    for c in range(n_c):
        o0 = off[c]
        o1 = off[c + 1]
        sx = L * winding[c, 0]
        sy = L * winding[c, 1]
        for k in range(o0, o1):
            a[k, 0] = pts[k, 0]
            a[k, 1] = pts[k, 1]
            if k == o1 - 1:
                b[k, 0] = pts[o0, 0] + sx
                b[k, 1] = pts[o0, 1] + sy
                k1 = o0
            else:
                b[k, 0] = pts[k + 1, 0]
                b[k, 1] = pts[k + 1, 1]
                k1 = k + 1
            seg_curve[k] = c
            dx = b[k, 0] - a[k, 0]
            dy = b[k, 1] - a[k, 1]
            ell = math.sqrt(dx * dx + dy * dy)
            if ell > lmax:
                lmax = ell
            if (
                pts[k, 0] != before[k, 0]
                or pts[k, 1] != before[k, 1]
                or pts[k1, 0] != before[k1, 0]
                or pts[k1, 1] != before[k1, 1]
            ):
                new[k] = 1
    for t in range(junction.shape[0]):
        new[junction[t]] = 1
    n = _grid_size_k(L, lmax * (1.0 + 1e-9) + 1e-12 * L)
    if n < 3:
        return -1
    T = _table_slots_k(n, m)
    cell, start, order = _bin_segments_table(a, b, L, n, T)
    hl = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
    for p in range(m):
        if new[p] == 0:
            continue
        cp = cell[p]
        cix = cp % n
        ciy = cp // n
        for dyc in range(-1, 2):
            for dxc in range(-1, 2):
                nx = (cix + dxc) % n
                ny = (ciy + dyc) % n
                key = ny * n + nx
                cc = _bucket(nx, ny, n, T)
                for q in range(start[cc], start[cc + 1]):
                    t = order[q]
                    if t == p or cell[t] != key:
                        continue
                    if p < t:
                        i = p
                        j = t
                    else:
                        i = t
                        j = p
                    mix = 0.5 * (a[i, 0] + b[i, 0])
                    miy = 0.5 * (a[i, 1] + b[i, 1])
                    mjx = 0.5 * (a[j, 0] + b[j, 0])
                    mjy = 0.5 * (a[j, 1] + b[j, 1])
                    sx = _period(mix - mjx, L)
                    sy = _period(miy - mjy, L)
                    ex = mix - mjx - sx * L
                    ey = miy - mjy - sy * L
                    rr = (hl[i] + hl[j]) * 1.000001 + 1e-300
                    if ex * ex + ey * ey > rr * rr:
                        continue
                    c = seg_curve[i]
                    if c == seg_curve[j]:
                        f = off[c]
                        last = off[c + 1] - 1
                        if j == i + 1 and sx == 0 and sy == 0:
                            continue
                        if i == f and j == last and sx == -winding[c, 0] and sy == -winding[c, 1]:
                            continue
                    ox = sx * L
                    oy = sy * L
                    if _segments_intersect(
                        a[i, 0], a[i, 1], b[i, 0], b[i, 1],
                        a[j, 0] + ox, a[j, 1] + oy, b[j, 0] + ox, b[j, 1] + oy,
                    ):  # fmt: skip
                        return 1
    return 0


def new_segments_cross(points, before, offsets, winding, L, junction):
    r"""Whether a new segment crosses any segment of the curves (the check of a surgery's
    pieces before it is committed).

    Parameters
    ----------
    points, before : array_like, shape (M, 2)
        The markers of the curves after and before the area restoration (unwrapped, curve
        after curve).
    offsets : array_like of int, shape (n + 1,)
        Curve ``c`` holds markers ``offsets[c] .. offsets[c + 1] - 1``.
    winding : array_like of int, shape (n, 2)
        Per-curve winding (the closing segment of curve ``c`` ends at its first marker plus
        ``L * winding[c]``).
    L : float
        Box side, ``> 0``.
    junction : array_like of int, shape (k,)
        Global indices of the junction edges (segment ``e`` joins markers ``e`` and ``e + 1``
        of its curve, cyclically).

    Returns
    -------
    bool
        Whether some pair of segments that intersect or touch, other than consecutive
        segments of a curve (the pairs of :func:`sharpfront._spatial.crossing_segment_pairs`),
        contains a new segment: a junction edge or a segment with a marker that differs from
        ``before``.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    bef = np.ascontiguousarray(before, dtype=np.float64)
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    w = np.ascontiguousarray(winding, dtype=np.int64).reshape(-1, 2)
    jn = np.ascontiguousarray(junction, dtype=np.int64).ravel()
    L = float(L)
    if not (math.isfinite(L) and L > 0.0):
        raise ValueError(f"L = {L!r}; allowed range: L > 0")
    if pts.ndim != 2 or pts.shape[1] != 2 or bef.shape != pts.shape:
        raise ValueError(
            f"points and before must have the same shape (M, 2), got {pts.shape} and {bef.shape}"
        )
    if (
        off.ndim != 1
        or off.size < 1
        or off[0] != 0
        or off[-1] != pts.shape[0]
        or np.any(np.diff(off) < 0)
    ):
        raise ValueError("offsets must be non-decreasing from 0 to the number of markers")
    if w.shape != (off.size - 1, 2):
        raise ValueError(f"winding must have shape ({off.size - 1}, 2), got {w.shape}")
    if jn.size and (jn.min() < 0 or jn.max() >= pts.shape[0]):
        raise ValueError(f"junction must hold segment indices in [0, {pts.shape[0]})")
    if pts.shape[0] == 0:
        return False
    r = _new_cross_kernel(pts, bef, off, w, L, jn)
    if r < 0:
        lmax = float(np.max(np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)))
        raise ValueError(
            f"box L = {L!r} is too small for the spatial hash: need L >= 3 * "
            f"(longest segment + contact distance) = {3 * lmax!r}"
        )
    return bool(r)


@njit(**_EXACT)
def _vanish_due_kernel(
    pts, off, winding, L, approx, thr_sel, min_markers, pi_r2, pi_rf2, pi_rr2, c4pi, roundness,
    due, due_area, due_perim,
):  # fmt: skip
    """The loops due for the circle law, selected from approximate areas: the candidates are
    the closed loops with ``|approx| < thr_sel`` or fewer than ``min_markers`` markers; for
    each, the exact signed area and length as ``Topology._vanish_due_subset`` computes them
    (the segment-table kernel on the loop's markers, the cross products summed as
    ``np.add.reduceat`` sums them: the first term plus numpy's pairwise sum of the rest, the
    winding term), then the test of ``Topology._vanish_candidates``: ``|a| < pi_r2`` or too
    few markers, and then ``|a| < pi_rf2``, or ``|a| < pi_rr2`` with isoperimetric ratio
    ``c4pi |a| / P^2 >= roundness``, or too few markers. Writes the due loops (increasing)
    with their exact areas and lengths; returns their number. Compiled without fast-math
    (the numpy arithmetic, rounded the same)."""
    n = off.shape[0] - 1
    nd = 0
    for c in range(n):
        o0 = off[c]
        m = off[c + 1] - o0
        if not (abs(approx[c]) < thr_sel or m < min_markers):
            continue
        if winding[c, 0] != 0 or winding[c, 1] != 0:
            continue
        if m == 0:
            area = 0.0
            per = 0.0
        else:
            p = pts[o0 : o0 + m]
            shift = np.empty((1, 2))
            shift[0, 0] = L * winding[c, 0]
            shift[0, 1] = L * winding[c, 1]
            b = np.empty((m, 2))
            ln = np.empty(m)
            s0 = np.empty(m)
            s1 = np.empty(m)
            cv = np.empty(m, np.int64)
            perim = np.zeros(1)
            o = np.zeros(2, np.int64)
            o[1] = m
            _segment_table_kernel(p, o, shift, b, ln, s0, s1, cv, perim)
            cr = np.empty(m)
            for k in range(m):
                cr[k] = p[k, 0] * b[k, 1] - p[k, 1] * b[k, 0]
            t = cr[0]
            if m > 1:
                t = t + _pairwise_sum(cr, 1, m - 1)
            area = t * 0.5 + 0.5 * (p[0, 0] * shift[0, 1] - p[0, 1] * shift[0, 0])
            per = perim[0]
        a = abs(area)
        if not (a < pi_r2 or m < min_markers):
            continue
        iso = c4pi * a / (max(per, 1e-300) * max(per, 1e-300)) if per > 0.0 else 0.0
        if a < pi_rf2 or (a < pi_rr2 and iso >= roundness) or m < min_markers:
            due[nd] = c
            due_area[nd] = area
            due_perim[nd] = per
            nd += 1
    return nd


def vanish_due_from_areas(front, approx, r_round, r_forced, roundness, min_markers):
    r"""The closed loops of ``front`` due for the circle law, selected with approximate areas.

    Parameters
    ----------
    front : FrontState
    approx : array_like, shape (n_curves,)
        Signed areas within round-off of the exact ones (0 where unknown: a candidate).
    r_round, r_forced : float
        Hand-off radii (``Topology.distances``), ``> 0``.
    roundness : float
        Isoperimetric ratio :math:`4\pi |a| / P^2` above which a loop below
        :math:`\pi r_{round}^2` is due.
    min_markers : int
        Loops with fewer markers are due.

    Returns
    -------
    due : ndarray, shape (k,), int64
        The due loops, increasing: area below :math:`\pi r_{forced}^2`, or below
        :math:`\pi r_{round}^2` and round, or too few markers; the candidates are those with
        :math:`|a_{approx}| < \pi \max(r_{round}, r_{forced})^2 (1 + 10^{-6}) + 10^{-9}`.
    area, perimeter : ndarray, shape (k,)
        Their exact signed areas and lengths (those of the segment table and
        ``topology._curve_areas``, bit for bit).
    """
    n = front.n_curves
    approx = np.ascontiguousarray(approx, dtype=np.float64)
    if approx.shape != (n,):
        raise ValueError(f"approx must have shape ({n},), got {approx.shape}")
    for name, v in (("r_round", r_round), ("r_forced", r_forced)):
        if not (math.isfinite(float(v)) and float(v) > 0.0):
            raise ValueError(f"{name} = {v!r}; allowed range: {name} > 0")
    r2 = max(r_round, r_forced) ** 2
    due = np.empty(n, np.int64)
    area = np.empty(n)
    per = np.empty(n)
    k = _vanish_due_kernel(
        np.ascontiguousarray(front.points, dtype=np.float64),
        np.ascontiguousarray(front.offsets, dtype=np.int64),
        np.ascontiguousarray(front.winding, dtype=np.int64),
        float(front.L),
        approx,
        math.pi * r2 * (1.0 + 1e-6) + 1e-9,
        int(min_markers),
        math.pi * r2,
        math.pi * r_forced**2,
        math.pi * r_round**2,
        4.0 * math.pi,
        float(roundness),
        due,
        area,
        per,
    )
    return due[:k].copy(), area[:k].copy(), per[:k].copy()
