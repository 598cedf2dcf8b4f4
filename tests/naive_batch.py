"""Plain references for the per-event-batch bookkeeping (seventh session, BATCH).

``observables_reference`` is :meth:`sharpfront.Simulation.observables` as it was up to the sixth
session: two compiled per-curve passes (``_signed_areas``, ``_perimeters``) and numpy on their
results. The fused compiled observables must reproduce it bit for bit. ``areas_perimeters_numpy``
is the same per-curve sums in plain numpy (sequential ``np.cumsum``, agreeing with the
compiled ones to rounding, since those may contract products into fused multiply-adds).
"""

from __future__ import annotations

import math

import numpy as np


def observables_reference(sim) -> dict:
    """The sixth session's ``Simulation.observables`` (numpy on the two compiled passes)."""
    from sharpfront._geometry_kernels import _perimeters, _signed_areas

    X, off, sh = sim.state.X, sim.state.offsets, sim.state.shift
    a = _signed_areas(X, off, sh)
    P = float(np.sum(_perimeters(X, off, sh)))
    closed = ~np.any(sim._winding != 0, axis=1)
    r = np.sqrt(np.maximum(sim.state.S, 0.0))
    cl = np.concatenate([np.sqrt(a[closed & (a > 0)] / np.pi), r[sim.state.csign > 0]])
    holes = int(np.sum(closed & (a < 0)) + np.sum(sim.state.csign < 0))
    raw = float(np.sum(a)) + math.pi * float(np.sum(sim.state.csign * sim.state.S))
    return {
        "t": sim.t,
        "ng": sim.ng,
        "clusters": int(cl.size),
        "holes": holes,
        "bands": int(np.sum(~closed)),
        "area": raw + sim._kA * sim.params.box_area,
        "perimeter": float(P + np.sum(2 * math.pi * r)),
        "mean_radius": float(cl.mean()) if cl.size else math.nan,
        "n_markers": int(X.shape[0]),
        "n_circles": int(sim.state.S.size),
    }


def areas_perimeters_numpy(points, offsets, shift):
    """Signed area and length of every curve, shapes (n,), (n,): per curve the shoelace terms
    and the segment lengths summed left to right (``np.cumsum``), closing segment last."""
    n = offsets.size - 1
    area, perim = np.zeros(n), np.zeros(n)
    for c in range(n):
        p = points[offsets[c] : offsets[c + 1]]
        if p.shape[0] == 0:
            continue
        q = np.roll(p, -1, axis=0)
        q[-1] = p[0] + shift[c]
        terms = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
        s = np.cumsum(np.append(terms, p[0, 0] * shift[c, 1] - p[0, 1] * shift[c, 0]))[-1]
        area[c] = 0.5 * s
        d = q - p
        perim[c] = np.cumsum(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2))[-1]
    return area, perim


def log_vanished_reference(sim, t0: float) -> None:
    """The sixth session's ``Simulation._log_vanished``: one ``EventLog.append`` per circle
    the chunk removed, in time order, then the circles dropped."""
    tv = sim.state.vanished_at
    gone = np.flatnonzero(tv >= 0.0)
    for j in gone[np.argsort(tv[gone], kind="stable")]:
        kind = "vanish" if sim.state.csign[j] > 0 else "hole_vanish"
        sim.event_log.append(
            t0 + float(tv[j]),
            kind,
            (int(sim._cids[j]),),
            (),
            sim._centers[j, 0],
            sim._centers[j, 1],
        )
    sim._remove_circles(gone)


def carry_state_numpy(keep, X, off, old_prev, old_off, old_has_prev, old_strain, summary):
    """What a replacing state takes from the old one, curve by curve in numpy: ``(Xp,
    has_prev, strain, area, perimeter, box)``; kept curves (``keep[c] >= 0``) copy the old
    rows, new ones take ``Xp = X``, ``has_prev = 0``, strain 0 and their summary computed
    (``areas_perimeters_numpy``, box by ``min``/``max``). ``summary``: the old ``(area,
    perimeter, box)``."""
    n = keep.size
    Xp = np.empty_like(X)
    has_prev = np.zeros(n, np.int64)
    strain = np.zeros((2, n))
    area, perim, box = np.empty(n), np.empty(n), np.empty((n, 4))
    for c in range(n):
        s = slice(off[c], off[c + 1])
        k = keep[c]
        if k >= 0:
            Xp[s] = old_prev[old_off[k] : old_off[k + 1]]
            has_prev[c] = old_has_prev[k]
            strain[:, c] = old_strain[:, k]
            area[c], perim[c], box[c] = summary[0][k], summary[1][k], summary[2][k]
        else:
            Xp[s] = X[s]
            box[c] = [*X[s].min(axis=0), *X[s].max(axis=0)]
    return Xp, has_prev, strain, area, perim, box


def loop_tests_numpy(U, U0, lim, rate, coef, dt, area, offsets, closed, thr, min_markers):
    """The run loop's per-chunk numpy expressions (sixth session), for the compiled tests of
    ``sharpfront._loop_kernels``: ``(due, (any, slack / rate min), predicted, (any, min
    |area| of closed), vanishing candidates)``."""
    due = np.flatnonzero(lim <= U)
    pos = rate > 0.0
    cap = (
        bool(np.any(pos)),
        float(np.min((lim[pos] - U0[pos]) / rate[pos])) if pos.any() else None,
    )
    pred = np.flatnonzero((U + coef * rate * dt > lim) & (U > U0))
    amin = (bool(closed.any()), float(np.abs(area[closed]).min()) if closed.any() else None)
    sizes = offsets[1:] - offsets[:-1]
    cand = np.flatnonzero(((np.abs(area) < thr) | (sizes < min_markers)) & closed)
    return due, cap, pred, amin, cand
