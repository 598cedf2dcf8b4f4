"""Slow, obviously correct references for the spatial hash, validity checker and surgery tests.

Brute force over all segment pairs and all nine period shifts; segment distances from shapely
(an independent implementation) rather than from the kernels' formula.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely

# the exact single-marker moves of the area restoration: the library's numpy code (kept in
# topology.py for the morphological fallback), reused by the reference rather than copied
from sharpfront.topology import _sequential_moves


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
    mid = 0.5 * (a + b)
    half = 0.5 * np.hypot(*(b - a).T)
    out = {}
    for sx, sy in itertools.product((-1, 0, 1), repeat=2):
        S = L * np.array([sx, sy], float)
        # triangle inequality: segments whose midpoints are farther apart than the half
        # lengths plus the distance cannot be closer than the distance
        dm = np.hypot(*(mid[:, None, :] - mid[None, :, :] - S).transpose(2, 0, 1))
        cand = np.argwhere(np.triu(dm <= half[:, None] + half[None, :] + distance, 1))
        for i, j in cand:
            i, j = int(i), int(j)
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
    mid = 0.5 * (a + b)
    half = 0.5 * np.hypot(*(b - a).T)
    out = set()
    for sx, sy in itertools.product((-1, 0, 1), repeat=2):
        S0 = L * np.array([sx, sy], float)
        dm = np.hypot(*(mid[:, None, :] - mid[None, :, :] - S0).transpose(2, 0, 1))
        # too far apart to touch (triangle inequality)
        cand = np.argwhere(np.triu(dm <= (half[:, None] + half[None, :]) * (1 + 1e-9), 1))
        for i, j in cand:
            i, j = int(i), int(j)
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


# ---------------------------------------------------------------------- random scenes
def _closed(c, R, n, kind, rng, cw=False, jitter=0.05):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + rng.uniform(0, 2 * np.pi)
    if kind == "circle":
        r = np.full(n, R)
    elif kind == "wobbly":
        k = int(rng.integers(2, 6))
        r = R * (1.0 + 0.15 * np.sin(k * t + rng.uniform(0, 6)))
    elif kind == "square":
        # square of half-side R / sqrt(2) sampled along its edges
        s = R / np.sqrt(2.0)
        per = np.linspace(0.0, 8.0 * s, n, endpoint=False)
        side = (per // (2 * s)).astype(int)
        u = per - side * 2 * s - s
        pts = np.empty((n, 2))
        pts[side == 0] = np.c_[u[side == 0], -s + 0 * u[side == 0]]
        pts[side == 1] = np.c_[s + 0 * u[side == 1], u[side == 1]]
        pts[side == 2] = np.c_[-u[side == 2], s + 0 * u[side == 2]]
        pts[side == 3] = np.c_[-s + 0 * u[side == 3], -u[side == 3]]
        p = c + pts
        return p[::-1].copy() if cw else p
    else:  # random convex-ish polygon: jittered angles
        r = R * (1.0 + jitter * rng.uniform(-1, 1, n))
    p = np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]
    return p[::-1].copy() if cw else p


def random_scene(
    rng, L=60.0, h=1.0, d=None, n_max=8, max_overlap=0.4, allow_stripe=True, kinds=None, jitter=0.05
):
    """A random front rich in contacts: clusters (circles, wobbly, squares, polygons) placed at
    random or snapped next to each other (gap in ``[-max_overlap, 1.5]`` times d, across the
    periodic boundary too), holes near their cluster's rim, optionally a stripe, optionally
    inverted (holes in a box-filling precipitate).

    Returns ``(front, info)``; shallow overlaps (depth <= max_overlap * d) make the initial front
    cross itself on purpose: the surgery must resolve them. ``kinds`` (default all four) limits
    the cluster kinds drawn; ``jitter`` is the relative radial jitter of the "polygon" kind
    (default 0.05: at h << d both sides of such a loop are within d nearly everywhere). With
    the defaults the random stream is the one of the earlier sessions.
    """
    from sharpfront.front import FrontState

    d = h if d is None else d
    all_kinds = ("circle", "wobbly", "square", "polygon")
    kinds = all_kinds if kinds is None else tuple(kinds)
    placed = []  # (center, R_outer_max)
    curves = []
    winding = []
    stripe = bool(allow_stripe and rng.uniform() < 0.2)
    if stripe:
        y0 = rng.uniform(0, L)
        wid = rng.uniform(3.0, 10.0)
        n = int(L / (h * rng.uniform(0.7, 1.3)))
        x = np.linspace(0, L, n, endpoint=False)
        amp = rng.uniform(0, 0.3) * wid
        bot = np.c_[x, y0 - wid / 2 + amp * np.sin(2 * np.pi * x / L + rng.uniform(0, 6))]
        top = np.c_[L - x, y0 + wid / 2 + amp * np.sin(2 * np.pi * (L - x) / L)]
        curves += [bot, top]
        winding += [[1, 0], [-1, 0]]
        stripe = (y0, wid / 2 + amp)
    n_cl = int(rng.integers(1, n_max + 1))
    for _ in range(60):
        if len(placed) >= n_cl:
            break
        kind = kinds[int(rng.integers(0, len(kinds)))]
        R = rng.uniform(2.0, 0.2 * L)
        Rmax = R * (1.16 if kind == "wobbly" else 1.06)
        if placed and rng.uniform() < 0.6:
            c0, R0 = placed[int(rng.integers(0, len(placed)))]
            ang = rng.uniform(0, 2 * np.pi)
            gap = rng.uniform(-max_overlap, 1.5) * d
            if rng.uniform() < 0.1:
                gap = 1e-9 * d  # near-coincident
            c = c0 + (R0 + Rmax + gap) * np.array([np.cos(ang), np.sin(ang)])
        else:
            c = rng.uniform(0, L, 2)
        ok = True
        # the snapped partner may overlap by design; others must not overlap deeper
        for c1, R1 in placed:
            dv = c - c1
            dv -= L * np.round(dv / L)
            if np.hypot(*dv) < R1 + Rmax - max_overlap * d:
                ok = False
        if Rmax > 0.45 * L:
            ok = False
        if stripe:
            dy = (c[1] - stripe[0] + L / 2) % L - L / 2
            if abs(dy) < stripe[1] + Rmax + 0.5 * d:
                ok = False
        if not ok:
            continue
        n = max(8, int(2 * np.pi * R / (h * rng.uniform(0.7, 1.3))))
        curves.append(_closed(c, R, n, kind, rng, jitter=jitter))
        winding.append([0, 0])
        placed.append((c, Rmax))
        if R > 4.0 and rng.uniform() < 0.35 and kind != "square":
            r = rng.uniform(1.0, R - 3.0)
            Rmin = R * (0.84 if kind == "wobbly" else 0.94)
            off = rng.uniform(0.0, max(Rmin - r + max_overlap * d * 0.9, 0.0))
            ang = rng.uniform(0, 2 * np.pi)
            ch = c + off * np.array([np.cos(ang), np.sin(ang)])
            nh = max(8, int(2 * np.pi * r / (h * rng.uniform(0.7, 1.3))))
            curves.append(_closed(ch, r, nh, "circle", rng, cw=True))
            winding.append([0, 0])
    invert = (not stripe) and rng.uniform() < 0.3
    bg = 0
    if invert:
        curves = [c[::-1].copy() for c in curves]
        bg = 1
    if stripe and rng.uniform() < 0.3:
        # empty band in precipitate: reverse the rims only when no clusters were placed
        if not placed:
            curves = [c[::-1].copy() for c in curves]
            winding = [[-w[0], -w[1]] for w in winding]
    front = FrontState.from_curves(
        curves, L, winding=np.array(winding).reshape(-1, 2), background=bg
    )
    return front, {"stripe": bool(stripe), "inverted": invert, "n_clusters": len(placed)}


# ---------------------------------------------------------------------- surgery windows
def window_min_distances(A0, A1, B0, B1, arcs=None, perimeter=0.0, arc_min=0.0, closed=False):
    """Numpy reference of ``sharpfront._surgery_kernels.window_min_distances``: the full
    (nA, nB) distance matrix (brute force ``seg_dist``), pairs of one curve closer than
    ``arc_min`` along it masked, then row and column minima."""
    A0, A1, B0, B1 = (np.asarray(x, float) for x in (A0, A1, B0, B1))
    nA, nB = A0.shape[0], B0.shape[0]
    dist = np.empty((nA, nB))
    for p in range(nA):
        for q in range(nB):
            dist[p, q] = seg_dist(A0[p], A1[p], B0[q], B1[q])
    if arcs is not None:
        sa0, sa1, sb0, sb1 = (np.asarray(x, float) for x in arcs)
        g = np.maximum(np.maximum(sb0[None, :] - sa1[:, None], sa0[:, None] - sb1[None, :]), 0)
        if closed:
            for kP in (-perimeter, perimeter):
                g2 = np.maximum(
                    np.maximum(sb0[None, :] + kP - sa1[:, None], sa0[:, None] - sb1[None, :] - kP),
                    0,
                )
                g = np.minimum(g, g2)
        dist = np.where(g < arc_min, np.inf, dist)
    return dist.min(axis=1), dist.min(axis=0)


# ---------------------------------------------------------------------------------------------
# The reconnection move's area restoration and junction-crossing test as numpy code (the
# implementation of sharpfront.topology up to the fifth session): the references the compiled
# kernels of sharpfront._events_kernels must match bit for bit.


def _proper_cross(a, b, c, e):
    """Whether segments a-b and c-e cross at one interior point (strict orientation signs;
    shared end points and collinear overlaps do not count)."""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    o1, o2 = orient(a, b, c), orient(a, b, e)
    o3, o4 = orient(c, e, a), orient(c, e, b)
    return o1 * o2 < 0.0 and o3 * o4 < 0.0


def _junction_crosses(p, lw, junction, window=8):
    """Whether a junction edge of a new piece crosses the other junction edge or one of the
    ``window`` segments on either side of it. ``p`` (m, 2) lifted markers, ``lw`` (2,) the
    lift of the closing edge (L * winding), ``junction``: marker indices, consecutive pairs
    (k, k + 1 mod m) being the junction edges."""
    m = p.shape[0]
    if m < 4:
        return False

    def seg(k):
        k0 = k % m
        a = p[k0] + lw * ((k - k0) // m)
        k1 = (k + 1) % m
        b = p[k1] + lw * ((k + 1 - k1) // m)
        return a, b

    edges = [int(junction[q]) for q in range(0, len(junction), 2)]
    for e in edges:
        a, b = seg(e)
        for q in range(-window, window + 1):
            if abs(q) <= 1 or 2 * window + 3 > m and (q % m) in (0, 1, m - 1):
                continue
            c, f = seg(e + q)
            if _proper_cross(a, b, c, f):
                return True
        for e2 in edges:
            if e2 != e and (e2 - e) % m not in (1, m - 1):
                c, f = seg(e2)
                if _proper_cross(a, b, c, f):
                    return True
    return False


def _compensate_candidates(pieces, radius, L):
    r"""Markers that restore a surgery's area defect: ``[(piece, marker, weight), ...]``.

    Markers within arc distance ``radius`` of each junction (the junction markers themselves
    excluded when possible), weighted by a tent :math:`\max(1 - s / r, 0.05)` in the arc
    distance ``s`` from the nearest junction; every marker of a piece of at most 6 markers.
    """
    cand = []  # (piece index, marker index, weight)
    for q, (p, w, junction) in enumerate(pieces):
        m = p.shape[0]
        if m <= 6:
            for k in range(m):
                cand.append((q, k, 1.0))
            continue
        seg = np.hypot(*np.diff(np.vstack([p, p[:1] + L * w]), axis=0).T)
        # arc distance of every marker from each junction marker
        cum = np.concatenate([[0.0], np.cumsum(seg)])[:m]
        P = float(seg.sum())
        best = np.full(m, np.inf)
        for jk in junction:
            dd = np.abs(cum - cum[jk])
            dd = np.minimum(dd, P - dd)
            best = np.minimum(best, dd)
        sel = np.flatnonzero(best <= radius)
        jset = set(junction)
        for k in sel:
            if k in jset:
                continue
            cand.append((q, int(k), max(1.0 - best[k] / (radius * 1.0001), 0.05)))
        if not sel.size:
            for k in range(m):
                cand.append((q, k, 1.0))
    return cand


def _smooth_normal_move(pieces, cand, target, L, max_move=math.inf):
    r"""Move all candidate markers at once by :math:`\alpha\,w_k\,\hat n_k` (unit normal of
    the chord :math:`p_{k+1} - p_{k-1}`, pointing out of the precipitate), with :math:`\alpha`
    the root of the exact quadratic :math:`A(\alpha) - A(0) = B\alpha + C\alpha^2 =`
    ``target``. Returns the realised area change (from the rounded new positions), or None when
    no suitable root exists (nothing is moved then).

    A simultaneous, smooth displacement field keeps the strands smooth however many markers
    share the defect; moving them one at a time along their current chord normals (each
    exact) zigzags once the per-marker move is comparable to the spacing, which happens when
    the spacing is much smaller than the contact distance (long zones, large defects).
    """
    D = [np.zeros_like(p) for p, _, _ in pieces]
    for q, k, wt in cand:
        p, w, _ = pieces[q]
        m = p.shape[0]
        prev = p[k - 1] if k > 0 else p[m - 1] - L * w
        nxt = p[k + 1] if k + 1 < m else p[0] + L * w
        c = nxt - prev
        cn = math.hypot(float(c[0]), float(c[1]))
        if cn > 0.0:
            D[q][k, 0] = wt * c[1] / cn
            D[q][k, 1] = -wt * c[0] / cn
    B = 0.0
    C = 0.0
    for (p, w, _), Dq in zip(pieces, D):
        pn = np.vstack([p[1:], p[:1] + L * w])  # p_{k+1} (lifted)
        Dn = np.roll(Dq, -1, axis=0)  # D_{k+1}
        lw = L * w
        B += 0.5 * float(
            np.sum(
                p[:, 0] * Dn[:, 1] - p[:, 1] * Dn[:, 0] + Dq[:, 0] * pn[:, 1] - Dq[:, 1] * pn[:, 0]
            )
        )
        B += 0.5 * float(Dq[0, 0] * lw[1] - Dq[0, 1] * lw[0])
        C += 0.5 * float(np.sum(Dq[:, 0] * Dn[:, 1] - Dq[:, 1] * Dn[:, 0]))
    if not (B > 0.0 and math.isfinite(B) and math.isfinite(C)):
        return None
    disc = B * B + 4.0 * C * target
    if disc < 0.0:
        return None
    alpha = 2.0 * target / (B + math.sqrt(disc))
    if abs(alpha) * max(float(np.abs(Dq).max()) if Dq.size else 0.0 for Dq in D) > max_move:
        return None  # too large a move for the local spacing: the caller widens the region
    realised = 0.0
    for (p, w, _), Dq in zip(pieces, D):
        old = p.copy()
        p += alpha * Dq
        dl = p - old  # the rounded displacement actually made
        pn = np.vstack([old[1:], old[:1] + L * w])
        dn = np.roll(dl, -1, axis=0)
        lw = L * w
        realised += 0.5 * float(
            np.sum(
                dl[:, 0] * pn[:, 1]
                - dl[:, 1] * pn[:, 0]
                + old[:, 0] * dn[:, 1]
                - old[:, 1] * dn[:, 0]
                + dl[:, 0] * dn[:, 1]
                - dl[:, 1] * dn[:, 0]
            )
        )
        realised += 0.5 * float(dl[0, 0] * lw[1] - dl[0, 1] * lw[0])
    return realised


def _compensate(pieces, target, radius, L):
    r"""Change the total signed area of ``pieces`` by ``target``, exactly.

    First one smooth simultaneous normal displacement of the markers near the junctions
    (:func:`_smooth_normal_move`, weights of :func:`_compensate_candidates`); the round-off
    residual (or, should no root exist, the whole target) then goes through exact
    single-marker moves: moving marker ``k`` along the normal of its chord
    :math:`c = p_{k+1} - p_{k-1}` by :math:`\delta` changes the area by exactly
    :math:`\tfrac12 \delta \times c`, so every move realises its share.
    """
    if target == 0.0:
        return
    # the smooth move may not exceed a third of the shortest nearby segment (a larger one folds
    # the curve at concave corners, where the normals converge): widen the region until it
    # fits (the whole of every piece at most)
    seg_min = math.inf
    total = 0.0
    for p, w, _ in pieces:
        seg = np.hypot(*np.diff(np.vstack([p, p[:1] + L * w]), axis=0).T)
        seg_min = min(seg_min, float(seg.min()))
        total = max(total, float(seg.sum()))
    cand = []
    realised = None
    for _ in range(8):
        cand = _compensate_candidates(pieces, radius, L)
        if not cand:
            return
        last = radius >= total
        realised = _smooth_normal_move(pieces, cand, target, L, math.inf if last else seg_min / 3.0)
        if realised is not None or last:
            break
        radius *= 2.0
    if realised is not None:
        target = target - realised
        if target == 0.0:
            return
    _sequential_moves(pieces, cand, target, L)


def compensate(pieces, target, radius, L):
    """Reference of :func:`sharpfront._events_kernels.compensate` (in place)."""
    _compensate(pieces, target, radius, L)


def junction_crosses(p, lw, junction, window=8):
    """Reference of :func:`sharpfront._events_kernels.junction_crosses`."""
    return _junction_crosses(p, lw, junction, window)


def loop_centroids(front, idx):
    """Reference of :func:`sharpfront._events_kernels.loop_centroids` (the numpy code of
    ``Topology._centroids`` up to the fifth session)."""
    out = np.empty((len(idx), 2))
    L = front.L
    for q, c in enumerate(idx):
        p = front.curve(c)
        r = np.concatenate((p[1:], p[:1]))  # np.roll(p, -1, axis=0)
        cr = p[:, 0] * r[:, 1] - p[:, 1] * r[:, 0]
        A = 0.5 * cr.sum()
        if A != 0.0:
            cx = np.sum((p[:, 0] + r[:, 0]) * cr) / (6.0 * A)
            cy = np.sum((p[:, 1] + r[:, 1]) * cr) / (6.0 * A)
        else:
            cx, cy = p.mean(axis=0)
        out[q] = (cx - L * math.floor(cx / L), cy - L * math.floor(cy / L))
    return out


def shoelace(p, close_to):
    """Reference of :func:`sharpfront._events_kernels.shoelace` (``topology._shoelace`` up
    to the fifth session)."""
    q = np.empty_like(p)
    q[:-1] = p[1:]
    q[-1] = close_to
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))


def compact(points, offsets, winding, ids, keep):
    """Reference of ``_events_kernels._compact_kernel`` (without the room for new curves):
    ``(points, offsets, winding, ids, removed winding sum, largest kept id)``."""
    keep = np.asarray(keep, bool)
    sizes = np.diff(offsets)[keep]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    pts = (
        np.concatenate([points[offsets[c] : offsets[c + 1]] for c in np.flatnonzero(keep)])
        if keep.any()
        else np.zeros((0, 2))
    )
    kept_ids = ids[keep]
    return (
        pts,
        off,
        winding[keep],
        kept_ids,
        winding[~keep].sum(axis=0),
        int(kept_ids.max()) if kept_ids.size else -1,
    )
