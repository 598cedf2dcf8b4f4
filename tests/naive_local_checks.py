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
