"""Slow, obviously correct references for the spatial hash, validity checker and surgery tests.

Brute force over all segment pairs and all nine period shifts; segment distances from shapely
(an independent implementation) rather than from the kernels' formula.
"""

from __future__ import annotations

import itertools

import numpy as np
import shapely


def segments(front):
    """Segment endpoints, curve index and arc-length intervals (plain loops)."""
    a, b, curve, s0, s1 = [], [], [], [], []
    perim = []
    for c in range(front.n_curves):
        p = front.curve(c)
        m = p.shape[0]
        s = 0.0
        for k in range(m):
            q = p[k + 1] if k + 1 < m else p[0] + front.L * front.winding[c]
            ln = float(np.hypot(*(q - p[k])))
            a.append(p[k].copy())
            b.append(np.asarray(q, float))
            curve.append(c)
            s0.append(s)
            s1.append(s + ln)
            s += ln
        perim.append(s)
    return np.array(a), np.array(b), np.array(curve), np.array(s0), np.array(s1), np.array(perim)


def seg_dist(a, b, c, d):
    """Distance between two segments via shapely."""
    return shapely.LineString([a, b]).distance(shapely.LineString([c, d]))


def _gap(i0, i1, j0, j1):
    return max(j0 - i1, i0 - j1, 0.0)


def same_curve_gap(i, j, shift, curve, s0, s1, perim, winding):
    """Arc separation on one lift (inf when the shifted copy is another strand)."""
    c = curve[i]
    w = winding[c]
    P = perim[c]
    if not np.any(w):
        if np.any(shift):
            return np.inf
        return min(_gap(s0[i], s1[i], s0[j] + k * P, s1[j] + k * P) for k in (-1, 0, 1))
    for k in range(-3, 4):
        if np.array_equal(np.asarray(shift), k * w):
            return _gap(s0[i], s1[i], s0[j] + k * P, s1[j] + k * P)
    return np.inf


def close_pairs(front, distance, arc_min=None, antiparallel_only=False):
    """Set of ``(i, j, sx, sy)`` for segment pairs closer than ``distance`` (brute force)."""
    arc_min = 2.0 * distance if arc_min is None else arc_min
    a, b, curve, s0, s1, perim = segments(front)
    L = front.L
    out = {}
    for i, j in itertools.combinations(range(len(a)), 2):
        for sx, sy in itertools.product((-1, 0, 1), repeat=2):
            S = L * np.array([sx, sy], float)
            d = seg_dist(a[i], b[i], a[j] + S, b[j] + S)
            if d >= distance:
                continue
            if curve[i] == curve[j]:
                g = same_curve_gap(i, j, (sx, sy), curve, s0, s1, perim, front.winding)
                if g < arc_min:
                    continue
            if antiparallel_only and np.dot(b[i] - a[i], b[j] - a[j]) > 0:
                continue
            out[(i, j, sx, sy)] = d
    return out


def crossing_pairs(front):
    """Set of ``(i, j, sx, sy)`` for intersecting non-consecutive segments (brute force)."""
    a, b, curve, s0, s1, perim = segments(front)
    L = front.L
    off = front.offsets
    out = set()
    for i, j in itertools.combinations(range(len(a)), 2):
        for sx, sy in itertools.product((-1, 0, 1), repeat=2):
            c = curve[i]
            if curve[j] == c:
                if j == i + 1 and sx == 0 and sy == 0:
                    continue
                w = front.winding[c]
                if i == off[c] and j == off[c + 1] - 1 and (sx, sy) == (-w[0], -w[1]):
                    continue
            S = L * np.array([sx, sy], float)
            if shapely.LineString([a[i], b[i]]).intersects(
                shapely.LineString([a[j] + S, b[j] + S])
            ):
                out.add((i, j, sx, sy))
    return out


def phase_at(front, x, y):
    """Precipitate indicator at a point from winding numbers of every loop image (no wrapping)."""
    if front.wraps:
        raise ValueError("phase_at handles fronts without wrapping curves only")
    L = front.L
    total = front.background
    for c in range(front.n_curves):
        p = front.curve(c)
        for sx, sy in itertools.product((-2, -1, 0, 1, 2), repeat=2):
            q = p + L * np.array([sx, sy])
            ang = np.arctan2(q[:, 1] - y, q[:, 0] - x)
            dang = np.diff(np.concatenate([ang, ang[:1]]))
            dang = (dang + np.pi) % (2 * np.pi) - np.pi
            total += int(round(dang.sum() / (2 * np.pi)))
    return total


def precipitate_area_raster(front, n=400):
    """Precipitate area by point sampling on an n x n grid of the box (no wrapping)."""
    L = front.L
    g = (np.arange(n) + 0.5) * L / n
    polys = []
    for c in range(front.n_curves):
        polys.append(front.curve(c))
    X, Y = np.meshgrid(g, g)
    ind = np.full(X.shape, front.background, dtype=int)
    import matplotlib.path as mpath

    pts = np.c_[X.ravel(), Y.ravel()]
    for c, p in enumerate(polys):
        sign = 1 if front.signed_areas()[c] > 0 else -1
        for sx, sy in itertools.product((-1, 0, 1), repeat=2):
            path = mpath.Path(p + L * np.array([sx, sy]))
            ind += sign * path.contains_points(pts).reshape(X.shape)
    return ind, float(ind.sum()) * (L / n) ** 2
