r"""Contour extraction on the periodic grid: a continuum field -> a :class:`~sharpfront.FrontState`.

Marching squares on the torus. Grid convention (as in :mod:`sharpfront.continuum`): ``n[i, j]`` is
the value at ``x = i h, y = j h`` with ``h = L / N``; cell ``(i, j)`` has the corners ``(i, j)``,
``(i+1, j)``, ``(i+1, j+1)``, ``(i, j+1)`` (indices mod ``N``). A corner is *inside* (precipitate)
when ``n > level``. Every grid edge whose two ends differ carries one crossing point (linear
interpolation); every cell joins its crossings by one or two oriented segments with the inside on
the left (saddles resolved by the cell-centre mean). Each crossing is the head of exactly one
segment and the tail of exactly one, so the curves are the cycles of a permutation; following a
cycle and summing the in-cell segment vectors gives unwrapped coordinates and, at the end, the
curve's winding ``(total displacement) / L``.

For a field sampled from a smooth function the polygon's area converges as :math:`O(h^2)`.
"""

from __future__ import annotations

import math

import numpy as np

from .front import FrontState

__all__ = ["front_from_field", "resample_curve"]

# Cell edges: 0 = bottom (y = j, from corner 00 to 10), 1 = right (x = i+1), 2 = top (y = j+1),
# 3 = left (x = i). Corners (bit order): 0 = (0,0), 1 = (1,0), 2 = (1,1), 3 = (0,1).
_EDGE_CORNERS = ((0, 1), (1, 2), (3, 2), (0, 3))
_CORNER_POS = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
_EDGE_MID = ((0.5, 0.0), (1.0, 0.5), (0.5, 1.0), (0.0, 0.5))


def _orient(e1: int, e2: int, states) -> tuple[int, int]:
    """Order the segment e1-e2 so that the inside lies on its left."""
    shared = set(_EDGE_CORNERS[e1]) & set(_EDGE_CORNERS[e2])
    if shared:  # adjacent edges: the segment cuts off their shared corner
        c = shared.pop()
    else:  # opposite edges: both corners on one side have the same state
        c = _EDGE_CORNERS[e1][0]
    m1, m2 = np.array(_EDGE_MID[e1]), np.array(_EDGE_MID[e2])
    d = m2 - m1
    nl = np.array([-d[1], d[0]])
    on_left = float(np.dot(np.array(_CORNER_POS[c]) - m1, nl)) > 0
    inside = bool(states[c])
    return (e1, e2) if on_left == inside else (e2, e1)


def _build_table():
    """table[case, saddle_flag] -> up to two (from_edge, to_edge) pairs, -1 padded."""
    table = -np.ones((16, 2, 2, 2), dtype=np.int64)
    for case in range(16):
        st = [(case >> b) & 1 for b in range(4)]
        crossed = [e for e in range(4) if st[_EDGE_CORNERS[e][0]] != st[_EDGE_CORNERS[e][1]]]
        for centre_inside in (0, 1):
            if len(crossed) == 2:
                segs = [_orient(crossed[0], crossed[1], st)]
            elif len(crossed) == 4:
                # Diagonal corners 0 and 2 share a state; they are connected through the cell
                # when the centre has their state, which isolates corners 1 and 3.
                if centre_inside == st[0]:
                    segs = [_orient(0, 1, st), _orient(2, 3, st)]  # around corners 1 and 3
                else:
                    segs = [_orient(3, 0, st), _orient(1, 2, st)]  # around corners 0 and 2
            else:
                segs = []
            for k, (a, b) in enumerate(segs):
                table[case, centre_inside, k] = (a, b)
    return table


_TABLE = _build_table()


def _check_field(n, L, level):
    n = np.asarray(n)
    if n.ndim != 2 or n.shape[0] != n.shape[1]:
        raise ValueError(f"n must be a square 2-D array of shape (N, N), got shape {n.shape}")
    if n.shape[0] < 2:
        raise ValueError(f"n must have N >= 2 points per side, got {n.shape[0]}")
    if not np.issubdtype(n.dtype, np.number):
        raise TypeError(f"n must be a real array, got dtype {n.dtype}")
    n = np.ascontiguousarray(n, dtype=np.float64)
    if not np.all(np.isfinite(n)):
        raise ValueError("n contains NaN or infinite values")
    L = float(L)
    if not (math.isfinite(L) and L > 0):
        raise ValueError(f"L = {L!r} is out of range; allowed range: L > 0")
    level = float(level)
    if not math.isfinite(level):
        raise ValueError(f"level = {level!r}; allowed range: finite")
    return n, L, level


def _segments(n: np.ndarray, level: float):
    """All oriented segments of the periodic field.

    Returns
    -------
    node_pos : ndarray, shape (2 N^2, 2)
        Crossing position (grid units, in [0, N)) of every grid edge (NaN where not crossed);
        edge ids: ``i*N + j`` for the x-edge from (i,j) to (i+1,j), ``N^2 + i*N + j`` for the
        y-edge from (i,j) to (i,j+1).
    tail, head : ndarray, shape (S,)
        Edge ids of every segment, oriented with the inside on the left.
    disp : ndarray, shape (S, 2)
        Segment vector head - tail (grid units, no period jumps).
    """
    N = n.shape[0]
    inside = n > level
    nx = np.roll(n, -1, axis=0)  # n[i+1, j]
    ny = np.roll(n, -1, axis=1)  # n[i, j+1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(inside != (nx > level), (level - n) / (nx - n), np.nan)
        ty = np.where(inside != (ny > level), (level - n) / (ny - n), np.nan)
    ii, jj = np.meshgrid(
        np.arange(N, dtype=np.float64), np.arange(N, dtype=np.float64), indexing="ij"
    )
    node_pos = np.empty((2 * N * N, 2))
    node_pos[: N * N, 0] = (ii + tx).ravel()
    node_pos[: N * N, 1] = jj.ravel()
    node_pos[N * N :, 0] = ii.ravel()
    node_pos[N * N :, 1] = (jj + ty).ravel()

    ip = np.roll(np.arange(N), -1)
    I, J = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    c0 = inside
    c1 = inside[ip, :]
    c2 = inside[ip][:, ip]
    c3 = inside[:, ip]
    case = c0 * 1 + c1 * 2 + c2 * 4 + c3 * 8
    centre = 0.25 * (n + n[ip, :] + n[ip][:, ip] + n[:, ip]) > level
    # Edge ids and local crossing coordinates per cell edge: bottom, right, top, left.
    eid = np.stack(
        [
            I * N + J,  # bottom: x-edge at (i, j)
            N * N + ip[I] * N + J,  # right: y-edge at (i+1, j)
            I * N + ip[J],  # top: x-edge at (i, j+1)
            N * N + I * N + J,  # left: y-edge at (i, j)
        ]
    )
    loc = np.stack(
        [
            np.stack([tx, np.zeros_like(tx)]),
            np.stack([np.ones_like(ty), ty[ip, :]]),
            np.stack([tx[:, ip], np.ones_like(tx)]),
            np.stack([np.zeros_like(ty), ty]),
        ]
    )  # (4 edges, 2 coords, N, N)
    segs = _TABLE[case, centre.astype(np.int64)]  # (N, N, 2 segs, 2)
    tails, heads, disps = [], [], []
    for k in range(2):
        a = segs[:, :, k, 0]
        b = segs[:, :, k, 1]
        sel = a >= 0
        if not sel.any():
            continue
        ci, cj = np.nonzero(sel)
        a, b = a[sel], b[sel]
        tails.append(eid[a, ci, cj])
        heads.append(eid[b, ci, cj])
        disps.append(loc[b, :, ci, cj] - loc[a, :, ci, cj])
    if not tails:
        return node_pos, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2))
    return node_pos, np.concatenate(tails), np.concatenate(heads), np.concatenate(disps)


def _cycles(tail, head, disp, node_pos, N):
    """Follow the permutation tail -> head; return (list of (m,2) point arrays, windings)."""
    S = tail.size
    seg_of_tail = np.full(2 * N * N, -1, dtype=np.int64)
    seg_of_tail[tail] = np.arange(S)
    if np.count_nonzero(seg_of_tail >= 0) != S:
        raise RuntimeError("internal error: a crossing is the tail of two segments")
    nxt = seg_of_tail[head]  # the segment after s starts where s ends
    if np.any(nxt < 0):
        raise RuntimeError("internal error: a crossing is the head of a segment but no tail")
    visited = np.zeros(S, dtype=bool)
    curves, windings = [], []
    for s0 in range(S):
        if visited[s0]:
            continue
        idx = []
        s = s0
        while not visited[s]:
            visited[s] = True
            idx.append(s)
            s = nxt[s]
        if s != s0:
            raise RuntimeError("internal error: marching-squares segments do not form cycles")
        idx = np.asarray(idx)
        steps = disp[idx]
        start = node_pos[tail[idx[0]]]
        pts = start + np.concatenate([np.zeros((1, 2)), np.cumsum(steps[:-1], axis=0)])
        total = steps.sum(axis=0)
        w = np.rint(total / N).astype(np.int64)
        if np.any(np.abs(total - w * N) > 1e-6 * N):
            raise RuntimeError("internal error: curve does not close on the torus")
        curves.append(pts)
        windings.append(w)
    return curves, windings


def resample_curve(points: np.ndarray, closing: np.ndarray, spacing: float) -> np.ndarray:
    r"""Resample a closed polyline at (nearly) uniform arc length.

    Parameters
    ----------
    points : ndarray, shape (m, 2)
        Unwrapped vertices; the curve closes from ``points[-1]`` to ``points[0] + closing``.
    closing : ndarray, shape (2,)
        Period shift ``L * winding`` of the closing segment.
    spacing : float
        Target spacing ``> 0``; the result has ``max(3, round(length / spacing))`` markers
        placed by linear interpolation, the first at ``points[0]``.

    Returns
    -------
    ndarray, shape (k, 2)
    """
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing = {spacing!r} is out of range; allowed range: spacing > 0")
    p = np.vstack([points, points[:1] + closing])
    seg = np.hypot(*np.diff(p, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = s[-1]
    k = max(3, int(round(length / spacing)))
    st = np.arange(k) * (length / k)
    keep = np.concatenate([[True], seg > 0])  # drop zero-length segments for interp
    x = np.interp(st, s[keep], p[keep, 0])
    y = np.interp(st, s[keep], p[keep, 1])
    return np.column_stack([x, y])


def front_from_field(n, L, level: float = 0.5, spacing: float | None = None) -> FrontState:
    r"""Extract the ``n = level`` contour of a periodic 2-D field as a :class:`FrontState`.

    Parameters
    ----------
    n : ndarray, shape (N, N)
        Field on the periodic grid, ``n[i, j]`` at ``(i L/N, j L/N)``.
    L : float
        Box side.
    level : float
        Contour level; the precipitate is ``n > level``.
    spacing : float, optional
        Target marker spacing; ``None`` keeps the marching-squares vertices (one per crossed grid
        edge, spacing between about ``0`` and ``sqrt 2 L/N``; repeated vertices removed).

    Returns
    -------
    FrontState
        Closed loops (clusters counter-clockwise, holes clockwise), wrapping curves with their
        winding, and ``background = 1`` when the region outside all closed loops is precipitate
        (decided by the sign of the total signed area when no curve wraps, or by the field
        itself when there is no interface at all). Curve ids are ``0..n_curves-1``.

    Notes
    -----
    Markers start at the crossing with the smallest edge id; coordinates are unwrapped from a
    start point inside ``[0, L)^2``.
    """
    n, L, level = _check_field(n, L, level)
    N = n.shape[0]
    h = L / N
    node_pos, tail, head, disp = _segments(n, level)
    if tail.size == 0:
        return FrontState.empty(L, background=int(bool(np.all(n > level))))
    curves, windings = _cycles(tail, head, disp, node_pos, N)
    out, wout = [], []
    for pts, w in zip(curves, windings):
        pts = pts * h
        closing = w * L
        if spacing is not None:
            pts = resample_curve(pts, closing.astype(np.float64), spacing)
        else:
            q = np.vstack([pts[1:], pts[:1] + closing])
            keep = np.hypot(*(q - pts).T) > 1e-12 * h
            pts = pts[keep]
        if pts.shape[0] < 3:
            continue  # a degenerate loop around a single grid point touching the level
        out.append(pts)
        wout.append(w)
    if not out:
        return FrontState.empty(L, background=int(bool(np.mean(n > level) > 0.5)))
    winding = np.asarray(wout, dtype=np.int64).reshape(-1, 2)
    front = FrontState.from_curves(out, L, winding=winding)
    if not front.wraps:
        total = float(np.sum(front.signed_areas()))
        front.background = 1 if total < 0 else 0
    return front
