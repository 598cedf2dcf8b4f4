r"""Validity checker for a :class:`~sharpfront.front.FrontState`.

A front is *valid* when

1. every segment has positive length (and, if bounds are given, a length within them);
2. no two segments intersect or touch, on the torus, except consecutive segments of one curve
   (so every curve is simple and no two curves cross) — found with the periodic spatial hash of
   :mod:`sharpfront._spatial` in O(M);
3. the orientation is consistent: the precipitate indicator, recovered from the signed crossings
   of scan lines, takes only the values 0 and 1 (a CCW rim inside a CCW rim, a hole in empty
   plate, a wrongly oriented stripe rim all break this), and for a front without wrapping curves
   the region outside every loop has the phase ``background``;
4. every closed loop has non-zero area; every wrapping curve has a primitive winding vector
   (``gcd = 1``) and all wrapping curves are parallel (equal winding up to sign), as disjoint
   simple curves on a torus must be;
5. the precipitate area lies in :math:`[0, L^2]`.

Scan lines (check 3): one horizontal line through a segment of every curve plus one vertical
line :math:`x = x_0`. Along a line with direction :math:`t`, crossing a segment of direction
:math:`u` changes the indicator by :math:`+1` if :math:`u \times t > 0` (the precipitate lies on
the left of every curve) and by :math:`-1` otherwise; the half-open rule
:math:`y_a \le Y < y_b` counts a line through a marker exactly once. The vertical line fixes the
indicator at the start of every horizontal line, so all lines are checked against one field.
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront._jit import njit

__all__ = ["check_front", "assert_valid_front"]

_MAX_LISTED = 10


@njit
def _hline_crossings(a, b, ys, L, x0, fill, out_line, out_x, out_sign):
    """Signed crossings of segments a-b with the horizontal lines ``y = ys[k] (mod L)``.

    ``ys`` sorted in [0, L). Positions ``out_x`` are ``(x - x0) mod L``; ``out_sign`` is +1 when
    moving in +x crosses into the precipitate (segment going down), -1 otherwise.
    """
    m = a.shape[0]
    nl = ys.shape[0]
    cnt = 0
    for k in range(m):
        ya = a[k, 1]
        yb = b[k, 1]
        if ya == yb:
            continue
        lo = min(ya, yb)
        hi = max(ya, yb)
        kmin = math.floor(lo / L)
        kmax = math.floor(hi / L)
        for per in range(kmin, kmax + 1):
            base = per * L
            # lines Y = base + ys[q] with lo <= Y <= hi
            q0 = np.searchsorted(ys, lo - base)
            for q in range(q0, nl):
                Y = base + ys[q]
                if Y > hi:
                    break
                if not ((ya <= Y < yb) or (yb <= Y < ya)):
                    continue
                if fill:
                    x = a[k, 0] + (Y - ya) / (yb - ya) * (b[k, 0] - a[k, 0])
                    x -= x0
                    x -= L * math.floor(x / L)
                    out_line[cnt] = q
                    out_x[cnt] = x
                    out_sign[cnt] = 1 if yb < ya else -1
                cnt += 1
    return cnt


def _scan(a, b, ys, L, x0):
    ys = np.ascontiguousarray(ys, dtype=np.float64)
    dl, dx, ds = np.empty(0, np.int64), np.empty(0), np.empty(0, np.int64)
    k = _hline_crossings(a, b, ys, L, x0, False, dl, dx, ds)
    line = np.empty(k, np.int64)
    x = np.empty(k)
    sign = np.empty(k, np.int64)
    if k:
        _hline_crossings(a, b, ys, L, x0, True, line, x, sign)
    order = np.lexsort((x, line))
    return line[order], x[order], sign[order]


def _start_phase(cum):
    """Phase before the first crossing given the running sums: 0, 1, None (free) or -1 (bad)."""
    if cum.size == 0:
        return None
    lo, hi = int(cum.min()), int(cum.max())
    if lo >= 0 and hi <= 1:
        return 0 if hi == 1 else None
    if lo >= -1 and hi <= 0:
        return 1 if lo == -1 else None
    return -1


def _orientation_problems(front, table) -> list[str]:
    L = front.L
    a, b = table["a"], table["b"]
    problems: list[str] = []
    n = front.n_curves
    if n == 0:
        return problems
    # one horizontal line per curve through the midpoint of its steepest segment
    dy = np.abs(b[:, 1] - a[:, 1])
    off = front.offsets
    idx = np.array([off[c] + int(np.argmax(dy[off[c] : off[c + 1]])) for c in range(n)])
    ymid = 0.5 * (a[idx, 1] + b[idx, 1])
    ys_all = ymid - L * np.floor(ymid / L)
    ys, line_curve = np.unique(ys_all, return_index=True)
    # the vertical line x = x0 (scan with x and y swapped; the sign flips with the mirror)
    x0 = L * 0.31830988618379067  # an irrational fraction of the box, unlikely to hit a marker
    sw_a = np.ascontiguousarray(a[:, ::-1])
    sw_b = np.ascontiguousarray(b[:, ::-1])
    _, vy, vs = _scan(sw_a, sw_b, np.array([x0]), L, 0.0)
    vs = -vs  # mirror
    vcum = np.cumsum(vs)
    if vcum.size and vcum[-1] != 0:
        problems.append(f"orientation: net signed crossings {vcum[-1]} along x = {x0:.6g}")
        return problems
    q = _start_phase(vcum)
    if q == -1:
        problems.append(f"orientation: precipitate indicator leaves {{0, 1}} along x = {x0:.6g}")
        return problems
    if q is None and not front.wraps:
        q = front.background
    # indicator on the vertical line at the height of each horizontal line
    pos = np.searchsorted(vy, ys, side="left")
    vstart = np.where(pos > 0, vcum[np.maximum(pos - 1, 0)] if vcum.size else 0, 0)
    line, hx, hs = _scan(a, b, ys, L, x0)
    bounds = np.searchsorted(line, np.arange(ys.size + 1))
    bad = []
    for k in range(ys.size):
        s = hs[bounds[k] : bounds[k + 1]]
        cum = np.cumsum(s)
        if cum.size and cum[-1] != 0:
            bad.append((k, "net signed crossings is not zero"))
            continue
        need = _start_phase(cum)
        if need == -1:
            bad.append((k, "indicator leaves {0, 1}"))
            continue
        if q is None:
            if need is not None:
                q = need - int(vstart[k])
            continue
        p = q + int(vstart[k])
        if p not in (0, 1):
            bad.append((k, f"indicator {p} on x = x0"))
        elif need is not None and need != p:
            bad.append((k, f"indicator {p} at the line start but {need} is needed"))
    for k, why in bad[:_MAX_LISTED]:
        c = int(line_curve[k])
        problems.append(
            f"orientation: curve {c} (id {int(front.ids[c])}), scan line y = {ys[k]:.6g}: {why}"
        )
    if len(bad) > _MAX_LISTED:
        problems.append(f"orientation: {len(bad) - _MAX_LISTED} more inconsistent scan lines")
    return problems


def check_front(front, spacing_bounds=None) -> list[str]:
    """List every way a front violates the validity conditions (module docstring).

    Parameters
    ----------
    front : FrontState
        The front to check.
    spacing_bounds : tuple of float, optional
        ``(h_min, h_max)`` with ``0 <= h_min < h_max``: every segment length must lie in
        ``[h_min, h_max]``.

    Returns
    -------
    problems : list of str
        Human-readable problems; empty when the front is valid.
    """
    from sharpfront import _spatial
    from sharpfront.front import FrontState

    if not isinstance(front, FrontState):
        raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
    if spacing_bounds is not None:
        try:
            h_min, h_max = (float(v) for v in spacing_bounds)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"spacing_bounds must be a pair (h_min, h_max) of floats, got {spacing_bounds!r}"
            ) from exc
        if not (math.isfinite(h_max) and 0.0 <= h_min < h_max):
            raise ValueError(
                f"spacing_bounds = {spacing_bounds!r}; allowed range: 0 <= h_min < h_max < inf"
            )
    problems: list[str] = []
    if front.n_curves == 0:
        return problems
    table = _spatial.segment_table(front)
    length = table["length"]
    zero = np.flatnonzero(length <= 0.0)
    for k in zero[:_MAX_LISTED]:
        problems.append(f"segment {int(k)} (curve {int(table['curve'][k])}) has zero length")
    if zero.size:
        return problems
    if spacing_bounds is not None:
        out = np.flatnonzero((length < h_min) | (length > h_max))
        for k in out[:_MAX_LISTED]:
            problems.append(
                f"segment {int(k)} (curve {int(table['curve'][k])}) has length {length[k]:.6g} "
                f"outside spacing_bounds [{h_min:.6g}, {h_max:.6g}]"
            )
        if out.size > _MAX_LISTED:
            problems.append(f"{out.size - _MAX_LISTED} more segments outside spacing_bounds")
    # topology of the windings
    w = front.winding
    wr = np.flatnonzero(np.any(w != 0, axis=1))
    for c in wr:
        if math.gcd(int(w[c, 0]), int(w[c, 1])) != 1:
            problems.append(f"curve {int(c)} has non-primitive winding {tuple(w[c])}")
    if wr.size:
        ref = w[wr[0]]
        par = np.all(w[wr] == ref, axis=1) | np.all(w[wr] == -ref, axis=1)
        if not np.all(par):
            problems.append("wrapping curves are not parallel (windings differ beyond sign)")
    areas = front.signed_areas()
    for c in np.flatnonzero((~np.any(w != 0, axis=1)) & (areas == 0.0)):
        problems.append(f"closed curve {int(c)} (id {int(front.ids[c])}) has zero area")
    # crossings
    if front.L < 3.0 * float(length.max()):
        problems.append(f"segments longer than L/3 = {front.L / 3:.6g}; cannot check crossings")
        return problems
    ci, cj, cs = _spatial.crossing_segment_pairs(front, table)
    for k in range(min(ci.size, _MAX_LISTED)):
        i, j = int(ci[k]), int(cj[k])
        problems.append(
            f"segments {i} (curve {int(table['curve'][i])}) and {j} (curve "
            f"{int(table['curve'][j])}, shifted by {tuple(int(v) for v in cs[k])} L) intersect"
        )
    if ci.size > _MAX_LISTED:
        problems.append(f"{ci.size - _MAX_LISTED} more intersecting segment pairs")
    if ci.size:
        return problems
    problems += _orientation_problems(front, table)
    if not front.wraps:
        A = front.precipitate_area()
        L2 = front.L * front.L
        tol = 1e-9 * L2
        if not (-tol <= A <= L2 + tol):
            problems.append(f"precipitate area {A:.6g} outside [0, L^2 = {L2:.6g}]")
    return problems


def assert_valid_front(front, spacing_bounds=None) -> None:
    """Raise ``ValueError`` listing the problems when :func:`check_front` finds any.

    Parameters
    ----------
    front : FrontState
    spacing_bounds : tuple of float, optional
        As in :func:`check_front`.
    """
    problems = check_front(front, spacing_bounds)
    if problems:
        raise ValueError("invalid front:\n- " + "\n- ".join(problems))
