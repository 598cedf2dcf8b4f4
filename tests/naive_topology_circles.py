"""Plain references for the many-circle integration of ``sharpfront._stepper_kernels``
(``_circles_coupled`` above ``K_COUPLED`` living circles): the signed-circle ODE by scipy
DOP853 with one terminal event on the smallest area (cheap for 10^3 circles), and the exact
radius of one circle under a prescribed g(t)."""

from __future__ import annotations

import math

import numpy as np


def vanish_times_min_event(S0, sign, t_end, closure, target=0.0, lin=0.0):
    r"""Vanishing times {index: t} of signed circles alone (``dS/dt = 2 (sign sqrt(S) g - 1)``;
    ``closure="area"``: :math:`g = \sum s / \sum r`, ``"reservoir"``: :math:`g =
    (\mathrm{target} - \pi\sum s S) / \mathrm{lin}`) before ``t_end``: DOP853 with one terminal
    event on ``min S``, :func:`naive_simulation.circle_ode_vanish_times` with ``one_event``."""
    from naive_simulation import circle_ode_vanish_times

    return circle_ode_vanish_times(S0, sign, t_end, closure, target, lin, one_event=True)[0]


def many_circles_scene(k, closure, seed=3):
    """k circles (radii U(2, 6)) in a box of side 15 sqrt(k); with the reservoir closure every
    fifth is a hole and eps leaves a supersaturation of 0.02. Returns
    ``(R0, sign, params, circles, L)`` (``circles``: the Simulation's ``circles=`` dict)."""
    from sharpfront import Params

    rng = np.random.default_rng(seed)
    Lb = 15.0 * math.sqrt(k)
    R0 = rng.uniform(2.0, 6.0, k)
    sign = np.ones(k, np.int64)
    eps = 0.3
    if closure == "reservoir":
        sign[::5] = -1
        eps = 0.02 + np.pi * np.sum(sign * R0**2) / Lb**2
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=Lb)
    circ = {"centers": rng.uniform(0, Lb, (k, 2)), "radii": R0, "ids": np.arange(k), "sign": sign}
    return R0, sign, p, circ, Lb


def radius_under_g(r0, sign, g, tau):
    """r(tau) of ``dr/dt = sign g(t) - 1 / r``, r(0) = r0, by DOP853 (rtol 1e-13), with the
    integrals of g the kernel's ``_slow_dr`` takes: returns (r, G, G1, G2, H, J) with
    G = int g, G1 = int G, G2 = int G1, H = int G^2, J = int t G over [0, tau]."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [sign * g(t) - 1.0 / y[0], g(t), y[1], y[2], y[1] ** 2, t * y[1]]

    sol = solve_ivp(rhs, (0.0, tau), [r0, 0, 0, 0, 0, 0], method="DOP853", rtol=1e-13, atol=1e-15)
    return tuple(float(x) for x in sol.y[:, -1])
