r"""Compiled kernels of the per-event work (loaded lazily by :mod:`sharpfront.topology`).

The reconnection move's area restoration (:func:`compensate`) and its junction-crossing test
(:func:`junction_crosses`), compiled. They reproduce the arithmetic of the numpy code they
replace *bit for bit* (so runs, event logs and restarts are unchanged): the kernels are
compiled without ``fastmath`` (no contraction into fused multiply-adds), sums over arrays use
numpy's pairwise summation (:func:`_pairwise_sum`), lengths use CPython's ``math.hypot``
algorithm (:func:`_py_hypot`, which differs from the C library's ``hypot`` in the last bit in
~0.3 % of cases), and the two-element dot product ``c @ c`` is the fused
:math:`\mathrm{fma}(c_1, c_1, c_0^2)` that numpy's BLAS computes on hardware with FMA
(:func:`_fma`).

The numpy references are ``tests/naive_topology.py::compensate`` and
``::junction_crosses`` (the pre-sixth-session implementations).
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront._jit import njit

__all__ = [
    "compact_curves",
    "compensate",
    "junction_crosses",
    "loop_centroids",
    "pack_pieces",
    "shoelace",
]

#: Compiled exactly as written: no fast-math flags (no FMA contraction, no reciprocal
#: rewriting), so the kernels round as the numpy code does.
_EXACT = {"fastmath": False}


@njit(fastmath={"contract"})
def _fma(a, b, c):
    """``a * b + c`` with the product and the sum contracted into one fused multiply-add
    (rounded once) where the hardware has one, as numpy's BLAS ``ddot`` computes a 2-vector
    ``c @ c`` there (the only fast-math flag here; the caller's own products stay separate)."""
    return a * b + c


@njit(**_EXACT)
def _pairwise_block(a, lo, n):
    """numpy's ``pairwise_sum`` of ``a[lo:lo + n]`` for ``n <= 128`` (eight accumulators)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    stop = n - (n % 8)
    while i < stop:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(**_EXACT)
def _pairwise_sum(a, lo, n):
    """numpy's ``np.add.reduce`` of ``a[lo:lo + n]`` (float64, contiguous): blocks of at most
    128 summed with eight accumulators, longer runs split at ``n2 = n // 2 - (n // 2) % 8``
    and the halves added (``pairwise_sum`` of numpy's loops), the same rounding. The
    recursion is unrolled into an explicit stack (cached numba code does not recurse)."""
    if n <= 128:
        return _pairwise_block(a, lo, n)
    slo = np.empty(64, np.int64)  # frames: start, length, left half done, its value
    sn = np.empty(64, np.int64)
    st = np.empty(64, np.int64)
    sl = np.empty(64)
    slo[0] = lo
    sn[0] = n
    st[0] = 0
    sp = 1
    while True:
        t = sp - 1
        if sn[t] > 128:  # push the left half
            n2 = sn[t] // 2
            n2 -= n2 % 8
            slo[sp] = slo[t]
            sn[sp] = n2
            st[sp] = 0
            sp += 1
            continue
        v = _pairwise_block(a, slo[t], sn[t])
        sp -= 1
        while True:  # hand the value up
            if sp == 0:
                return v
            q = sp - 1
            if st[q] == 0:  # left half done: push the right half
                sl[q] = v
                st[q] = 1
                n2 = sn[q] // 2
                n2 -= n2 % 8
                slo[sp] = slo[q] + n2
                sn[sp] = sn[q] - n2
                st[sp] = 0
                sp += 1
                break
            v = sl[q] + v  # both halves done
            sp -= 1


@njit(**_EXACT)
def _two_prod(x, y):
    """Exact product ``x * y = hi + lo`` (Dekker / Veltkamp splitting; no FMA needed)."""
    hi = x * y
    c = 134217729.0 * x  # 2^27 + 1
    xh = c - (c - x)
    xl = x - xh
    c = 134217729.0 * y
    yh = c - (c - y)
    yl = y - yh
    lo = ((xh * yh - hi) + xh * yl + xl * yh) + xl * yl
    return hi, lo


@njit(**_EXACT)
def _py_hypot(x, y):
    """CPython's ``math.hypot(x, y)`` (``vector_norm`` of Modules/mathmodule.c: scaled exact
    squares, a compensated sum and one differential correction of the square root), bit
    for bit for finite normal inputs (subnormal maxima and non-finite inputs as CPython)."""
    ax = abs(x)
    ay = abs(y)
    if math.isnan(ax) or math.isnan(ay):
        if math.isinf(ax) or math.isinf(ay):
            return math.inf
        return math.nan
    mx = ax if ax > ay else ay
    if math.isinf(mx):
        return mx
    if mx == 0.0:
        return mx
    _, e = math.frexp(mx)
    pre = 1.0
    if e < -1023:  # subnormal maximum: scaled to normals first (CPython's recursion)
        tiny = 2.2250738585072014e-308
        ax /= tiny
        ay /= tiny
        pre = tiny
        _, e = math.frexp(ax if ax > ay else ay)
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for q in range(2):
        v = (ax if q == 0 else ay) * scale
        hi, lo = _two_prod(v, v)
        s = csum + hi
        frac1 += lo
        frac2 += (csum - s) + hi
        csum = s
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_prod(-h, h)
    s = csum + hi
    frac1 += lo
    frac2 += (csum - s) + hi
    csum = s
    v = csum - 1.0 + (frac1 + frac2)
    h += v / (2.0 * h)
    if pre != 1.0:
        return pre * (h / scale)
    return h / scale


@njit(**_EXACT)
def _np_hypot(x, y):
    """``np.hypot`` (the C library's ``hypot``)."""
    return math.hypot(x, y)


@njit(**_EXACT)
def _lifted(P, o0, m, lwx, lwy, k):
    """Marker ``k`` (any integer) of the piece at ``P[o0:o0 + m]``, lifted by ``lw`` per
    turn: ``(x, y)``."""
    k0 = k % m
    t = (k - k0) // m
    return P[o0 + k0, 0] + lwx * t, P[o0 + k0, 1] + lwy * t


@njit(**_EXACT)
def _seg_lengths(P, o0, m, lwx, lwy, seg):
    """``np.hypot(*np.diff(np.vstack([p, p[:1] + lw]), axis=0).T)`` into ``seg[:m]``."""
    for k in range(m):
        if k + 1 < m:
            qx = P[o0 + k + 1, 0]
            qy = P[o0 + k + 1, 1]
        else:
            qx = P[o0, 0] + lwx
            qy = P[o0, 1] + lwy
        seg[k] = _np_hypot(qx - P[o0 + k, 0], qy - P[o0 + k, 1])


@njit(**_EXACT)
def _candidates(P, poff, lw, junc, joff, radius, cq, ck, cw, seg, cum, best):
    """The markers that restore the defect (``_compensate_candidates``): fills ``cq`` (piece),
    ``ck`` (marker within the piece), ``cw`` (weight); returns their count."""
    nc = 0
    for q in range(poff.size - 1):
        o0 = poff[q]
        m = poff[q + 1] - o0
        if m <= 6:
            for k in range(m):
                cq[nc] = q
                ck[nc] = k
                cw[nc] = 1.0
                nc += 1
            continue
        _seg_lengths(P, o0, m, lw[q, 0], lw[q, 1], seg)
        cum[0] = 0.0
        for k in range(1, m):
            cum[k] = cum[k - 1] + seg[k - 1]
        Ptot = _pairwise_sum(seg, 0, m)
        for k in range(m):
            best[k] = math.inf
        for jj in range(joff[q], joff[q + 1]):
            cj = cum[junc[jj]]
            for k in range(m):
                dd = abs(cum[k] - cj)
                alt = Ptot - dd
                if alt < dd:
                    dd = alt
                if dd < best[k]:
                    best[k] = dd
        nsel = 0
        for k in range(m):
            if best[k] <= radius:
                nsel += 1
                isj = False
                for jj in range(joff[q], joff[q + 1]):
                    if junc[jj] == k:
                        isj = True
                if isj:
                    continue
                w = 1.0 - best[k] / (radius * 1.0001)
                cq[nc] = q
                ck[nc] = k
                cw[nc] = w if not (0.05 > w) else 0.05
                nc += 1
        if nsel == 0:
            for k in range(m):
                cq[nc] = q
                ck[nc] = k
                cw[nc] = 1.0
                nc += 1
    return nc


@njit(**_EXACT)
def _prev_next(P, o0, m, lwx, lwy, k):
    """Neighbours of marker ``k`` of a piece (closing edge lifted): ``(px, py, nx, ny)``."""
    if k > 0:
        px = P[o0 + k - 1, 0]
        py = P[o0 + k - 1, 1]
    else:
        px = P[o0 + m - 1, 0] - lwx
        py = P[o0 + m - 1, 1] - lwy
    if k + 1 < m:
        nx = P[o0 + k + 1, 0]
        ny = P[o0 + k + 1, 1]
    else:
        nx = P[o0, 0] + lwx
        ny = P[o0, 1] + lwy
    return px, py, nx, ny


@njit(**_EXACT)
def _smooth_move(P, poff, lw, cq, ck, cw, nc, target, max_move, D, old, tmp):
    """``_smooth_normal_move``: returns ``(ok, realised)``; nothing is moved when not ok."""
    K = P.shape[0]
    for i in range(K):
        D[i, 0] = 0.0
        D[i, 1] = 0.0
    for r in range(nc):
        q = cq[r]
        k = ck[r]
        o0 = poff[q]
        m = poff[q + 1] - o0
        px, py, nx, ny = _prev_next(P, o0, m, lw[q, 0], lw[q, 1], k)
        c0 = nx - px
        c1 = ny - py
        cn = _py_hypot(c0, c1)
        if cn > 0.0:
            D[o0 + k, 0] = cw[r] * c1 / cn
            D[o0 + k, 1] = -cw[r] * c0 / cn
    B = 0.0
    C = 0.0
    for q in range(poff.size - 1):
        o0 = poff[q]
        m = poff[q + 1] - o0
        lwx = lw[q, 0]
        lwy = lw[q, 1]
        for k in range(m):
            if k + 1 < m:
                pnx = P[o0 + k + 1, 0]
                pny = P[o0 + k + 1, 1]
                dnx = D[o0 + k + 1, 0]
                dny = D[o0 + k + 1, 1]
            else:
                pnx = P[o0, 0] + lwx
                pny = P[o0, 1] + lwy
                dnx = D[o0, 0]
                dny = D[o0, 1]
            i = o0 + k
            tmp[k] = P[i, 0] * dny - P[i, 1] * dnx + D[i, 0] * pny - D[i, 1] * pnx
        B += 0.5 * _pairwise_sum(tmp, 0, m)
        B += 0.5 * (D[o0, 0] * lwy - D[o0, 1] * lwx)
        for k in range(m):
            i = o0 + k
            kn = o0 + k + 1 if k + 1 < m else o0
            tmp[k] = D[i, 0] * D[kn, 1] - D[i, 1] * D[kn, 0]
        C += 0.5 * _pairwise_sum(tmp, 0, m)
    if not (B > 0.0 and math.isfinite(B) and math.isfinite(C)):
        return False, 0.0
    disc = B * B + 4.0 * C * target
    if disc < 0.0:
        return False, 0.0
    alpha = 2.0 * target / (B + math.sqrt(disc))
    dmax = 0.0
    for i in range(K):
        for j in range(2):
            a = abs(D[i, j])
            if a > dmax:
                dmax = a
    if abs(alpha) * dmax > max_move:
        return False, 0.0
    realised = 0.0
    for q in range(poff.size - 1):
        o0 = poff[q]
        m = poff[q + 1] - o0
        lwx = lw[q, 0]
        lwy = lw[q, 1]
        for k in range(m):
            i = o0 + k
            old[i, 0] = P[i, 0]
            old[i, 1] = P[i, 1]
            P[i, 0] = P[i, 0] + alpha * D[i, 0]
            P[i, 1] = P[i, 1] + alpha * D[i, 1]
        for k in range(m):
            i = o0 + k
            dlx = P[i, 0] - old[i, 0]
            dly = P[i, 1] - old[i, 1]
            if k + 1 < m:
                pnx = old[i + 1, 0]
                pny = old[i + 1, 1]
                dnx = P[i + 1, 0] - old[i + 1, 0]
                dny = P[i + 1, 1] - old[i + 1, 1]
            else:
                pnx = old[o0, 0] + lwx
                pny = old[o0, 1] + lwy
                dnx = P[o0, 0] - old[o0, 0]
                dny = P[o0, 1] - old[o0, 1]
            tmp[k] = (
                dlx * pny - dly * pnx + old[i, 0] * dny - old[i, 1] * dnx + dlx * dny - dly * dnx
            )
        realised += 0.5 * _pairwise_sum(tmp, 0, m)
        dl0x = P[o0, 0] - old[o0, 0]
        dl0y = P[o0, 1] - old[o0, 1]
        realised += 0.5 * (dl0x * lwy - dl0y * lwx)
    return True, realised


@njit(**_EXACT)
def _sequential(P, poff, lw, cq, ck, cw, nc, target):
    """``_sequential_moves``: exact single-marker normal moves realising ``target``."""
    wsum = 0.0
    for r in range(nc):
        wsum += cw[r]
    remaining = target
    for n_pass in range(3):
        for r in range(nc):
            q = cq[r]
            k = ck[r]
            o0 = poff[q]
            m = poff[q + 1] - o0
            px, py, nx, ny = _prev_next(P, o0, m, lw[q, 0], lw[q, 1], k)
            c0 = nx - px
            c1 = ny - py
            cc = _fma(c1, c1, c0 * c0)
            if cc == 0.0:
                continue
            share = remaining if n_pass else target * cw[r] / wsum
            alpha = 2.0 * share / cc
            i = o0 + k
            xx = P[i, 0]
            xy = P[i, 1]
            t_old = 0.5 * (px * xy - py * xx + xx * ny - xy * nx)
            xx = xx + alpha * c1
            xy = xy + alpha * -c0
            P[i, 0] = xx
            P[i, 1] = xy
            t_new = 0.5 * (px * xy - py * xx + xx * ny - xy * nx)
            remaining -= t_new - t_old
            if n_pass:
                break
        if abs(remaining) <= 1e-15 * max(abs(target), 1.0):
            break


@njit(**_EXACT)
def _compensate_kernel(P, poff, lw, junc, joff, target, radius):
    """``_compensate`` on the packed pieces ``P`` (K, 2) (offsets ``poff``, lifts ``lw``
    (n, 2) = ``L * winding``, junction markers ``junc`` with offsets ``joff``), in place.
    Returns the number of candidate markers used (0 when nothing was to be done)."""
    if target == 0.0:
        return 0
    K = P.shape[0]
    seg = np.empty(K + 1)
    seg_min = math.inf
    total = 0.0
    for q in range(poff.size - 1):
        o0 = poff[q]
        m = poff[q + 1] - o0
        _seg_lengths(P, o0, m, lw[q, 0], lw[q, 1], seg)
        smin = math.inf
        for k in range(m):
            if seg[k] < smin:
                smin = seg[k]
        if smin < seg_min:
            seg_min = smin
        s = _pairwise_sum(seg, 0, m)
        if s > total:
            total = s
    cq = np.empty(K, np.int64)
    ck = np.empty(K, np.int64)
    cw = np.empty(K)
    cum = np.empty(K + 1)
    best = np.empty(K + 1)
    D = np.empty((K, 2))
    old = np.empty((K, 2))
    tmp = np.empty(K + 1)
    nc = 0
    ok = False
    realised = 0.0
    for _ in range(8):
        nc = _candidates(P, poff, lw, junc, joff, radius, cq, ck, cw, seg, cum, best)
        if nc == 0:
            return 0
        last = radius >= total
        ok, realised = _smooth_move(
            P, poff, lw, cq, ck, cw, nc, target, math.inf if last else seg_min / 3.0, D, old, tmp
        )
        if ok or last:
            break
        radius *= 2.0
    if ok:
        target = target - realised
        if target == 0.0:
            return nc
    _sequential(P, poff, lw, cq, ck, cw, nc, target)
    return nc


@njit(**_EXACT)
def _proper_cross(ax, ay, bx, by, cx, cy, ex, ey):
    """Segments a-b and c-e cross at one interior point (``topology._proper_cross``)."""
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (ey - ay) - (by - ay) * (ex - ax)
    o3 = (ex - cx) * (ay - cy) - (ey - cy) * (ax - cx)
    o4 = (ex - cx) * (by - cy) - (ey - cy) * (bx - cx)
    return o1 * o2 < 0.0 and o3 * o4 < 0.0


@njit(**_EXACT)
def _junction_crosses_kernel(P, o0, m, lwx, lwy, junc, j0, j1, window):
    """``topology._junction_crosses`` for the piece ``P[o0:o0 + m]`` with junction markers
    ``junc[j0:j1]`` (edges: every second entry)."""
    if m < 4:
        return False
    for ee in range(j0, j1, 2):
        e = junc[ee]
        ax, ay = _lifted(P, o0, m, lwx, lwy, e)
        bx, by = _lifted(P, o0, m, lwx, lwy, e + 1)
        for q in range(-window, window + 1):
            if abs(q) <= 1 or 2 * window + 3 > m and (q % m == 0 or q % m == 1 or q % m == m - 1):
                continue
            cx, cy = _lifted(P, o0, m, lwx, lwy, e + q)
            ex, ey = _lifted(P, o0, m, lwx, lwy, e + q + 1)
            if _proper_cross(ax, ay, bx, by, cx, cy, ex, ey):
                return True
        for ff in range(j0, j1, 2):
            e2 = junc[ff]
            dm = (e2 - e) % m
            if e2 != e and dm != 1 and dm != m - 1:
                cx, cy = _lifted(P, o0, m, lwx, lwy, e2)
                ex, ey = _lifted(P, o0, m, lwx, lwy, e2 + 1)
                if _proper_cross(ax, ay, bx, by, cx, cy, ex, ey):
                    return True
    return False


def pack_pieces(pieces, L):
    """Pack surgery pieces into the contiguous arrays the kernels take.

    Parameters
    ----------
    pieces : list of (ndarray (m, 2), array_like (2,), sequence of int)
        The new curves: lifted markers, winding, junction marker indices.
    L : float
        Box side.

    Returns
    -------
    P : ndarray, shape (K, 2)
        All markers, float64 (a copy: the caller reads moved markers back), K = sum of m.
    poff : ndarray, shape (n + 1,)
        Piece offsets into ``P`` (int64).
    lw : ndarray, shape (n, 2)
        ``L * winding`` of each piece.
    junc : ndarray, shape (J,)
        All junction indices (int64), piece ``q``'s in ``junc[joff[q]:joff[q + 1]]``.
    joff : ndarray, shape (n + 1,)
        Junction offsets (int64).
    """
    sizes = [p.shape[0] for p, _, _ in pieces]
    poff = np.zeros(len(pieces) + 1, np.int64)
    np.cumsum(sizes, out=poff[1:])
    P = np.ascontiguousarray(np.concatenate([p for p, _, _ in pieces]), dtype=np.float64)
    lw = np.empty((len(pieces), 2))
    for q, (_, w, _) in enumerate(pieces):
        lw[q] = L * np.asarray(w)
    js = [np.asarray(jn, np.int64).reshape(-1) for _, _, jn in pieces]
    joff = np.zeros(len(pieces) + 1, np.int64)
    np.cumsum([j.size for j in js], out=joff[1:])
    junc = np.ascontiguousarray(np.concatenate(js), dtype=np.int64)
    return P, poff, lw, junc, joff


def compensate(pieces, target, radius, L):
    r"""Change the total signed area of ``pieces`` by ``target``, exactly (in place).

    The compiled form of the reconnection's area restoration: one smooth simultaneous
    normal displacement :math:`p_k \mathrel{+}= \alpha w_k \hat n_k` of the markers within arc
    distance ``radius`` of the junctions (tent weights, :math:`\alpha` the root of the exact
    quadratic :math:`B\alpha + C\alpha^2 = \mathrm{target}`; the region doubled while the
    move exceeds a third of the shortest segment), then exact single-marker moves for the
    round-off (moving marker :math:`k` by :math:`\delta` changes the area by exactly
    :math:`\tfrac12\,\delta \times (p_{k+1} - p_{k-1})`). Same arithmetic, bit for bit, as
    the numpy reference ``tests/naive_topology.py::compensate``.

    Parameters
    ----------
    pieces : list of (ndarray (m, 2), array_like (2,), sequence of int)
        The new curves: lifted markers (float64, modified in place), winding, and the
        junction marker indices (consecutive pairs ``(k, k + 1 mod m)`` are the junction
        edges), ``m >= 1``.
    target : float
        The area change to realise (finite).
    radius : float
        Initial arc radius of the smooth move's region around the junctions (> 0).
    L : float
        Box side (> 0).
    """
    target = float(target)
    radius = float(radius)
    if not math.isfinite(target):
        raise ValueError(f"target = {target!r}; allowed range: finite")
    if not (math.isfinite(radius) and radius > 0.0):
        raise ValueError(f"radius = {radius!r}; allowed range: finite radius > 0")
    if not pieces or any(
        np.asarray(p).ndim != 2 or np.asarray(p).shape[0] < 1 for p, _, _ in pieces
    ):
        raise ValueError("pieces must be a non-empty list of (p (m >= 1, 2), w, junction)")
    P, poff, lw, junc, joff = pack_pieces(pieces, L)
    if junc.size and (np.any(junc < 0) or np.any(junc >= np.repeat(np.diff(poff), np.diff(joff)))):
        raise ValueError("junction indices must lie in 0..m-1 of their piece")
    _compensate_packed(pieces, P, poff, lw, junc, joff, target, radius)


def _compensate_packed(pieces, P, poff, lw, junc, joff, target, radius):
    """The kernel on packed pieces, the moved markers written back into ``pieces``."""
    if _compensate_kernel(P, poff, lw, junc, joff, float(target), float(radius)):
        for q, (p, _, _) in enumerate(pieces):
            p[...] = P[poff[q] : poff[q + 1]]


def _compensate_trusted(pieces, target, radius, L):
    """:func:`compensate` without the argument checks (the topology hook's own pieces)."""
    _compensate_packed(pieces, *pack_pieces(pieces, L), target, radius)


def junction_crosses(p, lw, junction, window=8):
    """Whether a junction edge of a new piece crosses the other junction edge or one of the
    ``window`` segments on either side of it (compiled ``topology._junction_crosses``).

    Parameters
    ----------
    p : ndarray, shape (m, 2)
        Lifted markers of the piece.
    lw : array_like, shape (2,)
        The lift of the closing edge, ``L * winding``.
    junction : sequence of int
        Marker indices; consecutive pairs ``(k, k + 1 mod m)`` are the junction edges (every
        second entry starts one).
    window : int
        Segments checked on either side of a junction edge (>= 0).
    """
    P = np.ascontiguousarray(p, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"p must have shape (m, 2), got {P.shape}")
    window = int(window)
    if window < 0:
        raise ValueError(f"window = {window!r}; allowed range: window >= 0")
    jn = np.ascontiguousarray(np.asarray(junction, np.int64).reshape(-1))
    lw = np.asarray(lw, np.float64).reshape(2)
    return bool(
        _junction_crosses_kernel(
            P, 0, P.shape[0], float(lw[0]), float(lw[1]), jn, 0, jn.size, window
        )
    )


@njit(**_EXACT)
def _centroids_kernel(points, offsets, idx, L, out, degenerate, tmp):
    """Area centroids of the closed loops ``idx`` (markers ``points``, offsets ``offsets``),
    wrapped into ``[0, L)``, into ``out`` (k, 2): shoelace terms
    :math:`c_k = p_k \\times p_{k+1}`, :math:`A = \\tfrac12 \\sum c_k`,
    :math:`x_c = \\sum (x_k + x_{k+1}) c_k / 6A` (numpy's pairwise sums, as
    ``Topology._centroids`` computed them). ``degenerate[q] = 1`` where ``A == 0`` (the row is
    then left for the caller)."""
    for q in range(idx.shape[0]):
        c = idx[q]
        o0 = offsets[c]
        m = offsets[c + 1] - o0
        for k in range(m):
            kn = o0 + k + 1 if k + 1 < m else o0
            tmp[k] = points[o0 + k, 0] * points[kn, 1] - points[o0 + k, 1] * points[kn, 0]
        A = 0.5 * _pairwise_sum(tmp, 0, m)
        if A == 0.0:
            degenerate[q] = 1
            continue
        degenerate[q] = 0
        for j in range(2):
            for k in range(m):
                kn = o0 + k + 1 if k + 1 < m else o0
                cr = points[o0 + k, 0] * points[kn, 1] - points[o0 + k, 1] * points[kn, 0]
                tmp[m + k] = (points[o0 + k, j] + points[kn, j]) * cr
            v = _pairwise_sum(tmp, m, m) / (6.0 * A)
            out[q, j] = v - L * math.floor(v / L)


def loop_centroids(points, offsets, idx, L):
    r"""Area centroids of closed loops, wrapped into the box.

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Markers (unwrapped), float64.
    offsets : ndarray, shape (n + 1,)
        Curve offsets, int64.
    idx : array_like of int, shape (k,)
        The loops (closed curves: no winding term is added).
    L : float
        Box side (> 0).

    Returns
    -------
    ndarray, shape (k, 2)
        :math:`\bigl(\sum (x_k + x_{k+1}) c_k,\ \sum (y_k + y_{k+1}) c_k\bigr) / 6A` with
        :math:`c_k = x_k y_{k+1} - y_k x_{k+1}`, :math:`A = \tfrac12 \sum c_k`, each
        coordinate wrapped into ``[0, L)``; the marker mean where :math:`A = 0`.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    ix = np.ascontiguousarray(np.asarray(idx, np.int64).reshape(-1))
    L = float(L)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (M, 2), got {pts.shape}")
    if not (math.isfinite(L) and L > 0):
        raise ValueError(f"L = {L!r}; allowed range: finite L > 0")
    n = off.size - 1
    if ix.size and (ix.min() < 0 or ix.max() >= n):
        raise ValueError(f"idx must be curve indices in [0, {n})")
    out = np.empty((ix.size, 2))
    if ix.size == 0:
        return out
    sizes = off[ix + 1] - off[ix]
    degenerate = np.zeros(ix.size, np.int64)
    _centroids_kernel(pts, off, ix, L, out, degenerate, np.empty(2 * int(sizes.max())))
    for q in np.flatnonzero(degenerate):
        cx, cy = pts[off[ix[q]] : off[ix[q] + 1]].mean(axis=0)
        out[q] = (cx - L * math.floor(cx / L), cy - L * math.floor(cy / L))
    return out


@njit(**_EXACT)
def _shoelace_kernel(p, cx, cy, tmp):
    """Half the shoelace sum of the polyline ``p`` (K, 2) closed by the edge ``p[-1] ->
    (cx, cy)``: :math:`\\tfrac12 \\sum_k p_k \\times p_{k+1}` (numpy's pairwise sum)."""
    K = p.shape[0]
    for k in range(K):
        if k + 1 < K:
            qx = p[k + 1, 0]
            qy = p[k + 1, 1]
        else:
            qx = cx
            qy = cy
        tmp[k] = p[k, 0] * qy - p[k, 1] * qx
    return 0.5 * _pairwise_sum(tmp, 0, K)


def shoelace(p, close_to):
    r"""Half the shoelace sum of a polyline closed by one more edge.

    Parameters
    ----------
    p : array_like, shape (K, 2)
        The vertices, ``K >= 1``.
    close_to : array_like, shape (2,)
        The end of the closing edge from ``p[-1]`` (``p[0]`` plus a lattice vector for a
        curve that wraps round the box).

    Returns
    -------
    float
        :math:`\tfrac12 \sum_{k} (x_k y_{k+1} - y_k x_{k+1})` with :math:`p_K` = ``close_to``,
        summed as ``np.sum`` sums (bit for bit the numpy expression of
        ``tests/naive_topology.py::shoelace``).
    """
    P = np.ascontiguousarray(p, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 1:
        raise ValueError(f"p must have shape (K >= 1, 2), got {P.shape}")
    c = np.asarray(close_to, dtype=np.float64).reshape(-1)
    if c.shape != (2,):
        raise ValueError(f"close_to must have shape (2,), got {c.shape}")
    return float(_shoelace_kernel(P, float(c[0]), float(c[1]), np.empty(P.shape[0])))


@njit
def _compact_kernel(points, offsets, winding, ids, keep, extra_m, extra_n):
    """The curves with ``keep[c] != 0`` of a front, in order, with room for ``extra_n``
    more curves of ``extra_m`` markers in all at the end (filled by the caller): returns
    ``(points (K + extra_m, 2), offsets (n_kept + 1,), winding (n_kept + extra_n, 2), ids
    (n_kept + extra_n,), removed winding sum (2,), largest kept id (-1: none))``. Copies
    only, in one pass over the kept curves."""
    n = offsets.shape[0] - 1
    nk = 0
    mk = 0
    for c in range(n):
        if keep[c]:
            nk += 1
            mk += offsets[c + 1] - offsets[c]
    pts = np.empty((mk + extra_m, 2))
    off = np.empty(nk + 1, np.int64)
    w = np.empty((nk + extra_n, 2), np.int64)
    out_ids = np.empty(nk + extra_n, np.int64)
    removed = np.zeros(2, np.int64)
    id_max = -1
    q = 0
    pos = 0
    off[0] = 0
    for c in range(n):
        if not keep[c]:
            removed[0] += winding[c, 0]
            removed[1] += winding[c, 1]
            continue
        for i in range(offsets[c], offsets[c + 1]):
            pts[pos, 0] = points[i, 0]
            pts[pos, 1] = points[i, 1]
            pos += 1
        off[q + 1] = pos
        w[q, 0] = winding[c, 0]
        w[q, 1] = winding[c, 1]
        out_ids[q] = ids[c]
        if ids[c] > id_max:
            id_max = ids[c]
        q += 1
    return pts, off, w, out_ids, removed, id_max


def compact_curves(points, offsets, winding, ids, keep, extra_markers=0, extra_curves=0):
    """The curves of a front where ``keep`` is True, in order (one compiled pass, copies only),
    with room for ``extra_curves`` new curves of ``extra_markers`` markers in all at the end.

    Parameters
    ----------
    points : ndarray, shape (M, 2)
    offsets : ndarray, shape (n + 1,)
    winding : ndarray, shape (n, 2)
    ids : ndarray, shape (n,)
    keep : array_like of bool, shape (n,)
    extra_markers, extra_curves : int
        Rows left unset at the end of the returned points and of winding/ids (>= 0).

    Returns
    -------
    points : ndarray, shape (K + extra_markers, 2)
        The kept curves' markers first (K of them).
    offsets : ndarray, shape (n_kept + 1,)
    winding : ndarray, shape (n_kept + extra_curves, 2)
    ids : ndarray, shape (n_kept + extra_curves,)
    removed_winding : ndarray, shape (2,)
        Sum of the windings of the curves left out.
    max_kept_id : int
        Largest id kept (-1 when none).
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    n = off.size - 1
    w = np.ascontiguousarray(winding, dtype=np.int64).reshape(-1, 2)
    cid = np.ascontiguousarray(ids, dtype=np.int64).reshape(-1)
    kp = np.ascontiguousarray(keep, dtype=bool).reshape(-1)
    if pts.ndim != 2 or pts.shape[1] != 2 or off[-1] != pts.shape[0]:
        raise ValueError("points must have shape (offsets[-1], 2)")
    if w.shape[0] != n or cid.shape[0] != n or kp.shape[0] != n:
        raise ValueError(f"winding, ids and keep must have {n} rows (one per curve)")
    if int(extra_markers) < 0 or int(extra_curves) < 0:
        raise ValueError("extra_markers and extra_curves must be >= 0")
    out = _compact_kernel(
        pts, off, w, cid, kp.astype(np.uint8), int(extra_markers), int(extra_curves)
    )
    return out[0], out[1], out[2], out[3], out[4], int(out[5])
