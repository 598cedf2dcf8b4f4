"""Plain references for the many-circle integration of ``sharpfront._stepper_kernels``
(``_circles_coupled`` above ``K_COUPLED`` living circles): the signed-circle ODE by scipy
DOP853 with one terminal event on the smallest area (cheap for 10^3 circles), and the exact
radius of one circle under a prescribed g(t)."""

from __future__ import annotations

import math

import numpy as np


def vanish_times_min_event(S0, sign, t_end, closure, target=0.0, lin=0.0):
    r"""Signed circles ``dS/dt = 2 (sign sqrt(S) g - 1)``, ``closure="area"``:
    :math:`g = \sum s / \sum r`, ``"reservoir"``: :math:`g = (\mathrm{target} - \pi\sum s S) /
    \mathrm{lin}`; DOP853 (rtol 1e-12, atol 1e-14) restarted at each vanishing, located by
    one terminal event on ``min S`` (continuous, so one event serves all circles).

    Returns {index: vanishing time} for the circles that vanish before ``t_end``."""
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
                g = sg.sum() / r.sum()
            else:
                g = (target - math.pi * np.sum(sg * y)) / lin
            return 2.0 * (sg * r * g - 1.0)

        def ev(_, y):
            return y.min()

        ev.terminal, ev.direction = True, -1
        sol = solve_ivp(rhs, (t, t_end), S[idx], method="DOP853", rtol=1e-12, atol=1e-14, events=ev)
        S[idx] = sol.y[:, -1]
        t = float(sol.t[-1])
        if not sol.t_events[0].size:
            break
        q = int(np.argmin(sol.y_events[0][0]))
        out[int(idx[q])] = t
        alive[idx[q]] = False
        S[idx[q]] = 0.0
    return out


def radius_under_g(r0, sign, g, tau):
    """r(tau) of ``dr/dt = sign g(t) - 1 / r``, r(0) = r0, by DOP853 (rtol 1e-13), with the
    integrals of g the kernel's ``_slow_dr`` takes: returns (r, G, G1, G2, H, J) with
    G = int g, G1 = int G, G2 = int G1, H = int G^2, J = int t G over [0, tau]."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [sign * g(t) - 1.0 / y[0], g(t), y[1], y[2], y[1] ** 2, t * y[1]]

    sol = solve_ivp(rhs, (0.0, tau), [r0, 0, 0, 0, 0, 0], method="DOP853", rtol=1e-13, atol=1e-15)
    return tuple(float(x) for x in sol.y[:, -1])
