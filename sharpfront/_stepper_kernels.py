"""Compiled stepper: BGN parametric scheme (BE or variable-step BDF2) with exact scalar closure.

Private module; the public entry points are :class:`sharpfront.stepper.Stepper` and
:class:`sharpfront.simulation.Simulation`. The scheme and its derivation are in docs/methods.md.

Layout of the float64 configuration vector ``cfg`` (indices below):
dt, dt_prev, n_steps, bdf2, target, lin, h_lo, h_hi, area_min, disp_budget, alpha_t,
allow_negative_circles, n_min, x_safe, q_safe, turn, r_max.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit

# cfg indices
C_DT = 0
C_DT_PREV = 1
C_NSTEPS = 2
C_BDF2 = 3
C_TARGET = 4
C_LIN = 5
C_HLO = 6
C_HHI = 7
C_AREA_MIN = 8
C_BUDGET = 9
C_ALPHA = 10
C_ALLOW_NEG = 11
C_NMIN = 12
C_XSAFE = 13
C_QSAFE = 14
C_TURN = 15
C_RMAX = 16
N_CFG = 17

# out indices
O_STEPS = 0
O_FLAG = 1
O_F = 2
O_DISP = 3
O_CURVE = 4
O_DT_PREV = 5
N_OUT = 6

# flags
F_DONE = 0
F_REMESH = 1
F_SMALL_LOOP = 2
F_CIRCLE_VANISH = 3
F_UNSTABLE = 4
F_BUDGET = 5


@njit
def _solve_curve(m, d00, d01, d11, cc, R, G, Y):
    """Solve one cyclic block-tridiagonal SPD system for 2 right-hand sides (in place).

    The matrix has 2x2 symmetric diagonal blocks ``(d00, d01, d11)[k]`` and scalar multiples of
    the identity ``cc[k]`` coupling blocks ``k`` and ``k+1`` (``cc[m-1]`` couples ``m-1`` and
    ``0``). ``R`` (m, 4, 2): columns 0, 1 are the right-hand sides on entry and the solutions on
    exit; columns 2, 3 are work space (Sherman–Morrison–Woodbury columns). ``G`` (m, 3) and
    ``Y`` are work arrays.
    """
    c_end = cc[m - 1]
    gam = -(d00[0] + d11[0]) * 0.5
    # Woodbury columns u = [gam I at block 0; c_end I at block m-1]
    for k in range(m):
        for q in range(2, 4):
            R[k, q, 0] = 0.0
            R[k, q, 1] = 0.0
    R[0, 2, 0] = gam
    R[0, 3, 1] = gam
    R[m - 1, 2, 0] += c_end
    R[m - 1, 3, 1] += c_end
    # forward elimination on T' = A - u v^T
    for k in range(m):
        a = d00[k]
        b = d01[k]
        d = d11[k]
        if k == 0:
            a -= gam
            d -= gam
        if k == m - 1:
            a -= c_end * c_end / gam
            d -= c_end * c_end / gam
        if k > 0:
            cp = cc[k - 1]
            c2 = cp * cp
            a -= c2 * G[k - 1, 0]
            b -= c2 * G[k - 1, 1]
            d -= c2 * G[k - 1, 2]
            for q in range(4):
                yx = R[k - 1, q, 0]
                yy = R[k - 1, q, 1]
                R[k, q, 0] -= cp * (G[k - 1, 0] * yx + G[k - 1, 1] * yy)
                R[k, q, 1] -= cp * (G[k - 1, 1] * yx + G[k - 1, 2] * yy)
        det = a * d - b * b
        G[k, 0] = d / det
        G[k, 1] = -b / det
        G[k, 2] = a / det
    # back substitution
    for k in range(m - 1, -1, -1):
        for q in range(4):
            rx = R[k, q, 0]
            ry = R[k, q, 1]
            if k < m - 1:
                rx -= cc[k] * R[k + 1, q, 0]
                ry -= cc[k] * R[k + 1, q, 1]
            R[k, q, 0] = G[k, 0] * rx + G[k, 1] * ry
            R[k, q, 1] = G[k, 1] * rx + G[k, 2] * ry
    # Woodbury: x = y - Z (I + v^T Z)^{-1} v^T y,  v = [I at 0; (c_end/gam) I at m-1]
    s = c_end / gam
    h00 = 1.0 + R[0, 2, 0] + s * R[m - 1, 2, 0]
    h10 = R[0, 2, 1] + s * R[m - 1, 2, 1]
    h01 = R[0, 3, 0] + s * R[m - 1, 3, 0]
    h11 = 1.0 + R[0, 3, 1] + s * R[m - 1, 3, 1]
    det = h00 * h11 - h01 * h10
    for q in range(2):
        vx = R[0, q, 0] + s * R[m - 1, q, 0]
        vy = R[0, q, 1] + s * R[m - 1, q, 1]
        wx = (h11 * vx - h01 * vy) / det
        wy = (-h10 * vx + h00 * vy) / det
        for k in range(m):
            R[k, q, 0] -= R[k, 2, 0] * wx + R[k, 3, 0] * wy
            R[k, q, 1] -= R[k, 2, 1] * wx + R[k, 3, 1] * wy


@njit
def _run_chunk(X, Xp, offsets, shift, has_prev, S, Sp, csign, chas_prev, cfg, out):
    """Advance the front and the signed circles by up to ``cfg[C_NSTEPS]`` steps of ``cfg[C_DT]``.

    Arrays are updated in place: ``X`` (M, 2) current markers, ``Xp`` (M, 2) markers one step
    earlier (valid where ``has_prev[c]``), ``S``/``Sp`` (k,) squared circle radii now / one step
    earlier, ``csign`` (k,) +1 cluster / -1 hole, ``chas_prev`` (k,). ``shift`` (n, 2) is
    ``L * winding``. ``out`` (N_OUT,) receives steps done, stop flag, the last ``f = mu (n_g -
    ng_eq)``, the displacement used, the curve that raised the flag and the last step size.

    Each step: per curve, solve the BGN system (normal velocity ``f - K`` with ``f`` unknown) for
    the two right-hand sides (base, ``f``-coefficient); the new total area is then a quadratic in
    ``f``; the closure ``raw_area(f) + lin * f = target`` is solved exactly.
    """
    M = X.shape[0]
    n = offsets.size - 1
    k_circ = S.shape[0]
    dt = cfg[C_DT]
    dt_prev = cfg[C_DT_PREV]
    n_steps = int(cfg[C_NSTEPS])
    bdf2 = cfg[C_BDF2] != 0.0
    target = cfg[C_TARGET]
    lin = cfg[C_LIN]
    h_lo = cfg[C_HLO]
    h_hi = cfg[C_HHI]
    area_min = cfg[C_AREA_MIN]
    budget = cfg[C_BUDGET]
    alpha = cfg[C_ALPHA]
    allow_neg = cfg[C_ALLOW_NEG] != 0.0
    n_min = int(cfg[C_NMIN])
    x_safe = cfg[C_XSAFE]
    q_safe = cfg[C_QSAFE]
    turn = cfg[C_TURN] != 0.0
    r_max = cfg[C_RMAX]

    Xs = np.empty((M, 2))
    U = np.empty((M, 2))
    V = np.empty((M, 2))
    R = np.empty((M, 4, 2))
    G = np.empty((M, 3))
    d00 = np.empty(M)
    d01 = np.empty(M)
    d11 = np.empty(M)
    cc = np.empty(M)
    hp = np.empty(M)
    nv = np.empty((M, 2))
    ca0 = np.empty(n)
    ca1 = np.empty(n)
    ca2 = np.empty(n)
    cs0 = np.empty(k_circ)
    cs1 = np.empty(k_circ)
    Y = np.empty(1)

    out[O_STEPS] = 0.0
    out[O_FLAG] = F_DONE
    out[O_F] = np.nan
    out[O_DISP] = 0.0
    out[O_CURVE] = -1.0
    out[O_DT_PREV] = dt_prev
    disp_used = 0.0
    for step in range(n_steps):
        omega = dt / dt_prev if dt_prev > 0.0 else 0.0
        use2 = bdf2 and omega > 0.0 and omega <= 2.0
        if use2:
            a_c = (1.0 + 2.0 * omega) / (1.0 + omega)
            b_c = omega * omega / (1.0 + omega)
        # ------------------------------------------------------------ per-curve solves
        for c in range(n):
            o0 = offsets[c]
            o1 = offsets[c + 1]
            m = o1 - o0
            wx = shift[c, 0]
            wy = shift[c, 1]
            second = use2 and has_prev[c] != 0
            if second:
                # extrapolate only while it moves markers by less than x_safe segment lengths
                # and the markers are nearly equidistributed (max/min segment <= q_safe)
                hmin_c = np.inf
                hmax_c = 0.0
                for k in range(m):
                    i = o0 + k
                    j1 = i + 1 if k < m - 1 else o0
                    ex = 0.0 if k < m - 1 else wx
                    ey = 0.0 if k < m - 1 else wy
                    hh = np.hypot(X[j1, 0] + ex - X[i, 0], X[j1, 1] + ey - X[i, 1])
                    dd = omega * np.hypot(X[i, 0] - Xp[i, 0], X[i, 1] - Xp[i, 1])
                    hmin_c = min(hmin_c, hh)
                    hmax_c = max(hmax_c, hh)
                    if dd > x_safe * hh:
                        second = False
                        break
                if hmax_c > q_safe * hmin_c:
                    second = False
            if second:
                aa = a_c
                bb = b_c
                om = omega
            else:
                aa = 1.0
                bb = 0.0
                om = 0.0
            dtp = dt / aa
            if om == 0.0:
                for k in range(m):
                    i = o0 + k
                    Xs[i, 0] = X[i, 0]
                    Xs[i, 1] = X[i, 1]
            else:
                # extrapolate the NORMAL part of the last displacement only: the tangential part
                # is a reparametrisation, and extrapolating it feeds a weakly damped tangential
                # (marker-spacing) mode of BDF2; the normal part carries the 2nd-order geometry
                for k in range(m):
                    i = o0 + k
                    if k == 0:
                        px = X[o1 - 1, 0] - wx
                        py = X[o1 - 1, 1] - wy
                    else:
                        px = X[i - 1, 0]
                        py = X[i - 1, 1]
                    if k == m - 1:
                        qx = X[o0, 0] + wx
                        qy = X[o0, 1] + wy
                    else:
                        qx = X[i + 1, 0]
                        qy = X[i + 1, 1]
                    nx = qy - py
                    ny = px - qx
                    nn = nx * nx + ny * ny
                    pr = om * (nx * (X[i, 0] - Xp[i, 0]) + ny * (X[i, 1] - Xp[i, 1])) / nn
                    Xs[i, 0] = X[i, 0] + pr * nx
                    Xs[i, 1] = X[i, 1] + pr * ny
            # segment lengths h_{k+1/2} of the (extrapolated) geometry
            for k in range(m):
                i = o0 + k
                if k == m - 1:
                    qx = Xs[o0, 0] + wx
                    qy = Xs[o0, 1] + wy
                else:
                    qx = Xs[i + 1, 0]
                    qy = Xs[i + 1, 1]
                hp[i] = np.hypot(qx - Xs[i, 0], qy - Xs[i, 1])
                cc[k + o0] = -1.0 / hp[i]
            wrap = wx != 0.0 or wy != 0.0
            for k in range(m):
                i = o0 + k
                if k == 0:
                    im = o1 - 1
                    pxs = Xs[im, 0] - wx
                    pys = Xs[im, 1] - wy
                    px = X[im, 0] - wx
                    py = X[im, 1] - wy
                    hm = hp[im]
                else:
                    im = i - 1
                    pxs = Xs[im, 0]
                    pys = Xs[im, 1]
                    px = X[im, 0]
                    py = X[im, 1]
                    hm = hp[im]
                if k == m - 1:
                    qxs = Xs[o0, 0] + wx
                    qys = Xs[o0, 1] + wy
                    qx = X[o0, 0] + wx
                    qy = X[o0, 1] + wy
                else:
                    qxs = Xs[i + 1, 0]
                    qys = Xs[i + 1, 1]
                    qx = X[i + 1, 0]
                    qy = X[i + 1, 1]
                h = hp[i]
                nx = 0.5 * (qys - pys)
                ny = -0.5 * (qxs - pxs)
                nv[i, 0] = nx
                nv[i, 1] = ny
                ell = 0.5 * (hm + h)
                gam = 1.0
                if turn:
                    # gamma = K_BGN / K_turn on X*: the scheme's curvature becomes the turning
                    # angle per unit length (discrete Gauss-Bonnet exact), O(h^2) from 1
                    tax = (Xs[i, 0] - pxs) / hm
                    tay = (Xs[i, 1] - pys) / hm
                    tbx = (qxs - Xs[i, 0]) / h
                    tby = (qys - Xs[i, 1]) / h
                    phi = np.arctan2(tax * tby - tay * tbx, tax * tbx + tay * tby)
                    if abs(phi) > 1e-6:
                        kb = -(nx * (tbx - tax) + ny * (tby - tay)) / (nx * nx + ny * ny)
                        gam = kb * ell / phi
                        if not (gam > 0.5):
                            gam = 0.5
                        elif gam > 2.0:
                            gam = 2.0
                w = gam / (dtp * ell)
                lap = 1.0 / hm + 1.0 / h
                a = lap + w * nx * nx
                b = w * nx * ny
                d = lap + w * ny * ny
                if wrap and alpha > 0.0:
                    nn = nx * nx + ny * ny
                    ta = alpha * ell / dtp / nn
                    a += ta * ny * ny
                    b -= ta * nx * ny
                    d += ta * nx * nx
                d00[i] = a
                d01[i] = b
                d11[i] = d
                # D(X^m) with the metric of X*
                Dx = (qx - X[i, 0]) / h - (X[i, 0] - px) / hm
                Dy = (qy - X[i, 1]) / h - (X[i, 1] - py) / hm
                g = 0.0
                if second:
                    g = (bb / aa) * (nx * (X[i, 0] - Xp[i, 0]) + ny * (X[i, 1] - Xp[i, 1]))
                R[i, 0, 0] = Dx + nx * g * w
                R[i, 0, 1] = Dy + ny * g * w
                R[i, 1, 0] = gam * nx
                R[i, 1, 1] = gam * ny
            _solve_curve(
                m,
                d00[o0:o1],
                d01[o0:o1],
                d11[o0:o1],
                cc[o0:o1],
                R[o0:o1],
                G[o0:o1],
                Y,
            )
            # u = X + dX_base, v = dX_f; signed-area coefficients a(f) = a0 + a1 f + a2 f^2
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for k in range(m):
                i = o0 + k
                U[i, 0] = X[i, 0] + R[i, 0, 0]
                U[i, 1] = X[i, 1] + R[i, 0, 1]
                V[i, 0] = R[i, 1, 0]
                V[i, 1] = R[i, 1, 1]
            for k in range(m):
                i = o0 + k
                if k == m - 1:
                    ux = U[o0, 0] + wx
                    uy = U[o0, 1] + wy
                    vx = V[o0, 0]
                    vy = V[o0, 1]
                else:
                    ux = U[i + 1, 0]
                    uy = U[i + 1, 1]
                    vx = V[i + 1, 0]
                    vy = V[i + 1, 1]
                s0 += U[i, 0] * uy - U[i, 1] * ux
                s1 += U[i, 0] * vy - U[i, 1] * vx + V[i, 0] * uy - V[i, 1] * ux
                s2 += V[i, 0] * vy - V[i, 1] * vx
            s0 += U[o0, 0] * wy - U[o0, 1] * wx
            s1 += V[o0, 0] * wy - V[o0, 1] * wx
            ca0[c] = 0.5 * s0
            ca1[c] = 0.5 * s1
            ca2[c] = 0.5 * s2
        # ------------------------------------------------------------ signed circles
        q0 = -target
        q1 = lin
        q2 = 0.0
        for c in range(n):
            q0 += ca0[c]
            q1 += ca1[c]
            q2 += ca2[c]
        for j in range(k_circ):
            second = use2 and chas_prev[j] != 0
            if second:
                aa = a_c
                bb = b_c
                om = omega
            else:
                aa = 1.0
                bb = 0.0
                om = 0.0
            dtp = dt / aa
            sst = S[j] + om * (S[j] - Sp[j])
            rr = np.sqrt(sst) if sst > 0.0 else 0.0
            cs0[j] = -2.0 * dtp + (bb / aa) * (S[j] - Sp[j])
            cs1[j] = 2.0 * dtp * csign[j] * rr
            q0 += csign[j] * np.pi * (S[j] + cs0[j])
            q1 += csign[j] * np.pi * cs1[j]
        # ------------------------------------------------------------ exact closure
        disc = q1 * q1 - 4.0 * q2 * q0
        if not (disc >= 0.0) or q1 == 0.0 or not np.isfinite(disc):
            out[O_FLAG] = F_UNSTABLE
            break
        sq = np.sqrt(disc)
        if q1 > 0.0:
            f = -2.0 * q0 / (q1 + sq)
        else:
            f = -2.0 * q0 / (q1 - sq)
        if not np.isfinite(f):
            out[O_FLAG] = F_UNSTABLE
            break
        # ------------------------------------------------------------ new state, checks
        bad = False
        neg = False
        for j in range(k_circ):
            if S[j] + cs0[j] + cs1[j] * f < 0.0:
                neg = True
        if neg and not allow_neg:
            out[O_FLAG] = F_CIRCLE_VANISH
            break
        dmax = 0.0
        for c in range(n):
            o0 = offsets[c]
            o1 = offsets[c + 1]
            m = o1 - o0
            wx = shift[c, 0]
            wy = shift[c, 1]
            for k in range(m):
                i = o0 + k
                U[i, 0] += f * V[i, 0]
                U[i, 1] += f * V[i, 1]
            for k in range(m):
                i = o0 + k
                if k == m - 1:
                    j1 = o0
                    ex = wx
                    ey = wy
                else:
                    j1 = i + 1
                    ex = 0.0
                    ey = 0.0
                nx_ = U[j1, 0] + ex - U[i, 0]
                ny_ = U[j1, 1] + ey - U[i, 1]
                ox = Xs[j1, 0] + ex - Xs[i, 0]
                oy = Xs[j1, 1] + ey - Xs[i, 1]
                if not (nx_ * ox + ny_ * oy > 0.0):
                    bad = True
                ddx = U[i, 0] - X[i, 0]
                ddy = U[i, 1] - X[i, 1]
                dd = ddx * ddx + ddy * ddy
                if dd > dmax:
                    dmax = dd
        if bad or not np.isfinite(dmax):
            out[O_FLAG] = F_UNSTABLE
            break
        # commit
        for i in range(M):
            Xp[i, 0] = X[i, 0]
            Xp[i, 1] = X[i, 1]
            X[i, 0] = U[i, 0]
            X[i, 1] = U[i, 1]
        for c in range(n):
            has_prev[c] = 1
        for j in range(k_circ):
            snew = S[j] + cs0[j] + cs1[j] * f
            Sp[j] = S[j]
            S[j] = snew
            chas_prev[j] = 1
        dt_prev = dt
        disp_used += np.sqrt(dmax)
        out[O_STEPS] = step + 1.0
        out[O_F] = f
        out[O_DISP] = disp_used
        out[O_DT_PREV] = dt_prev
        if neg:
            out[O_FLAG] = F_CIRCLE_VANISH
            break
        # remesh and small-loop checks on the committed state
        flag = F_DONE
        for c in range(n):
            o0 = offsets[c]
            o1 = offsets[c + 1]
            m = o1 - o0
            wx = shift[c, 0]
            wy = shift[c, 1]
            closed = wx == 0.0 and wy == 0.0
            if closed and abs(ca0[c] + ca1[c] * f + ca2[c] * f * f) < area_min:
                flag = F_SMALL_LOOP
                out[O_CURVE] = c
                break
            smin = np.inf
            smax = 0.0
            for k in range(m):
                i = o0 + k
                if k == m - 1:
                    qx = X[o0, 0] + wx
                    qy = X[o0, 1] + wy
                else:
                    qx = X[i + 1, 0]
                    qy = X[i + 1, 1]
                h = np.hypot(qx - X[i, 0], qy - X[i, 1])
                smin = min(smin, h)
                smax = max(smax, h)
                if h > h_hi or (h < h_lo and m > n_min):
                    flag = F_REMESH
                    out[O_CURVE] = c
                    break
            if flag == F_DONE and smax > r_max * smin:
                flag = F_REMESH
                out[O_CURVE] = c
        if flag != F_DONE:
            out[O_FLAG] = flag
            break
        if disp_used >= budget:
            out[O_FLAG] = F_BUDGET
            break
