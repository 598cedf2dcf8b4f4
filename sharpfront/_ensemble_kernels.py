"""Compiled kernels of the circle ensemble (private; the public wrappers live in ensemble.py).

Every kernel takes contiguous float64/int64 arrays and scalars only. The state is the vector of
squared radii ``S_i = R_i**2`` of the live clusters; all clusters share one scalar
``g = mu (n_g - ng_eq)``, so that

.. math:: dS_i/dt = 2 (g \\sqrt{S_i} - 1).

Closures (``closure`` code): 0 = area (``g = N / sum R``, which keeps ``sum S`` fixed), 1 =
reservoir (``g = ga - gb * sum S`` with ``ga = mu (eps - ng_eq)``, ``gb = mu pi / L**2``).

Status codes returned by the steppers: 0 ok, 1 a cluster not predicted to vanish went
non-positive (step must be rejected and retried smaller), 2 the vanishing cluster became
supercritical (``g R_v >= 1``) during an R_v-parametrised step.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from numba import prange

from ._jit import FASTMATH_REASSOC
from ._jit import njit as _njit

# These kernels keep ``reassoc`` (see sharpfront._jit): 1.5x faster at 10^6 circles, and a run
# compiled in the process and one loaded from the cache agree bit for bit (tests/test_reproducible.py).
njit = partial(_njit, fastmath=FASTMATH_REASSOC)

AREA = 0
RESERVOIR = 1


@njit
def _closure_g(closure, n, sum_r, sum_s, ga, gb):
    """The multiplier ``g`` from the closure, given N, sum R and sum S."""
    if closure == AREA:
        if sum_r > 0.0:
            return n / sum_r
        return 0.0
    return ga - gb * sum_s


# Block length of the passes over all clusters (2048: 16 KB per array, L1-sized; 1024–32768
# measured within run-to-run noise of each other). The blocks are fixed by the index alone, and the
# partial results are combined in block order, so every result is independent of the number of
# threads (``prange`` runs the blocks; one thread gives the same bits as many).
BLOCK = 2048
# Interleaved lanes of the per-cluster path loops (fixed: independent of the thread count).
LANES = 16


# No fastmath in the canonical sums: ``reassoc`` would let LLVM regroup the additions differently
# in different call sites (or cancel a compensation term), and the cached ``sum S, sum R`` of a
# state must be the same bits whichever pass computed them (bit-identical resumes). Four explicit
# lanes keep the loop fast without reassociation.
@njit(fastmath=False)
def _lane_sums(S, lo, hi):
    """Plain ``sum S[lo:hi]`` and ``sum sqrt(S[lo:hi])`` in four fixed lanes (canonical order)."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r3 = 0.0
    i = lo
    while i + 4 <= hi:
        x0 = S[i]
        x1 = S[i + 1]
        x2 = S[i + 2]
        x3 = S[i + 3]
        a0 += x0
        a1 += x1
        a2 += x2
        a3 += x3
        r0 += math.sqrt(x0) if x0 > 0.0 else 0.0
        r1 += math.sqrt(x1) if x1 > 0.0 else 0.0
        r2 += math.sqrt(x2) if x2 > 0.0 else 0.0
        r3 += math.sqrt(x3) if x3 > 0.0 else 0.0
        i += 4
    while i < hi:
        x0 = S[i]
        a0 += x0
        r0 += math.sqrt(x0) if x0 > 0.0 else 0.0
        i += 1
    return (a0 + a1) + (a2 + a3), (r0 + r1) + (r2 + r3)


@njit(fastmath=False)
def _neumaier(parts, m):
    """Neumaier-compensated ``sum parts[:m]`` in index order."""
    s = 0.0
    c = 0.0
    for i in range(m):
        x = parts[i]
        t = s + x
        if abs(s) >= abs(x):
            c += (s - t) + x
        else:
            c += (x - t) + s
        s = t
    return s + c


@njit(parallel=True)
def _sums(S):
    """Canonical ``sum S`` and ``sum sqrt(S)``: :func:`_lane_sums` per block of :data:`BLOCK`,
    the block sums added with compensation in block order."""
    n = S.size
    nb = (n + BLOCK - 1) // BLOCK
    ps = np.empty(max(nb, 1))
    pr = np.empty(max(nb, 1))
    for b in prange(nb):
        lo = b * BLOCK
        ps[b], pr[b] = _lane_sums(S, lo, min(n, lo + BLOCK))
    return _neumaier(ps, nb), _neumaier(pr, nb)


@njit
def _vanish_time(R0, g0, gdot, n_sub):
    """Time for a shrinking cluster of radius R0 to vanish under ``g(tau) = g0 + gdot tau``.

    Integrates the regular ODE ``dtau/dR = R / (g(tau) R - 1)`` from ``R0`` down to 0 with
    ``n_sub`` classical RK4 steps in R. Returns ``inf`` if the cluster is (or becomes) not
    subcritical (``g R >= 1``).
    """
    if g0 * R0 >= 1.0:
        return np.inf
    dR = -R0 / n_sub
    tau = 0.0
    R = R0
    for _ in range(n_sub):
        d1 = g0 + gdot * tau
        den = d1 * R - 1.0
        if den >= 0.0:
            return np.inf
        k1 = R / den
        Rm = R + 0.5 * dR
        den = (g0 + gdot * (tau + 0.5 * dR * k1)) * Rm - 1.0
        if den >= 0.0:
            return np.inf
        k2 = Rm / den
        den = (g0 + gdot * (tau + 0.5 * dR * k2)) * Rm - 1.0
        if den >= 0.0:
            return np.inf
        k3 = Rm / den
        Re = R + dR
        den = (g0 + gdot * (tau + dR * k3)) * Re - 1.0
        if den >= 0.0:
            return np.inf
        k4 = Re / den
        tau += dR * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        R = Re
    return tau


@njit
def _dtau_dR(R, tau, g0, gdot, gdd=0.0):
    """``dtau/dR = R / (g(tau) R - 1)``, ``g = g0 + gdot tau + gdd tau^2``; +1 if not subcritical."""
    den = (g0 + (gdot + gdd * tau) * tau) * R - 1.0
    if den >= 0.0:
        return 1.0
    return R / den


@njit
def _hermite_inverse(Ra, Rb, ta, tb, fa, fb, target):
    """R in [Rb, Ra] where the cubic Hermite tau(R) through (Ra, ta, fa), (Rb, tb, fb) = target."""
    dR = Rb - Ra
    lo = 0.0
    hi = 1.0
    x = (target - ta) / (tb - ta) if tb > ta else 1.0
    for _ in range(40):
        x2 = x * x
        x3 = x2 * x
        val = (
            (2 * x3 - 3 * x2 + 1) * ta
            + (x3 - 2 * x2 + x) * dR * fa
            + (-2 * x3 + 3 * x2) * tb
            + (x3 - x2) * dR * fb
        )
        der = (
            (6 * x2 - 6 * x) * ta
            + (3 * x2 - 4 * x + 1) * dR * fa
            + (-6 * x2 + 6 * x) * tb
            + (3 * x2 - 2 * x) * dR * fb
        )
        f = val - target
        if f > 0.0:
            hi = x
        else:
            lo = x
        xn = x - f / der if der > 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-15:
            x = xn
            break
        x = xn
    return Ra + x * dR


@njit
def _doomed_path(R0, g0, gdot, n_sub, h, gdd=0.0):
    """Path of a small shrinking cluster over a step of length h, ``g = g0 + gdot tau + gdd tau^2``.

    Integrates ``dtau/dR = R/(g(tau) R - 1)`` (regular through R = 0) with RK4 steps in R
    from ``R0`` to 0 on a grid uniform in ``S = R^2`` (each substep covers about the same
    time), ``max(n_sub, ceil(n_sub R0^2 / (2 h)))`` substeps (so ``n_sub`` of them per ``2 h``
    of S: a substep spans at most about ``h / n_sub`` in time, however large ``R0^2 / h``), and
    reads off, by inverse cubic Hermite interpolation on the substep that crosses them, the
    radii at ``tau = h/2`` and ``tau = h`` (survivors stop there).

    Returns ``(tv, R_half, R_end)``: ``tv`` the vanishing time (``> h`` if it survives the step;
    ``inf`` if the cluster is or becomes supercritical, in which case the radii are undefined).
    """
    if g0 * R0 >= 1.0:
        return np.inf, 0.0, 0.0
    m = max(n_sub, int(math.ceil(n_sub * R0 * R0 / (2.0 * h))))
    tau = 0.0
    R = R0
    f = _dtau_dR(R, tau, g0, gdot, gdd)
    r_half = -1.0
    r_end = -1.0
    for sub in range(m):
        k1 = f
        Re = R0 * math.sqrt(1.0 - (sub + 1.0) / m) if sub < m - 1 else 0.0
        dR = Re - R
        Rm = 0.5 * (R + Re)
        k2 = _dtau_dR(Rm, tau + 0.5 * dR * k1, g0, gdot, gdd)
        k3 = _dtau_dR(Rm, tau + 0.5 * dR * k2, g0, gdot, gdd)
        k4 = _dtau_dR(Re, tau + dR * k3, g0, gdot, gdd)
        if k2 > 0.0 or k3 > 0.0 or k4 > 0.0:
            return np.inf, 0.0, 0.0
        tn = tau + dR * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        fn = _dtau_dR(Re, tn, g0, gdot, gdd)
        if fn > 0.0:
            return np.inf, 0.0, 0.0
        if r_half < 0.0 and tn >= 0.5 * h:
            r_half = _hermite_inverse(R, Re, tau, tn, f, fn, 0.5 * h)
        if r_end < 0.0 and tn >= h:
            r_end = _hermite_inverse(R, Re, tau, tn, f, fn, h)
            return max(tn, h * (1.0 + 1e-15)), r_half, r_end
        tau = tn
        f = fn
        R = Re
    if r_half < 0.0:
        r_half = 0.0
    return tau, r_half, 0.0


@njit
def _g_area(tau, n0, tvs, d0, d1, d2, cb=0.0):
    """Area closure inside a step: ``g = N(tau) / D(tau)``, N a staircase, D quadratic.

    ``N(tau) = n0 - #{tvs <= tau}`` (``tvs`` sorted vanishing times inside the step) and
    ``D(tau) = d0 + d1 tau + d2 tau^2`` approximates ``sum R`` (continuous in time).
    """
    k = np.searchsorted(tvs, tau, side="right")
    return (n0 - k + cb * tau) / (d0 + (d1 + d2 * tau) * tau)


@njit
def _dtau_dR_area(R, tau, n0, tvs, d0, d1, d2, cb=0.0):
    """:func:`_dtau_dR` with g from :func:`_g_area`."""
    den = _g_area(tau, n0, tvs, d0, d1, d2, cb) * R - 1.0
    if den >= 0.0:
        return 1.0
    return R / den


@njit
def _doomed_path_area(R0, n0, tvs, d0, d1, d2, n_sub, h, cb=0.0):
    """:func:`_doomed_path` with the area-closure g of :func:`_g_area` (jumps at vanishings)."""
    if _g_area(0.0, n0, tvs, d0, d1, d2, cb) * R0 >= 1.0:
        return np.inf, 0.0, 0.0
    m = max(n_sub, int(math.ceil(n_sub * R0 * R0 / (2.0 * h))))
    tau = 0.0
    R = R0
    f = _dtau_dR_area(R, tau, n0, tvs, d0, d1, d2, cb)
    r_half = -1.0
    r_end = -1.0
    for sub in range(m):
        k1 = f
        Re = R0 * math.sqrt(1.0 - (sub + 1.0) / m) if sub < m - 1 else 0.0
        dR = Re - R
        Rm = 0.5 * (R + Re)
        k2 = _dtau_dR_area(Rm, tau + 0.5 * dR * k1, n0, tvs, d0, d1, d2, cb)
        k3 = _dtau_dR_area(Rm, tau + 0.5 * dR * k2, n0, tvs, d0, d1, d2, cb)
        k4 = _dtau_dR_area(Re, tau + dR * k3, n0, tvs, d0, d1, d2, cb)
        if k2 > 0.0 or k3 > 0.0 or k4 > 0.0:
            return np.inf, 0.0, 0.0
        tn = tau + dR * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        fn = _dtau_dR_area(Re, tn, n0, tvs, d0, d1, d2, cb)
        if fn > 0.0:
            return np.inf, 0.0, 0.0
        if r_half < 0.0 and tn >= 0.5 * h:
            r_half = _hermite_inverse(R, Re, tau, tn, f, fn, 0.5 * h)
        if r_end < 0.0 and tn >= h:
            r_end = _hermite_inverse(R, Re, tau, tn, f, fn, h)
            return max(tn, h * (1.0 + 1e-15)), r_half, r_end
        tau = tn
        f = fn
        R = Re
    if r_half < 0.0:
        r_half = 0.0
    return tau, r_half, 0.0


@njit
def _t_step(S, sum_s0, sum_r0, h, closure, ga, gb, gdot, theta, n_sub, tv, acc, K, gdd=0.0):
    """One classical RK4 step of size ``h`` in time, with in-step vanishing located.

    Clusters with ``S_i < theta * h`` that are subcritical ("doomed") do not take part in the
    RK4 update: each follows its own regular path :func:`_doomed_path` (``g`` extrapolated
    linearly with ``gdot``), which gives its vanishing time ``tv[i]`` (relative to the step
    start) and its radius at the stage times; it enters the closure (count and radius) only
    while alive. All other clusters are advanced by RK4 with the stage value of ``g`` solved
    from the closure. ``S`` is left unchanged; the new values are written to ``acc`` (0 exactly
    for those that vanished); ``tv`` holds ``inf`` for non-doomed clusters and ``> h`` for
    doomed survivors. ``K`` is work space.

    ``sum_s0, sum_r0`` are ``sum S`` and ``sum sqrt(S)`` at the step start.

    Returns ``(status, n_vanished, g_start, g_end_estimate)``.
    """
    n = S.size
    g0 = _closure_g(closure, float(n), sum_r0, sum_s0, ga, gb)
    # Paths of the doomed clusters; their contributions at the stage times h/2 and h.
    nv = 0
    n_doomed = 0
    vr_half = 0.0
    vs_half = 0.0
    vn_half = 0.0
    vr_end = 0.0
    vs_end = 0.0
    vn_end = 0.0
    for i in range(n):
        tv[i] = np.inf
        if S[i] < theta * h:
            t, rh, re = _doomed_path(math.sqrt(S[i]), g0, gdot, n_sub, h, gdd)
            if t < np.inf:
                if t > h and re == 0.0:
                    t = h  # survives to within round-off of the step end: vanishes there
                tv[i] = t
                n_doomed += 1
                if t <= h:
                    nv += 1
                    acc[i] = 0.0
                else:
                    acc[i] = re * re
                    vr_end += re
                    vs_end += re * re
                    vn_end += 1.0
                if t > 0.5 * h:
                    vr_half += rh
                    vs_half += rh * rh
                    vn_half += 1.0
    n_big = n - n_doomed
    # Stage 1.
    g1 = g0
    sr = 0.0
    ss = 0.0
    for i in range(n):
        if tv[i] < np.inf:
            continue
        k = 2.0 * (g1 * math.sqrt(S[i]) - 1.0)
        acc[i] = S[i] + h / 6.0 * k
        y = S[i] + 0.5 * h * k
        K[i] = k
        ss += y
        sr += math.sqrt(y) if y > 0.0 else 0.0
    g2 = _closure_g(closure, n_big + vn_half, sr + vr_half, ss + vs_half, ga, gb)
    sr = 0.0
    ss = 0.0
    for i in range(n):
        if tv[i] < np.inf:
            continue
        y = S[i] + 0.5 * h * K[i]
        k = 2.0 * (g2 * (math.sqrt(y) if y > 0.0 else 0.0) - 1.0)
        acc[i] += h / 3.0 * k
        y = S[i] + 0.5 * h * k
        K[i] = k
        ss += y
        sr += math.sqrt(y) if y > 0.0 else 0.0
    g3 = _closure_g(closure, n_big + vn_half, sr + vr_half, ss + vs_half, ga, gb)
    sr = 0.0
    ss = 0.0
    for i in range(n):
        if tv[i] < np.inf:
            continue
        y = S[i] + 0.5 * h * K[i]
        k = 2.0 * (g3 * (math.sqrt(y) if y > 0.0 else 0.0) - 1.0)
        acc[i] += h / 3.0 * k
        y = S[i] + h * k
        K[i] = k
        ss += y
        sr += math.sqrt(y) if y > 0.0 else 0.0
    g4 = _closure_g(closure, n_big + vn_end, sr + vr_end, ss + vs_end, ga, gb)
    status = 0
    for i in range(n):
        if tv[i] < np.inf:
            continue
        y = S[i] + h * K[i]
        k = 2.0 * (g4 * (math.sqrt(y) if y > 0.0 else 0.0) - 1.0)
        snew = acc[i] + h / 6.0 * k
        if not snew > 0.0:
            status = 1
        acc[i] = snew
    return status, nv, g0, g4, g3


@njit
def _rv_step(S, v, s0, s1, n_sub, closure, ga, gb, acc, K, Y):
    """Advance all clusters with the radius ``s = R_v`` of cluster ``v`` as independent variable.

    Integrates, with ``n_sub`` RK4 steps uniform in s**2 from ``s0`` to ``s1`` (``s1 < s0``),

    .. math:: dS_i/ds = 2 (g \\sqrt{S_i} - 1)\\, w,\\qquad dt/ds = w = s / (g s - 1),

    which is regular through ``s -> 0`` (the vanishing of cluster v), so ``s1 = 0`` locates that
    vanishing to the accuracy of the integrator. ``S[v]`` is set to ``s1**2`` at the end.
    Returns ``(status, dt)``.
    """
    n = S.size
    s = s0
    t = 0.0
    q0 = s0 * s0
    dq = (s1 * s1 - q0) / n_sub
    for sub in range(n_sub):
        # substeps uniform in s**2 (each covers about the same time)
        s_next = s1 if sub == n_sub - 1 else math.sqrt(max(q0 + (sub + 1) * dq, 0.0))
        ds = s_next - s
        acc_t = 0.0
        for stage in range(4):
            if stage == 0:
                sc = s
                a = 0.0
            elif stage == 1 or stage == 2:
                sc = s + 0.5 * ds
                a = 0.5 * ds
            else:
                sc = s + ds
                a = ds
            sr = sc
            ss = sc * sc
            for i in range(n):
                if i == v:
                    continue
                if stage == 0:
                    y = S[i]
                else:
                    y = S[i] + a * K[i]
                Y[i] = y
                ss += y
                sr += math.sqrt(y) if y > 0.0 else 0.0
            g = _closure_g(closure, float(n), sr, ss, ga, gb)
            den = g * sc - 1.0
            if den >= 0.0:
                return 2, t
            w = sc / den
            b = ds / 6.0 if (stage == 0 or stage == 3) else ds / 3.0
            for i in range(n):
                if i == v:
                    continue
                y = Y[i]
                k = 2.0 * (g * (math.sqrt(y) if y > 0.0 else 0.0) - 1.0) * w
                if stage == 0:
                    acc[i] = S[i] + b * k
                else:
                    acc[i] += b * k
                K[i] = k
            acc_t += b * w
        for i in range(n):
            if i != v:
                S[i] = acc[i]
        t += acc_t
        s = s_next
    S[v] = s1 * s1
    status = 0
    for i in range(n):
        if i != v and not S[i] > 0.0:
            status = 1
    return status, t


@njit
def _project_area(S, target):
    """Shift the live S_i (weights proportional to R_i) so that ``sum S == target`` exactly.

    This is the update affine in a step-averaged multiplier: ``S_i += 2 dg h R_i`` with the
    scalar ``dg`` solved exactly; two passes make the compensated sum hit ``target`` to
    round-off. Returns the relative correction applied.
    """
    total = 0.0
    for _ in range(2):
        s, r = _sums(S)
        d = target - s
        if r <= 0.0:
            return 0.0
        f = d / r
        for i in range(S.size):
            if S[i] > 0.0:
                S[i] += f * math.sqrt(S[i])
        total += abs(d)
    return total / target if target > 0.0 else 0.0


@njit(parallel=True)
def _project_and_sums(S, target, s, r):
    """Shift the live S_i by ``f R_i`` so that ``sum S == target``; return the new sums.

    ``s, r`` are ``sum S`` and ``sum sqrt(S)`` of the input (any accurate estimate: the shift
    ``f = (target - s) / r`` is repeated, at most three times, until the canonical sum is within
    1e-14 of ``target``: one pass when the estimate is good to that). The returned sums are
    bit-identical to :func:`_sums` of the result:
    each block is shifted and then summed by :func:`_lane_sums`, so one pass does both.
    """
    n = S.size
    nb = (n + BLOCK - 1) // BLOCK
    ps = np.empty(max(nb, 1))
    pr = np.empty(max(nb, 1))
    for _ in range(3):
        if r <= 0.0:
            return s, r
        f = (target - s) / r
        for b in prange(nb):
            lo = b * BLOCK
            hi = min(n, lo + BLOCK)
            for i in range(lo, hi):
                x = S[i]
                if x > 0.0:
                    S[i] = x + f * math.sqrt(x)
            ps[b], pr[b] = _lane_sums(S, lo, hi)
        s = _neumaier(ps, nb)
        r = _neumaier(pr, nb)
        if abs(target - s) <= 1e-14 * abs(target):
            break
    return s, r


@njit
def _compact(S, ids, keep_mask):
    """Move the kept entries of S and ids to the front (in order); returns their count."""
    j = 0
    for i in range(S.size):
        if keep_mask[i]:
            S[j] = S[i]
            ids[j] = ids[i]
            j += 1
    return j


@njit
def _compact_xy(S, ids, xy, keep_mask):
    """As :func:`_compact`, also moving the centres ``xy`` (shape (n, 2))."""
    j = 0
    for i in range(S.size):
        if keep_mask[i]:
            S[j] = S[i]
            ids[j] = ids[i]
            xy[j, 0] = xy[i, 0]
            xy[j, 1] = xy[i, 1]
            j += 1
    return j


# ---------------------------------------------------------------------- neighbour search
@njit
def _pair_hit(x, y, r, L, extra, i, j):
    dx = x[j] - x[i]
    dy = y[j] - y[i]
    dx -= L * np.floor(dx / L + 0.5)
    dy -= L * np.floor(dy / L + 0.5)
    lim = r[i] + r[j] + extra
    return dx * dx + dy * dy <= lim * lim


@njit
def _pairs_kernel(x, y, r, L, extra, m):
    """Pairs (i < j) with minimum-image distance <= r_i + r_j + extra; m x m cell list.

    ``x, y`` must lie in [0, L). With ``m < 3`` all pairs are tested.
    """
    n = x.size
    cap = 4 * n + 16
    out = np.empty((cap, 2), np.int64)
    p = 0
    if m < 3:
        for i in range(n):
            for j in range(i + 1, n):
                if _pair_hit(x, y, r, L, extra, i, j):
                    if p == cap:
                        cap *= 2
                        new = np.empty((cap, 2), np.int64)
                        new[:p] = out[:p]
                        out = new
                    out[p, 0] = i
                    out[p, 1] = j
                    p += 1
        return out[:p].copy()
    cs = L / m
    cell = np.empty(n, np.int64)
    count = np.zeros(m * m + 1, np.int64)
    for i in range(n):
        cx = int(x[i] / cs)
        cy = int(y[i] / cs)
        if cx >= m:
            cx = m - 1
        if cy >= m:
            cy = m - 1
        c = cx * m + cy
        cell[i] = c
        count[c + 1] += 1
    for c in range(m * m):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    for i in range(n):
        c = cell[i]
        cx = c // m
        cy = c % m
        for ox in range(-1, 2):
            nx = (cx + ox) % m
            for oy in range(-1, 2):
                ny = (cy + oy) % m
                nc = nx * m + ny
                for q in range(count[nc], count[nc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    if _pair_hit(x, y, r, L, extra, i, j):
                        if p == cap:
                            cap *= 2
                            new = np.empty((cap, 2), np.int64)
                            new[:p] = out[:p]
                            out = new
                        out[p, 0] = i
                        out[p, 1] = j
                        p += 1
    return out[:p].copy()


# ---------------------------------------------------------------------- coalescence
@njit
def _merge_pairs(S, xy, ids, L, pairs, next_id, ev_parents, ev_child, ev_xy):
    """Merge touching circles pairwise, in the order of ``pairs`` (union-find on roots).

    Each merge of roots a, b (a keeps the slot) sets ``S_a <- S_a + S_b`` (area conserved
    exactly) and moves the centre to the area-weighted mean, using the minimum-image
    displacement: ``x_a <- x_a + S_b / (S_a + S_b) * mi(x_b - x_a)``, wrapped into [0, L).
    The slot b gets ``S_b = 0``; the merged circle gets a new id. Events are written to
    ``ev_parents`` (k, 2), ``ev_child`` (k,), ``ev_xy`` (k, 2). Returns the number of merges.
    """
    n = S.size
    parent = np.arange(n)
    k = 0
    for q in range(pairs.shape[0]):
        a = pairs[q, 0]
        while parent[a] != a:
            a = parent[a]
        b = pairs[q, 1]
        while parent[b] != b:
            b = parent[b]
        if a == b:
            continue
        if b < a:
            a, b = b, a
        sa = S[a]
        sb = S[b]
        st = sa + sb
        f = sb / st
        for d in range(2):
            dd = xy[b, d] - xy[a, d]
            dd -= L * np.floor(dd / L + 0.5)
            v = xy[a, d] + f * dd
            v -= L * np.floor(v / L)
            if v >= L:
                v = 0.0
            xy[a, d] = v
        ev_parents[k, 0] = ids[a]
        ev_parents[k, 1] = ids[b]
        ev_child[k] = next_id + k
        ev_xy[k, 0] = xy[a, 0]
        ev_xy[k, 1] = xy[a, 1]
        ids[a] = next_id + k
        S[a] = st
        S[b] = 0.0
        parent[b] = a
        k += 1
    return k


@njit
def _mid_stage(S, K, acc, lo, hi, g, h, c_next):
    """RK4 stage 2 or 3 on ``S[lo:hi]``: ``K`` holds sqrt of this stage's value on entry and of
    the next one (``S + c_next k``) on exit; returns the block's ``sum y`` and ``sum sqrt(y)``."""
    ss = 0.0
    sr = 0.0
    for i in range(lo, hi):
        s = S[i]
        k = 2.0 * (g * K[i] - 1.0)
        acc[i] += h / 3.0 * k
        y = s + c_next * k
        q = math.sqrt(max(y, 0.0))
        K[i] = q
        ss += y
        sr += q
    return ss, sr


@njit
def _add_parts(part, nb, s0, r0):
    """``s0 + sum part[:nb, 0]`` and ``r0 + sum part[:nb, 1]``, in block order."""
    ss = s0
    sr = r0
    for b in range(nb):
        ss += part[b, 0]
        sr += part[b, 1]
    return ss, sr


@njit(parallel=True)
def _t_step_sorted(S, sum_s0, sum_r0, h, closure, ga, gb, gdot, theta, n_sub, tv, acc, K, gdd=0.0):
    """:func:`_t_step` for S sorted ascending (no coalescence: radii never cross).

    The doomed clusters are then the prefix ``S[:nd]`` with ``S < theta h``, and the RK4 passes
    run branch-free over ``S[nd:]`` in blocks of :data:`BLOCK` (``prange``; the block sums are
    added in block order, so the result does not depend on the number of threads).

    Area closure: ``g = N / sum R`` with N a staircase, one step down per vanishing inside the
    step. The bulk's RK4 stages see instead a count linear in time, ``c(tau) = ca + cb tau``,
    with the same integral and first moment over the step as the staircase (predicted
    vanishing times ``t_k``: ``int c = N h - sum (h - t_k)``, ``int tau c = N h^2/2 - sum
    (h^2 - t_k^2)/2``): sampling the staircase at the stage nodes is a first-order error per
    vanishing (docs/ensemble.md §3). The returned ``g_end, g_half`` are the true-count values.

    Returns ``(status, n_vanished, g_start, g_end, nd, g_half, sum_v, sum_rv, ca, cb)``; ``sum_v``,
    ``sum_rv`` are ``sum acc`` and ``sum sqrt(acc)`` over the bulk ``acc[nd:]`` (plain block
    sums). Status 3 means a prefix cluster is not subcritical (use :func:`_t_step` instead).
    """
    n = S.size
    g0 = _closure_g(closure, float(n), sum_r0, sum_s0, ga, gb)
    lim = theta * h
    nd = np.searchsorted(S, lim)
    # doomed prefix: own paths, in blocks
    # doomed prefix in LANES interleaved lanes (lane b: i = b, b + LANES, ...): the path cost
    # grows with S along the sorted prefix, so contiguous blocks would load one thread more
    ndb = LANES
    dp = np.zeros((ndb, 10))
    for b in prange(ndb):
        for i in range(b, nd, ndb):
            t, rh, re = _doomed_path(math.sqrt(S[i]), g0, gdot, n_sub, h, gdd)
            if t == np.inf:
                dp[b, 9] = 1.0
                tv[i] = np.inf
                continue
            if t > h and re == 0.0:
                t = h
            tv[i] = t
            if t <= h:
                dp[b, 0] += 1.0
                acc[i] = 0.0
                dp[b, 7] += h - t
                dp[b, 8] += 0.5 * (h - t) * (h + t)
            else:
                acc[i] = re * re
                dp[b, 4] += re
                dp[b, 5] += re * re
                dp[b, 6] += 1.0
            if t > 0.5 * h:
                dp[b, 1] += rh
                dp[b, 2] += rh * rh
                dp[b, 3] += 1.0
    v = np.zeros(10)
    for b in range(ndb):
        for j in range(10):
            v[j] += dp[b, j]
    nv = int(v[0])
    if v[9] > 0.0:
        return 3, 0, g0, g0, nd, g0, 0.0, 0.0, float(n), 0.0
    vr_half, vs_half, vn_half = v[1], v[2], v[3]
    vr_end, vs_end, vn_end = v[4], v[5], v[6]
    n_big = n - nd
    ca = float(n)
    cb = 0.0
    if closure == AREA and nv > 0:
        i0 = n * h - v[7]
        i1 = 0.5 * n * h * h - v[8]
        cb = 12.0 * (i1 - 0.5 * h * i0) / (h * h * h)
        ca = (i0 - 0.5 * cb * h * h) / h
    c_half = n_big + vn_half if cb == 0.0 else ca + 0.5 * h * cb
    c_end = n_big + vn_end if cb == 0.0 else ca + h * cb
    g1 = g0 if cb == 0.0 else _closure_g(closure, ca, sum_r0, sum_s0, ga, gb)
    # K holds sqrt(y) of the next stage value (computed once for the stage sums, reused for k)
    nb = (n_big + BLOCK - 1) // BLOCK
    part = np.empty((max(nb, 1), 2))
    for b in prange(nb):
        lo = nd + b * BLOCK
        ss = 0.0
        sr = 0.0
        for i in range(lo, min(n, lo + BLOCK)):
            s = S[i]
            k = 2.0 * (g1 * math.sqrt(s) - 1.0)
            acc[i] = s + h / 6.0 * k
            y = s + 0.5 * h * k
            q = math.sqrt(max(y, 0.0))
            K[i] = q
            ss += y
            sr += q
        part[b, 0] = ss
        part[b, 1] = sr
    ss, sr = _add_parts(part, nb, vs_half, vr_half)
    g2 = _closure_g(closure, c_half, sr, ss, ga, gb)
    for b in prange(nb):
        lo = nd + b * BLOCK
        part[b, 0], part[b, 1] = _mid_stage(S, K, acc, lo, min(n, lo + BLOCK), g2, h, 0.5 * h)
    ss, sr = _add_parts(part, nb, vs_half, vr_half)
    g3 = _closure_g(closure, c_half, sr, ss, ga, gb)
    g3t = _closure_g(closure, n_big + vn_half, sr, ss, ga, gb)
    for b in prange(nb):
        lo = nd + b * BLOCK
        part[b, 0], part[b, 1] = _mid_stage(S, K, acc, lo, min(n, lo + BLOCK), g3, h, h)
    ss, sr = _add_parts(part, nb, vs_end, vr_end)
    g4 = _closure_g(closure, c_end, sr, ss, ga, gb)
    g4t = _closure_g(closure, n_big + vn_end, sr, ss, ga, gb)
    smin = np.empty(max(nb, 1))
    for b in prange(nb):
        lo = nd + b * BLOCK
        m = np.inf
        ss = 0.0
        sr = 0.0
        for i in range(lo, min(n, lo + BLOCK)):
            k = 2.0 * (g4 * K[i] - 1.0)
            x = acc[i] + h / 6.0 * k
            acc[i] = x
            m = min(m, x)
            ss += x
            sr += math.sqrt(max(x, 0.0))
        smin[b] = m
        part[b, 0] = ss
        part[b, 1] = sr
    status = 0
    sv = 0.0
    rv = 0.0
    for b in range(nb):
        if not smin[b] > 0.0:
            status = 1
        sv += part[b, 0]
        rv += part[b, 1]
    return status, nv, g0, g4t, nd, g3t, sv, rv, ca, cb


@njit(parallel=True)
def _correct_doomed(tv, acc, m, h, g0, gdot, gdd, n_sub, S):
    """Re-integrate the doomed clusters of a batch step (``tv[:m] < inf``) with a corrected g.

    After the RK4 stages the multiplier is known at both ends of the step, so the paths of the
    clusters that vanish inside it are recomputed with ``g = g0 + gdot tau + gdd tau^2`` (the
    quadratic through the previous step start, this step start and the stage-4 end value)
    instead of the extrapolation used for the stages. Updates ``tv`` and ``acc`` (0 for
    vanished); a path that turns supercritical keeps its predicted values. Returns the number
    of clusters that vanish within the step.
    """
    cnt = np.zeros(LANES, np.int64)
    for b in prange(LANES):  # interleaved lanes (see _t_step_sorted); counts are exact
        for i in range(b, m, LANES):
            if tv[i] == np.inf:
                continue
            t, rh, re = _doomed_path(math.sqrt(S[i]), g0, gdot, n_sub, h, gdd)
            if t < np.inf:
                if t > h and re == 0.0:
                    t = h
                tv[i] = t
                acc[i] = 0.0 if t <= h else re * re
            if tv[i] <= h:
                cnt[b] += 1
    return int(cnt.sum())


@njit(parallel=True)
def _correct_doomed_area(tv, acc, m, h, n0, tvs, d0, d1, d2, n_sub, S, cb=0.0):
    """:func:`_correct_doomed` for the area closure, with g from :func:`_g_area`."""
    cnt = np.zeros(LANES, np.int64)
    for b in prange(LANES):  # interleaved lanes (see _t_step_sorted); counts are exact
        for i in range(b, m, LANES):
            if tv[i] == np.inf:
                continue
            t, rh, re = _doomed_path_area(math.sqrt(S[i]), n0, tvs, d0, d1, d2, n_sub, h, cb)
            if t < np.inf:
                if t > h and re == 0.0:
                    t = h
                tv[i] = t
                acc[i] = 0.0 if t <= h else re * re
            if tv[i] <= h:
                cnt[b] += 1
    return int(cnt.sum())
