"""Compiled kernels of the circle/polygon hybrid (private; public wrappers in sharpfront.hybrid).

* :func:`_shape_errors` — per closed loop: signed area, centroid, and the exact area of the
  intersection of the polygon with the equal-area disc centred at the centroid (sum over the
  edges of the signed area of triangle (centre, p_i, p_{i+1}) intersected with the disc).
* :func:`_gap_targets` — the target arrays of :func:`_boundary_gaps` (circles, then one
  segment per marker) in one pass.
* :func:`_boundary_gaps` — for query circles, the smallest distance between the query circle's
  boundary and any other interface (circles and polygon segments, minimum image on the torus),
  found with a uniform cell list; also the smallest *effective* gap, the distance less the
  worst-case approach of the pair over a time horizon (per-pair closing speeds).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit


@njit
def _tri_disc(px, py, qx, qy, r):
    """Signed area of triangle (0, p, q) intersected with the disc |x| <= r (centre at 0)."""
    dx = qx - px
    dy = qy - py
    a = dx * dx + dy * dy
    if a == 0.0:
        return 0.0
    b = px * dx + py * dy
    c = px * px + py * py - r * r
    disc = b * b - a * c
    t1 = 2.0
    t2 = 2.0
    if disc > 0.0:
        s = math.sqrt(disc)
        # roots of a t^2 + 2 b t + c = 0, cancellation-free
        qq = -(b + s) if b >= 0.0 else -(b - s)
        r1 = qq / a
        r2 = c / qq if qq != 0.0 else r1
        t1 = min(r1, r2)
        t2 = max(r1, r2)
    # sub-segments [0, t1], [t1, t2], [t2, 1] (empty ones skipped): no allocation
    u0 = 0.0
    u1 = t1 if 0.0 < t1 < 1.0 else 0.0
    u2 = t2 if 0.0 < t2 < 1.0 else u1
    r2 = r * r
    out = 0.0
    for k in range(3):
        if k == 0:
            ta, tb = u0, u1
        elif k == 1:
            ta, tb = u1, u2
        else:
            ta, tb = u2, 1.0
        if tb <= ta:
            continue
        ax = px + ta * dx
        ay = py + ta * dy
        bx = px + tb * dx
        by = py + tb * dy
        tm = 0.5 * (ta + tb)
        mx = px + tm * dx
        my = py + tm * dy
        cr = ax * by - ay * bx
        if mx * mx + my * my <= r2:
            out += 0.5 * cr
        else:
            out += 0.5 * r2 * math.atan2(cr, ax * bx + ay * by)
    return out


@njit
def _shape_errors(points, offsets, shift, area, cen, radius, inter, err):
    r"""Per curve ``c``: signed area ``area[c]``, centroid ``cen[c]`` (unwrapped), equal-area
    radius ``radius[c]``, intersection area ``inter[c]`` of the loop with the disc and the
    relative symmetric difference ``err[c] = 2 (|a| - I) / |a|``. Wrapping curves (nonzero
    ``shift``) get NaN centroid/radius and ``err = inf``."""
    n = offsets.size - 1
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        if shift[c, 0] != 0.0 or shift[c, 1] != 0.0 or o1 - o0 < 3:
            area[c] = np.nan
            cen[c, 0] = np.nan
            cen[c, 1] = np.nan
            radius[c] = np.nan
            inter[c] = np.nan
            err[c] = np.inf
            continue
        # shoelace area and centroid relative to the first marker (less cancellation)
        x0 = points[o0, 0]
        y0 = points[o0, 1]
        s = 0.0
        sx = 0.0
        sy = 0.0
        for i in range(o0, o1):
            j = i + 1 if i + 1 < o1 else o0
            ax = points[i, 0] - x0
            ay = points[i, 1] - y0
            bx = points[j, 0] - x0
            by = points[j, 1] - y0
            cr = ax * by - ay * bx
            s += cr
            sx += (ax + bx) * cr
            sy += (ay + by) * cr
        a = 0.5 * s
        area[c] = a
        if a == 0.0:
            cen[c, 0] = np.nan
            cen[c, 1] = np.nan
            radius[c] = 0.0
            inter[c] = 0.0
            err[c] = np.inf
            continue
        cx = sx / (6.0 * a)
        cy = sy / (6.0 * a)
        cen[c, 0] = x0 + cx
        cen[c, 1] = y0 + cy
        r = math.sqrt(abs(a) / math.pi)
        radius[c] = r
        acc = 0.0
        for i in range(o0, o1):
            j = i + 1 if i + 1 < o1 else o0
            acc += _tri_disc(
                points[i, 0] - x0 - cx,
                points[i, 1] - y0 - cy,
                points[j, 0] - x0 - cx,
                points[j, 1] - y0 - cy,
                r,
            )
        I = acc if a > 0.0 else -acc
        inter[c] = I
        e = 2.0 * (abs(a) - I) / abs(a)
        err[c] = e if e > 0.0 else 0.0


@njit
def _seg_gap(ax, ay, bx, by, r):
    """Distance between the circle |x| = r and segment ab (coordinates relative to its centre);
    negative when they cross. Also returns whether the segment lies inside the disc."""
    dx = bx - ax
    dy = by - ay
    ll = dx * dx + dy * dy
    t = 0.0
    if ll > 0.0:
        t = -(ax * dx + ay * dy) / ll
        t = min(1.0, max(0.0, t))
    px = ax + t * dx
    py = ay + t * dy
    dmin = math.sqrt(px * px + py * py)
    dmax = max(math.sqrt(ax * ax + ay * ay), math.sqrt(bx * bx + by * by))
    g = max(dmin - r, r - dmax)
    return g, r - dmax > 0.0


@njit
def _boundary_gaps(
    qx, qy, qr, qown, qu, qph, tx, ty, te, tkind, tdx, tdy, town, tgas, tprec, L, cut, w, m,
    gap, inside, partner, egap, epartner,
):  # fmt: skip
    r"""Smallest boundary distance from each query circle to the targets, raw and after the
    worst-case approach over a horizon.

    Queries: centres ``(qx, qy)`` in ``[0, L)``, radii ``qr``, owner codes ``qown``, closing
    speeds ``qu`` and the phase outside the query disc ``qph`` (0 gas, 1 precipitate).
    Targets: centres ``(tx, ty)`` in ``[0, L)`` (segment midpoints for segments), extents
    ``te`` (radius or half-length), kind 0 circle / 1 segment, half-vectors ``(tdx, tdy)`` for
    segments, owner codes ``town`` (a target with the query's owner code is skipped), and the
    speeds at which the target closes a gap filled with gas (``tgas``) or precipitate
    (``tprec``). Per pair the *effective gap* is

    .. math:: g_e = g - w\,(u_q + u_t),

    ``u_t`` the target speed of the query's phase. Only targets whose effective gap can be
    ``<= cut`` are examined (centre distance less both extents at most
    ``cut + w (u_q + u_t)``; ``gap``/``egap`` are ``inf`` when none is): raw gaps and
    effective gaps ``<= cut`` are exact, larger ones are ``inf`` or some value ``> cut``.
    ``inside`` counts targets lying inside the query disc; ``partner`` / ``epartner`` are the
    indices of the targets with the smallest raw / effective gap (-1 if none). ``m`` x ``m``
    cells; ``cut`` finite (the wrapper passes ``2 L`` for "every pair").
    """
    count, order, m_used = _gap_grid(tx, ty, te, tgas, tprec, L, w, m)
    _gap_query(
        qx, qy, qr, qown, qu, qph, tx, ty, te, tkind, tdx, tdy, town, tgas, tprec, L, cut, w,
        m_used, count, order, gap, inside, partner, egap, epartner,
    )  # fmt: skip


@njit
def _gap_grid(tx, ty, te, tgas, tprec, L, w, m):
    """The cell list of :func:`_boundary_gaps`: every target entered in the cells its reach
    disc (radius ``te + w max(tgas, tprec)``) can touch, on ``m`` x ``m`` cells (coarsened
    while the entries exceed 64 per target). Returns ``(count, order, m)``: the cell ``c``
    holds the targets ``order[count[c]:count[c + 1]]``. A grid built for a horizon ``w``
    serves every query of the same targets with a horizon ``<= w`` (their reach discs are
    contained in those used here)."""
    nt = tx.size
    # every target is entered in the cells its *reach* disc can touch, radius
    # R_t = te + w max(u_gas, u_prec) (a square of cells around its own), so a query scans only
    # the cells of its own reach, radius qr + cut + w u_q: a pair whose effective gap can be
    # <= cut has intersecting reach discs, hence a common cell (a few large or fast targets
    # fill many cells instead of widening every query's search); the grid is coarsened while
    # the entries exceed 64 per target (a few targets that reach across the box would
    # otherwise fill every cell)
    ax = np.empty(nt, np.int64)
    while True:
        s = L / m
        cnt = 0
        for k in range(nt):
            rk = te[k] + w * max(tgas[k], tprec[k])
            a = int(math.ceil(rk / s)) if rk < L else m
            ax[k] = a
            n1 = m if 2 * a + 1 >= m else 2 * a + 1
            cnt += n1 * n1
        if m == 1 or cnt <= 64 * nt + 4 * m * m:
            break
        m = max(1, m // 2)
    count = np.zeros(m * m + 1, np.int64)
    for k in range(nt):
        ix0 = min(int(tx[k] / s), m - 1)
        iy0 = min(int(ty[k] / s), m - 1)
        a = ax[k]
        n1 = m if 2 * a + 1 >= m else 2 * a + 1
        for i in range(n1):
            ix = i if n1 == m else (ix0 - a + i) % m
            for j in range(n1):
                iy = j if n1 == m else (iy0 - a + j) % m
                count[ix * m + iy + 1] += 1
    for c in range(m * m):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(cnt, np.int64)
    for k in range(nt):
        ix0 = min(int(tx[k] / s), m - 1)
        iy0 = min(int(ty[k] / s), m - 1)
        a = ax[k]
        n1 = m if 2 * a + 1 >= m else 2 * a + 1
        for i in range(n1):
            ix = i if n1 == m else (ix0 - a + i) % m
            for j in range(n1):
                iy = j if n1 == m else (iy0 - a + j) % m
                c = ix * m + iy
                order[fill[c]] = k
                fill[c] += 1
    return count, order, m


@njit
def _gap_query(
    qx, qy, qr, qown, qu, qph, tx, ty, te, tkind, tdx, tdy, town, tgas, tprec, L, cut, w, m,
    count, order, gap, inside, partner, egap, epartner,
):  # fmt: skip
    """The queries of :func:`_boundary_gaps` on the cell list ``(count, order)`` of
    :func:`_gap_grid` (``m`` x ``m`` cells, built for a horizon ``>= w``); ``seen`` visits
    each target once per query."""
    nt = tx.size
    nq = qx.size
    s = L / m
    seen = np.full(nt, -1, np.int64)
    for q in range(nq):
        reach = qr[q] + cut + w * qu[q]
        ww = int(math.ceil(reach / s)) if reach < L else m
        ix0 = min(int(qx[q] / s), m - 1)
        iy0 = min(int(qy[q] / s), m - 1)
        full = 2 * ww + 1 >= m
        nx = m if full else 2 * ww + 1
        best = np.inf
        bi = -1
        ebest = np.inf
        ebi = -1
        nin = 0
        for a in range(nx):
            ix = a if full else (ix0 - ww + a) % m
            for b in range(nx):
                iy = b if full else (iy0 - ww + b) % m
                cc = ix * m + iy
                for p in range(count[cc], count[cc + 1]):
                    k = order[p]
                    if seen[k] == q or town[k] == qown[q]:
                        continue
                    seen[k] = q
                    ut = tgas[k] if qph[q] == 0 else tprec[k]
                    ddx = tx[k] - qx[q]
                    ddy = ty[k] - qy[q]
                    ddx -= L * math.floor(ddx / L + 0.5)
                    ddy -= L * math.floor(ddy / L + 0.5)
                    d = math.sqrt(ddx * ddx + ddy * ddy)
                    if d - te[k] - qr[q] > cut + w * (qu[q] + ut):
                        continue
                    if tkind[k] == 0:
                        g = max(d - qr[q] - te[k], abs(qr[q] - te[k]) - d)
                        isin = qr[q] - te[k] - d > 0.0
                    else:
                        g, isin = _seg_gap(
                            ddx - tdx[k], ddy - tdy[k], ddx + tdx[k], ddy + tdy[k], qr[q]
                        )
                    if isin:
                        nin += 1
                    if g < best:
                        best = g
                        bi = k
                    ge = g - w * (qu[q] + ut)
                    if ge < ebest:
                        ebest = ge
                        ebi = k
        gap[q] = best
        inside[q] = nin
        partner[q] = bi
        egap[q] = ebest
        epartner[q] = ebi


@njit
def _gap_targets(
    cx, cy, cr, cgas, cprec, cids, P, offsets, shift, pgas, pprec, pids, L,
    tx, ty, te, tkind, tdx, tdy, town, tgas, tprec, tid,
):  # fmt: skip
    r"""Fill the target arrays of :func:`_boundary_gaps` (size ``k + M``): the ``k`` circles
    first (centres ``(cx, cy)``, radii ``cr``, speeds ``cgas``/``cprec``, ids ``cids``; owner
    code ``-1 - j``), then one segment per marker of the curves ``P`` (M, 2) / ``offsets``
    (n + 1,) (segment ``i`` from ``P[i]`` to the next marker of its curve, the last one shifted
    by ``shift[c]`` = ``L * winding[c]``): midpoint wrapped into ``[0, L)``, half-length, half-
    vector, owner code ``c``, the curve's speeds ``pgas[c]``/``pprec[c]`` and id ``pids[c]``."""
    k = cx.size
    for j in range(k):
        tx[j] = cx[j] % L
        ty[j] = cy[j] % L
        te[j] = cr[j]
        tkind[j] = 0
        tdx[j] = 0.0
        tdy[j] = 0.0
        town[j] = -1 - j
        tgas[j] = cgas[j]
        tprec[j] = cprec[j]
        tid[j] = cids[j]
    n = offsets.size - 1
    for c in range(n):
        a = offsets[c]
        b = offsets[c + 1]
        for i in range(a, b):
            px = P[i, 0]
            py = P[i, 1]
            if i + 1 < b:
                qx = P[i + 1, 0]
                qy = P[i + 1, 1]
            else:
                qx = P[a, 0] + shift[c, 0]
                qy = P[a, 1] + shift[c, 1]
            hx = 0.5 * (qx - px)
            hy = 0.5 * (qy - py)
            t = k + i
            tx[t] = (0.5 * (px + qx)) % L
            ty[t] = (0.5 * (py + qy)) % L
            te[t] = math.hypot(hx, hy)
            tkind[t] = 1
            tdx[t] = hx
            tdy[t] = hy
            town[t] = c
            tgas[t] = pgas[c]
            tprec[t] = pprec[c]
            tid[t] = pids[c]
