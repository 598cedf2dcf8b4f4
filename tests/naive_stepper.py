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


def curve_scan(P, Q, Xs):
    """The post-step checks of one closed curve (no winding) after a step ``Q -> P``, with the
    extrapolated markers ``Xs`` (all (m, 2)); reference of ``_stepper_kernels._curve_scan``
    with ``full`` and of ``_lane_post``.

    With ``d = P - Q``, ``a_k = P_k - P_{k-1}``, ``b_k = P_{k+1} - P_k``,
    ``l_k = (|a_k| + |b_k|) / 2`` and ``c_k = Q_{k+1} - Q_{k-1}`` (indices cyclic):
    strain ``sqrt(max_k max(|d_{k+1} - d_k|^2 / |b_k|^2,
    |d_k|^2 (a_k x b_k)^2 / (|a_k|^2 |b_k|^2 l_k^2)))``, the smallest and largest ``|b_k|``,
    the length ``sum_k |b_k|``, ``max_k |d_k|^2``, ``max_k (d_k x c_k)^2 / |c_k|^2`` and whether
    some ``b_k . (Xs_{k+1} - Xs_k) <= 0``; the box (xmin, ymin, xmax, ymax) of ``P``.
    Returns ``(strain, smin, smax, length, dmax2, dnmax2, bad, box)``."""
    d = P - Q
    b = np.roll(P, -1, axis=0) - P
    a = np.roll(b, 1, axis=0)
    hb2 = np.sum(b * b, axis=1)
    ha2 = np.sum(a * a, axis=1)
    hb = np.sqrt(hb2)
    ell = 0.5 * (np.sqrt(ha2) + hb)
    dd = np.sum(d * d, axis=1)
    s = np.roll(d, -1, axis=0) - d
    cr = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    t1 = np.sum(s * s, axis=1) / hb2
    t2 = dd * cr * cr / (ha2 * hb2 * ell * ell)
    c = np.roll(Q, -1, axis=0) - np.roll(Q, 1, axis=0)
    cn = d[:, 0] * c[:, 1] - d[:, 1] * c[:, 0]
    t3 = cn * cn / np.sum(c * c, axis=1)
    o = np.roll(Xs, -1, axis=0) - Xs
    bad = bool(np.any(~(np.sum(b * o, axis=1) > 0.0)))
    box = np.array([P[:, 0].min(), P[:, 1].min(), P[:, 0].max(), P[:, 1].max()])
    strain = float(np.sqrt(max(t1.max(), t2.max())))
    return strain, hb.min(), hb.max(), hb.sum(), dd.max(), t3.max(), bad, box
