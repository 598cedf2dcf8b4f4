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
