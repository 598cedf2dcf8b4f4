"""Plain numpy references for the stepper's per-curve summary (tests/test_stepper.py)."""

import numpy as np


def curve_summary(X, offsets, shift):
    """Per-curve raw signed area (shoelace with the closing segment to ``X[o0] + shift`` and
    the winding term ``x0 wy - y0 wx``), length, and box (xmin, ymin, xmax, ymax) of the
    unwrapped markers. Returns arrays of shapes (n,), (n,), (n, 4)."""
    n = len(offsets) - 1
    area = np.empty(n)
    per = np.empty(n)
    box = np.empty((n, 4))
    for c in range(n):
        P = X[offsets[c] : offsets[c + 1]]
        w = shift[c]
        Q = np.vstack([P[1:], P[:1] + w])
        area[c] = 0.5 * (
            np.sum(P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]) + P[0, 0] * w[1] - P[0, 1] * w[0]
        )
        per[c] = np.sum(np.linalg.norm(Q - P, axis=1))
        box[c] = [P[:, 0].min(), P[:, 1].min(), P[:, 0].max(), P[:, 1].max()]
    return area, per, box
