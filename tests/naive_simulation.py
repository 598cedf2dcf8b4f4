"""Plain references for the Simulation's circle integration (vanish="ode").

Slow, obviously correct: scipy's DOP853 at rtol 1e-12 on the circle ODE in S = R^2 with the
closure solved at every evaluation, event by event; numpy loops for the curves' length, turning
and area.
"""

from __future__ import annotations

import math

import numpy as np


def _event(q):
    def e(_, y):
        return y[q]

    e.terminal, e.direction = True, -1
    return e


def _min_event(_, y):
    return y.min()


_min_event.terminal, _min_event.direction = True, -1


def circle_ode_vanish_times(
    S0, sign, t_end, closure, target=0.0, lin=0.0, P=0.0, Kp=0.0, one_event=False
):
    r"""Signed circles ``dS/dt = 2 (sign sqrt(S) g - 1)`` under the closure, integrated by
    ``solve_ivp(method="DOP853", rtol=1e-12)`` with a terminal event per circle, or with
    ``one_event`` a single terminal event on ``min S`` (continuous, so it serves all circles:
    cheap for 10^3 circles).

    ``closure="area"``: :math:`g = (K_p + 2\pi\sum s) / (P + 2\pi\sum r)` (``P``, ``Kp``: a
    fixed polygon length and turning, 0 for circles alone); ``"reservoir"``:
    :math:`g = (\mathrm{target} - \pi\sum s S) / \mathrm{lin}`.

    Returns ``(times, S_end)``: {index: vanishing time} and S (k,) at ``t_end`` (0 if gone).
    """
    from scipy.integrate import solve_ivp

    S = np.asarray(S0, float).copy()
    sign = np.asarray(sign, float)
    alive = np.ones(S.size, bool)
    t, out = 0.0, {}
    while alive.any() and t < t_end:
        idx = np.flatnonzero(alive)
        sg = sign[idx]

        def rhs(_, y, sg=sg):
            r = np.sqrt(np.maximum(y, 0.0))
            if closure == "area":
                g = (Kp + 2 * math.pi * sg.sum()) / (P + 2 * math.pi * r.sum())
            else:
                g = (target - math.pi * np.sum(sg * y)) / lin
            return 2.0 * (sg * r * g - 1.0)

        evs = [_min_event] if one_event else [_event(q) for q in range(idx.size)]
        sol = solve_ivp(
            rhs, (t, t_end), S[idx], method="DOP853", rtol=1e-12, atol=1e-14, events=evs
        )
        S[idx] = sol.y[:, -1]
        if one_event:
            hit = [int(np.argmin(sol.y_events[0][0]))] if sol.t_events[0].size else []
        else:
            hit = [q for q in range(idx.size) if sol.t_events[q].size]
        t = sol.t[-1]
        if not hit:
            break
        for q in hit:
            out[int(idx[q])] = t
            alive[idx[q]] = False
            S[idx[q]] = 0.0
    return out, S


def length_turning_area(points, offsets, shift, prev=None, has_prev=None):
    """Total length (now and of ``prev`` where ``has_prev``), total turning 2 pi (#CCW - #CW
    closed loops) and total raw signed area, by numpy per curve."""
    P = Pm = K = A = 0.0
    for c in range(offsets.size - 1):
        x = points[offsets[c] : offsets[c + 1]]
        nxt = np.roll(x, -1, axis=0)
        nxt[-1] = x[0] + shift[c]
        P += float(np.sum(np.hypot(*(nxt - x).T)))
        a = 0.5 * float(np.sum(x[:, 0] * nxt[:, 1] - nxt[:, 0] * x[:, 1]))
        A += a
        if prev is not None and has_prev[c]:
            y = prev[offsets[c] : offsets[c + 1]]
            ny = np.roll(y, -1, axis=0)
            ny[-1] = y[0] + shift[c]
            Pm += float(np.sum(np.hypot(*(ny - y).T)))
        else:
            Pm += float(np.sum(np.hypot(*(nxt - x).T)))
        if not np.any(shift[c]):
            K += 2 * math.pi * (1 if a > 0 else -1)
    return P, Pm, K, A
