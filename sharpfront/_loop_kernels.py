"""Compiled per-chunk bookkeeping of :meth:`sharpfront.Simulation.run` (private).

The run loop's O(n) tests on the per-curve arrays of the local contact checks (used
displacement ``U``, its value at the last check ``U0``, the limit ``lim``, the last rate
``rate``) and on the stepper's per-curve summary, each in one pass without temporaries. Compiled
without fast-math: every comparison and value is the numpy expression's it replaces, bit for
bit (the references are those expressions, tests/naive_batch.py).
"""

from __future__ import annotations

import numpy as np

from ._jit import njit

_EXACT = {"fastmath": False}


@njit(**_EXACT)
def _index_le(a, b, out):
    """Indices ``i`` with ``a[i] <= b[i]`` into ``out``, in order; returns their number
    (``np.flatnonzero(a <= b)``)."""
    k = 0
    for i in range(a.shape[0]):
        if a[i] <= b[i]:
            out[k] = i
            k += 1
    return k


@njit(**_EXACT)
def _slack_over_rate(lim, U0, rate):
    """``(any, value)``: whether some ``rate[i] > 0``, and then ``np.min((lim - U0)[pos] /
    rate[pos])`` over those (NaN if a quotient is NaN, as ``np.min``)."""
    found = False
    best = np.inf
    for i in range(rate.shape[0]):
        r = rate[i]
        if r > 0.0:
            v = (lim[i] - U0[i]) / r
            if v != v:
                return True, v
            if not found or v < best:
                best = v
            found = True
    return found, best


@njit(**_EXACT)
def _index_predicted(U, rate, lim, U0, coef, dt, out):
    """Indices ``i`` with ``U[i] + coef * rate[i] * dt > lim[i]`` and ``U[i] > U0[i]`` into
    ``out``, in order; returns their number (the products in numpy's order,
    ``(coef * rate) * dt``)."""
    k = 0
    for i in range(U.shape[0]):
        if U[i] + coef * rate[i] * dt > lim[i] and U[i] > U0[i]:
            out[k] = i
            k += 1
    return k


@njit(**_EXACT)
def _min_abs_where(a, mask):
    """``(any, value)``: whether ``mask`` has a True entry, and then ``np.abs(a[mask]).min()``
    (NaN propagates)."""
    found = False
    best = np.inf
    for i in range(a.shape[0]):
        if mask[i]:
            v = abs(a[i])
            if v != v:
                return True, v
            if not found or v < best:
                best = v
            found = True
    return found, best


@njit(**_EXACT)
def _index_vanish_candidates(area, offsets, closed, thr, min_markers, out):
    """Indices of the closed curves with ``|area| < thr`` or fewer than ``min_markers``
    markers into ``out``, in order; returns their number."""
    k = 0
    for c in range(area.shape[0]):
        if closed[c] and (abs(area[c]) < thr or offsets[c + 1] - offsets[c] < min_markers):
            out[k] = c
            k += 1
    return k
