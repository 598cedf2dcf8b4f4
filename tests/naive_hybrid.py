"""Slow, obviously correct numpy references for sharpfront._hybrid_kernels."""

from __future__ import annotations

import math

import numpy as np


def polygon_disc_intersection(poly, center, r):
    """Area of (simple polygon ``poly`` (m, 2), either orientation) intersected with the disc.

    Green's theorem on the boundary of the intersection: every edge is cut at its crossings
    with the circle; pieces inside the disc contribute ``x dy - y dx`` along the edge, pieces
    outside contribute the circular arc between their end angles (``r^2 dtheta``).
    """
    p = np.asarray(poly, float) - np.asarray(center, float)
    total = 0.0
    m = p.shape[0]
    for i in range(m):
        a = p[i]
        b = p[(i + 1) % m]
        d = b - a
        # |a + t d|^2 = r^2
        A = d @ d
        B = 2 * a @ d
        C = a @ a - r * r
        ts = [0.0, 1.0]
        disc = B * B - 4 * A * C
        if A > 0 and disc > 0:
            for s in (-1.0, 1.0):
                t = (-B + s * math.sqrt(disc)) / (2 * A)
                if 0 < t < 1:
                    ts.append(t)
        ts.sort()
        for ta, tb in zip(ts[:-1], ts[1:]):
            u = a + ta * d
            v = a + tb * d
            mid = a + 0.5 * (ta + tb) * d
            if mid @ mid <= r * r:
                total += 0.5 * (u[0] * v[1] - u[1] * v[0])
            else:
                th = math.atan2(v[1], v[0]) - math.atan2(u[1], u[0])
                th = (th + math.pi) % (2 * math.pi) - math.pi
                total += 0.5 * r * r * th
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - p[:, 1] * np.roll(p[:, 0], -1))
    return total if area > 0 else -total


def shape_error(poly):
    """``(error, area, centroid, radius)`` of a closed polygon against its equal-area disc."""
    p = np.asarray(poly, float)
    q = np.roll(p, -1, axis=0)
    cr = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    a = 0.5 * cr.sum()
    cen = ((p + q) * cr[:, None]).sum(axis=0) / (6 * a)
    r = math.sqrt(abs(a) / math.pi)
    inter = polygon_disc_intersection(p, cen, r)
    return 2 * (abs(a) - inter) / abs(a), a, cen, r


def boundary_gaps(qc, qr, qowner, circles_c, circles_r, segs_a, segs_b, seg_owner, L):
    """Brute-force minimum boundary distance of every query circle to every other interface.

    Owners: circle ``j`` has owner ``-1 - j``; a segment has its curve index. Returns
    ``(gap, inside)`` as in :func:`sharpfront.hybrid.boundary_gaps`.
    """
    nq = len(qr)
    gap = np.full(nq, np.inf)
    inside = np.zeros(nq, int)
    for i in range(nq):
        c = np.asarray(qc[i], float)
        r = float(qr[i])
        for j in range(len(circles_r)):
            if qowner[i] == -1 - j:
                continue
            d = np.asarray(circles_c[j], float) - c
            d -= L * np.round(d / L)
            dd = float(np.hypot(*d))
            rj = float(circles_r[j])
            g = max(dd - r - rj, abs(r - rj) - dd)
            gap[i] = min(gap[i], g)
            inside[i] += r - rj - dd > 0
        for k in range(len(segs_a)):
            if qowner[i] == seg_owner[k]:
                continue
            a = np.asarray(segs_a[k], float)
            b = np.asarray(segs_b[k], float)
            mid = 0.5 * (a + b)
            sh = mid - c
            sh = L * np.round(sh / L)
            a = a - c - sh
            b = b - c - sh
            # closest point by dense sampling refined exactly: project the origin
            d = b - a
            t = np.clip(-(a @ d) / (d @ d), 0, 1) if d @ d > 0 else 0.0
            dmin = float(np.hypot(*(a + t * d)))
            dmax = max(float(np.hypot(*a)), float(np.hypot(*b)))
            gap[i] = min(gap[i], max(dmin - r, r - dmax))
            inside[i] += r - dmax > 0
    return gap, inside


def effective_gaps(
    qc, qr, qowner, qu, qphase, circles_c, circles_r, circles_u, segs_a, segs_b, seg_owner,
    seg_u, L, w,
):  # fmt: skip
    """Brute-force smallest effective gap ``g - w (u_q + u_t)`` of every query circle.

    ``circles_u`` (k, 2) and ``seg_u`` (n_seg, 2): target speeds (gas, precipitate); the
    column used is the query's phase ``qphase`` (0 gas, 1 precipitate). Gaps as in
    :func:`boundary_gaps`, each pair separately.
    """
    nq = len(qr)
    out = np.full(nq, np.inf)
    for i in range(nq):
        c = np.asarray(qc[i], float)
        r = float(qr[i])
        col = int(qphase[i])
        for j in range(len(circles_r)):
            if qowner[i] == -1 - j:
                continue
            d = np.asarray(circles_c[j], float) - c
            d -= L * np.round(d / L)
            dd = float(np.hypot(*d))
            rj = float(circles_r[j])
            g = max(dd - r - rj, abs(r - rj) - dd)
            out[i] = min(out[i], g - w * (qu[i] + circles_u[j][col]))
        for k in range(len(segs_a)):
            if qowner[i] == seg_owner[k]:
                continue
            a = np.asarray(segs_a[k], float)
            b = np.asarray(segs_b[k], float)
            mid = 0.5 * (a + b)
            sh = L * np.round((mid - c) / L)
            a = a - c - sh
            b = b - c - sh
            d = b - a
            t = np.clip(-(a @ d) / (d @ d), 0, 1) if d @ d > 0 else 0.0
            dmin = float(np.hypot(*(a + t * d)))
            dmax = max(float(np.hypot(*a)), float(np.hypot(*b)))
            g = max(dmin - r, r - dmax)
            out[i] = min(out[i], g - w * (qu[i] + seg_u[k][col]))
    return out


def closing_speeds(f, f_slack, circle_sign, circle_r, curves_K):
    """Reference of :func:`sharpfront.hybrid.closing_speeds` from given curvatures: per circle
    and per curve (list of marker-curvature arrays) the (gas, precipitate) columns
    ``max((f+ - K)_+)``, ``max((K - f-)_+)``, ``f+- = f +- f_slack |f|``."""
    fh, fl = f + f_slack * abs(f), f - f_slack * abs(f)
    circ = [(max(fh - s / r, 0.0), max(s / r - fl, 0.0)) for s, r in zip(circle_sign, circle_r)]
    curv = [(max(0.0, float(np.max(fh - K))), max(0.0, float(np.max(K - fl)))) for K in curves_K]
    return np.array(circ, float).reshape(-1, 2), np.array(curv, float).reshape(-1, 2)
