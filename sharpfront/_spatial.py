"""Periodic uniform-grid spatial hash over the segments of a front, and segment-distance kernels.

Private module: the numba kernels here take contiguous float64/int64 arrays and scalars only;
:func:`segment_table`, :func:`close_segment_pairs` and :func:`crossing_segment_pairs` are the
validating wrappers that :mod:`sharpfront.topology` and :mod:`sharpfront.validity` call.

Segments
--------
Segment ``k`` (a global marker index) of curve ``c`` joins ``points[k]`` to ``points[k + 1]``, or,
for the last marker of the curve, to ``points[offsets[c]] + L * winding[c]`` (the front contract
of :mod:`sharpfront.front`). Each segment also carries the arc-length interval ``[s0, s1]`` of its
curve, so that two segments of one curve can be told apart as *neighbours along the curve*
(excluded from contact) or *distant parts of the curve* (a neck, a self-approach, a curve meeting
its own periodic image).

Hash
----
Segments are binned by their midpoint, wrapped into ``[0, L)^2``, on an ``n x n`` grid whose cell
side ``L / n`` is at least ``max_segment_length + distance``; two segments closer than
``distance`` then have midpoints in the same or adjacent cells (3 x 3 stencil, periodic), and the
period vector that brings segment ``j`` next to segment ``i`` is ``L * round((m_i - m_j) / L)``.
Building and querying cost O(M) for a bounded number of segments per cell. The cell table is
dense (one slot per cell) while the cell count is comparable to the segment count, and a
hashed table of ~2M slots otherwise (a sparse front in a large box: one huge curve, few
clusters), so there is no cap on the cell count and no O(cells) work.
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront._jit import njit

__all__ = [
    "segment_table",
    "close_segment_pairs",
    "crossing_segment_pairs",
    "grid_size",
    "table_slots",
    "segment_distance",
    "curve_summary",
    "near_curves",
    "near_pairs",
    "local_check",
]


# ---------------------------------------------------------------------- scalar kernels
@njit
def _point_seg_dist2(px, py, ax, ay, bx, by):
    """Squared distance from point p to segment a-b."""
    ux = bx - ax
    uy = by - ay
    wx = px - ax
    wy = py - ay
    uu = ux * ux + uy * uy
    t = 0.0
    if uu > 0.0:
        t = (wx * ux + wy * uy) / uu
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    dx = wx - t * ux
    dy = wy - t * uy
    return dx * dx + dy * dy


@njit
def _orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle a, b, c (> 0 when c is left of a->b)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit
def _on_segment(ax, ay, bx, by, cx, cy):
    """Whether c (known collinear with a-b) lies within the bounding box of a-b."""
    return min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by)


@njit
def _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
    """Whether closed segments a-b and c-d share a point (touching counts)."""
    # exact bounding-box rejection first: the orientation signs of (nearly) collinear
    # disjoint segments are round-off and can mimic a proper crossing
    if (
        max(ax, bx) < min(cx, dx)
        or max(cx, dx) < min(ax, bx)
        or max(ay, by) < min(cy, dy)
        or max(cy, dy) < min(ay, by)
    ):
        return False
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0.0 and o2 < 0.0) or (o1 < 0.0 and o2 > 0.0)) and (
        (o3 > 0.0 and o4 < 0.0) or (o3 < 0.0 and o4 > 0.0)
    ):
        return True
    if o1 == 0.0 and _on_segment(ax, ay, bx, by, cx, cy):
        return True
    if o2 == 0.0 and _on_segment(ax, ay, bx, by, dx, dy):
        return True
    if o3 == 0.0 and _on_segment(cx, cy, dx, dy, ax, ay):
        return True
    if o4 == 0.0 and _on_segment(cx, cy, dx, dy, bx, by):
        return True
    return False


@njit
def _seg_seg_dist2(ax, ay, bx, by, cx, cy, dx, dy):
    """Squared distance between closed segments a-b and c-d (0 when they intersect)."""
    if _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
        return 0.0
    d = _point_seg_dist2(ax, ay, cx, cy, dx, dy)
    d = min(d, _point_seg_dist2(bx, by, cx, cy, dx, dy))
    d = min(d, _point_seg_dist2(cx, cy, ax, ay, bx, by))
    d = min(d, _point_seg_dist2(dx, dy, ax, ay, bx, by))
    return d


# ---------------------------------------------------------------------- hash kernels
@njit
def _part1by1(x):
    """Spread the low 16 bits of x to the even bit positions (Morton interleave)."""
    x &= 0xFFFF
    x = (x | (x << 8)) & 0x00FF00FF
    x = (x | (x << 4)) & 0x0F0F0F0F
    x = (x | (x << 2)) & 0x33333333
    x = (x | (x << 1)) & 0x55555555
    return x


@njit
def _bucket(ix, iy, n, T):
    """Table slot of cell (ix, iy): the flat index when the table is dense (``T == n * n``),
    else the low bits of the cell's Morton (Z-order) code, ``T`` a power of two.

    The Morton slots tile the plane periodically (cells ``2^k`` apart in both directions
    share a slot, the kernels tell them apart by the true cell key) and keep neighbouring
    cells close in memory, so a curve's 3 x 3 queries stay in cache.
    """
    if T == n * n:
        return iy * n + ix
    return (_part1by1(ix) | (_part1by1(iy) << 1)) & (T - 1)


@njit
def _bin_segments_table(a, b, L, n, T):
    """Counting sort of segments by the table slot of the cell of their wrapped midpoint.

    Returns ``(cell, start, order)``: ``cell`` (M,) flat cell key ``iy * n + ix`` of every
    segment, ``start`` (T + 1,) and ``order`` (M,) such that slot ``k`` holds
    ``order[start[k]:start[k+1]]`` (in increasing segment index). With ``T == n * n`` the slot
    is the cell itself; otherwise several cells may share a slot (callers compare ``cell``).
    """
    m = a.shape[0]
    cell = np.empty(m, np.int64)
    slot = np.empty(m, np.int64)
    counts = np.zeros(T + 1, np.int64)
    inv = n / L
    for k in range(m):
        mx = 0.5 * (a[k, 0] + b[k, 0])
        my = 0.5 * (a[k, 1] + b[k, 1])
        mx -= L * math.floor(mx / L)
        my -= L * math.floor(my / L)
        ix = int(mx * inv)
        iy = int(my * inv)
        if ix >= n:
            ix = n - 1
        if iy >= n:
            iy = n - 1
        if ix < 0:
            ix = 0
        if iy < 0:
            iy = 0
        cell[k] = iy * n + ix
        c = _bucket(ix, iy, n, T)
        slot[k] = c
        counts[c + 1] += 1
    start = np.empty(T + 1, np.int64)
    start[0] = 0
    for c in range(T):
        start[c + 1] = start[c] + counts[c + 1]
    fill = start[:-1].copy()
    order = np.empty(m, np.int64)
    for k in range(m):
        c = slot[k]
        order[fill[c]] = k
        fill[c] += 1
    return cell, start, order


@njit
def _cell_key(ax, ay, bx, by, L, inv, n):
    """Flat cell key ``iy * n + ix`` of the wrapped midpoint of segment a-b (as binned by
    :func:`_bin_segments_table`)."""
    mx = 0.5 * (ax + bx)
    my = 0.5 * (ay + by)
    mx -= L * math.floor(mx / L)
    my -= L * math.floor(my / L)
    ix = int(mx * inv)
    iy = int(my * inv)
    if ix >= n:
        ix = n - 1
    if iy >= n:
        iy = n - 1
    if ix < 0:
        ix = 0
    if iy < 0:
        iy = 0
    return iy * n + ix


@njit
def _hot_segments(a, b, L, n, sub):
    """Indices (increasing) of the segments whose cell lies in the periodic 3 x 3 block
    around the cell of some segment of ``sub``: every segment a query from ``sub`` can meet.
    O(M) arithmetic with a small open-addressing set of the hot cells (no table over all
    cells)."""
    m = a.shape[0]
    inv = n / L
    size = 64
    while size < 36 * sub.shape[0]:
        size *= 2
    mask = size - 1
    keys = np.full(size, -1, np.int64)
    for q in range(sub.shape[0]):
        p = sub[q]
        c = _cell_key(a[p, 0], a[p, 1], b[p, 0], b[p, 1], L, inv, n)
        cx = c % n
        cy = c // n
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                key = ((cy + dy) % n) * n + (cx + dx) % n
                h = (key * 0x9E3779B1) & mask
                while keys[h] != -1 and keys[h] != key:
                    h = (h + 1) & mask
                keys[h] = key
    out = np.empty(m, np.int64)
    k = 0
    for t in range(m):
        key = _cell_key(a[t, 0], a[t, 1], b[t, 0], b[t, 1], L, inv, n)
        h = (key * 0x9E3779B1) & mask
        while keys[h] != -1:
            if keys[h] == key:
                out[k] = t
                k += 1
                break
            h = (h + 1) & mask
    return out[:k].copy()


@njit
def _bin_segments(a, b, L, n):
    """Dense-table :func:`_bin_segments_table` (``T = n * n`` slots, one per cell)."""
    return _bin_segments_table(a, b, L, n, n * n)


@njit(inline="always")
def _period(dx, L):
    """``floor(dx / L + 0.5)``, the period count that brings a difference into [-L/2, L/2):
    0 without the division for ``|dx| < L/4`` (nearly every candidate pair)."""
    if -0.25 * L < dx < 0.25 * L:
        return 0
    return int(math.floor(dx / L + 0.5))


@njit
def _lift_gap(s0i, s1i, s0j, s1j):
    """Arc-length gap between intervals [s0i, s1i] and [s0j, s1j] (0 when they touch/overlap)."""
    g = s0j - s1i
    h = s0i - s1j
    if h > g:
        g = h
    if g < 0.0:
        g = 0.0
    return g


@njit
def _same_curve_gap(i, j, sx, sy, a_curve, s0, s1, perim, winding):
    """Arc-length separation of segments i and j (j shifted by (sx, sy) periods) of one curve.

    Returns ``inf`` when the shifted segment is not on the same lift of the curve (a different
    periodic image: always a genuine contact).
    """
    c = a_curve
    wx = winding[c, 0]
    wy = winding[c, 1]
    P = perim[c]
    if wx == 0 and wy == 0:
        if sx != 0 or sy != 0:
            return np.inf
        g = _lift_gap(s0[i], s1[i], s0[j], s1[j])
        g = min(g, _lift_gap(s0[i], s1[i], s0[j] + P, s1[j] + P))
        g = min(g, _lift_gap(s0[i], s1[i], s0[j] - P, s1[j] - P))
        return g
    # wrapping curve: the lift through segment i is periodic with period vector L*w and arc P
    if wx != 0:
        if sx % wx != 0:
            return np.inf
        k = sx // wx
    else:
        if sy % wy != 0:
            return np.inf
        k = sy // wy
    if sx != k * wx or sy != k * wy:
        return np.inf
    return _lift_gap(s0[i], s1[i], s0[j] + k * P, s1[j] + k * P)


@njit
def _close_pairs_kernel(
    a,
    b,
    seg_curve,
    s0,
    s1,
    perim,
    winding,
    L,
    n,
    start,
    order,
    cell,
    dist,
    arc_min,
    antiparallel_only,
    fill,
    out_i,
    out_j,
    out_s,
    out_d,
):
    """Find segment pairs closer than ``dist`` (see :func:`close_segment_pairs`).

    Dense table (``start`` has ``n * n + 1`` entries, one slot per cell): cell pairs are
    visited once each with the half stencil (0,0), (1,0), (-1,1), (0,1), (1,1) (needs
    ``n >= 3``), O(cells + M). Hashed table (fewer slots than cells, see
    :func:`_bin_segments_table`): every segment ``i`` visits the 3 x 3 periodic block of cells
    around its own (nine distinct cells) and pairs with the segments ``j > i`` binned there,
    comparing true cell keys, O(M) whatever the number of cells — that is
    :func:`_close_pairs_subset_kernel` with every segment in the subset. (The pair test is
    written out in both kernels: a helper returning a tuple is not inlined and costs 2x.) With
    ``fill`` False only counts; otherwise also writes the first ``len(out_i)`` pairs into
    ``out_*``. Returns the number of pairs.
    """
    m = a.shape[0]
    T = start.shape[0] - 1
    if T != n * n:
        # hashed table: every segment in the subset (a pair from its smaller index, in index
        # order: the same pairs in the same order as a loop over i < j)
        return _close_pairs_subset_kernel(
            a, b, seg_curve, s0, s1, perim, winding, L, n, start, order, cell, dist, arc_min,
            antiparallel_only, np.arange(m), np.ones(m, np.int64), fill, out_i, out_j, out_s,
            out_d,
        )  # fmt: skip
    d2max = dist * dist
    hl = np.empty(m)
    mx = np.empty(m)
    my = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
        mx[k] = 0.5 * (a[k, 0] + b[k, 0])
        my[k] = 0.5 * (a[k, 1] + b[k, 1])
    cnt = 0
    # cell-sorted copies of what the candidate test reads (midpoint, half length,
    # direction): the inner loops walk contiguous memory
    smx = np.empty(m)
    smy = np.empty(m)
    shl = np.empty(m)
    stx = np.empty(m)
    sty = np.empty(m)
    for q in range(m):
        p = order[q]
        smx[q] = mx[p]
        smy[q] = my[p]
        shl[q] = hl[p]
        stx[q] = b[p, 0] - a[p, 0]
        sty[q] = b[p, 1] - a[p, 1]
    offx = np.array([0, 1, -1, 0, 1])
    offy = np.array([0, 0, 1, 1, 1])
    for cy in range(n):
        for cx in range(n):
            c0 = cy * n + cx
            lo0 = start[c0]
            hi0 = start[c0 + 1]
            if lo0 == hi0:
                continue
            for kk in range(5):
                c1 = ((cy + offy[kk]) % n) * n + (cx + offx[kk]) % n
                hi1 = start[c1 + 1]
                for q in range(lo0, hi0):
                    p = order[q]
                    qmx = smx[q]
                    qmy = smy[q]
                    qhl = shl[q] + dist
                    qtx = stx[q]
                    qty = sty[q]
                    r0 = q + 1 if kk == 0 else start[c1]
                    for r in range(r0, hi1):
                        # the cheap conjunctive tests first (same results, fewer exact
                        # distances); the direction test needs no period shift: first
                        if antiparallel_only and qtx * stx[r] + qty * sty[r] > 0.0:
                            continue
                        t = order[r]
                        if p < t:
                            i = p
                            j = t
                            dxm = qmx - smx[r]
                            dym = qmy - smy[r]
                        else:
                            i = t
                            j = p
                            dxm = smx[r] - qmx
                            dym = smy[r] - qmy
                        sx = _period(dxm, L)
                        sy = _period(dym, L)
                        ox = sx * L
                        oy = sy * L
                        ex = dxm - ox
                        ey = dym - oy
                        rr = (qhl + shl[r]) * (1.0 + 1e-12)  # (a prefilter: never tighter)
                        if ex * ex + ey * ey >= rr * rr:
                            continue
                        if seg_curve[i] == seg_curve[j]:
                            g = _same_curve_gap(i, j, sx, sy, seg_curve[i], s0, s1, perim, winding)
                            if g < arc_min:
                                continue
                        d2 = _seg_seg_dist2(
                            a[i, 0], a[i, 1], b[i, 0], b[i, 1], a[j, 0] + ox, a[j, 1] + oy, b[j, 0] + ox, b[j, 1] + oy
                        )  # fmt: skip
                        if d2 >= d2max:
                            continue
                        if fill and cnt < out_i.shape[0]:
                            out_i[cnt] = i
                            out_j[cnt] = j
                            out_s[cnt, 0] = sx
                            out_s[cnt, 1] = sy
                            out_d[cnt] = math.sqrt(d2)
                        cnt += 1
    return cnt


@njit
def _close_pairs_subset_kernel(
    a,
    b,
    seg_curve,
    s0,
    s1,
    perim,
    winding,
    L,
    n,
    start,
    order,
    cell,
    dist,
    arc_min,
    antiparallel_only,
    sub,
    in_sub,
    fill,
    out_i,
    out_j,
    out_s,
    out_d,
):
    """:func:`_close_pairs_kernel` restricted to the pairs with at least one segment in
    ``sub`` (int64 segment indices; ``in_sub`` (M,) int64 is 1 on them): each such segment
    queries the 3 x 3 cells around its own, O(len(sub)) after the O(M) binning. A pair with
    both segments in ``sub`` is taken from its smaller index only. Dense and hashed tables
    alike (the slot of a cell comes from :func:`_bucket`)."""
    m = a.shape[0]
    T = start.shape[0] - 1
    d2max = dist * dist
    hl = np.empty(m)
    mx = np.empty(m)
    my = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
        mx[k] = 0.5 * (a[k, 0] + b[k, 0])
        my[k] = 0.5 * (a[k, 1] + b[k, 1])
    cnt = 0
    for q0 in range(sub.shape[0]):
        p = sub[q0]
        ci = cell[p]
        cix = ci % n
        ciy = ci // n
        for dyc in range(-1, 2):
            ny = (ciy + dyc) % n
            for dxc in range(-1, 2):
                nx = (cix + dxc) % n
                key = ny * n + nx
                sl = _bucket(nx, ny, n, T)
                for q in range(start[sl], start[sl + 1]):
                    t = order[q]
                    if t == p or cell[t] != key:
                        continue
                    if in_sub[t] and t < p:
                        continue
                    if p < t:
                        i = p
                        j = t
                    else:
                        i = t
                        j = p
                    sx = _period(mx[i] - mx[j], L)
                    sy = _period(my[i] - my[j], L)
                    ox = sx * L
                    oy = sy * L
                    ex = mx[i] - mx[j] - ox
                    ey = my[i] - my[j] - oy
                    rr = hl[i] + hl[j] + dist
                    if ex * ex + ey * ey >= rr * rr:
                        continue
                    if antiparallel_only:
                        dot = (b[i, 0] - a[i, 0]) * (b[j, 0] - a[j, 0]) + (b[i, 1] - a[i, 1]) * (
                            b[j, 1] - a[j, 1]
                        )
                        if dot > 0.0:
                            continue
                    if seg_curve[i] == seg_curve[j]:
                        g = _same_curve_gap(i, j, sx, sy, seg_curve[i], s0, s1, perim, winding)
                        if g < arc_min:
                            continue
                    d2 = _seg_seg_dist2(
                        a[i, 0], a[i, 1], b[i, 0], b[i, 1], a[j, 0] + ox, a[j, 1] + oy, b[j, 0] + ox, b[j, 1] + oy
                    )  # fmt: skip
                    if d2 >= d2max:
                        continue
                    if fill and cnt < out_i.shape[0]:
                        out_i[cnt] = i
                        out_j[cnt] = j
                        out_s[cnt, 0] = sx
                        out_s[cnt, 1] = sy
                        out_d[cnt] = math.sqrt(d2)
                    cnt += 1
    return cnt


@njit
def _crossing_kernel(
    a, b, seg_curve, offsets, winding, L, n, start, order, cell, fill, out_i, out_j, out_s
):
    """Find pairs of non-adjacent segments that intersect (touching counts)."""
    m = a.shape[0]
    T = start.shape[0] - 1
    dense = T == n * n
    hl = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
    cnt = 0
    for i in range(m):
        ci = cell[i]
        cix = ci % n
        ciy = ci // n
        mix = 0.5 * (a[i, 0] + b[i, 0])
        miy = 0.5 * (a[i, 1] + b[i, 1])
        for dyc in range(-1, 2):
            for dxc in range(-1, 2):
                nx = (cix + dxc) % n
                ny = (ciy + dyc) % n
                key = ny * n + nx
                cc = _bucket(nx, ny, n, T)
                for q in range(start[cc], start[cc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    if not dense and cell[j] != key:
                        continue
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
                        f = offsets[c]
                        last = offsets[c + 1] - 1
                        if j == i + 1 and sx == 0 and sy == 0:
                            continue
                        if i == f and j == last and sx == -winding[c, 0] and sy == -winding[c, 1]:
                            continue
                    ox = sx * L
                    oy = sy * L
                    if _segments_intersect(
                        a[i, 0],
                        a[i, 1],
                        b[i, 0],
                        b[i, 1],
                        a[j, 0] + ox,
                        a[j, 1] + oy,
                        b[j, 0] + ox,
                        b[j, 1] + oy,
                    ):
                        if fill:
                            out_i[cnt] = i
                            out_j[cnt] = j
                            out_s[cnt, 0] = sx
                            out_s[cnt, 1] = sy
                        cnt += 1
    return cnt


@njit
def _seg_dist_many(a, b, c, d):
    """Distances between segment rows a[k]-b[k] and c[k]-d[k], shape (K,)."""
    k = a.shape[0]
    out = np.empty(k)
    for q in range(k):
        out[q] = math.sqrt(
            _seg_seg_dist2(a[q, 0], a[q, 1], b[q, 0], b[q, 1], c[q, 0], c[q, 1], d[q, 0], d[q, 1])
        )
    return out


@njit
def _segment_table_kernel(pts, off, shift, b, length, s0, s1, curve, perim):
    """Fill the segment table of :func:`segment_table` in one pass: ``b`` (M, 2) segment ends,
    ``length``/``s0``/``s1`` (M,) length and arc interval along its curve, ``curve`` (M,),
    ``perim`` (n,); ``shift`` (n, 2) is ``L * winding``."""
    n = off.shape[0] - 1
    for c in range(n):
        o0 = off[c]
        o1 = off[c + 1]
        s = 0.0
        for k in range(o0, o1):
            if k == o1 - 1:
                bx = pts[o0, 0] + shift[c, 0]
                by = pts[o0, 1] + shift[c, 1]
            else:
                bx = pts[k + 1, 0]
                by = pts[k + 1, 1]
            b[k, 0] = bx
            b[k, 1] = by
            dx = bx - pts[k, 0]
            dy = by - pts[k, 1]
            ell = math.sqrt(dx * dx + dy * dy)
            length[k] = ell
            s0[k] = s
            s += ell
            s1[k] = s
            curve[k] = c
        perim[c] = s


@njit
def _curve_summary_kernel(pts, off, shift, box, area, perim):
    """One pass over the markers: per curve ``c`` the bounding box ``box[c] = (xmin, xmax,
    ymin, ymax)`` of its markers and of its closing end ``points[first] + shift[c]`` (so it
    contains every segment, unwrapped), the signed area (shoelace with the winding term, as
    :func:`sharpfront._geometry_kernels._signed_areas`) and the length (as
    :func:`_segment_table_kernel`)."""
    _curve_summary_masked(pts, off, shift, np.zeros(0, np.int64), box, area, perim)


@njit
def _curve_summary_masked(pts, off, shift, skip, box, area, perim):
    """:func:`_curve_summary_kernel` for the curves with ``skip[c] == 0`` only (``skip``
    (n,) int64, or empty: every curve); the others' rows are left as they are."""
    n = off.shape[0] - 1
    masked = skip.shape[0] == n
    for c in range(n):
        if masked and skip[c]:
            continue
        o0 = off[c]
        o1 = off[c + 1]
        wx = shift[c, 0]
        wy = shift[c, 1]
        if o1 == o0:
            box[c, 0] = box[c, 1] = box[c, 2] = box[c, 3] = np.nan
            area[c] = 0.0
            perim[c] = 0.0
            continue
        x0 = pts[o0, 0]
        y0 = pts[o0, 1]
        xlo = xhi = x0
        ylo = yhi = y0
        s = 0.0
        a = 0.0
        for k in range(o0, o1):
            px = pts[k, 0]
            py = pts[k, 1]
            if k == o1 - 1:
                qx = x0 + wx
                qy = y0 + wy
            else:
                qx = pts[k + 1, 0]
                qy = pts[k + 1, 1]
            xlo = min(xlo, qx)
            xhi = max(xhi, qx)
            ylo = min(ylo, qy)
            yhi = max(yhi, qy)
            a += px * qy - py * qx
            dx = qx - px
            dy = qy - py
            s += math.sqrt(dx * dx + dy * dy)
        box[c, 0] = xlo
        box[c, 1] = xhi
        box[c, 2] = ylo
        box[c, 3] = yhi
        area[c] = 0.5 * (a + x0 * wy - y0 * wx)
        perim[c] = s


@njit
def _periodic_overlap(lo_a, hi_a, lo_b, hi_b, pad, L):
    """Whether ``[lo_a - pad, hi_a + pad]`` meets ``[lo_b, hi_b] + k L`` for some integer k."""
    klo = math.ceil((lo_a - pad - hi_b) / L)
    khi = math.floor((hi_a + pad - lo_b) / L)
    return klo <= khi


@njit
def _boxes_close(box, q, c, pad, L):
    """Whether the boxes of curves q and c come within ``pad`` in both axes for one period
    shift (a necessary condition for two of their segments to be closer than ``pad``)."""
    return _periodic_overlap(box[q, 0], box[q, 1], box[c, 0], box[c, 1], pad, L) and (
        _periodic_overlap(box[q, 2], box[q, 3], box[c, 2], box[c, 3], pad, L)
    )


@njit
def _cell_range(lo, hi, inv, ng):
    """First cell and count of the cells (per axis, periodic) that ``[lo, hi]`` covers."""
    i0 = int(math.floor(lo * inv))
    i1 = int(math.floor(hi * inv))
    cnt = i1 - i0 + 1
    if cnt >= ng:
        return 0, ng
    return i0 % ng, cnt


@njit
def _near_curves_kernel(box, Q, pad, L, mark):
    """Mark (``mark[c] = 1``, ``mark`` (n,) int64 zeros on entry) the curves of ``Q`` and every
    curve whose box comes within ``pad`` of the box of a curve of ``Q`` (:func:`_boxes_close`).

    The boxes are registered on a coarse periodic grid of about ``n`` cells (a box covering
    more than 64 cells goes to a list tested against every query instead); each query box,
    grown by ``pad`` and one cell each side, visits its cells. O(n + cells covered) to build,
    O(candidates) per query: no work proportional to the markers.
    """
    n = box.shape[0]
    ng = max(1, int(math.sqrt(n)))
    inv = ng / L
    big_cells = 64
    cnt = np.zeros(ng * ng + 1, np.int64)
    bx0 = np.empty(n, np.int64)
    bnx = np.empty(n, np.int64)
    by0 = np.empty(n, np.int64)
    bny = np.empty(n, np.int64)
    n_big = 0
    for c in range(n):
        if not (box[c, 0] <= box[c, 1]):  # empty curve
            bnx[c] = 0
            bny[c] = 0
            continue
        bx0[c], bnx[c] = _cell_range(box[c, 0], box[c, 1], inv, ng)
        by0[c], bny[c] = _cell_range(box[c, 2], box[c, 3], inv, ng)
        if bnx[c] * bny[c] > big_cells:
            n_big += 1
            continue
        for u in range(bny[c]):
            iy = by0[c] + u
            if iy >= ng:
                iy -= ng
            for v in range(bnx[c]):
                ix = bx0[c] + v
                if ix >= ng:
                    ix -= ng
                cnt[iy * ng + ix + 1] += 1
    start = np.empty(ng * ng + 1, np.int64)
    start[0] = 0
    for k in range(ng * ng):
        start[k + 1] = start[k] + cnt[k + 1]
    fill = start[:-1].copy()
    items = np.empty(start[ng * ng], np.int64)
    big = np.empty(n_big, np.int64)
    nb = 0
    for c in range(n):
        if bnx[c] * bny[c] == 0:
            continue
        if bnx[c] * bny[c] > big_cells:
            big[nb] = c
            nb += 1
            continue
        for u in range(bny[c]):
            iy = by0[c] + u
            if iy >= ng:
                iy -= ng
            for v in range(bnx[c]):
                ix = bx0[c] + v
                if ix >= ng:
                    ix -= ng
                k = iy * ng + ix
                items[fill[k]] = c
                fill[k] += 1
    for t in range(Q.shape[0]):
        mark[Q[t]] = 1
    for t in range(Q.shape[0]):
        q = Q[t]
        if not (box[q, 0] <= box[q, 1]):
            continue
        s = 1.0 / inv
        qx0, qnx = _cell_range(box[q, 0] - pad - s, box[q, 1] + pad + s, inv, ng)
        qy0, qny = _cell_range(box[q, 2] - pad - s, box[q, 3] + pad + s, inv, ng)
        if qnx * qny >= n:
            for c in range(n):
                if mark[c] == 0 and bnx[c] * bny[c] > 0 and _boxes_close(box, q, c, pad, L):
                    mark[c] = 1
            continue
        for u in range(qny):
            iy = qy0 + u
            if iy >= ng:
                iy -= ng
            for v in range(qnx):
                ix = qx0 + v
                if ix >= ng:
                    ix -= ng
                k = iy * ng + ix
                for r in range(start[k], start[k + 1]):
                    c = items[r]
                    if mark[c] == 0 and _boxes_close(box, q, c, pad, L):
                        mark[c] = 1
        for r in range(nb):
            c = big[r]
            if mark[c] == 0 and _boxes_close(box, q, c, pad, L):
                mark[c] = 1


@njit
def _gather_segments_kernel(pts, off, shift, S, a, b, curve, s0, s1, perim, glob):
    """The rows of :func:`_segment_table_kernel` for the curves ``S`` (increasing) only, packed:
    ``a``, ``b`` (k, 2), ``curve`` (k,) (global curve index), ``s0``, ``s1`` (k,), ``glob``
    (k,) the global segment index of each row (increasing); ``perim`` (n,) gets the lengths of
    the curves of ``S``. Same arithmetic as the full table (bit-identical rows). Returns the
    largest segment length."""
    r = 0
    lmax = 0.0
    for t in range(S.shape[0]):
        c = S[t]
        o0 = off[c]
        o1 = off[c + 1]
        s = 0.0
        for k in range(o0, o1):
            if k == o1 - 1:
                bx = pts[o0, 0] + shift[c, 0]
                by = pts[o0, 1] + shift[c, 1]
            else:
                bx = pts[k + 1, 0]
                by = pts[k + 1, 1]
            a[r, 0] = pts[k, 0]
            a[r, 1] = pts[k, 1]
            b[r, 0] = bx
            b[r, 1] = by
            dx = bx - pts[k, 0]
            dy = by - pts[k, 1]
            ell = math.sqrt(dx * dx + dy * dy)
            if ell > lmax:
                lmax = ell
            s0[r] = s
            s += ell
            s1[r] = s
            curve[r] = c
            glob[r] = k
            r += 1
        perim[c] = s
    return lmax


# small closed curves of the query set: their pairs with themselves are found by a direct loop
# over the curve's own (contiguous) packed segments instead of the hash, whose 3 x 3 cells are
# mostly filled with the curve's neighbours along itself (about 95 % of the hash candidates
# that pass the midpoint test in a coarsening run, nearly all rejected by the arc criterion)
_SELF_LOOP_MAX = 96


_SINK_BATCH = 4096  # candidate pairs buffered before the pair test runs on them


@njit
def _pair_sink(
    ci, cj, csx, csy, nc, a, b, seg_curve, s0, s1, perim, winding, L, d2max, arc_min, d, sgn,
    esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d, cnt, flag,
):  # fmt: skip
    """The pair test and limit sink of :func:`_local_limits_kernel` for the first ``nc``
    buffered candidates ``ci[r] < cj[r]`` (``cj`` shifted by ``(csx, csy)`` periods) that
    passed the midpoint prefilter; returns the updated count of returned pairs. The loops
    that find candidates only buffer them (a call per pair would cost more than the test:
    numba passes and reference-counts every array argument). ``flag`` (k,): the
    :func:`_self_loop_flags` of the packed segments; a pair of a flagged curve with itself
    skips the arc criterion here (its finder applied it)."""
    for r in range(nc):
        i = ci[r]
        j = cj[r]
        sx = csx[r]
        sy = csy[r]
        ox = sx * L
        oy = sy * L
        x = seg_curve[i]
        y = seg_curve[j]
        if x == y and flag[i] == 0:
            # the arc criterion first: the commonest rejection (filters commute); the pairs
            # of a flagged curve with itself (:func:`_self_loop_flags`) passed the same test
            # (written out for shift 0) before they were buffered
            g = _same_curve_gap(i, j, sx, sy, x, s0, s1, perim, winding)
            if g < arc_min:
                continue
        dot = (b[i, 0] - a[i, 0]) * (b[j, 0] - a[j, 0]) + (b[i, 1] - a[i, 1]) * (b[j, 1] - a[j, 1])
        facing = dot <= 0.0
        sel = facing and (esc_mode == 2 or (esc_mode == 1 and x != y and sgn[x] * sgn[y] < 0.0))
        # a pair that can lower neither limit nor come back is skipped before its exact
        # distance: g >= gb, the distance of the two segments' boxes, and s >= (gb - d/2)/2
        # ((gb - d)/2 when selected), floored (same results: the limits only decrease)
        gx = max(
            min(a[i, 0], b[i, 0]) - max(a[j, 0], b[j, 0]) - ox,
            min(a[j, 0], b[j, 0]) + ox - max(a[i, 0], b[i, 0]),
            0.0,
        )
        gy = max(
            min(a[i, 1], b[i, 1]) - max(a[j, 1], b[j, 1]) - oy,
            min(a[j, 1], b[j, 1]) + oy - max(a[i, 1], b[i, 1]),
            0.0,
        )
        gb = math.sqrt(gx * gx + gy * gy) * (1.0 - 1e-12)
        if not (facing and gb < window):
            slb = 0.5 * (gb - d) if sel else 0.5 * (gb - 0.5 * d)
            if slb < floor_:
                slb = floor_
            if U[x] + slb >= lim[x] and U[y] + slb >= lim[y]:
                continue
        d2 = _seg_seg_dist2(
            a[i, 0], a[i, 1], b[i, 0], b[i, 1], a[j, 0] + ox, a[j, 1] + oy, b[j, 0] + ox, b[j, 1] + oy
        )  # fmt: skip
        if d2 >= d2max:
            continue
        g = math.sqrt(d2)
        s = 0.5 * (g - 0.5 * d)
        if sel and g >= window:
            s = min(s, 0.5 * (g - d))
        if s < floor_:
            s = floor_
        v = U[x] + s
        if v < lim[x]:
            lim[x] = v
        v = U[y] + s
        if v < lim[y]:
            lim[y] = v
        if facing and g < window:
            if cnt < out_i.shape[0]:
                out_i[cnt] = i
                out_j[cnt] = j
                out_s[cnt, 0] = sx
                out_s[cnt, 1] = sy
                out_d[cnt] = g
            cnt += 1
    return cnt


@njit
def _self_loop_flags(seg_curve, winding, in_sub, mx, my, L, cx, cy, cell, n):
    """Per packed segment (``seg_curve`` grouped by curve, as :func:`_gather_segments_kernel`
    packs it): 1 when its curve is queried (``in_sub``), closed (winding 0), has at most
    ``_SELF_LOOP_MAX`` segments and its segment midpoints ``mx``, ``my`` span less than
    ``L / 4`` in both axes (so every pair of its segments has period shift 0, see
    :func:`_period`): its pairs with itself go to :func:`_self_pairs`. Also writes the cell
    coordinates ``cx``, ``cy`` (k,) of every segment."""
    k = seg_curve.shape[0]
    flag = np.zeros(k, np.int64)
    q = 0.25 * L
    r0 = 0
    while r0 < k:
        c = seg_curve[r0]
        r1 = r0 + 1
        while r1 < k and seg_curve[r1] == c:
            r1 += 1
        if in_sub[r0] and winding[c, 0] == 0 and winding[c, 1] == 0:
            xlo = xhi = mx[r0]
            ylo = yhi = my[r0]
            for r in range(r0 + 1, r1):
                xlo = min(xlo, mx[r])
                xhi = max(xhi, mx[r])
                ylo = min(ylo, my[r])
                yhi = max(yhi, my[r])
            if xhi - xlo < q and yhi - ylo < q:
                f = 1 if r1 - r0 <= _SELF_LOOP_MAX else 2
                for r in range(r0, r1):
                    flag[r] = f
        r0 = r1
    for r in range(k):
        cyr = cell[r] // n
        cy[r] = cyr
        cx[r] = cell[r] - cyr * n
    return flag


@njit(inline="always")
def _adjacent(u, v, n):
    """Whether periodic cell coordinates u and v (in [0, n)) differ by at most one."""
    e = u - v
    if e < 0:
        e = -e
    return e <= 1 or e == n - 1


@njit
def _self_pairs(
    a, b, seg_curve, s0, s1, perim, winding, L, n, mx, my, hl, cx, cy, flag, dist, arc_min, d,
    sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d, cnt, ci, cj, csx, csy,
    nc,
):  # fmt: skip
    """The pairs of each flagged curve (:func:`_self_loop_flags`) with itself: the pairs
    ``i < j`` of its contiguous packed segments that the hash would visit (midpoints in
    adjacent cells, shift 0 (flagged curves span less than L/4), the same midpoint
    prefilter) and that pass the arc criterion of distant parts, added to the ``nc``
    candidates already buffered; all of them then go through :func:`_pair_sink`. Returns
    the final count of returned pairs.

    The arc criterion is that of :func:`_same_curve_gap` at shift 0, written out: for
    ``i < j`` the gap is ``min(s0[j] - s1[i], s0[i] - (s1[j] - P))`` (the third lift,
    ``s0[j] + P - s1[i]``, is never smaller), and both terms are monotone in ``j``, so the
    pairs at arc gap ``>= arc_min`` are one contiguous range of ``j`` per ``i``: a curve of
    m segments costs O(m^2 / 2) cheap tests at most, and nothing for its neighbours along
    itself (most of what the hash visits)."""
    k = a.shape[0]
    d2max = dist * dist
    r0 = 0
    while r0 < k:
        c = seg_curve[r0]
        r1 = r0 + 1
        while r1 < k and seg_curve[r1] == c:
            r1 += 1
        if flag[r0] == 1:
            P = perim[c]
            for i in range(r0, r1):
                mxi = mx[i]
                myi = my[i]
                hli = hl[i]
                s1i = s1[i]
                s0i = s0[i]
                j = i + 1
                while j < r1 and s0[j] - s1i < arc_min:
                    j += 1
                while j < r1 and s0i - (s1[j] - P) >= arc_min:
                    ex = mxi - mx[j]
                    ey = myi - my[j]
                    rr = hli + hl[j] + dist
                    if ex * ex + ey * ey < rr * rr and (
                        _adjacent(cx[i], cx[j], n) and _adjacent(cy[i], cy[j], n)
                    ):
                        ci[nc] = i
                        cj[nc] = j
                        csx[nc] = 0
                        csy[nc] = 0
                        nc += 1
                        if nc == _SINK_BATCH:
                            cnt = _pair_sink(
                                ci, cj, csx, csy, nc, a, b, seg_curve, s0, s1, perim, winding,
                                L, d2max, arc_min, d, sgn, esc_mode, window, floor_, U, lim,
                                out_i, out_j, out_s, out_d, cnt, flag,
                            )  # fmt: skip
                            nc = 0
                    j += 1
        r0 = r1
    return _pair_sink(
        ci, cj, csx, csy, nc, a, b, seg_curve, s0, s1, perim, winding, L, d2max, arc_min, d,
        sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d, cnt, flag,
    )  # fmt: skip


@njit
def _local_limits_kernel(
    a,
    b,
    seg_curve,
    s0,
    s1,
    perim,
    winding,
    L,
    n,
    start,
    order,
    cell,
    dist,
    arc_min,
    sub,
    in_sub,
    d,
    sgn,
    esc_mode,
    window,
    floor_,
    U,
    lim,
    out_i,
    out_j,
    out_s,
    out_d,
):
    """The pair loop of :func:`_close_pairs_subset_kernel` (all directions) with the limit
    update of :meth:`sharpfront.topology.Topology.check_local` as its sink, so that the pairs
    within ``dist`` (= R) need not be returned: for every pair (curves x, y, gap g)

    ``lim[z] = min(lim[z], U[z] + max(s, floor_))``, z = x, y, with ``s = (g - d/2)/2``, and
    ``s = min(s, (g - d)/2)`` for a *selected* pair at ``g >= window`` (``esc_mode`` 1: facing
    pairs of two different curves with ``sgn[x] sgn[y] < 0`` (closed loops of opposite
    orientation; ``sgn`` is 0 on wrapping curves); 2: every facing pair; 0: none).

    Only the facing pairs with ``g < window`` (contacts and the escape window, which the caller
    refines) are written to ``out_*`` (the first ``len(out_i)``); returns their number. The
    updates are minima, so a second call (after an overflow) changes nothing more. The pairs
    of a small closed queried curve with itself come from :func:`_self_pairs` (the same
    pairs: the hash skips them); the candidates that pass the midpoint
    prefilter are buffered and tested by :func:`_pair_sink`.
    ``a``/``b``/``seg_curve``/... are packed grouped by curve (:func:`_gather_segments_kernel`).
    """
    m = a.shape[0]
    T = start.shape[0] - 1
    d2max = dist * dist
    hl = np.empty(m)
    mx = np.empty(m)
    my = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
        mx[k] = 0.5 * (a[k, 0] + b[k, 0])
        my[k] = 0.5 * (a[k, 1] + b[k, 1])
    cx = np.empty(m, np.int64)
    cy = np.empty(m, np.int64)
    flag = _self_loop_flags(seg_curve, winding, in_sub, mx, my, L, cx, cy, cell, n)
    cnt = 0
    nc = 0
    ci = np.empty(_SINK_BATCH, np.int64)
    cj = np.empty(_SINK_BATCH, np.int64)
    csx = np.empty(_SINK_BATCH, np.int64)
    csy = np.empty(_SINK_BATCH, np.int64)
    # the candidates of the 3 x 3 cells around a query's cell (true cell keys checked),
    # copied once per run of queries in the same cell (consecutive segments of a curve mostly
    # share theirs): the queries then loop over contiguous copies
    cand = np.empty(m, np.int64)
    cmx = np.empty(m)
    cmy = np.empty(m)
    chl = np.empty(m)
    ccur = np.empty(m, np.int64)
    cins = np.empty(m, np.int64)
    ncand = 0
    last = -1
    for q0 in range(sub.shape[0]):
        p = sub[q0]
        xp = seg_curve[p]
        fp = flag[p]
        Pp = perim[xp]
        if cell[p] != last:
            last = cell[p]
            ncand = 0
            cix = cx[p]
            ciy = cy[p]
            for dyc in range(-1, 2):
                ny = ciy + dyc
                if ny < 0:
                    ny += n
                elif ny >= n:
                    ny -= n
                for dxc in range(-1, 2):
                    nx = cix + dxc
                    if nx < 0:
                        nx += n
                    elif nx >= n:
                        nx -= n
                    key = ny * n + nx
                    sl = _bucket(nx, ny, n, T)
                    for q in range(start[sl], start[sl + 1]):
                        t = order[q]
                        if cell[t] != key:
                            continue
                        cand[ncand] = t
                        cmx[ncand] = mx[t]
                        cmy[ncand] = my[t]
                        chl[ncand] = hl[t]
                        ccur[ncand] = seg_curve[t]
                        cins[ncand] = in_sub[t]
                        ncand += 1
        pmx = mx[p]
        pmy = my[p]
        phl = hl[p]
        for u in range(ncand):
            t = cand[u]
            if t == p:
                continue
            if cins[u] and t < p:
                continue
            if fp == 1 and ccur[u] == xp:
                continue  # _self_pairs
            if p < t:
                i = p
                j = t
                dxm = pmx - cmx[u]
                dym = pmy - cmy[u]
            else:
                i = t
                j = p
                dxm = cmx[u] - pmx
                dym = cmy[u] - pmy
            sx = _period(dxm, L)
            sy = _period(dym, L)
            ex = dxm - sx * L
            ey = dym - sy * L
            rr = phl + chl[u] + dist
            if ex * ex + ey * ey >= rr * rr:
                continue
            if fp == 2 and ccur[u] == xp:
                # a large closed curve with itself (shift 0): the arc criterion of
                # _self_pairs here, before the buffer (exactly _pair_sink's test)
                if s0[j] - s1[i] < arc_min or s0[i] - (s1[j] - Pp) < arc_min:
                    continue
            ci[nc] = i
            cj[nc] = j
            csx[nc] = sx
            csy[nc] = sy
            nc += 1
            if nc == _SINK_BATCH:
                cnt = _pair_sink(
                    ci, cj, csx, csy, nc, a, b, seg_curve, s0, s1, perim, winding, L, d2max,
                    arc_min, d, sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s,
                    out_d, cnt, flag,
                )  # fmt: skip
                nc = 0
    return _self_pairs(
        a, b, seg_curve, s0, s1, perim, winding, L, n, mx, my, hl, cx, cy, flag, dist, arc_min,
        d, sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d, cnt, ci, cj, csx,
        csy, nc,
    )  # fmt: skip


@njit
def _full_limits_kernel(
    a, b, seg_curve, s0, s1, perim, winding, L, n, start, order, cell, dist, arc_min, d, sgn,
    esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d,
):  # fmt: skip
    """:func:`_local_limits_kernel` with every segment in the query set, on a dense table
    (``start`` has ``n * n + 1`` entries): the cell pairs of the half stencil of
    :func:`_close_pairs_kernel` (each segment pair once, cell-sorted copies of what the
    candidate test reads), the same pair test (:func:`_pair_sink`), the same limit sink and
    the same returned pairs (in another order; the caller sorts); the small closed curves'
    pairs with themselves from :func:`_self_pairs`, as in the subset loop. The check of every
    curve (start of a run, interrupts) costs about half the subset loop's."""
    m = a.shape[0]
    d2max = dist * dist
    hl = np.empty(m)
    mx = np.empty(m)
    my = np.empty(m)
    for k in range(m):
        hl[k] = 0.5 * math.sqrt((b[k, 0] - a[k, 0]) ** 2 + (b[k, 1] - a[k, 1]) ** 2)
        mx[k] = 0.5 * (a[k, 0] + b[k, 0])
        my[k] = 0.5 * (a[k, 1] + b[k, 1])
    cxs = np.empty(m, np.int64)
    cys = np.empty(m, np.int64)
    flag = _self_loop_flags(seg_curve, winding, np.ones(m, np.int64), mx, my, L, cxs, cys, cell, n)
    smx = np.empty(m)
    smy = np.empty(m)
    shl = np.empty(m)
    scur = np.empty(m, np.int64)
    sfl = np.empty(m, np.int64)
    for q in range(m):
        p = order[q]
        smx[q] = mx[p]
        smy[q] = my[p]
        shl[q] = hl[p]
        scur[q] = seg_curve[p]
        sfl[q] = flag[p]
    offx = np.array([0, 1, -1, 0, 1])
    offy = np.array([0, 0, 1, 1, 1])
    cnt = 0
    nc = 0
    ci = np.empty(_SINK_BATCH, np.int64)
    cj = np.empty(_SINK_BATCH, np.int64)
    csx = np.empty(_SINK_BATCH, np.int64)
    csy = np.empty(_SINK_BATCH, np.int64)
    for cy in range(n):
        for cx in range(n):
            c0 = cy * n + cx
            lo0 = start[c0]
            hi0 = start[c0 + 1]
            if lo0 == hi0:
                continue
            for kk in range(5):
                yy = cy + offy[kk]
                if yy >= n:
                    yy -= n
                xx = cx + offx[kk]
                if xx >= n:
                    xx -= n
                elif xx < 0:
                    xx += n
                c1 = yy * n + xx
                hi1 = start[c1 + 1]
                for q in range(lo0, hi0):
                    p = order[q]
                    xq = scur[q]
                    fq = sfl[q]
                    r0 = q + 1 if kk == 0 else start[c1]
                    for r in range(r0, hi1):
                        if fq == 1 and scur[r] == xq:
                            continue  # _self_pairs
                        t = order[r]
                        if p < t:
                            i = p
                            j = t
                            dxm = smx[q] - smx[r]
                            dym = smy[q] - smy[r]
                        else:
                            i = t
                            j = p
                            dxm = smx[r] - smx[q]
                            dym = smy[r] - smy[q]
                        sx = _period(dxm, L)
                        sy = _period(dym, L)
                        ex = dxm - sx * L
                        ey = dym - sy * L
                        rr = shl[q] + shl[r] + dist
                        if ex * ex + ey * ey >= rr * rr:
                            continue
                        if fq == 2 and scur[r] == xq:
                            # as in _local_limits_kernel
                            Pq = perim[xq]
                            if s0[j] - s1[i] < arc_min or s0[i] - (s1[j] - Pq) < arc_min:
                                continue
                        ci[nc] = i
                        cj[nc] = j
                        csx[nc] = sx
                        csy[nc] = sy
                        nc += 1
                        if nc == _SINK_BATCH:
                            cnt = _pair_sink(
                                ci, cj, csx, csy, nc, a, b, seg_curve, s0, s1, perim, winding, L,
                                d2max, arc_min, d, sgn, esc_mode, window, floor_, U, lim, out_i,
                                out_j, out_s, out_d, cnt, flag,
                            )  # fmt: skip
                            nc = 0
    return _self_pairs(
        a, b, seg_curve, s0, s1, perim, winding, L, n, mx, my, hl, cxs, cys, flag, dist,
        arc_min, d, sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d, cnt, ci,
        cj, csx, csy, nc,
    )  # fmt: skip


@njit
def _grid_size_k(L, cell_min):
    """:func:`grid_size` (no cap argument), compiled."""
    n = int(math.floor(L / cell_min))
    if n < 1:
        n = 1
    return min(n, 1 << 26)


@njit
def _table_slots_k(n, m):
    """:func:`table_slots`, compiled."""
    if n * n <= 8 * m + 4096:
        return n * n
    T = 64
    while T < 2 * m:
        T *= 2
    return T


@njit
def _local_check_kernel(
    pts, off, winding, L, Q, U, lim, R, d, arc_min, esc_mode, window, floor_, area, perim,
    out_i, out_j, out_s, out_d, out_c, sbox, sarea, sperim, have, slack, van_area,
    min_markers, nvan,
):  # fmt: skip
    """The whole of :func:`local_check` in one call (see there): writes ``area``/``perim``
    (n,), updates ``lim``, and writes the facing pairs below ``window`` (global segment
    indices, shift, gap, curves) into ``out_*``; returns their number (-1: box too small).

    ``have`` (n,) int64, or empty: the curves with ``have[c] != 0`` take their box, area and
    length from ``sbox`` (n, 4) ``(xmin, ymin, xmax, ymax)`` of the markers, ``sarea``,
    ``sperim`` (the box grown by the closing end ``points[first] + L * winding``), the others
    are measured here (one pass over their markers).

    The two steps around it that :meth:`sharpfront.topology.Topology.check_local` made in
    numpy are done here too: first ``lim[q] = U[q] + slack`` for ``q`` in ``Q`` (skipped for
    ``slack < 0``), and ``nvan[0]`` receives the number of curves that may be due for the
    circle law (``|area| < van_area`` or fewer than ``min_markers`` markers: the prefilter of
    ``Topology._vanish_candidates``, the same comparisons). A rerun after an overflow of
    ``out_*`` resets the limits of ``Q`` and lowers them to the same minima (the same
    result)."""
    n = off.shape[0] - 1
    if slack >= 0.0:
        for t in range(Q.shape[0]):
            lim[Q[t]] = U[Q[t]] + slack
    shift = np.empty((n, 2))
    for c in range(n):
        shift[c, 0] = L * winding[c, 0]
        shift[c, 1] = L * winding[c, 1]
    box = np.empty((n, 4))
    if have.shape[0] == n:
        for c in range(n):
            if have[c] == 0:
                continue
            o0 = off[c]
            if off[c + 1] == o0:
                box[c, 0] = box[c, 1] = box[c, 2] = box[c, 3] = np.nan
                area[c] = 0.0
                perim[c] = 0.0
                continue
            ex = pts[o0, 0] + shift[c, 0]
            ey = pts[o0, 1] + shift[c, 1]
            box[c, 0] = min(sbox[c, 0], ex)
            box[c, 1] = max(sbox[c, 2], ex)
            box[c, 2] = min(sbox[c, 1], ey)
            box[c, 3] = max(sbox[c, 3], ey)
            area[c] = sarea[c]
            perim[c] = sperim[c]
    _curve_summary_masked(pts, off, shift, have, box, area, perim)
    sgn = np.zeros(n)
    nv = 0
    for c in range(n):
        if winding[c, 0] == 0 and winding[c, 1] == 0:
            if area[c] > 0.0:
                sgn[c] = 1.0
            elif area[c] < 0.0:
                sgn[c] = -1.0
        if abs(area[c]) < van_area or off[c + 1] - off[c] < min_markers:
            nv += 1
    nvan[0] = nv
    mark = np.zeros(n, np.int64)
    pad = R * (1.0 + 1e-9) + 1e-9 * L
    _near_curves_kernel(box, Q, pad, L, mark)
    ns = 0
    k = 0
    for c in range(n):
        if mark[c]:
            ns += 1
            k += off[c + 1] - off[c]
    if k == 0:
        return 0
    S = np.empty(ns, np.int64)
    t = 0
    for c in range(n):
        if mark[c]:
            S[t] = c
            t += 1
    a = np.empty((k, 2))
    b = np.empty((k, 2))
    seg_curve = np.empty(k, np.int64)
    s0 = np.empty(k)
    s1 = np.empty(k)
    glob = np.empty(k, np.int64)
    perim_s = np.zeros(n)
    lmax = _gather_segments_kernel(pts, off, shift, S, a, b, seg_curve, s0, s1, perim_s, glob)
    ng = _grid_size_k(L, lmax + R)
    if ng < 3:
        return -1
    cell, start, order = _bin_segments_table(a, b, L, ng, _table_slots_k(ng, k))
    inq = np.zeros(n, np.int64)
    for t in range(Q.shape[0]):
        inq[Q[t]] = 1
    in_sub = np.empty(k, np.int64)
    nsub = 0
    for r in range(k):
        in_sub[r] = inq[seg_curve[r]]
        nsub += in_sub[r]
    sub = np.empty(nsub, np.int64)
    t = 0
    for r in range(k):
        if in_sub[r]:
            sub[t] = r
            t += 1
    if nsub == k and start.shape[0] == ng * ng + 1 and ng >= 3:
        # every segment is queried (the check of all curves): each pair once, dense table
        cnt = _full_limits_kernel(
            a, b, seg_curve, s0, s1, perim_s, winding, L, ng, start, order, cell, R, arc_min,
            d, sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d,
        )  # fmt: skip
    else:
        cnt = _local_limits_kernel(
            a, b, seg_curve, s0, s1, perim_s, winding, L, ng, start, order, cell, R, arc_min,
            sub, in_sub, d, sgn, esc_mode, window, floor_, U, lim, out_i, out_j, out_s, out_d,
        )  # fmt: skip
    for r in range(min(cnt, out_i.shape[0])):
        li = out_i[r]
        lj = out_j[r]
        out_c[r, 0] = seg_curve[li]
        out_c[r, 1] = seg_curve[lj]
        out_i[r] = glob[li]
        out_j[r] = glob[lj]
    return cnt


# ---------------------------------------------------------------------- public wrappers
def segment_table(front, buffers=None):
    """Endpoints, curve index and arc-length interval of every segment of a front.

    Parameters
    ----------
    front : FrontState
    buffers : dict, optional
        Workspace owned by the caller (start with ``{}``): the arrays are views of buffers
        kept there (grown by 1.25x when short), so repeated tables of a front of about the same
        size reuse memory instead of touching fresh pages (at 10^5 markers the first touch of
        new arrays costs several times the kernel). The views are valid until the next call
        with the same ``buffers``.

    Returns
    -------
    table : dict
        ``a``, ``b`` : ndarray, shape (M, 2) — segment start and end (unwrapped);
        ``curve`` : ndarray, shape (M,) int64 — curve of each segment;
        ``s0``, ``s1`` : ndarray, shape (M,) — arc length along its curve at start and end;
        ``perimeter`` : ndarray, shape (n,) — length of every curve;
        ``length`` : ndarray, shape (M,) — segment lengths.
    """
    pts = np.ascontiguousarray(front.points, dtype=np.float64)
    off = np.ascontiguousarray(front.offsets, dtype=np.int64)
    n = off.size - 1
    m = pts.shape[0]
    shift = np.ascontiguousarray(front.L * front.winding, dtype=np.float64).reshape(n, 2)
    if buffers is None:
        b = np.empty((m, 2))
        length = np.empty(m)
        s0 = np.empty(m)
        s1 = np.empty(m)
        curve = np.empty(m, np.int64)
        perimeter = np.zeros(n)
    else:
        if buffers.get("m", -1) < m:
            cap = max(m, int(1.25 * buffers.get("m", 0)))
            buffers.update(m=cap, b=np.empty((cap, 2)), length=np.empty(cap), s0=np.empty(cap),
                           s1=np.empty(cap), curve=np.empty(cap, np.int64))  # fmt: skip
        if buffers.get("n", -1) < n:
            cap = max(n, int(1.25 * buffers.get("n", 0)))
            buffers.update(n=cap, perimeter=np.empty(cap))
        b = buffers["b"][:m]
        length = buffers["length"][:m]
        s0 = buffers["s0"][:m]
        s1 = buffers["s1"][:m]
        curve = buffers["curve"][:m]
        perimeter = buffers["perimeter"][:n]
        perimeter[:] = 0.0
    _segment_table_kernel(pts, off, shift, b, length, s0, s1, curve, perimeter)
    return {
        "a": pts,
        "b": b,
        "curve": curve,
        "s0": s0,
        "s1": s1,
        "perimeter": perimeter,
        "length": length,
    }


def grid_size(L: float, cell_min: float, max_cells=None) -> int:
    """Cells per side ``n`` of the hash: the largest ``n`` with ``L / n >= cell_min``
    (``n >= 1``; optionally capped so that ``n**2 <= max_cells``).

    The table of :func:`_hash` is dense (one slot per cell) only while ``n**2`` is comparable
    to the number of segments, and hashed otherwise, so no cap is needed: cells stay as small
    as the contact test allows however large the box. Returns 1 or 2 only when the box is too
    small for a 3 x 3 stencil (see the callers).
    """
    if not (np.isfinite(cell_min) and cell_min > 0):
        raise ValueError(f"cell_min = {cell_min!r}; allowed range: finite cell_min > 0")
    n = max(1, int(math.floor(L / cell_min)))
    if max_cells is not None:
        n = max(1, min(n, int(math.isqrt(int(max_cells)))))
    # cell keys iy * n + ix and the hash products stay far inside int64
    return min(n, 1 << 26)


def table_slots(n: int, m: int) -> int:
    """Slots of the cell table for ``n x n`` cells and ``m`` segments: ``n**2`` (dense) when
    ``n**2 <= 8 m + 4096``, else the power of two ``>= 2 m`` (hashed; memory and set-up O(m)).
    The dense table is faster (neighbouring cells are neighbours in memory) while it is not
    much larger than the segment list."""
    if n * n <= 8 * m + 4096:
        return n * n
    return 1 << max(6, int(2 * m - 1).bit_length())


def _hash(table, L, cell_min):
    n = grid_size(L, cell_min)
    if n < 3:
        raise ValueError(
            f"box L = {L!r} is too small for the spatial hash: need L >= 3 * "
            f"(longest segment + contact distance) = {3 * cell_min!r}"
        )
    m = int(table["a"].shape[0])
    cell, start, order = _bin_segments_table(table["a"], table["b"], float(L), n, table_slots(n, m))
    return n, cell, start, order


def close_segment_pairs(
    front, distance, arc_min=None, antiparallel_only=False, table=None, curves=None
):
    r"""All pairs of segments closer than ``distance`` that are not neighbours along a curve.

    Parameters
    ----------
    front : FrontState
    distance : float
        Contact distance :math:`d > 0`; a pair is reported when the Euclidean distance between
        the closed segments (segment ``j`` shifted by the period vector ``L * shift``) is
        :math:`< d`.
    arc_min : float, optional
        Two segments of the same lift of one curve are reported only when the arc length between
        them (the shorter way round a closed loop) is :math:`\ge` ``arc_min``; default ``2 d``,
        which no pair on a round loop reaches (see docs/topology.md).
    antiparallel_only : bool
        Report only pairs whose directions have a non-positive dot product (facing fronts).
    table : dict, optional
        A precomputed :func:`segment_table` of ``front``.
    curves : array_like of int, optional
        Only the pairs with at least one segment on one of these curves (indices into the
        front); the query then costs O(their segments) after the O(M) binning.

    Returns
    -------
    i, j : ndarray, shape (K,), int64
        Segment (global marker) indices, ``i < j``.
    shift : ndarray, shape (K, 2), int64
        Period vector (units of L) added to segment ``j`` to bring it next to segment ``i``.
    dist : ndarray, shape (K,)
        Distances.
    """
    d = float(distance)
    if not (np.isfinite(d) and d > 0):
        raise ValueError(f"distance = {distance!r}; allowed range: finite distance > 0")
    am = 2.0 * d if arc_min is None else float(arc_min)
    if not (np.isfinite(am) and am >= 0):
        raise ValueError(f"arc_min = {arc_min!r}; allowed range: finite arc_min >= 0")
    if table is None:
        table = segment_table(front)
    m = table["a"].shape[0]
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2), np.int64), np.zeros(0))
    if m == 0:
        return empty
    cell_min = float(table["length"].max()) + d
    if curves is not None:
        local = _local_subset_query(front, table, curves, cell_min, d, am, antiparallel_only)
        if local is not None:
            return local
    n, cell, start, order = _hash(table, front.L, cell_min)
    args = (
        table["a"],
        table["b"],
        table["curve"],
        table["s0"],
        table["s1"],
        table["perimeter"],
        front.winding,
        float(front.L),
        n,
        start,
        order,
        cell,
        d,
        am,
        bool(antiparallel_only),
    )
    kernel = _close_pairs_kernel
    if curves is not None:
        sub, in_sub = _subset_segments(front, curves)
        if sub.size == 0:
            return empty
        args = args + (sub, in_sub)
        kernel = _close_pairs_subset_kernel
    # one pass into buffers of a guessed size; a second pass only when they overflow
    cap = max(256, m // 16)
    bufs = _pair_buffers(cap)
    k = kernel(*args, True, *bufs)
    if k == 0:
        return empty
    if k > cap:
        bufs = _pair_buffers(k)
        kernel(*args, True, *bufs)
    # a canonical order (by i, then j, then shift), independent of the table layout
    out = tuple(x[:k] for x in bufs)
    srt = np.lexsort((out[2][:, 1], out[2][:, 0], out[1], out[0]))
    return tuple(np.ascontiguousarray(x[srt]) for x in out)


def curve_summary(front):
    """Per-curve bounding boxes, signed areas and lengths in one compiled pass (O(M), a few ns
    per marker: no segment table).

    Parameters
    ----------
    front : FrontState

    Returns
    -------
    summary : dict
        ``box`` : ndarray, shape (n, 4) — ``(xmin, xmax, ymin, ymax)`` of the curve's
        (unwrapped) markers and closing end ``points[first] + L * winding``, so it contains
        every segment of the curve; ``area`` : ndarray, shape (n,) — signed area
        (:meth:`FrontState.signed_areas`, up to round-off); ``perimeter`` : ndarray, shape (n,).
    """
    pts = np.ascontiguousarray(front.points, dtype=np.float64)
    off = np.ascontiguousarray(front.offsets, dtype=np.int64)
    n = off.size - 1
    shift = np.ascontiguousarray(front.L * front.winding, dtype=np.float64).reshape(n, 2)
    box = np.empty((n, 4))
    area = np.empty(n)
    perim = np.empty(n)
    _curve_summary_kernel(pts, off, shift, box, area, perim)
    return {"box": box, "area": area, "perimeter": perim}


def near_curves(front, curves, distance, summary=None):
    """The curves ``curves`` and every curve that may have a segment closer than ``distance``
    to one of theirs (bounding boxes within ``distance`` in both axes for one period shift).

    Parameters
    ----------
    front : FrontState
    curves : array_like of int
        Curve indices.
    distance : float
        ``>= 0``.
    summary : dict, optional
        A :func:`curve_summary` of ``front``.

    Returns
    -------
    ndarray, shape (k,), int64
        Sorted curve indices (a superset of ``curves``). O(n_curves) plus the candidates.
    """
    dd = float(distance)
    if not (np.isfinite(dd) and dd >= 0):
        raise ValueError(f"distance = {distance!r}; allowed range: finite distance >= 0")
    n = front.n_curves
    cv = np.unique(np.asarray(curves, dtype=np.int64).ravel())
    if cv.size and (cv[0] < 0 or cv[-1] >= n):
        raise ValueError(f"curves must be curve indices in [0, {n}); got {cv[[0, -1]]}")
    if cv.size == 0:
        return cv
    if summary is None:
        summary = curve_summary(front)
    L = float(front.L)
    # a margin far above the round-off of the boxes and of the distances (never tighter)
    pad = dd * (1.0 + 1e-9) + 1e-9 * L
    mark = np.zeros(n, np.int64)
    _near_curves_kernel(summary["box"], cv, pad, L, mark)
    return np.flatnonzero(mark).astype(np.int64)


def _local_segments(front, curves, dist, summary):
    """Segment table and hash of the curves near ``curves`` (within ``dist``), packed; None when
    there is nothing to query. Returns ``(args, glob, a, b, seg_curve)``: ``args`` the first 17
    arguments of :func:`_close_pairs_subset_kernel` up to ``in_sub`` with ``antiparallel_only``
    left out (inserted by the caller), ``glob`` (k,) the global index of each packed segment."""
    n = front.n_curves
    if summary is None:
        summary = curve_summary(front)
    S = near_curves(front, curves, dist, summary)
    if S.size == 0 or front.n_markers == 0:
        return None
    L = float(front.L)
    off = np.ascontiguousarray(front.offsets, dtype=np.int64)
    k = int((off[S + 1] - off[S]).sum())
    if k == 0:
        return None
    pts = np.ascontiguousarray(front.points, dtype=np.float64)
    shift = np.ascontiguousarray(front.L * front.winding, dtype=np.float64).reshape(n, 2)
    a = np.empty((k, 2))
    b = np.empty((k, 2))
    seg_curve = np.empty(k, np.int64)
    s0 = np.empty(k)
    s1 = np.empty(k)
    glob = np.empty(k, np.int64)
    perim = np.zeros(n)
    lmax = _gather_segments_kernel(pts, off, shift, S, a, b, seg_curve, s0, s1, perim, glob)
    ng = grid_size(L, float(lmax) + dist)
    if ng < 3:
        raise ValueError(
            f"box L = {L!r} is too small for the spatial hash: need L >= 3 * "
            f"(longest segment + contact distance) = {3 * (float(lmax) + dist)!r}"
        )
    cell, start, order = _bin_segments_table(a, b, L, ng, table_slots(ng, k))
    inq = np.zeros(n, np.int64)
    inq[np.asarray(curves, dtype=np.int64).ravel()] = 1
    in_sub = inq[seg_curve]
    sub = np.flatnonzero(in_sub).astype(np.int64)
    winding = np.ascontiguousarray(front.winding, dtype=np.int64)
    args = (a, b, seg_curve, s0, s1, perim, winding, L, ng, start, order, cell, sub, in_sub)
    return args, glob


def _check_dist(distance, arc_min):
    d = float(distance)
    if not (np.isfinite(d) and d > 0):
        raise ValueError(f"distance = {distance!r}; allowed range: finite distance > 0")
    am = 2.0 * d if arc_min is None else float(arc_min)
    if not (np.isfinite(am) and am >= 0):
        raise ValueError(f"arc_min = {arc_min!r}; allowed range: finite arc_min >= 0")
    return d, am


def near_pairs(front, distance, curves, arc_min=None, antiparallel_only=False, summary=None):
    r"""The pairs of :func:`close_segment_pairs` with a segment on one of ``curves``, found
    without the table of all segments: O(n_curves) for the candidate curves (bounding boxes,
    :func:`near_curves`) plus O(markers of ``curves`` and of the candidates).

    Parameters
    ----------
    front : FrontState
    distance, arc_min, antiparallel_only
        As in :func:`close_segment_pairs`.
    curves : array_like of int
        Curve indices (the query set).
    summary : dict, optional
        A :func:`curve_summary` of ``front`` (boxes).

    Returns
    -------
    i, j : ndarray, shape (K,), int64
        Segment (global marker) indices, ``i < j``, in the canonical order of
        :func:`close_segment_pairs` (by ``i``, then ``j``, then shift): the same pairs.
    shift : ndarray, shape (K, 2), int64
    dist : ndarray, shape (K,)
    curve_i, curve_j : ndarray, shape (K,), int64
        Curve of each segment.
    dot : ndarray, shape (K,)
        Dot product of the two segments' direction vectors (:math:`\le 0`: facing).
    """
    d, am = _check_dist(distance, arc_min)
    e_i = np.zeros(0, np.int64)
    empty = (e_i, e_i, np.zeros((0, 2), np.int64), np.zeros(0), e_i, e_i, np.zeros(0))
    loc = _local_segments(front, curves, d, summary)
    if loc is None:
        return empty
    (a, b, seg_curve, s0, s1, perim, winding, L, ng, start, order, cell, sub, in_sub), glob = loc
    args = (a, b, seg_curve, s0, s1, perim, winding, L, ng, start, order, cell, d, am)
    args = args + (bool(antiparallel_only), sub, in_sub)
    cap = max(256, 16 * sub.size)
    bufs = _pair_buffers(cap)
    cnt = _close_pairs_subset_kernel(*args, True, *bufs)
    if cnt > cap:
        bufs = _pair_buffers(cnt)
        _close_pairs_subset_kernel(*args, True, *bufs)
    li, lj, osh, od = (x[:cnt] for x in bufs)
    srt = np.lexsort((osh[:, 1], osh[:, 0], lj, li))  # glob is increasing: same order
    li, lj = li[srt], lj[srt]
    ta = b[li] - a[li]
    tb = b[lj] - a[lj]
    dot = ta[:, 0] * tb[:, 0] + ta[:, 1] * tb[:, 1]
    return (
        glob[li],
        glob[lj],
        np.ascontiguousarray(osh[srt]),
        np.ascontiguousarray(od[srt]),
        seg_curve[li],
        seg_curve[lj],
        dot,
    )


def local_check(
    front,
    radius,
    curves,
    U,
    lim,
    d,
    arc_min,
    esc_mode,
    window,
    floor,
    summary=None,
    valid=None,
    work=None,
):
    r"""The limit update of a local contact check in one compiled call, without the table of
    all segments: per-curve boxes, areas and lengths (one O(M) pass, a few ns per marker, or
    handed in: ``summary``), the
    candidate curves (:func:`near_curves`), the packed segments of those and of ``curves``,
    their hash, and the pairs within ``radius`` (:math:`R`) with a segment on one of
    ``curves``, reduced to the limits inside the pair loop: for every such pair (curves x, y,
    gap g)

    .. math::

        \Lambda_z \leftarrow \min(\Lambda_z,\ U_z + \max(s, \mathrm{floor})),\quad
        s = (g - d/2)/2 \ \ (\min(s, (g - d)/2) \text{ for a selected pair at } g \ge
        \mathrm{window})

    for z = x, y (selected: ``esc_mode`` 1, facing pairs of two closed loops of opposite
    orientation; 2, every facing pair; 0, none). The caller sets the limits of ``curves``
    themselves first. The same pairs and gaps as :func:`near_pairs` (tested).

    Parameters
    ----------
    front : FrontState
    radius : float
        :math:`R > 0`.
    curves : ndarray of int64
        Sorted, unique, valid curve indices (the caller validates).
    U : ndarray, shape (n,)
        Cumulative displacements.
    lim : ndarray, shape (n,), float64, contiguous
        Limits, updated in place.
    d, arc_min, window, floor : float
        Contact distance, arc criterion of distant parts, escape window, slack floor.
    esc_mode : {0, 1, 2}
    summary : tuple of ndarray, optional
        ``(box, area, perimeter)``, shapes (n, 4), (n,), (n,), float64: per curve the exact
        bounding box ``(xmin, ymin, xmax, ymax)`` of its (unwrapped) markers, its signed
        area and its length, as the compiled step leaves them
        (:attr:`sharpfront.stepper.StepperState.curve_box`, ``curve_area``,
        ``curve_perimeter`` with ``summary_ok``). The box pass over the markers (O(M), the
        largest part of a check with few due curves at 10^4 clusters) is then skipped for
        those curves, and their ``area``/``perimeter`` are returned as given. The box must
        contain the markers (a larger box costs time, never pairs); the closing end
        ``points[first] + L * winding`` is added here.
    valid : array_like of bool, shape (n,), optional
        With ``summary``: the curves whose rows of ``summary`` describe ``front`` (default:
        all); the others (curves changed since, e.g. by a surgery) are measured here.
    work : dict, optional
        Workspace kept by the caller between calls (the buffers of the returned pairs are
        kept there and reused; the returned arrays are fresh either way).

    Returns
    -------
    pairs : tuple
        ``(i, j, shift, dist, curve_i, curve_j)``: the *facing* pairs with ``g < window``
        (contacts and the escape window), global segment indices ``i < j``, canonical order
        (by i, then j, then shift).
    area, perimeter : ndarray, shape (n,)
        Signed area and length of every curve (from ``summary`` where given and valid).
    """
    R, am = _check_dist(radius, arc_min)
    n = front.n_curves
    if lim.shape != (n,) or lim.dtype != np.float64 or not lim.flags.c_contiguous:
        raise ValueError(f"lim must be a contiguous float64 array of shape ({n},)")
    if esc_mode not in (0, 1, 2):
        raise ValueError(f"esc_mode = {esc_mode!r}; allowed values: 0, 1, 2")
    sbox, sarea, sper, have = _summary_args(summary, valid, n)
    pairs, area, perim, _ = _local_check_core(
        front, np.ascontiguousarray(curves, dtype=np.int64), U, lim, -1.0, R, d, am, esc_mode,
        window, floor, (sbox, sarea, sper, have), -1.0, 0, work,
    )  # fmt: skip
    return pairs, area, perim


def _local_check_core(
    front, Q, U, lim, slack, R, d, am, esc_mode, window, floor, summ, van_area, min_markers, work
):  # fmt: skip
    """:func:`local_check` on validated arguments (``Q`` int64, ``summ`` the kernel's
    ``(sbox, sarea, sperim, have)``); the kernel also sets
    ``lim[Q] = U[Q] + slack`` first (``slack >= 0``) and counts the curves that may be due for
    the circle law (``van_area``, ``min_markers``). ``work``: a dict keeping the pair buffers
    between calls (grown on overflow), or None. Returns ``(pairs, area, perimeter,
    n_vanish_candidates)``."""
    n = front.n_curves
    pts = np.ascontiguousarray(front.points, dtype=np.float64)
    off = np.ascontiguousarray(front.offsets, dtype=np.int64)
    winding = np.ascontiguousarray(front.winding, dtype=np.int64)
    L = float(front.L)
    Uc = np.ascontiguousarray(U, dtype=np.float64)
    area = np.empty(n)
    perim = np.empty(n)
    # room for the returned pairs (facing, below the escape window: few); a rerun with room
    # for all of them redoes the whole call (the limits are minima: the same result)
    nvan = np.zeros(1, np.int64)
    bufs = None if work is None else work.get("lc_bufs")
    if bufs is None:
        bufs = _check_buffers(
            max(4096 if work is not None else 256, 4 * int(np.sum(off[Q + 1] - off[Q])))
        )
    while True:
        cap = bufs[0].shape[0]
        cnt = _local_check_kernel(
            pts, off, winding, L, Q, Uc, lim, R, float(d), am, int(esc_mode), float(window),
            float(floor), area, perim, *bufs, *summ, float(slack), float(van_area),
            int(min_markers), nvan,
        )  # fmt: skip
        if cnt <= cap:
            break
        bufs = _check_buffers(cnt)
    if work is not None:
        work["lc_bufs"] = bufs
    if cnt < 0:
        raise ValueError(
            f"box L = {L!r} is too small for the spatial hash: need L >= 3 * "
            f"(longest segment + distance {R!r})"
        )
    oi, oj, osh, od, oc = bufs[0][:cnt], bufs[1][:cnt], bufs[2][:cnt], bufs[3][:cnt], bufs[4]
    if cnt > 1:
        srt = np.lexsort((osh[:, 1], osh[:, 0], oj, oi))
        pairs = (
            oi[srt],
            oj[srt],
            np.ascontiguousarray(osh[srt]),
            od[srt],
            oc[:cnt, 0][srt],
            oc[:cnt, 1][srt],
        )
    else:  # (copies: the buffers are reused)
        pairs = (
            oi.copy(),
            oj.copy(),
            osh.copy(),
            od.copy(),
            oc[:cnt, 0].copy(),
            oc[:cnt, 1].copy(),
        )
    return pairs, area, perim, int(nvan[0])


def _summary_args(summary, valid, n):
    """Validated ``summary``/``valid`` of :func:`local_check` -> the kernel's ``(sbox, sarea,
    sperim, have)`` (``have`` empty: no summary)."""
    if summary is None:
        if valid is not None:
            raise ValueError("valid is given without summary")
        return np.zeros((0, 4)), np.zeros(0), np.zeros(0), np.zeros(0, np.int64)
    if not isinstance(summary, (tuple, list)) or len(summary) != 3:
        raise TypeError("summary must be a tuple (box, area, perimeter)")
    box, area, per = (np.ascontiguousarray(x, dtype=np.float64) for x in summary)
    if box.shape != (n, 4) or area.shape != (n,) or per.shape != (n,):
        raise ValueError(
            f"summary must have shapes ({n}, 4), ({n},), ({n},); got {box.shape}, "
            f"{area.shape}, {per.shape}"
        )
    if valid is None:
        have = np.ones(n, np.int64)
    else:
        v = np.asarray(valid)
        if v.shape != (n,) or v.dtype != np.bool_:
            raise ValueError(f"valid must be a bool array of shape ({n},)")
        have = v.astype(np.int64)
    return box, area, per, have


def _subset_segments(front, curves):
    """Validated curve subset -> (sorted segment indices (k,), in_sub (M,) int64)."""
    m = front.n_markers
    cv = np.unique(np.asarray(curves, dtype=np.int64).ravel())
    if cv.size and (cv[0] < 0 or cv[-1] >= front.n_curves):
        raise ValueError(
            f"curves must be curve indices in [0, {front.n_curves}); got {cv[[0, -1]]}"
        )
    in_sub = np.zeros(m, np.int64)
    off = front.offsets
    for c in cv:
        in_sub[off[c] : off[c + 1]] = 1
    return np.flatnonzero(in_sub).astype(np.int64), in_sub


def _local_subset_query(front, table, curves, cell_min, d, am, antiparallel_only):
    """The subset query of :func:`close_segment_pairs` on the segments near the subset only:
    the segments in the 3 x 3 cells around the subset's cells (:func:`_hot_segments`) are
    binned into a small hashed table, so a query from a few curves costs O(M) arithmetic
    instead of the O(M + cells) table of all segments. Same pairs as the full-table subset
    query. None when the subset is not small (the caller uses the full table)."""
    m = table["a"].shape[0]
    sub, _ = _subset_segments(front, curves)
    if sub.size == 0:
        return (
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros((0, 2), np.int64),
            np.zeros(0),
        )
    if 8 * sub.size > m:
        return None
    L = float(front.L)
    n = grid_size(L, cell_min)
    if n < 3:
        return None  # the caller raises the box-too-small error
    near = _hot_segments(table["a"], table["b"], L, n, sub)
    k = near.size
    a = np.ascontiguousarray(table["a"][near])
    b = np.ascontiguousarray(table["b"][near])
    T = 1 << max(6, int(2 * k - 1).bit_length())
    if T == n * n:
        T *= 2  # keep the hashed layout (slots told apart by the true cell key)
    cell, start, order = _bin_segments_table(a, b, L, n, T)
    in_sub = np.zeros(k, np.int64)
    in_sub[np.searchsorted(near, sub)] = 1
    loc = np.flatnonzero(in_sub).astype(np.int64)
    args = (
        a,
        b,
        np.ascontiguousarray(table["curve"][near]),
        np.ascontiguousarray(table["s0"][near]),
        np.ascontiguousarray(table["s1"][near]),
        table["perimeter"],
        front.winding,
        L,
        n,
        start,
        order,
        cell,
        d,
        am,
        bool(antiparallel_only),
        loc,
        in_sub,
    )
    cap = max(256, k // 4)
    bufs = _pair_buffers(cap)
    cnt = _close_pairs_subset_kernel(*args, True, *bufs)
    if cnt > cap:
        bufs = _pair_buffers(cnt)
        _close_pairs_subset_kernel(*args, True, *bufs)
    oi, oj, osh, od = (x[:cnt] for x in bufs)
    oi, oj = near[oi], near[oj]  # increasing map: i < j is kept
    srt = np.lexsort((osh[:, 1], osh[:, 0], oj, oi))
    return tuple(np.ascontiguousarray(x[srt]) for x in (oi, oj, osh, od))


def _pair_buffers(k):
    return (np.empty(k, np.int64), np.empty(k, np.int64), np.empty((k, 2), np.int64), np.empty(k))


def _check_buffers(k):
    """:func:`_pair_buffers` plus the two curves of each pair, shape (k, 2)."""
    return _pair_buffers(k) + (np.empty((k, 2), np.int64),)


def _dummy_outputs():
    return (np.empty(0, np.int64), np.empty(0, np.int64), np.empty((0, 2), np.int64), np.empty(0))


def crossing_segment_pairs(front, table=None):
    """All pairs of segments that intersect or touch, other than consecutive segments of a curve.

    Parameters
    ----------
    front : FrontState
    table : dict, optional
        A precomputed :func:`segment_table`.

    Returns
    -------
    i, j : ndarray, shape (K,), int64
        Segment indices, ``i < j``.
    shift : ndarray, shape (K, 2), int64
        Period vector (units of L) added to segment ``j``.
    """
    if table is None:
        table = segment_table(front)
    m = table["a"].shape[0]
    if m == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2), np.int64)
    cell_min = float(table["length"].max()) * (1.0 + 1e-9) + 1e-12 * front.L
    n, cell, start, order = _hash(table, front.L, cell_min)
    args = (
        table["a"],
        table["b"],
        table["curve"],
        front.offsets,
        front.winding,
        float(front.L),
        n,
        start,
        order,
        cell,
    )
    d = _dummy_outputs()
    k = _crossing_kernel(*args, False, d[0], d[1], d[2])
    out_i = np.empty(k, np.int64)
    out_j = np.empty(k, np.int64)
    out_s = np.empty((k, 2), np.int64)
    if k:
        _crossing_kernel(*args, True, out_i, out_j, out_s)
        srt = np.lexsort((out_s[:, 1], out_s[:, 0], out_j, out_i))
        out_i, out_j, out_s = out_i[srt], out_j[srt], np.ascontiguousarray(out_s[srt])
    return out_i, out_j, out_s


def segment_distance(a, b, c, d):
    """Euclidean distance between segments ``a[k]-b[k]`` and ``c[k]-d[k]``.

    Parameters
    ----------
    a, b, c, d : array_like, shape (K, 2)

    Returns
    -------
    dist : ndarray, shape (K,)
    """
    arrs = [np.ascontiguousarray(np.atleast_2d(x), dtype=np.float64) for x in (a, b, c, d)]
    shp = arrs[0].shape
    if len(shp) != 2 or shp[1] != 2 or any(x.shape != shp for x in arrs):
        raise ValueError("a, b, c, d must all have the same shape (K, 2)")
    return _seg_dist_many(*arrs)
