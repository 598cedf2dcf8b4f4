r"""Marker refinement and coarsening that keeps every curve's enclosed area exactly.

A curve is remeshed only when one of its segments leaves the band :math:`[h_{lo}, h_{hi}]`
(defaults :math:`h_{lo} = h/2`, :math:`h_{hi} = 2h` for the target spacing ``h``), or when its
max/min segment-length ratio exceeds ``ratio_max`` (the Simulation uses 2):

1. *resampling*: the curve gets ``max(n_min, round(P/h))`` markers (P its length), equally
   spaced in the chord-length parameter, on the cubic Hermite interpolant of the old markers with
   chord-direction tangents (Catmull-Rom-like; positions accurate to O(h^4) on smooth curves);
   its first marker stays where it was. Resampling the whole curve (rather than inserting or
   deleting single markers) keeps the spacing uniform, which the second-order accuracy of the
   curvature needs; the markers of the previous time level are resampled at the same
   parameters so the BDF2 history survives;
2. *area restoration*: the remeshed curve is displaced along its (unnormalised) vertex normals
   :math:`n_j = \tfrac12 (X_{j+1} - X_{j-1})^\perp` by :math:`\lambda n_j`, with the scalar
   :math:`\lambda` the root of the quadratic :math:`a(X + \lambda n) = a_{\rm before}`, so the
   signed area of the curve is unchanged to round-off (:math:`|\lambda| = O(h^2\kappa)`).

The kernels are private; :func:`remesh` is the validating public wrapper.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit
from .front import FrontState

__all__ = ["remesh", "spacing_bounds", "DEFAULT_LO", "DEFAULT_HI", "N_MIN"]

#: Default lower bound of the segment length, as a fraction of the target spacing.
DEFAULT_LO = 0.5
#: Default upper bound of the segment length, as a multiple of the target spacing.
DEFAULT_HI = 2.0
#: Markers per curve below which no marker is deleted.
N_MIN = 8


def spacing_bounds(spacing: float, lo: float = DEFAULT_LO, hi: float = DEFAULT_HI):
    """Segment-length band ``(lo * spacing, hi * spacing)`` outside which a curve is remeshed."""
    return lo * spacing, hi * spacing


@njit(inline="always")
def _norm(x, y):
    """sqrt(x^2 + y^2) (cheaper than the library hypot; coordinates are far from overflow)."""
    return np.sqrt(x * x + y * y)


@njit
def _area_coeffs(U, V, o0, o1, wx, wy):
    """Coefficients of the signed area of curve ``U + f V`` as a quadratic in ``f``."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    m = o1 - o0
    for k in range(m):
        i = o0 + k
        if k == m - 1:
            ux = U[o0, 0] + wx
            uy = U[o0, 1] + wy
            vx = V[o0, 0]
            vy = V[o0, 1]
        else:
            ux = U[i + 1, 0]
            uy = U[i + 1, 1]
            vx = V[i + 1, 0]
            vy = V[i + 1, 1]
        s0 += U[i, 0] * uy - U[i, 1] * ux
        s1 += U[i, 0] * vy - U[i, 1] * vx + V[i, 0] * uy - V[i, 1] * ux
        s2 += V[i, 0] * vy - V[i, 1] * vx
    s0 += U[o0, 0] * wy - U[o0, 1] * wx
    s1 += V[o0, 0] * wy - V[o0, 1] * wx
    return 0.5 * s0, 0.5 * s1, 0.5 * s2


@njit
def _hermite(points, o0, m, wx, wy, k, u, out, row):
    """Point at parameter ``u`` in [0, 1) of segment ``k`` of a curve on the cubic Hermite
    interpolant with chord-direction tangents (Catmull-Rom-like, scaled by the segment length)."""
    # markers k-1, k, k+1, k+2 with the closing shift
    i1 = o0 + k
    p1x = points[i1, 0]
    p1y = points[i1, 1]
    if k + 1 < m:
        p2x = points[i1 + 1, 0]
        p2y = points[i1 + 1, 1]
    else:
        p2x = points[o0, 0] + wx
        p2y = points[o0, 1] + wy
    if k > 0:
        p0x = points[i1 - 1, 0]
        p0y = points[i1 - 1, 1]
    else:
        p0x = points[o0 + m - 1, 0] - wx
        p0y = points[o0 + m - 1, 1] - wy
    if k + 2 < m:
        p3x = points[i1 + 2, 0]
        p3y = points[i1 + 2, 1]
    else:
        p3x = points[o0 + k + 2 - m, 0] + wx
        p3y = points[o0 + k + 2 - m, 1] + wy
    seg = _norm(p2x - p1x, p2y - p1y)
    d0 = _norm(p2x - p0x, p2y - p0y)
    d1 = _norm(p3x - p1x, p3y - p1y)
    t1x = (p2x - p0x) * seg / d0
    t1y = (p2y - p0y) * seg / d0
    t2x = (p3x - p1x) * seg / d1
    t2y = (p3y - p1y) * seg / d1
    u2 = u * u
    u3 = u2 * u
    h00 = 2.0 * u3 - 3.0 * u2 + 1.0
    h10 = u3 - 2.0 * u2 + u
    h01 = -2.0 * u3 + 3.0 * u2
    h11 = u3 - u2
    out[row, 0] = h00 * p1x + h10 * t1x + h01 * p2x + h11 * t2x
    out[row, 1] = h00 * p1y + h10 * t1y + h01 * p2y + h11 * t2y


@njit
def _remesh(points, prev, offsets, shift, h, h_lo, h_hi, n_min, r_max):
    """Resample every curve with a segment outside ``[h_lo, h_hi]`` (or a max/min segment ratio
    above ``r_max``); returns new arrays.

    A remeshed curve of chord length P gets ``max(n_min, round(P / h))`` markers, equally spaced
    in the chord-length parameter of the old markers, on the cubic Hermite interpolant; its first
    marker stays. ``prev`` (the markers one step earlier, same layout) is resampled at the same
    parameter values, so the two-step (BDF2) history survives. Returns ``(new_points (M', 2),
    new_prev (M', 2), new_offsets (n + 1,), changed (n,) int64)``; the enclosed areas are restored
    by :func:`_restore_areas` afterwards.
    """
    n = offsets.size - 1
    # one pass over the segments: each curve's length and whether it leaves the band (the
    # resampling below reuses both; sixth session: the copy pass no longer measures again)
    Pc = np.empty(n)
    needc = np.zeros(n, np.int64)
    total = 0
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        m = o1 - o0
        wx = shift[c, 0]
        wy = shift[c, 1]
        need = False
        P = 0.0
        smin = np.inf
        smax = 0.0
        for k in range(m):
            i = o0 + k
            if k == m - 1:
                qx = points[o0, 0] + wx
                qy = points[o0, 1] + wy
            else:
                qx = points[i + 1, 0]
                qy = points[i + 1, 1]
            s = _norm(qx - points[i, 0], qy - points[i, 1])
            P += s
            smin = min(smin, s)
            smax = max(smax, s)
            if s > h_hi or (s < h_lo and m > n_min):
                need = True
        if smax > r_max * smin:
            need = True
        Pc[c] = P
        needc[c] = need
        total += max(n_min, int(np.round(P / h))) if need else m  # exactly the new size
    out = np.empty((total, 2))
    outp = np.empty((total, 2))
    new_off = np.zeros(n + 1, np.int64)
    changed = np.zeros(n, np.int64)
    pos = 0
    for c in range(n):
        o0 = offsets[c]
        o1 = offsets[c + 1]
        m = o1 - o0
        wx = shift[c, 0]
        wy = shift[c, 1]
        P = Pc[c]
        if not needc[c]:
            for i in range(o0, o1):
                out[pos, 0] = points[i, 0]
                out[pos, 1] = points[i, 1]
                outp[pos, 0] = prev[i, 0]
                outp[pos, 1] = prev[i, 1]
                pos += 1
            new_off[c + 1] = pos
            continue
        changed[c] = 1
        m_new = max(n_min, int(np.round(P / h)))
        ds = P / m_new
        k = 0
        s_k = 0.0  # chord length at the start of segment k
        if k + 1 < m:
            len_k = _norm(points[o0 + 1, 0] - points[o0, 0], points[o0 + 1, 1] - points[o0, 1])
        for r in range(m_new):
            target = r * ds
            while True:
                if k + 1 < m:
                    qx = points[o0 + k + 1, 0]
                    qy = points[o0 + k + 1, 1]
                else:
                    qx = points[o0, 0] + wx
                    qy = points[o0, 1] + wy
                len_k = _norm(qx - points[o0 + k, 0], qy - points[o0 + k, 1])
                if target < s_k + len_k or k == m - 1:
                    break
                s_k += len_k
                k += 1
            u = (target - s_k) / len_k
            if u < 0.0:
                u = 0.0
            if u >= 1.0:
                u = 1.0 - 1e-15
            _hermite(points, o0, m, wx, wy, k, u, out, pos)
            _hermite(prev, o0, m, wx, wy, k, u, outp, pos)
            pos += 1
        new_off[c + 1] = pos
    return out, outp, new_off, changed  # pos == total: no trimming copy


@njit
def _gather_curves(dst, dst_off, src, src_off, which):
    """Copy whole curves between marker arrays (in place): for every ``c`` with
    ``which[c] >= 0``, the markers of curve ``which[c]`` of ``src`` (Ms, 2) (offsets
    ``src_off``) become those of curve ``c`` of ``dst`` (Md, 2) (offsets ``dst_off``); both
    curves must have the same size. Returns the number of markers copied (-1 on a size
    mismatch, nothing copied from that curve on)."""
    done = 0
    for c in range(which.shape[0]):
        k = which[c]
        if k < 0:
            continue
        o = dst_off[c]
        m = dst_off[c + 1] - o
        p = src_off[k]
        if src_off[k + 1] - p != m:
            return -1
        for q in range(m):
            dst[o + q, 0] = src[p + q, 0]
            dst[o + q, 1] = src[p + q, 1]
        done += m
    return done


@njit
def _restore_areas(points, offsets, shift, targets, changed):
    """Displace each changed curve along its vertex normals so its signed area equals
    ``targets[c]`` (in place). Returns the largest |lambda| * |n_j| used (a displacement)."""
    n = offsets.size - 1
    M = points.shape[0]
    nv = np.empty((M, 2))  # only the changed curves' rows are written and read
    dmax = 0.0
    for c in range(n):
        if changed[c] == 0:
            continue
        o0 = offsets[c]
        o1 = offsets[c + 1]
        m = o1 - o0
        wx = shift[c, 0]
        wy = shift[c, 1]
        nmax = 0.0
        for k in range(m):
            i = o0 + k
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
            nv[i, 0] = 0.5 * (qy - py)
            nv[i, 1] = -0.5 * (qx - px)
            nmax = max(nmax, _norm(nv[i, 0], nv[i, 1]))
        a0, a1, a2 = _area_coeffs(points, nv, o0, o1, wx, wy)
        q0 = a0 - targets[c]
        disc = a1 * a1 - 4.0 * a2 * q0
        if disc < 0.0 or a1 == 0.0:
            lam = -q0 / a1 if a1 != 0.0 else 0.0
        else:
            sq = np.sqrt(disc)
            lam = -2.0 * q0 / (a1 + sq) if a1 > 0.0 else -2.0 * q0 / (a1 - sq)
        for k in range(m):
            i = o0 + k
            points[i, 0] += lam * nv[i, 0]
            points[i, 1] += lam * nv[i, 1]
        dmax = max(dmax, abs(lam) * nmax)
    return dmax


def remesh(
    front: FrontState,
    spacing: float,
    lo: float = DEFAULT_LO,
    hi: float = DEFAULT_HI,
    n_min: int = N_MIN,
    ratio_max: float = math.inf,
) -> tuple[FrontState, np.ndarray]:
    r"""Refine/coarsen the curves of ``front`` whose segments leave ``[lo*h, hi*h]``.

    Parameters
    ----------
    front : FrontState
    spacing : float
        Target marker spacing ``h > 0``.
    lo, hi : float
        Band of allowed segment lengths in units of ``h``; ``0 < lo < 1 < hi`` and
        ``hi >= 2 lo`` (so that a refined or coarsened segment lands inside the band).
    n_min : int
        No marker is removed from a curve with ``n_min`` or fewer markers (``>= 3``).
    ratio_max : float
        Also resample curves whose max/min segment-length ratio exceeds this (``> 1``; default
        no limit).

    Returns
    -------
    new_front : FrontState
        Same ids, winding and background; every curve's signed area unchanged to round-off.
    changed : ndarray, shape (n,), bool
        Which curves were remeshed.
    """
    from ._geometry_kernels import _signed_areas

    if not isinstance(front, FrontState):
        raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
    h = float(spacing)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"spacing = {spacing!r}; allowed range: spacing > 0")
    if not (0 < lo < 1 < hi and hi >= 2 * lo):
        raise ValueError(f"lo = {lo!r}, hi = {hi!r}; allowed range: 0 < lo < 1 < hi, hi >= 2 lo")
    if not isinstance(n_min, (int, np.integer)) or n_min < 3:
        raise ValueError(f"n_min = {n_min!r}; allowed range: integer >= 3")
    if not ratio_max > 1.0:
        raise ValueError(f"ratio_max = {ratio_max!r}; allowed range: ratio_max > 1")
    shift = np.ascontiguousarray(front.L * front.winding.astype(np.float64))
    before = _signed_areas(front.points, front.offsets, shift)
    pts, _, off, changed = _remesh(
        front.points, front.points, front.offsets, shift, h, lo * h, hi * h, int(n_min), ratio_max
    )
    _restore_areas(pts, off, shift, before, changed)
    new = FrontState(pts, off, front.L, front.winding.copy(), front.ids.copy(), front.background)
    new.next_id = front.next_id
    return new, changed.astype(bool)
