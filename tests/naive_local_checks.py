"""Plain reference of the local contact check's limit update (Topology.check_local).

Pairs from the brute-force :func:`naive_topology.close_pairs` (all nine period shifts, shapely
distances); the limit formulas written out pair by pair.
"""

from __future__ import annotations

import numpy as np
from naive_topology import close_pairs, segments


def naive_limits(front, Q, U, lim, d, R, arc_min):
    """Limits after a local check of curves ``Q`` (no hole-escape refinement).

    ``lim[x] = U[x] + (R - d/2)/2`` for x in Q, then for every pair within R with a segment on
    a curve of Q: ``lim[z] = min(lim[z], U[z] + max((g - d/2)/2, 1e-3 d))`` for both curves.
    Returns ``(lim, contact)``, contact: a facing pair (non-positive direction product) with
    ``g < d`` among those pairs.
    """
    a, b, curve, _, _, _ = segments(front)
    Q = set(int(q) for q in Q)
    lim = np.array(lim, float, copy=True)
    for x in Q:
        lim[x] = U[x] + 0.5 * (R - 0.5 * d)
    contact = False
    for (i, j, _sx, _sy), g in close_pairs(front, R, arc_min).items():
        x, y = int(curve[i]), int(curve[j])
        if x not in Q and y not in Q:
            continue
        s = max(0.5 * (g - 0.5 * d), 1e-3 * d)
        lim[x] = min(lim[x], U[x] + s)
        lim[y] = min(lim[y], U[y] + s)
        if g < d and np.dot(b[i] - a[i], b[j] - a[j]) <= 0.0:
            contact = True
    return lim, contact


def naive_boxes(front):
    """Per-curve ``(xmin, xmax, ymin, ymax)`` of the markers and the closing end, shape (n, 4)."""
    out = np.empty((front.n_curves, 4))
    for c in range(front.n_curves):
        p = front.curve(c)
        q = np.vstack([p, p[0] + front.L * front.winding[c]])
        out[c] = (q[:, 0].min(), q[:, 0].max(), q[:, 1].min(), q[:, 1].max())
    return out


def naive_near_curves(front, Q, pad):
    """Curves whose box comes within ``pad`` of the box of a curve of Q in both axes for one
    period shift (explicit shifts -3..3), plus Q itself: the set :func:`near_curves` must
    return."""
    box = naive_boxes(front)
    L = front.L
    out = set(int(q) for q in Q)
    for q in Q:
        for c in range(front.n_curves):
            ok = [False, False]
            for ax in (0, 1):
                lo, hi = box[q, 2 * ax] - pad, box[q, 2 * ax + 1] + pad
                for k in range(-3, 4):
                    if box[c, 2 * ax] + k * L <= hi and lo <= box[c, 2 * ax + 1] + k * L:
                        ok[ax] = True
            if ok[0] and ok[1]:
                out.add(c)
    return out


def naive_local_check(front, Q, U, lim, d, R, arc_min, esc_mode, window, floor):
    """The limit update of ``_spatial.local_check`` written out pair by pair over the
    brute-force pairs within R (all shifts, shapely distances): ``lim[z] = min(lim[z], U[z] +
    max(s, floor))`` for both curves of every pair with a segment on Q, ``s = (g - d/2)/2``,
    and ``min(s, (g - d)/2)`` for a selected pair at ``g >= window`` (esc_mode 1: facing
    pairs of two closed loops of opposite signed area; 2: every facing pair). Returns the
    limits and the dict of the facing pairs with ``g < window`` (the pairs it returns)."""
    a, b, curve, _, _, _ = segments(front)
    areas = front.signed_areas()
    closed = ~np.any(front.winding != 0, axis=1)
    sgn = np.where(closed, np.sign(areas), 0.0)
    Q = set(int(q) for q in Q)
    lim = np.array(lim, float, copy=True)
    back = {}
    for key, g in close_pairs(front, R, arc_min).items():
        i, j = key[0], key[1]
        x, y = int(curve[i]), int(curve[j])
        if x not in Q and y not in Q:
            continue
        facing = np.dot(b[i] - a[i], b[j] - a[j]) <= 0.0
        sel = facing and (esc_mode == 2 or (esc_mode == 1 and x != y and sgn[x] * sgn[y] < 0))
        s = 0.5 * (g - 0.5 * d)
        if sel and g >= window:
            s = min(s, 0.5 * (g - d))
        s = max(s, floor)
        lim[x] = min(lim[x], U[x] + s)
        lim[y] = min(lim[y], U[y] + s)
        if facing and g < window:
            back[key] = g
    return lim, back


def naive_pieces_cross(pieces, before, L):
    """Reference of ``sharpfront.topology._pieces_cross`` (its code until the seventh
    session): every crossing pair of the pieces (``crossing_segment_pairs``, the hash of all
    their segments), then whether one of the two is new. Whether the surgery made a crossing:
    a junction edge or a segment with a marker moved by the area restoration that crosses any
    segment of the new pieces (on the torus).

    ``pieces``: ``[(p (m, 2), w (2,), junction), ...]`` with ``junction`` the marker indices
    whose consecutive pairs are the junction edges; ``before``: the markers before the area
    move, same shapes. Crossings between two untouched segments were there before the surgery
    (parents that overlap, e.g. an initial scene) and do not count."""
    from sharpfront import _spatial
    from sharpfront.front import FrontState

    pts = np.ascontiguousarray(np.concatenate([p for p, _, _ in pieces]), dtype=np.float64)
    sizes = [p.shape[0] for p, _, _ in pieces]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    w = np.array([np.asarray(w, np.int64) for _, w, _ in pieces], np.int64).reshape(-1, 2)
    tmp = FrontState._trusted(pts, off, L, w, np.arange(len(pieces), dtype=np.int64), 0, 0)
    ci, cj, _ = _spatial.crossing_segment_pairs(tmp)
    if ci.size == 0:
        return False
    new = np.zeros(pts.shape[0], bool)
    for q, ((p, _, jn), p0) in enumerate(zip(pieces, before)):
        moved = np.any(p != p0, axis=1)
        seg_new = moved | np.roll(moved, -1)  # segment k: markers k and k + 1
        for e in list(jn)[0::2]:
            seg_new[int(e)] = True
        new[off[q] : off[q + 1]] = seg_new
    return bool(np.any(new[ci] | new[cj]))
