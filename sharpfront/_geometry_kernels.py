"""Numba kernels for polygon-front geometry (private; see :mod:`sharpfront.geometry`).

All kernels take contiguous float64/int64 arrays: ``points`` (M, 2), ``offsets`` (n + 1,) and
``shift`` (n, 2) = ``L * winding`` (the vector added to a curve's first marker to close it).
"""

from __future__ import annotations

import math

import numpy as np

from ._events_kernels import _pairwise_sum
from ._jit import njit


@njit
def _signed_areas(points, offsets, shift):
    """Signed area of every curve (shoelace incl. the winding term), shape (n,)."""
    n = offsets.size - 1
    out = np.empty(n)
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        wx = shift[c, 0]
        wy = shift[c, 1]
        s = 0.0
        for i in range(o0, o1):
            if i + 1 < o1:
                qx = points[i + 1, 0]
                qy = points[i + 1, 1]
            else:
                qx = points[o0, 0] + wx
                qy = points[o0, 1] + wy
            s += points[i, 0] * qy - points[i, 1] * qx
        s += points[o0, 0] * wy - points[o0, 1] * wx
        out[c] = 0.5 * s
    return out


@njit
def _perimeters(points, offsets, shift):
    """Length of every curve, shape (n,) (``sqrt`` rather than ``hypot``: ~5x cheaper, and the
    observables sum it after every event batch)."""
    n = offsets.size - 1
    out = np.empty(n)
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        s = 0.0
        for i in range(o0, o1):
            if i + 1 < o1:
                qx = points[i + 1, 0]
                qy = points[i + 1, 1]
            else:
                qx = points[o0, 0] + shift[c, 0]
                qy = points[o0, 1] + shift[c, 1]
            dx = qx - points[i, 0]
            dy = qy - points[i, 1]
            s += math.sqrt(dx * dx + dy * dy)
        out[c] = s
    return out


@njit
def _vertex_geometry(points, offsets, shift, normals, curvature, weights):
    """Unit vertex normals, discrete curvature and lumped arc-length weights of every marker.

    The vertex normal is the right-hand normal of the chord ``X[j+1] - X[j-1]`` (outward for the
    precipitate); the lumped weight is ``l_j = (h[j-1/2] + h[j+1/2]) / 2``; the curvature is the
    BGN discrete curvature :math:`K_j = -\\,n_j \\cdot D_j / |n_j|^2` with
    :math:`n_j = \\tfrac12 (X_{j+1}-X_{j-1})^\\perp` and
    :math:`D_j = (X_{j+1}-X_j)/h_{j+1/2} - (X_j-X_{j-1})/h_{j-1/2}` (K > 0 on a CCW circle).
    Results are written into ``normals`` (M, 2), ``curvature`` (M,), ``weights`` (M,).
    """
    n = offsets.size - 1
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        m = o1 - o0
        wx = shift[c, 0]
        wy = shift[c, 1]
        for k in range(m):
            i = o0 + k
            # previous and next marker with the closing shift
            if k == 0:
                px = points[o1 - 1, 0] - wx
                py = points[o1 - 1, 1] - wy
            else:
                px = points[i - 1, 0]
                py = points[i - 1, 1]
            if k == m - 1:
                qx = points[o0, 0] + wx
                qy = points[o0, 1] + wy
            else:
                qx = points[i + 1, 0]
                qy = points[i + 1, 1]
            ax = points[i, 0] - px
            ay = points[i, 1] - py
            bx = qx - points[i, 0]
            by = qy - points[i, 1]
            ha = np.hypot(ax, ay)
            hb = np.hypot(bx, by)
            nx = 0.5 * (qy - py)
            ny = -0.5 * (qx - px)
            nn = nx * nx + ny * ny
            dx = bx / hb - ax / ha
            dy = by / hb - ay / ha
            nrm = np.sqrt(nn)
            normals[i, 0] = nx / nrm
            normals[i, 1] = ny / nrm
            curvature[i] = -(nx * dx + ny * dy) / nn
            weights[i] = 0.5 * (ha + hb)


@njit
def _seg_cross(ax, ay, bx, by, cx, cy, dx, dy):
    """Whether closed segments AB and CD intersect (collinear overlaps count)."""
    # exact bounding-box rejection first: the orientation signs of (nearly) collinear
    # disjoint segments are round-off and can mimic a proper crossing
    if (
        max(ax, bx) < min(cx, dx)
        or max(cx, dx) < min(ax, bx)
        or max(ay, by) < min(cy, dy)
        or max(cy, dy) < min(ay, by)
    ):
        return False
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return True
    # touching / collinear cases
    if d1 == 0.0 and min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by):
        return True
    if d2 == 0.0 and min(ax, bx) <= dx <= max(ax, bx) and min(ay, by) <= dy <= max(ay, by):
        return True
    if d3 == 0.0 and min(cx, dx) <= ax <= max(cx, dx) and min(cy, dy) <= ay <= max(cy, dy):
        return True
    if d4 == 0.0 and min(cx, dx) <= bx <= max(cx, dx) and min(cy, dy) <= by <= max(cy, dy):
        return True
    return False


@njit
def _segment_intersections(points, offsets, shift, L, max_pairs):
    """Pairs of intersecting segments on the torus, via a uniform-grid hash (O(M) expected).

    Segment ``i`` joins marker ``i`` to the next marker of its curve. Adjacent segments of one
    curve (which share a marker) are not reported. Returns an (k, 2) int64 array of segment
    indices ``i < j``, at most ``max_pairs`` rows.
    """
    M = points.shape[0]
    n = offsets.size - 1
    out = np.empty((max_pairs, 2), np.int64)
    if M == 0:
        return out[:0]
    seg_curve = np.empty(M, np.int64)
    ex = np.empty(M)
    ey = np.empty(M)
    hmax = 0.0
    for c in range(n):
        for i in range(offsets[c], offsets[c + 1]):
            seg_curve[i] = c
            if i + 1 < offsets[c + 1]:
                ex[i] = points[i + 1, 0]
                ey[i] = points[i + 1, 1]
            else:
                ex[i] = points[offsets[c], 0] + shift[c, 0]
                ey[i] = points[offsets[c], 1] + shift[c, 1]
            h = max(abs(ex[i] - points[i, 0]), abs(ey[i] - points[i, 1]))
            if h > hmax:
                hmax = h
    # two intersecting segments have start points within 2*hmax of each other per axis
    ncell = int(L / max(2.0 * hmax, 1e-300))
    if ncell < 3:
        ncell = 1
    if ncell > 4096:
        ncell = 4096
    cs = L / ncell
    # bucket segments by the cell of their start point (wrapped into the box)
    cell_of = np.empty(M, np.int64)
    count = np.zeros(ncell * ncell + 1, np.int64)
    for i in range(M):
        gx = int(np.floor((points[i, 0] % L) / cs)) % ncell
        gy = int(np.floor((points[i, 1] % L) / cs)) % ncell
        cell_of[i] = gx * ncell + gy
        count[cell_of[i] + 1] += 1
    for k in range(ncell * ncell):
        count[k + 1] += count[k]
    order = np.empty(M, np.int64)
    fill = count[:-1].copy()
    for i in range(M):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    npairs = 0
    reach = 1 if ncell >= 3 else 0
    for i in range(M):
        ax = points[i, 0]
        ay = points[i, 1]
        bx = ex[i]
        by = ey[i]
        gx = cell_of[i] // ncell
        gy = cell_of[i] % ncell
        for ddx in range(-reach, reach + 1):
            for ddy in range(-reach, reach + 1):
                cx_ = (gx + ddx) % ncell
                cy_ = (gy + ddy) % ncell
                cell = cx_ * ncell + cy_
                for kk in range(count[cell], count[cell + 1]):
                    j = order[kk]
                    if j <= i:
                        continue
                    c = seg_curve[i]
                    if seg_curve[j] == c:
                        o0 = offsets[c]
                        o1 = offsets[c + 1]
                        m = o1 - o0
                        di = j - i
                        if di == 1 or di == m - 1:
                            continue
                    # bring segment j next to segment i (minimum image of its start point)
                    sx = -L * np.round((points[j, 0] - ax) / L)
                    sy = -L * np.round((points[j, 1] - ay) / L)
                    if ncell < 3:
                        # tiny grid: test every periodic image
                        hit = False
                        for ix in range(-1, 2):
                            for iy in range(-1, 2):
                                if _seg_cross(
                                    ax,
                                    ay,
                                    bx,
                                    by,
                                    points[j, 0] + sx + ix * L,
                                    points[j, 1] + sy + iy * L,
                                    ex[j] + sx + ix * L,
                                    ey[j] + sy + iy * L,
                                ):
                                    hit = True
                    else:
                        hit = _seg_cross(
                            ax,
                            ay,
                            bx,
                            by,
                            points[j, 0] + sx,
                            points[j, 1] + sy,
                            ex[j] + sx,
                            ey[j] + sy,
                        )
                    if hit and npairs < max_pairs:
                        out[npairs, 0] = i
                        out[npairs, 1] = j
                        npairs += 1
    return out[:npairs]


@njit
def _areas_perimeters(points, offsets, shift, area, perim):
    """Signed area and length of every curve in one pass over the markers, written into
    ``area`` (n,) and ``perim`` (n,): the same per-curve sums, in the same order and with
    the same arithmetic as :func:`_signed_areas` and :func:`_perimeters` (so bit for bit
    their values); the two running sums are independent, so the fused loop costs about one
    of the two passes."""
    n = offsets.size - 1
    for c in range(n):
        area[c], perim[c] = _curve_area_perimeter(
            points, offsets[c], offsets[c + 1], shift[c, 0], shift[c, 1]
        )


@njit(fastmath=False)
def _observables_kernel(points, offsets, shift, closed, S, csign, area, perim, tmp):
    """The sums of :meth:`sharpfront.Simulation.observables` in one compiled call.

    ``closed`` (n,) bool: closed loops; ``S``, ``csign`` (k,): the signed circles' squared
    radii and signs; ``area``, ``perim`` (n,): filled with the curves' signed areas and
    lengths (:func:`_areas_perimeters`); ``tmp`` (n + k,) scratch. Returns ``(sum of the
    curve areas, sum of csign * S, total length incl. circles, clusters, holes, bands, sum of
    the cluster radii)``, each sum as numpy's ``np.sum`` forms it (pairwise), the radii as
    ``np.sqrt(a / np.pi)`` of the CCW loops followed by the cluster circles'
    ``sqrt(max(S, 0))``; compiled without fast-math, so every value is the numpy
    expression's bit for bit.
    """
    n = offsets.size - 1
    k = S.size
    _areas_perimeters(points, offsets, shift, area, perim)
    a_sum = _pairwise_sum(area, 0, n)
    p_sum = _pairwise_sum(perim, 0, n)
    for j in range(k):
        tmp[j] = csign[j] * S[j]
    cs_sum = _pairwise_sum(tmp, 0, k)
    for j in range(k):
        tmp[j] = 2 * math.pi * math.sqrt(max(S[j], 0.0))
    p_total = p_sum + _pairwise_sum(tmp, 0, k)
    holes = 0
    bands = 0
    q = 0
    for c in range(n):
        if not closed[c]:
            bands += 1
        elif area[c] > 0:
            tmp[q] = math.sqrt(area[c] / np.pi)
            q += 1
        elif area[c] < 0:
            holes += 1
    for j in range(k):
        if csign[j] > 0:
            tmp[q] = math.sqrt(max(S[j], 0.0))
            q += 1
        elif csign[j] < 0:
            holes += 1
    r_sum = _pairwise_sum(tmp, 0, q)
    return a_sum, cs_sum, p_total, q, holes, bands, r_sum


@njit
def _curve_area_perimeter(points, o0, o1, wx, wy):
    """``(area, length)`` of the curve ``points[o0:o1]`` (closing shift ``(wx, wy)``), the
    per-curve sums of :func:`_areas_perimeters` (bit for bit those of :func:`_signed_areas`
    and :func:`_perimeters`: the same sums in the same order)."""
    s = 0.0
    p = 0.0
    for i in range(o0, o1 - 1):
        px = points[i, 0]
        py = points[i, 1]
        qx = points[i + 1, 0]
        qy = points[i + 1, 1]
        s += px * qy - py * qx
        dx = qx - px
        dy = qy - py
        p += math.sqrt(dx * dx + dy * dy)
    if o1 > o0:
        px = points[o1 - 1, 0]
        py = points[o1 - 1, 1]
        qx = points[o0, 0] + wx
        qy = points[o0, 1] + wy
        s += px * qy - py * qx
        dx = qx - px
        dy = qy - py
        p += math.sqrt(dx * dx + dy * dy)
        s += points[o0, 0] * wy - points[o0, 1] * wx
    return 0.5 * s, p


@njit
def _carry_state_kernel(
    keep, flags, X, off, shift, old_prev, old_off, old_has_prev, Xp, has_prev,
    old_strain, strain, old_area, old_perim, old_box, ca, cp, cb,
):  # fmt: skip
    """The per-curve state a replacing front takes from the one it replaces, in one pass over
    the new curves: curve ``c`` is old curve ``keep[c]`` unchanged where ``keep[c] >= 0``,
    else new. ``X`` (M, 2), ``off`` (n + 1,), ``shift`` (n, 2): the new front.

    ``flags`` bit 1: previous markers ``Xp`` (M, 2) and ``has_prev`` (n,): a kept curve takes
    the old ones (``old_prev`` with offsets ``old_off``, ``old_has_prev``), a new one its own
    markers ``X`` and 0 (without bit 1 neither is written). Bit 2: the step strain rows
    ``strain`` (2, n) from ``old_strain`` (2, n_old) (0 for a new curve, whose value is not
    read). Bit 4: the per-curve summary ``ca``, ``cp`` (n,), ``cb`` (n, 4) (area, length,
    box): a kept curve's rows copied, a new curve's computed from ``X``
    (:func:`_curve_area_perimeter`, the exact per-curve sums; the box exact). Copies only,
    except the new curves' sums. Returns the number of kept curves, or -1 when a kept
    curve's size differs from its old curve's (the curves from it on are not written)."""
    n = keep.shape[0]
    do_prev = (flags & 1) != 0
    do_strain = (flags & 2) != 0
    do_sum = (flags & 4) != 0
    kept = 0
    for c in range(n):
        o = off[c]
        m = off[c + 1] - o
        k = keep[c]
        if k >= 0:
            p = old_off[k]
            if old_off[k + 1] - p != m:
                return -1
            if do_prev:
                for q in range(m):
                    Xp[o + q, 0] = old_prev[p + q, 0]
                    Xp[o + q, 1] = old_prev[p + q, 1]
                has_prev[c] = old_has_prev[k]
            if do_strain:
                strain[0, c] = old_strain[0, k]
                strain[1, c] = old_strain[1, k]
            if do_sum:
                ca[c] = old_area[k]
                cp[c] = old_perim[k]
                for j in range(4):
                    cb[c, j] = old_box[k, j]
            kept += 1
            continue
        if do_prev:
            for q in range(m):
                Xp[o + q, 0] = X[o + q, 0]
                Xp[o + q, 1] = X[o + q, 1]
            has_prev[c] = 0
        if do_strain:
            strain[0, c] = 0.0
            strain[1, c] = 0.0
        if do_sum:
            a, per = _curve_area_perimeter(X, o, o + m, shift[c, 0], shift[c, 1])
            ca[c] = a
            cp[c] = per
            x0 = np.inf
            y0 = np.inf
            x1 = -np.inf
            y1 = -np.inf
            for i in range(o, o + m):
                x0 = min(x0, X[i, 0])
                y0 = min(y0, X[i, 1])
                x1 = max(x1, X[i, 0])
                y1 = max(y1, X[i, 1])
            cb[c, 0] = x0
            cb[c, 1] = y0
            cb[c, 2] = x1
            cb[c, 3] = y1
    return kept
