r"""Morphological fallback of the contact surgery (shapely; loaded lazily by the topology hook).

When the reconnection move of :mod:`sharpfront.topology` cannot resolve a contact safely (a
zone that swallows most of a loop, zone ends paired across a zigzag, a piece that would cross
itself or another curve, ...: docs/topology.md sections 3 and 11), the contact is resolved on
the *involved closed loops only* by a morphological operation at the contact resolution
:math:`d`:

1. the loops are placed in one local unwrapped patch (the lift of the contact, periodic images
   of further loops moved next to it) and the local phase field is built with shapely: loops of
   the outer phase's sign are united, the others subtracted, largest first;
2. gaps of empty plate narrower than :math:`d` are closed and precipitate necks narrower than
   :math:`d` opened: ``closing = buffer(+r).buffer(-r)``, ``opening = buffer(-r).buffer(+r)``
   with :math:`r = (1/2 + m) d` (margin :math:`m`, so that the result's facing gaps are
   :math:`\ge (1 + 2m) d` and the detection does not trip on it again); for a loop group whose
   outer phase is precipitate (a hole rim outermost) the same is done on the empty region;
3. the area is brought back by one offset ``buffer(delta)`` (secant on :math:`\delta`), the rings
   are resampled at spacing ``h`` (outer rims with the precipitate on the left, holes the other
   way round) and the remaining defect (resampling, round-off) is restored exactly by one smooth
   normal move of all markers (:func:`sharpfront.topology._compensate`);
4. the result is accepted only when its rings are simple, cross no other curve, and have no
   facing pair closer than :math:`d` (among themselves or with a nearby loop: a nearby closed
   loop within :math:`d` is added to the group and the whole is redone).

A group with one curve that wraps round the torus (a band of winding :math:`w \ne 0`, period
:math:`T = L w`) plus closed loops is handled on the universal cover (:func:`_band_resolve`):
the band is lifted over three periods into a strip polygon closed far outside the box on its
precipitate side, the closed loops are placed once per period, the same smoothing is applied,
and one period of the smoothed rim (from a vertex near the start of the middle lift to its
translate by :math:`T`) is cut back into a band of winding :math:`w`; closed rings are kept when
their centroid lies in that period. The offset restores the area inside a window of one period,
the exact restoration uses the band area formula of :mod:`sharpfront.front`, and the acceptance
check is the same. A band that the result of a group of closed loops touches joins the group
(the loops are then moved next to its lift). Refused: two or more wrapping curves in one group,
and a loop meeting its own periodic image (a contact of a curve with a lift of itself not along
its winding).
"""

from __future__ import annotations

import math

import numpy as np

__all__: list[str] = []

_RADII = (0.6, 0.75, 0.9, 1.1)  # smoothing radii tried, units of d
_QUAD_SEGS = 8  # buffer arcs: segments per quarter circle (an arc of radius r: ~0.2 r each)
_MAX_GROUP = 8  # loops in one fallback at most


class Refusal(Exception):
    """The fallback cannot resolve this contact (reason in the message)."""


def _signed_area(p):
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))


def _region(loops, outer_positive):
    """Phase region (shapely) of ``loops``: list of (points (m, 2), signed area).

    ``outer_positive``: the region is the precipitate (positive loops add, negative subtract);
    otherwise it is the empty plate (negative loops add, positive subtract). Largest first.
    """
    import shapely
    from shapely.geometry import Polygon

    R = None
    for p, a in sorted(loops, key=lambda x: -abs(x[1])):
        poly = Polygon(p)
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
            poly = shapely.union_all(
                [
                    g
                    for g in getattr(poly, "geoms", [poly])
                    if g.geom_type in ("Polygon", "MultiPolygon")
                ]
            )
        add = (a > 0) == outer_positive
        if R is None:
            R = poly if add else None
            if R is None:
                raise Refusal("the largest loop of the group is not of the outer phase")
            continue
        R = R.union(poly) if add else R.difference(poly)
    return R


def _smooth(R, r, precipitate, order):
    """Closing and opening of the precipitate at radius r, in the given order ("co": closing
    first, "oc": opening first). ``R`` is the precipitate region when ``precipitate`` is
    True, else the empty region (whose opening is the precipitate's closing)."""

    q = _QUAD_SEGS

    def close_p(G):
        if precipitate:
            return G.buffer(r, quad_segs=q).buffer(-r, quad_segs=q)
        return G.buffer(-r, quad_segs=q).buffer(r, quad_segs=q)

    def open_p(G):
        if precipitate:
            return G.buffer(-r, quad_segs=q).buffer(r, quad_segs=q)
        return G.buffer(r, quad_segs=q).buffer(-r, quad_segs=q)

    return open_p(close_p(R)) if order == "co" else close_p(open_p(R))


def _fix_area(R, target, d, area=None):
    """Offset ``R`` by the delta that makes its area ``target`` (secant; a few buffers).

    ``area``: callable giving the area that counts (default ``G.area``; a band uses the area
    inside a window of one period)."""
    if area is None:

        def area(G):
            return G.area

    A = area(R)
    if A <= 0.0:
        return R
    P = max(R.length, 1e-300)
    lo_d, lo_f = 0.0, A - target
    if lo_f == 0.0:
        return R
    delta = -lo_f / P
    best = R
    for _ in range(6):
        delta = float(np.clip(delta, -0.45 * d, 0.45 * d))
        G = R.buffer(delta, quad_segs=_QUAD_SEGS) if delta != 0.0 else R
        f = area(G) - target
        best = G
        if abs(f) <= 1e-9 * max(target, 1.0) or delta == lo_d:
            break
        if f == lo_f:
            break
        nd = delta - f * (delta - lo_d) / (f - lo_f)
        lo_d, lo_f = delta, f
        delta = nd
    return best


def _rings(G, precipitate):
    """Oriented rings of a (multi)polygon: list of (points (m, 2) without the closing point).

    For the precipitate region, exteriors CCW and interiors CW; for the empty region the
    other way round (the precipitate lies on the left of every curve)."""
    out = []
    geoms = getattr(G, "geoms", [G])
    for g in geoms:
        if g.geom_type != "Polygon" or g.is_empty:
            continue
        for ring, is_ext in [(g.exterior, True), *((r, False) for r in g.interiors)]:
            p = np.asarray(ring.coords)[:-1]
            if p.shape[0] < 3:
                continue
            a = _signed_area(p)
            want_ccw = is_ext == precipitate
            if (a > 0) != want_ccw:
                p = p[::-1]
            out.append(np.ascontiguousarray(p, dtype=np.float64))
    return out


def _resample(p, h, W=None):
    """Ring ``p`` (m, 2) resampled at uniform arc length, spacing close to ``h``.

    ``W`` (2,): the period ``L * winding`` of a band (its last segment ends at ``p[0] + W``);
    None for a closed loop."""
    W = np.zeros(2) if W is None else np.asarray(W, float)
    q = np.vstack([p, p[:1] + W])
    seg = np.hypot(*np.diff(q, axis=0).T)
    keep = np.r_[seg > 0]
    if not np.all(keep):
        q = np.vstack([p[keep], p[keep][:1] + W])
        seg = np.hypot(*np.diff(q, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    P = float(s[-1])
    n = max(int(math.ceil(P / h)), 3)
    t = np.arange(n) * (P / n)
    return np.ascontiguousarray(np.c_[np.interp(t, s, q[:, 0]), np.interp(t, s, q[:, 1])])


def resolve(front, table, group, shifts, d, h, arc_factor, touched=None, reason=""):
    """Resolve the contact between the closed loops ``group`` morphologically.

    Parameters
    ----------
    front : FrontState
    table : dict
        Its :func:`sharpfront._spatial.segment_table`.
    group : list of int
        Curve indices (closed loops), at most two at the start (the contact's curves).
    shifts : list of ndarray (2,)
        The lift of each loop (units of L), e.g. ``[0, S]`` for the contact pair ``(i, j+S)``.
    d, h : float
        Contact distance and marker spacing.
    arc_factor : float
        Same-curve pairs closer than ``arc_factor * d`` along the curve are not contacts.
    touched : ndarray of bool, optional
        Curves already replaced in this pass (never added to the group).
    reason : str
        Why the reconnection move refused (for the event's info).

    Returns
    -------
    pieces : list of ndarray (m, 2)
        New curves (precipitate on the left), area restored exactly: closed loops, and at
        most one band when the group held a wrapping curve.
    windings : list of ndarray (2,) int64
        The winding of each piece (zero for the closed loops).
    group : list of int
        The curves they replace (the contact's curves plus any loop added).
    info : str

    Raises
    ------
    Refusal
        When the contact cannot be resolved this way (two wrapping curves, a loop meeting its
        own image, a patch too large for the box, a result that still crosses or touches, ...).
    """
    from sharpfront import _spatial

    L = front.L
    group = [int(c) for c in group]
    shifts = [np.asarray(s, float) for s in shifts]
    if len(set(group)) != len(group):
        raise Refusal("a loop meeting its own periodic image")
    for _attempt in range(_MAX_GROUP):
        wrapping = [c for c in group if np.any(front.winding[c] != 0)]
        if len(wrapping) > 1:
            raise Refusal(
                "more than one wrapping curve in the group (ids "
                + ", ".join(str(int(front.ids[c])) for c in wrapping)
                + ")"
            )
        if wrapping:
            rings, winds, r, lo, hi = _band_resolve(front, group, shifts, d, h, arc_factor)
        else:
            lifted = [front.curve(c) + L * s for c, s in zip(group, shifts)]
            allp = np.concatenate(lifted)
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            # the patch may be wider than the box (a loop larger than L - d across, which no
            # lift of its own meets in the plane): whether a ring then comes near a periodic
            # image of itself or of another ring is for the acceptance check on the torus
            # below (crossings and contacts between images are found there, and refuse)
            areas = [_signed_area(p) for p in lifted]
            old = float(sum(areas))
            big = int(np.argmax(np.abs(areas)))
            outer_pos = areas[big] > 0
            loops = list(zip(lifted, areas))
            R = _region(loops, outer_pos)
            target = abs(old)
            if R is None or R.is_empty:
                raise Refusal("empty region")
            rings, r = _smooth_rings(R, outer_pos, target, old, d, h, L, arc_factor)
            winds = [np.zeros(2, np.int64) for _ in rings]
        # ---- the acceptance check, on the rings and every loop near them
        c0 = 0.5 * (lo + hi)
        near, near_shift = _nearby(front, table, group, touched, lo - 2 * d, hi + 2 * d, c0)
        curves = rings + [front.curve(c) + L * s for c, s in zip(near, near_shift)]
        wind = list(winds) + [front.winding[c] for c in near]
        tmp = _trusted_front(curves, wind, L)
        tt = _spatial.segment_table(tmp)
        nr = len(rings)
        ci, cj, _ = _spatial.crossing_segment_pairs(tmp, tt)
        ca, cb = tt["curve"][ci], tt["curve"][cj]
        bad = (ca < nr) | (cb < nr)
        pi, pj, _, pd = _spatial.close_segment_pairs(
            tmp, d, arc_factor * d, antiparallel_only=True, table=tt
        )
        pa, pb = tt["curve"][pi], tt["curve"][pj]
        badc = (pa < nr) | (pb < nr)
        if not np.any(bad) and not np.any(badc):
            info = (
                f"morphological r={r / d:.2f}d loops={len(group)} ({reason})"
                if reason
                else f"morphological r={r / d:.2f}d loops={len(group)}"
            )
            return rings, winds, group, info
        # loops of the neighbourhood that the result crosses or touches join the group
        others = set()
        for x, y in zip(np.r_[ca[bad], pa[badc]], np.r_[cb[bad], pb[badc]]):
            for z in (x, y):
                if z >= nr:
                    others.add(int(z) - nr)
        if not others:
            raise Refusal(
                f"the smoothed loops still cross or touch themselves "
                f"({int(np.sum(bad))} crossings, {int(np.sum(badc))} contacts)"
            )
        if len(group) + len(others) > _MAX_GROUP:
            raise Refusal("too many loops in one contact group")
        for z in sorted(others):
            c = int(near[z])
            if np.any(front.winding[c] != 0):
                if any(np.any(front.winding[g] != 0) for g in group):
                    raise Refusal(
                        f"curve id {int(front.ids[c])} (wrapping) touches the result of a "
                        "group that holds a wrapping curve already"
                    )
                # the loops are lifted next to the band by _band_resolve
            group.append(c)
            shifts.append(np.asarray(near_shift[z], float))
    raise Refusal("group did not converge")


def _smooth_rings(R, outer_pos, target, old, d, h, L, arc_factor):
    """Smooth ``R`` (:func:`_smooth`), bring its area back to ``target`` by an offset, resample
    the rings at ``h`` and restore the signed area ``old`` exactly; the first of a few radii
    and orders (and up to three rounds of each: the offset can thin a neck or a gap below d
    again) whose rings do not cross and have no facing pair closer than d wins.

    Returns ``(rings, r)``: list of (m, 2), and the radius used; raises :class:`Refusal` when
    none of them gives such rings. A gap just below d is bridged by the closing with a thin
    bridge that the opening cuts again, and the offset moves it back: no single radius works
    for every scene, but one of a handful does (docs/topology.md section 11)."""
    for fac in _RADII:
        r = fac * d
        for order in ("co", "oc"):
            G = R
            for _ in range(3):
                G = _smooth(G, r, outer_pos, order)
                G = _fix_area(G, target, d)
                if G.is_empty:
                    break
                rings = _rings(G, outer_pos)
                if not rings:
                    break
                rings = [_resample(p, h) for p in rings]
                _restore_area(rings, old, L)
                if not _free_of_contacts(
                    rings, [np.zeros(2, np.int64)] * len(rings), L, d, arc_factor
                ):
                    continue
                return rings, r
    raise Refusal("no smoothing radius gives rings free of contacts")


def _restore_area(rings, target, L):
    r"""Move the markers of the closed ``rings`` (list of (m, 2), changed in place) so that
    their signed areas sum to ``target`` exactly: one uniform normal move of every marker
    along the unit normal of its chord :math:`p_{k+1} - p_{k-1}`, :math:`\alpha` the root of
    the exact quadratic :math:`B\alpha + C\alpha^2 = \Delta`, then the round-off residual
    through exact single-marker moves (:func:`sharpfront.topology._sequential_moves`)."""
    from sharpfront.topology import _compensate, _sequential_moves

    delta = target - sum(_signed_area(p) for p in rings)
    if delta == 0.0:
        return
    D = []
    B = C = 0.0
    for p in rings:
        c = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
        cn = np.hypot(c[:, 0], c[:, 1])
        cn[cn == 0.0] = np.inf
        Dq = np.c_[c[:, 1] / cn, -c[:, 0] / cn]
        pn, Dn = np.roll(p, -1, axis=0), np.roll(Dq, -1, axis=0)
        B += 0.5 * float(
            np.sum(
                p[:, 0] * Dn[:, 1] - p[:, 1] * Dn[:, 0] + Dq[:, 0] * pn[:, 1] - Dq[:, 1] * pn[:, 0]
            )
        )
        C += 0.5 * float(np.sum(Dq[:, 0] * Dn[:, 1] - Dq[:, 1] * Dn[:, 0]))
        D.append(Dq)
    disc = B * B + 4.0 * C * delta
    pieces = [(p, np.zeros(2, np.int64), [0]) for p in rings]
    if not (B > 0.0 and disc >= 0.0):
        _compensate(pieces, delta, 1e300, L)  # the general path (no root: exact moves)
        return
    alpha = 2.0 * delta / (B + math.sqrt(disc))
    for p, Dq in zip(rings, D):
        p += alpha * Dq
    # the residual (round-off of the move) on a few markers of the largest ring, exactly
    rest = target - sum(_signed_area(p) for p in rings)
    big = int(np.argmax([p.shape[0] for p in rings]))
    m = rings[big].shape[0]
    cand = [(big, int(k), 1.0) for k in np.linspace(0, m - 1, min(m, 4)).astype(int)]
    _sequential_moves(pieces, cand, rest, L)


def _nearby(front, table, group, touched, lo, hi, c0):
    """Curves (not in ``group``, not ``touched``) with a segment in the box [lo, hi] (lifted
    next to ``c0``), and the lift of each (units of L)."""
    L = front.L
    a, b = table["a"], table["b"]
    mid = 0.5 * (a + b)
    k = np.rint((mid - c0) / L)
    aa, bb = a - L * k, b - L * k
    inb = (
        (np.minimum(aa[:, 0], bb[:, 0]) <= hi[0])
        & (np.maximum(aa[:, 0], bb[:, 0]) >= lo[0])
        & (np.minimum(aa[:, 1], bb[:, 1]) <= hi[1])
        & (np.maximum(aa[:, 1], bb[:, 1]) >= lo[1])
    )
    cur = table["curve"][inb]
    kk = k[inb]
    gset = set(group)
    out, sh = [], []
    seen = {}
    for c, kv in zip(cur.tolist(), kk.tolist()):
        if c in gset or (touched is not None and touched[c]):
            continue
        if c in seen:
            continue
        if np.any(front.winding[c] != 0):
            # a wrapping curve: its whole lift is used as is (the nearest lift of its start)
            seen[c] = True
            out.append(c)
            sh.append(np.zeros(2))
            continue
        # one lift per loop: that of its first segment in the box
        seen[c] = True
        out.append(c)
        sh.append(-np.asarray(kv, float))  # the segment was moved by -L k
    return out, sh


def _trusted_front(curves, winding, L):
    """A FrontState of ``curves`` (list of (m, 2)) for the acceptance check only (no
    validation: the total winding of a patch need not vanish)."""
    from sharpfront.front import FrontState

    pts = np.ascontiguousarray(np.concatenate(curves), dtype=np.float64)
    off = np.concatenate([[0], np.cumsum([c.shape[0] for c in curves])]).astype(np.int64)
    w = np.array(winding, np.int64).reshape(-1, 2)
    return FrontState._trusted(pts, off, L, w, np.arange(len(curves), dtype=np.int64), 0, 0)


def _free_of_contacts(rings, winds, L, d, arc_factor):
    """True when the rings (closed loops or bands of windings ``winds``) cross nowhere and have
    no facing pair of segments closer than ``d`` (the acceptance test of every smoothing)."""
    from sharpfront import _spatial

    tmp = _trusted_front(rings, winds, L)
    tt = _spatial.segment_table(tmp)
    if _spatial.crossing_segment_pairs(tmp, tt)[0].size:
        return False
    pairs = _spatial.close_segment_pairs(tmp, d, arc_factor * d, antiparallel_only=True, table=tt)
    return pairs[0].size == 0


def _curve_area(p, W):
    """Signed area of one curve, ``p`` (m, 2), ``W = L * winding`` (the front.py formula)."""
    q = np.roll(p, -1, axis=0)
    q[-1] = p[0] + W
    return 0.5 * float(
        np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]) + p[0, 0] * W[1] - p[0, 1] * W[0]
    )


def _band_resolve(front, group, shifts, d, h, arc_factor):
    r"""The smoothing of a group with one wrapping curve (a band), on the universal cover.

    The band (winding :math:`w`, period :math:`T = L w`, lifted by its shift) is repeated over
    three periods :math:`P - T, P, P + T`, an open polyline from :math:`p_0 - T` to
    :math:`p_0 + 2T`, closed on its precipitate side (the left, normal :math:`n`) at a distance
    of :math:`L` beyond its farthest marker: a strip polygon. The closed loops of the group are
    placed once in every period (added or subtracted by sign). The strip is smoothed as in
    :func:`_smooth_rings`; the offset restores the area inside the window of one period
    :math:`\{x : 0 \le (x - p_0)\cdot\hat T < |T|\}` (below the closing line by 4 d, so
    that the line, which the offset moves too, stays outside); the middle period of the rim is cut
    back into a band (:func:`_band_rings`) and the group's signed area restored exactly.

    Returns ``(rings, windings, r, lo, hi)``: the pieces, their windings, the radius used and
    the bounding box of the middle lift (for the acceptance check's neighbourhood).
    """
    from shapely.geometry import Polygon

    L = front.L
    wc = [c for c in group if np.any(front.winding[c] != 0)][0]
    w = np.asarray(front.winding[wc], np.int64)
    T = L * w.astype(float)
    nT = float(math.hypot(T[0], T[1]))
    u = T / nT
    n = np.array([-u[1], u[0]])  # the precipitate side of the band
    k = group.index(wc)
    P = front.curve(wc) + L * shifts[k]
    loops = [
        (front.curve(c) + L * s, _signed_area(front.curve(c)))
        for c, s in zip(group, shifts)
        if c != wc
    ]
    if loops:
        # the loops as a whole are moved by the lattice vector across the band that puts
        # them nearest to its lift (a band that joined a group of loops was not lifted with
        # them): e (integer, a e_y - b e_x = 1 for w = (a, b)) steps by L / |w| across it
        from shapely.geometry import LineString, MultiPoint

        cands = [
            (ex, ey)
            for ex in range(-3, 4)
            for ey in range(-3, 4)
            if int(w[0]) * ey - int(w[1]) * ex == 1
        ]
        if not cands:
            raise Refusal(f"winding {w.tolist()} of the band is not primitive")
        e = L * np.array(min(cands, key=lambda v: v[0] ** 2 + v[1] ** 2), float)
        lp = np.concatenate([p for p, _ in loops])
        line = LineString(np.concatenate([P - T, P, P + T]))
        k0 = round(float((np.median(P @ n) - np.median(lp @ n)) / (e @ n)))
        ks = [k0 - 1, k0, k0 + 1, 0]
        k = min(ks, key=lambda kk: line.distance(MultiPoint(lp + kk * e)))
        loops = [(p + k * e, a) for p, a in loops]
        # and each along the band by a multiple of T into the middle period (its copies at
        # -T, 0, T then cover that period and both its ends)
        u0 = float(P[0] @ u)
        loops = [(p - np.floor((float(np.mean(p @ u)) - u0) / nT) * T, a) for p, a in loops]
    allp = np.concatenate([P] + [p for p, _ in loops])
    perp = allp @ n
    # images of the band lie L / |w| apart across it (w primitive)
    if perp.max() - perp.min() > L / float(math.hypot(w[0], w[1])) - d:
        raise Refusal("the band and its loops span the box across the band")
    old = _curve_area(P, T) + sum(a for _, a in loops)
    p0 = P[0]
    far = perp.max() + L  # the strip's closing line, far outside the box
    lift = np.concatenate([P - T, P, P + T, (p0 + 2.0 * T)[None, :]])
    a_far = p0 + 2.0 * T + (far - (p0 + 2.0 * T) @ n) * n
    b_far = p0 - T + (far - (p0 - T) @ n) * n
    strip = np.concatenate([lift, a_far[None, :], b_far[None, :]])
    import shapely

    R = Polygon(strip)
    if not R.is_valid:
        R = shapely.make_valid(R)
        R = shapely.union_all(
            [g for g in getattr(R, "geoms", [R]) if g.geom_type in ("Polygon", "MultiPolygon")]
        )
    for p, a in sorted(loops, key=lambda x: -abs(x[1])):
        for sk in (-1.0, 0.0, 1.0):
            poly = Polygon(p + sk * T)
            if not poly.is_valid:
                poly = shapely.make_valid(poly)
            R = R.union(poly) if a > 0 else R.difference(poly)
    lo_perp = perp.min() - 4.0 * d - L
    win = Polygon(
        [
            p0 + (lo_perp - p0 @ n) * n,
            p0 + T + (lo_perp - p0 @ n) * n,
            p0 + T + (far - 4.0 * d - p0 @ n) * n,
            p0 + (far - 4.0 * d - p0 @ n) * n,
        ]
    )

    def area(G):
        return G.intersection(win).area

    target = area(R)
    for fac in _RADII:
        r = fac * d
        for order in ("co", "oc"):
            G = R
            for _ in range(3):
                G = _smooth(G, r, True, order)
                G = _fix_area(G, target, d, area)
                if G.is_empty:
                    break
                got = _band_rings(G, T, u, n, p0, far, d)
                if got is None:
                    break
                band, closed = got
                rings = [_resample(band, h, T)] + [_resample(p, h) for p in closed]
                winds = [w.copy()] + [np.zeros(2, np.int64) for _ in closed]
                # the offset left the area of one period close to the old one; a defect of
                # more than 0.02 d per unit length would mean a ring lost or doubled by the cut
                per = sum(
                    float(np.sum(np.hypot(*np.diff(np.vstack([p, p[:1] + Wq]), axis=0).T)))
                    for p, Wq in zip(rings, [T] + [np.zeros(2)] * len(closed))
                )
                dA = old - sum(
                    _curve_area(p, L * np.asarray(wq, float)) for p, wq in zip(rings, winds)
                )
                if abs(dA) > 0.02 * d * per:
                    continue
                _restore_area_w(rings, winds, old, L)
                if not _free_of_contacts(rings, winds, L, d, arc_factor):
                    continue
                mid = np.concatenate([P] + [p for p, _ in loops])
                return rings, winds, r, mid.min(axis=0), mid.max(axis=0)
    raise Refusal("no smoothing radius gives a band free of contacts")


def _band_rings(G, T, u, n, p0, far, d):
    """Cut one period out of the smoothed strip ``G``: ``(band, closed)`` or None.

    ``band`` (m, 2): the rim from the vertex nearest (along the band) to the start ``p0`` of
    the middle lift up to, not including, its translate by ``T`` (found among the rim's
    vertices to 1e-9 d; None if absent: the smoothing was not periodic there); ``closed``: the
    other rings (islands CCW, holes CW) whose centroid lies in that period."""
    nT = float(math.hypot(T[0], T[1]))
    geoms = [g for g in getattr(G, "geoms", [G]) if g.geom_type == "Polygon" and not g.is_empty]
    if not geoms:
        return None
    big = max(range(len(geoms)), key=lambda q: geoms[q].area)
    ext = np.asarray(geoms[big].exterior.coords)[:-1]
    if _signed_area(ext) < 0:
        ext = ext[::-1]
    m = ext.shape[0]
    # rim vertices: not on the far closing line, not near the strip's ends
    su = (ext - p0) @ u
    rim = (ext @ n < far - 4.0 * d) & (su > -0.5 * nT) & (su < 1.5 * nT)
    if not np.any(rim):
        return None
    cand = np.flatnonzero(rim)
    k0 = int(cand[np.argmin(np.abs(su[cand]) + np.hypot(*(ext[cand] - p0).T) * 1e-3)])
    x1 = ext[k0] + T
    dist = np.hypot(*(ext - x1).T)
    k1 = int(np.argmin(dist))
    if dist[k1] > 1e-9 * d:
        return None
    idx = (k0 + np.arange((k1 - k0) % m)) % m
    if idx.size < 3:
        return None
    band = np.ascontiguousarray(ext[idx])
    if np.any(band @ n >= far - 4.0 * d):  # the cut ran onto the strip's closing line
        return None
    s0 = float((ext[k0] - p0) @ u)
    closed = []
    for q, g in enumerate(geoms):
        rl = ([] if q == big else [(g.exterior, True)]) + [(ri, False) for ri in g.interiors]
        for ring, is_ext in rl:
            p = np.asarray(ring.coords)[:-1]
            if p.shape[0] < 3:
                continue
            a = _signed_area(p)
            if (a > 0) != is_ext:
                p = p[::-1]
            c = np.asarray(ring.centroid.coords)[0]
            t = float((c - p0) @ u) - s0
            if 0.0 <= t < nT:
                closed.append(np.ascontiguousarray(p, dtype=np.float64))
    return band, closed


def _restore_area_w(rings, winds, target, L):
    r"""Move the markers of ``rings`` (list of (m, 2), windings ``winds``; changed in place)
    so that their signed areas (band formula of :mod:`sharpfront.front`) sum to ``target``
    exactly: one uniform move of every marker along the unit normal of its chord, by the root
    of the exact quadratic :math:`a(\alpha) = a_0 + B\alpha + C\alpha^2` (coefficients from
    :math:`a(\pm 1)`), then the round-off residual through exact single-marker moves
    (:func:`sharpfront.topology._sequential_moves`)."""
    from sharpfront.topology import _compensate, _sequential_moves

    Ws = [L * np.asarray(w, float) for w in winds]

    def total(ps):
        return sum(_curve_area(p, W) for p, W in zip(ps, Ws))

    a0 = total(rings)
    delta = target - a0
    if delta == 0.0:
        return
    D = []
    for p, W in zip(rings, Ws):
        nxt = np.roll(p, -1, axis=0)
        prv = np.roll(p, 1, axis=0)
        nxt[-1] = p[0] + W
        prv[0] = p[-1] - W
        c = nxt - prv
        cn = np.hypot(c[:, 0], c[:, 1])
        cn[cn == 0.0] = np.inf
        D.append(np.c_[c[:, 1] / cn, -c[:, 0] / cn])
    ap = total([p + Dq for p, Dq in zip(rings, D)])
    am = total([p - Dq for p, Dq in zip(rings, D)])
    B = 0.5 * (ap - am)
    C = 0.5 * (ap + am) - a0
    disc = B * B + 4.0 * C * delta
    pieces = [(p, np.asarray(w, np.int64), [0]) for p, w in zip(rings, winds)]
    if not (B > 0.0 and disc >= 0.0):
        _compensate(pieces, delta, 1e300, L)
        return
    alpha = 2.0 * delta / (B + math.sqrt(disc))
    for p, Dq in zip(rings, D):
        p += alpha * Dq
    rest = target - total(rings)
    big = int(np.argmax([p.shape[0] for p in rings]))
    m = rings[big].shape[0]
    cand = [(big, int(k), 1.0) for k in np.linspace(0, m - 1, min(m, 4)).astype(int)]
    _sequential_moves(pieces, cand, rest, L)
