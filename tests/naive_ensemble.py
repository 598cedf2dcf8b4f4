"""Slow, obviously correct references for the circle ensemble (tests and validation only).

* :func:`reference_vanishing_times` — scipy DOP853 (rtol 1e-12) on dS_i/dt = 2 (g sqrt(S_i) - 1),
  restarted at each vanishing (located by solve_ivp's event root finding).
* :func:`rk4_numpy` — a plain numpy classical RK4 in S = R^2 with fixed step, clusters removed
  when S would go negative (the "theorist's" quick integrator; first-order in event times).
* :func:`brute_contact_pairs` — O(N^2) periodic contact pairs.
* :func:`naive_merge` — pairwise area-conserving merging in Python.
"""

from __future__ import annotations

import math

import numpy as np


def closure_g(S, closure, params):
    """The multiplier g = mu (n_g - ng_eq) for squared radii S."""
    R = np.sqrt(np.maximum(S, 0.0))
    if closure == "area":
        return S.size / R.sum()
    return params.mu * (params.eps - params.ng_eq - math.pi * S.sum() / params.box_area)


def reference_vanishing_times(radii, params, closure, n_stop=0, rtol=1e-12, t_end=np.inf):
    """Vanishing times (ascending) until ``n_stop`` clusters remain, by DOP853 with restarts.

    Returns ``(times, n_rhs)``: the i-th entry of ``times`` is when the cluster count fell from
    N - i to N - i - 1.
    """
    from scipy.integrate import solve_ivp

    S = np.sort(np.asarray(radii, float) ** 2)
    t = 0.0
    out = []
    nfev = 0
    while S.size > max(n_stop, 1) or (S.size == 1 and closure == "reservoir" and n_stop == 0):

        def rhs(_t, y):
            R = np.sqrt(np.maximum(y, 0.0))
            if closure == "area":
                g = y.size / R.sum()
            else:
                g = params.mu * (params.eps - params.ng_eq - math.pi * y.sum() / params.box_area)
            return 2.0 * (g * R - 1.0)

        def ev(_t, y):
            return y[0]

        ev.terminal = True
        ev.direction = -1
        span = (t, t + 10.0 * S[-1] + 10.0) if not np.isfinite(t_end) else (t, t_end)
        sol = solve_ivp(
            rhs, span, S, method="DOP853", rtol=rtol, atol=rtol * 1e-3 * S.mean(), events=ev
        )
        nfev += sol.nfev
        if sol.status != 1:
            break
        t = float(sol.t_events[0][0])
        y = sol.y_events[0][0]
        out.append(t)
        S = np.sort(y[1:])
        S = S[S > 0]
    return np.asarray(out), nfev


def rk4_numpy(radii, params, closure, h_frac, n_stop):
    """Fixed-fraction (h = h_frac * mean S) numpy RK4 in S; returns vanishing times list."""
    S = np.asarray(radii, float) ** 2
    t = 0.0
    times = []
    A0 = S.sum()

    def f(S):
        R = np.sqrt(np.maximum(S, 0.0))
        return 2.0 * (closure_g(S, closure, params) * R - 1.0)

    while S.size > n_stop:
        h = h_frac * S.mean()
        k1 = f(S)
        k2 = f(S + 0.5 * h * k1)
        k3 = f(S + 0.5 * h * k2)
        k4 = f(S + h * k3)
        Sn = S + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        gone = Sn <= 0
        if np.any(gone):
            # linear interpolation of the crossing inside the step
            frac = S[gone] / (S[gone] - Sn[gone])
            times.extend(sorted((t + frac * h).tolist()))
            Sn = Sn[~gone]
            if closure == "area":
                Sn *= A0 / Sn.sum()
        S = Sn
        t += h
    return np.asarray(times)


def brute_contact_pairs(centers, radii, L, contact):
    """All (i < j) with minimum-image distance <= R_i + R_j + contact, O(N^2)."""
    c = np.asarray(centers, float)
    r = np.asarray(radii, float)
    out = []
    for i in range(c.shape[0]):
        d = c[i + 1 :] - c[i]
        d -= L * np.round(d / L)
        dist = np.hypot(d[:, 0], d[:, 1])
        for k in np.flatnonzero(dist <= r[i] + r[i + 1 :] + contact):
            out.append((i, i + 1 + int(k)))
    return np.asarray(out, np.int64).reshape(-1, 2)


def naive_merge(centers, radii, L, contact):
    """Merge touching circles until none touch (Python loops). Returns (centers, radii)."""
    c = [np.asarray(x, float) for x in np.asarray(centers, float)]
    a = [float(r) ** 2 for r in np.asarray(radii, float)]
    changed = True
    while changed:
        changed = False
        for i in range(len(a)):
            for j in range(i + 1, len(a)):
                d = c[j] - c[i]
                d -= L * np.round(d / L)
                if math.hypot(*d) <= math.sqrt(a[i]) + math.sqrt(a[j]) + contact:
                    new = c[i] + a[j] / (a[i] + a[j]) * d
                    c[i] = new % L
                    a[i] += a[j]
                    del c[j], a[j]
                    changed = True
                    break
            if changed:
                break
    return np.asarray(c).reshape(-1, 2), np.sqrt(np.asarray(a))


def naive_doomed_path(R0, g_of_t, h, jumps=()):
    """Reference for the in-step path of one shrinking cluster under a given g(t).

    Vanishing time: ``dt/dR = R/(g(t) R - 1)`` (regular through R = 0) integrated from R0 to 0
    with scipy DOP853 (rtol 1e-12), restarted at each time in ``jumps`` (where g may jump).
    Radii at h/2 and h: ``dR/dt = g(t) - 1/R`` forward in t, piecewise between the jumps.
    Returns ``(t_vanish, R(h/2), R(h))``; a radius is NaN when its time is at or after the
    vanishing (the compiled kernel reports 0 there).
    """
    from scipy.integrate import solve_ivp

    brk = sorted(float(x) for x in jumps if x > 0)
    R, t = float(R0), 0.0
    while True:
        nxt = [b for b in brk if b > t]
        ev = None
        if nxt:
            tb = nxt[0]

            def ev(_R, y, tb=tb):
                return y[0] - tb

            ev.terminal = True
        sol = solve_ivp(
            lambda r, y: [r / (g_of_t(y[0]) * r - 1.0)],
            (R, 0.0),
            [t],
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            events=ev,
        )
        if ev is not None and sol.t_events[0].size:
            R, t = float(sol.t_events[0][0]), tb
            continue
        tv = float(sol.y[0, -1])
        break
    out = []
    for tt in (0.5 * h, h):
        if tt >= tv:
            out.append(math.nan)
            continue
        r, t = float(R0), 0.0
        for b in [x for x in brk if x < tt] + [tt]:
            sol = solve_ivp(
                lambda _t, y: [g_of_t(_t) - 1.0 / y[0]],
                (t, b),
                [r],
                method="DOP853",
                rtol=1e-12,
                atol=1e-14,
            )
            r, t = float(sol.y[0, -1]), b
        out.append(r)
    return tv, out[0], out[1]
