"""Compiled stepper: BGN parametric scheme (BE or variable-step BDF2) with exact scalar closure.

Private module; the public entry points are :class:`sharpfront.stepper.Stepper` and
:class:`sharpfront.simulation.Simulation`. The scheme and its derivation are in docs/methods.md.

Layout of the float64 configuration vector ``cfg`` (indices below):
dt, dt_prev, n_steps, bdf2, target, lin, h_lo, h_hi, area_min, disp_budget, alpha_t,
allow_negative_circles, n_min, x_safe, q_safe, turn, r_max, step_max, circle_scheme
(0: circles in the stepper's own linearised BE/BDF2 step; 1: integrated on their own with the
closure's instantaneous g, in-step vanishing, see ``_circles_coupled``).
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
C_STEP_MAX = 17
C_CSCHEME = 18
C_STRAIN_IN = 19  # 1: ``strain`` holds the per-curve step strain of the current X, Xp
C_AREA_ROUND = 20  # a closed loop below this area and ...
C_ROUND = 21  # ... with isoperimetric ratio >= this also stops the chunk (0: off)
N_CFG = 22

# out indices
O_STEPS = 0
O_FLAG = 1
O_F = 2
O_DISP = 3
O_CURVE = 4
O_DT_PREV = 5
O_DISP_DONE = 6  # displacement of the committed steps (also when the last one was rejected)
O_NEAR = 7  # 1 when one more step like the last committed one would exceed the budget
O_RATE = 8  # the last committed step's displacement per unit time (0 if none)
O_STRAIN_OK = 9  # 1 when ``strain`` on return is that of the returned X, Xp
O_SUMMARY = 10  # 1 when ``carea``, ``cper``, ``cbox`` describe the returned X (a step committed)
N_OUT = 11

# flags
F_DONE = 0
F_REMESH = 1
F_SMALL_LOOP = 2
F_CIRCLE_VANISH = 3
F_UNSTABLE = 4
F_BUDGET = 5
F_TOO_FAR = 6


@njit(inline="always")
def _norm(x, y):
    """sqrt(x^2 + y^2) (the library hypot guards against overflow at ~15 ns a call; marker
    coordinates are far from that range)."""
    return np.sqrt(x * x + y * y)


@njit(inline="always")
def _turn_angle(sn, cs):
    """atan2(sn, cs) for unit (cs, sn), via tan(phi/2) = sn/(1+cs) and its odd Taylor series
    when |tan(phi/2)| < 0.15 (truncation error < 1e-11 relative), else the library atan."""
    if cs > -0.9:
        x = sn / (1.0 + cs)
        if abs(x) < 0.15:
            x2 = x * x
            return (
                2.0
                * x
                * (
                    1.0
                    - x2
                    * (
                        1.0 / 3.0
                        - x2 * (1.0 / 5.0 - x2 * (1.0 / 7.0 - x2 * (1.0 / 9.0 - x2 * (1.0 / 11.0))))
                    )
                )
            )
        return 2.0 * np.arctan(x)
    return np.arctan2(sn, cs)


@njit
def _curve_scan(P, Q, Xs, o0, m, wx, wy, full):
    """One pass over one curve's segments of ``P`` (after) against ``Q`` (before),
    ``d = P - Q``: the step strain ``max_k max(|d_{k+1} - d_k| / h_k, |d_k| |sin phi_k| / l_k)``
    (segment strain, and displacement over the local radius of curvature ``l_k / phi_k``, both
    on ``P``; evaluated in squares, one square root at the end), the smallest and largest
    segment length and the length of ``P``. With ``full`` also the step checks: the largest
    squared displacement ``|d_k|^2``, the largest squared normal displacement
    ``(d_k x c_k)^2 / |c_k|^2`` (``c_k = Q_{k+1} - Q_{k-1}``, tangential sliding cannot cause
    contact) and whether some segment of ``P`` points against the same segment of ``Xs``.
    Returns ``(strain, smin, smax, length, dmax2, dnmax2, bad)``. (One compiled function for
    the chunk's fused pass and ``_step_strain``: the strain is the same bit for bit.)"""
    smax = 0.0
    smin = np.inf
    st2 = 0.0
    per = 0.0
    dmax2 = 0.0
    dn2max = 0.0
    bad = False
    # segment m-1 (closing) first, for the turning angle at marker 0
    e = o0 + m - 1
    ax = P[o0, 0] + wx - P[e, 0]
    ay = P[o0, 1] + wy - P[e, 1]
    ha2 = ax * ax + ay * ay
    ha = np.sqrt(ha2)
    dx = P[o0, 0] - Q[o0, 0]
    dy = P[o0, 1] - Q[o0, 1]
    qpx = Q[e, 0] - wx
    qpy = Q[e, 1] - wy
    for k in range(m):
        i = o0 + k
        j1 = i + 1 if k < m - 1 else o0
        ex = 0.0 if k < m - 1 else wx
        ey = 0.0 if k < m - 1 else wy
        bx = P[j1, 0] + ex - P[i, 0]
        by = P[j1, 1] + ey - P[i, 1]
        hb2 = bx * bx + by * by
        hb = np.sqrt(hb2)
        smin = min(smin, hb)
        smax = max(smax, hb)
        per += hb
        dx1 = P[j1, 0] - Q[j1, 0]
        dy1 = P[j1, 1] - Q[j1, 1]
        sx = dx1 - dx
        sy = dy1 - dy
        st2 = max(st2, (sx * sx + sy * sy) / hb2)
        cr = ax * by - ay * bx
        ell = 0.5 * (ha + hb)
        dd = dx * dx + dy * dy
        st2 = max(st2, dd * (cr * cr) / (ha2 * hb2 * ell * ell))
        if full:
            ox = Xs[j1, 0] + ex - Xs[i, 0]
            oy = Xs[j1, 1] + ey - Xs[i, 1]
            if not (bx * ox + by * oy > 0.0):
                bad = True
            dmax2 = max(dmax2, dd)
            qnx = Q[j1, 0] + ex
            qny = Q[j1, 1] + ey
            cx = qnx - qpx
            cy = qny - qpy
            cn = dx * cy - dy * cx
            dn2max = max(dn2max, cn * cn / (cx * cx + cy * cy))
            qpx = Q[i, 0]
            qpy = Q[i, 1]
        ax = bx
        ay = by
        ha = hb
        ha2 = hb2
        dx = dx1
        dy = dy1
    return np.sqrt(st2), smin, smax, per, dmax2, dn2max, bad


@njit
def _step_strain(P, Q, o0, m, wx, wy):
    """Step strain (see ``_curve_scan``) and max/min segment ratio of one curve."""
    st, smin, smax, _, _, _, _ = _curve_scan(P, Q, Q, o0, m, wx, wy, False)
    return st, smax / smin


@njit(inline="always")
def _extrap(X, Xp, o0, m, k, wx, wy, om, Xs):
    """Write X*_k = X_k + om ((X_k - Xp_k) . nu_k) nu_k (normal part only) into Xs."""
    i = o0 + k
    if om == 0.0:
        Xs[i, 0] = X[i, 0]
        Xs[i, 1] = X[i, 1]
        return
    if k == 0:
        px = X[o0 + m - 1, 0] - wx
        py = X[o0 + m - 1, 1] - wy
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


#: columns of the per-curve scratch ``scr`` (m, NSCR) of ``_solve_curve``: the four
#: right-hand sides (2-vectors) of the block elimination, the inverse pivot block, the coupling
SCR_G = 8
SCR_C = 11
NSCR = 12

#: columns of the per-curve workspace ``cw`` (n, NCW) of ``_run_chunk``: area coefficients,
#: step strain and segment ratio (the BDF2 switch), flag, area, length, box of the trial step
CW_A0 = 0
CW_A1 = 1
CW_A2 = 2
CW_DISP = 3
CW_RATIO = 4
CW_FLAG = 5
CW_AREA = 6
CW_PER = 7
CW_BOX = 8
CW_LEN = 12  # (12-14: length of X, of Xp, raw signed area of X, for the circles' coupling)
CW_LENP = 13
CW_LAREA = 14
CW_LANE = 15  # 1: solved in a lane batch this step (its displacements are in the packed rows)
CW_OM = 16  # ... with this omega (0: backward Euler)
NCW = 17


@njit
def _solve_curve(X, Xp, o0, m, wx, wy, om, aa, bb, dt, turn, alpha, Xs, V, scr):
    """Assemble and solve one curve's BGN system; returns the area coefficients ``(a0, a1, a2)``
    of ``X + V0 + f V1``.

    The matrix has 2x2 symmetric diagonal blocks and scalar multiples of the identity
    ``c[k] = -1/h[k+1/2]`` coupling blocks ``k`` and ``k+1`` (``c[m-1]`` couples ``m-1`` and
    ``0``). The cyclic corner is removed by the Sherman-Morrison-Woodbury splitting
    ``A = T' + u v^T`` with ``u = [gam I; 0; ...; c_end I]``, ``v = [I; 0; ...; (c_end/gam) I]``,
    ``gam = -tr(D_0)/2``, which leaves ``T'`` block-tridiagonal and SPD (its first and last
    diagonal blocks grow). One forward pass assembles the rows on the fly and eliminates for
    four right-hand sides (base, ``f``-coefficient, the two columns of ``u``) into the
    per-curve scratch ``scr`` (m, NSCR) (cache-resident: a curve has tens to hundreds of
    markers); the back substitution runs there too; the Woodbury-corrected base and
    ``f``-coefficient displacements go to ``V[o0:o0+m]`` = (V0x, V0y, V1x, V1y), with the
    area coefficients in the same pass. ``Xs`` receives the extrapolated markers X*.
    Divisions: one reciprocal per segment length, one per pivot block, one each for the
    extrapolation, the turning-angle factor and the metric weight.
    """
    o1 = o0 + m
    dtp = dt / aa
    ba = bb / aa
    wrap = wx != 0.0 or wy != 0.0
    _extrap(X, Xp, o0, m, 0, wx, wy, om, Xs)
    _extrap(X, Xp, o0, m, m - 1, wx, wy, om, Xs)
    hm = _norm(Xs[o0, 0] + wx - Xs[o1 - 1, 0], Xs[o0, 1] + wy - Xs[o1 - 1, 1])
    ihm = 1.0 / hm
    c_end = -ihm
    # unit vector of the segment before marker 0 (the closing one), then of each previous
    tbx = (Xs[o0, 0] + wx - Xs[o1 - 1, 0]) * ihm
    tby = (Xs[o0, 1] + wy - Xs[o1 - 1, 1]) * ihm
    gam = 1.0
    g0 = 0.0
    g1 = 0.0
    g2 = 0.0
    for k in range(m):
        i = o0 + k
        if k + 1 < m - 1:
            _extrap(X, Xp, o0, m, k + 1, wx, wy, om, Xs)
        if k == 0:
            pxs = Xs[o1 - 1, 0] - wx
            pys = Xs[o1 - 1, 1] - wy
            px = X[o1 - 1, 0] - wx
            py = X[o1 - 1, 1] - wy
        else:
            pxs = Xs[i - 1, 0]
            pys = Xs[i - 1, 1]
            px = X[i - 1, 0]
            py = X[i - 1, 1]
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
        xi = X[i, 0]
        yi = X[i, 1]
        xsi = Xs[i, 0]
        ysi = Xs[i, 1]
        h = _norm(qxs - xsi, qys - ysi)
        ih = 1.0 / h
        nx = 0.5 * (qys - pys)
        ny = -0.5 * (qxs - pxs)
        ell = 0.5 * (hm + h)
        de = dtp * ell
        tax = tbx
        tay = tby
        tbx = (qxs - xsi) * ih
        tby = (qys - ysi) * ih
        g_ = 1.0
        w = 0.0
        if turn:
            # gamma = K_BGN / K_turn on X* (turning-angle-consistent curvature); one division
            # for gamma and the metric weight w = gamma / (dtp ell)
            phi = _turn_angle(tax * tby - tay * tbx, tax * tbx + tay * tby)
            if abs(phi) > 1e-6:
                npf = (nx * nx + ny * ny) * phi
                rr = 1.0 / (npf * de)
                g_ = -(nx * (tbx - tax) + ny * (tby - tay)) * ell * de * rr
                if not (g_ > 0.5):
                    g_ = 0.5
                    w = 0.5 / de
                elif g_ > 2.0:
                    g_ = 2.0
                    w = 2.0 / de
                else:
                    w = g_ * npf * rr
            else:
                w = 1.0 / de
        else:
            w = 1.0 / de
        lap = ihm + ih
        a = lap + w * nx * nx
        b = w * nx * ny
        d = lap + w * ny * ny
        if wrap and alpha > 0.0:
            ta = alpha * ell / (dtp * (nx * nx + ny * ny))
            a += ta * ny * ny
            b -= ta * nx * ny
            d += ta * nx * nx
        Dx = (qx - xi) * ih - (xi - px) * ihm
        Dy = (qy - yi) * ih - (yi - py) * ihm
        gw = 0.0
        if bb != 0.0:
            gw = ba * (nx * (xi - Xp[i, 0]) + ny * (yi - Xp[i, 1])) * w
        r0x = Dx + nx * gw
        r0y = Dy + ny * gw
        r1x = g_ * nx
        r1y = g_ * ny
        r2x = 0.0
        r2y = 0.0
        r3x = 0.0
        r3y = 0.0
        if k == 0:
            gam = -(a + d) * 0.5
            r2x = gam
            r3y = gam
            a -= gam
            d -= gam
        if k == m - 1:
            r2x += c_end
            r3y += c_end
            a -= c_end * c_end / gam
            d -= c_end * c_end / gam
        if k > 0:
            cp = scr[k - 1, SCR_C]
            c2 = cp * cp
            a -= c2 * g0
            b -= c2 * g1
            d -= c2 * g2
            cg0 = cp * g0
            cg1 = cp * g1
            cg2 = cp * g2
            yx = scr[k - 1, 0]
            yy = scr[k - 1, 1]
            r0x -= cg0 * yx + cg1 * yy
            r0y -= cg1 * yx + cg2 * yy
            yx = scr[k - 1, 2]
            yy = scr[k - 1, 3]
            r1x -= cg0 * yx + cg1 * yy
            r1y -= cg1 * yx + cg2 * yy
            yx = scr[k - 1, 4]
            yy = scr[k - 1, 5]
            r2x -= cg0 * yx + cg1 * yy
            r2y -= cg1 * yx + cg2 * yy
            yx = scr[k - 1, 6]
            yy = scr[k - 1, 7]
            r3x -= cg0 * yx + cg1 * yy
            r3y -= cg1 * yx + cg2 * yy
        idet = 1.0 / (a * d - b * b)
        g0 = d * idet
        g1 = -b * idet
        g2 = a * idet
        scr[k, 0] = r0x
        scr[k, 1] = r0y
        scr[k, 2] = r1x
        scr[k, 3] = r1y
        scr[k, 4] = r2x
        scr[k, 5] = r2y
        scr[k, 6] = r3x
        scr[k, 7] = r3y
        scr[k, SCR_G] = g0
        scr[k, SCR_G + 1] = g1
        scr[k, SCR_G + 2] = g2
        scr[k, SCR_C] = -ih
        hm = h
        ihm = ih
    # back substitution (in the scratch)
    for k in range(m - 1, -1, -1):
        g0 = scr[k, SCR_G]
        g1 = scr[k, SCR_G + 1]
        g2 = scr[k, SCR_G + 2]
        if k < m - 1:
            c = scr[k, SCR_C]
            for q in range(4):
                rx = scr[k, 2 * q] - c * scr[k + 1, 2 * q]
                ry = scr[k, 2 * q + 1] - c * scr[k + 1, 2 * q + 1]
                scr[k, 2 * q] = g0 * rx + g1 * ry
                scr[k, 2 * q + 1] = g1 * rx + g2 * ry
        else:
            for q in range(4):
                rx = scr[k, 2 * q]
                ry = scr[k, 2 * q + 1]
                scr[k, 2 * q] = g0 * rx + g1 * ry
                scr[k, 2 * q + 1] = g1 * rx + g2 * ry
    # Woodbury: the 2x2 capacitance system
    s = c_end / gam
    e = m - 1
    h00 = 1.0 + scr[0, 4] + s * scr[e, 4]
    h10 = scr[0, 5] + s * scr[e, 5]
    h01 = scr[0, 6] + s * scr[e, 6]
    h11 = 1.0 + scr[0, 7] + s * scr[e, 7]
    idet = 1.0 / (h00 * h11 - h01 * h10)
    v0x = scr[0, 0] + s * scr[e, 0]
    v0y = scr[0, 1] + s * scr[e, 1]
    w0x = (h11 * v0x - h01 * v0y) * idet
    w0y = (-h10 * v0x + h00 * v0y) * idet
    v1x = scr[0, 2] + s * scr[e, 2]
    v1y = scr[0, 3] + s * scr[e, 3]
    w1x = (h11 * v1x - h01 * v1y) * idet
    w1y = (-h10 * v1x + h00 * v1y) * idet
    # corrected displacements into V, and the area coefficients of X + V0 + f V1
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    pux = 0.0
    puy = 0.0
    pvx = 0.0
    pvy = 0.0
    ux0 = 0.0
    uy0 = 0.0
    vx0 = 0.0
    vy0 = 0.0
    for k in range(m):
        i = o0 + k
        r2x = scr[k, 4]
        r2y = scr[k, 5]
        r3x = scr[k, 6]
        r3y = scr[k, 7]
        d0x = scr[k, 0] - (r2x * w0x + r3x * w0y)
        d0y = scr[k, 1] - (r2y * w0x + r3y * w0y)
        vx = scr[k, 2] - (r2x * w1x + r3x * w1y)
        vy = scr[k, 3] - (r2y * w1x + r3y * w1y)
        V[i, 0] = d0x
        V[i, 1] = d0y
        V[i, 2] = vx
        V[i, 3] = vy
        ux = X[i, 0] + d0x
        uy = X[i, 1] + d0y
        if k > 0:
            s0 += pux * uy - puy * ux
            s1 += pux * vy - puy * vx + pvx * uy - pvy * ux
            s2 += pvx * vy - pvy * vx
        else:
            ux0 = ux
            uy0 = uy
            vx0 = vx
            vy0 = vy
        pux = ux
        puy = uy
        pvx = vx
        pvy = vy
    # closing segment (last -> first + W) and the winding term
    s0 += pux * (uy0 + wy) - puy * (ux0 + wx)
    s1 += pux * vy0 - puy * vx0 + pvx * (uy0 + wy) - pvy * (ux0 + wx)
    s2 += pvx * vy0 - pvy * vx0
    s0 += ux0 * wy - uy0 * wx
    s1 += vx0 * wy - vy0 * wx
    return 0.5 * s0, 0.5 * s1, 0.5 * s2


# ---------------------------------------------------------------------------------------------
# Lane-parallel solve: up to NL closed curves at once, one per SIMD lane. Each loop over the
# rows (markers) runs an inner loop over the lanes whose trip count is a runtime value, so
# that LLVM's loop vectoriser packs the lanes into SIMD registers (a compile-time count is
# unrolled, and the unrolled code is not vectorised). The lane arrays are flat with the index
# ((row * NFIELDS + field) * NL + lane), as uint64 (``_u``): every access of a loop is then a
# constant distance from the others, and the vectoriser needs no run-time alias checks
# (numba's negative-index select and 3-d strides hid that). A batch holds curves of similar
# marker count (``_lane_plan``); a curve of m_l < m markers (m the batch's largest) is padded
# with rows that are the identity and decoupled (their coupling and right-hand sides are
# zero, so their solution is exactly zero and the real rows are those of the curve alone).
# The arithmetic per lane is that of ``_solve_curve`` (same operations, same order; branches
# become selects), with one exception: the library arctan of the turning angle becomes
# ``_atan_sel`` (Cephes' rational approximation, within 2 ulp of the library's). A batch with
# a turning angle in the ``cs <= -0.9`` branch (arctan2 in ``_turn_angle``) is redone by
# ``_solve_curve``.
# ---------------------------------------------------------------------------------------------
NL = 8  # lanes per batch
LANE_M_MIN = 4  # curves with fewer markers, and wrapping curves, take ``_solve_curve``
LANE_M_MAX = 512  # ... and so do curves with more (their scratch would leave the cache)
LANE_PAD = 1.25  # a batch's largest marker count is at most this times its smallest, plus 2

#: fields of the packed markers ``pk`` (m + 3 rows, NPK, NL): X, Xp, X*, the corrected
#: displacements V0, V1; row r holds marker (r - 1) mod m_l of its lane (closed curves, no shift)
PK_X = 0
PK_XP = 2
PK_XS = 4
PK_V = 6
NPK = 10
#: fields of the rows kept for ``_lane_post`` (``pa``: m + 3 rows, NPA, NL, the rows of ``pk``):
#: the corrected displacements V0, V1 (``_solve_lanes`` copies them out of its cache-resident
#: ``pk``; ``_lane_post`` packs X and X* again)
PA_V = 0
NPA = 4
#: fields of the lane elimination scratch ``z`` (m + 1 rows: -1 to m - 1, NZ, NL): the four
#: right-hand sides (0-7), inverse pivot (8-10), coupling -1/h (11), segment length (12),
#: unit tangent (13-14), gam (15, carried along the rows)
Z_G = 8
Z_C = 11
Z_H = 12
Z_TB = 13
Z_GAM = 15
NZ = 16
#: per-lane parameters ``lp`` (NLP, NL): dt / a, b / a, omega, m_l - 1 (as a float)
LP_DTP = 0
LP_BA = 1
LP_OM = 2
LP_LAST = 3
NLP = 4
#: fields of the per-lane results ``acc`` (NACC, NL): Woodbury weights w0 (2), w1 (2), the
#: area sums s0, s1, s2, the first marker's u and v, the previous marker's u and v; the length
#: of X, of Xp and the raw signed area of X (``_curve_len_area``'s sums); the number of rows
#: with a turning angle in the arctan2 branch (``_lane_forward``)
ACC_LEN = 15
ACC_BAD = 18
NACC = 19

# Cephes atan (double): atan(x) = x + x z P(z) / Q(z), z = x^2, on |x| <= 0.66, with the
# reductions x -> (x - 1)/(x + 1) (+ pi/4) above 0.66 and x -> -1/x (+ pi/2) above tan(3 pi/8)
_AT_P0 = -8.750608600031904122785e-1
_AT_P1 = -1.615753718733365076637e1
_AT_P2 = -7.500855792314704667340e1
_AT_P3 = -1.228866684490136173410e2
_AT_P4 = -6.485021904942025371773e1
_AT_Q0 = 2.485846490142306297962e1
_AT_Q1 = 1.650270098316988542046e2
_AT_Q2 = 4.328810604912902668951e2
_AT_Q3 = 4.853903996359136964868e2
_AT_Q4 = 1.945506571482613964425e2
_AT_T3P8 = 2.41421356237309504880
_AT_MOREBITS = 6.123233995736765886130e-17


@njit(inline="always")
def _u(i):
    """A lane-array index as uint64 (numba then emits no negative-index select)."""
    return np.uint64(i)


@njit(inline="always")
def _ip(r, f, l):
    """Index of row ``r``, field ``f``, lane ``l`` of ``pk``."""
    return _u((r * NPK + f) * NL + l)


@njit(inline="always")
def _iz(k, f, l):
    """Index of row ``k`` (>= -1: row -1 is the zero row before row 0), field ``f``, lane
    ``l`` of ``z``."""
    return _u(((k + 1) * NZ + f) * NL + l)


@njit(inline="always")
def _ia(r, f, l):
    """Index of row ``r``, field ``f``, lane ``l`` of ``pa``."""
    return _u((r * NPA + f) * NL + l)


@njit(inline="always")
def _il(f, l):
    """Index of field ``f``, lane ``l`` of ``lp`` and ``acc``."""
    return _u(f * NL + l)


@njit(inline="always")
def _atan_sel(x):
    """arctan(x) without branches (selects only; vectorisable): Cephes' atan, within 2 ulp of
    the library function."""
    ax = abs(x)
    big = ax > _AT_T3P8
    mid = ax > 0.66
    num = -1.0 if big else (ax - 1.0 if mid else ax)
    den = ax if big else (ax + 1.0 if mid else 1.0)
    xr = num / den
    y0 = 0.5 * np.pi if big else (0.25 * np.pi if mid else 0.0)
    mb = _AT_MOREBITS if big else (0.5 * _AT_MOREBITS if mid else 0.0)
    z = xr * xr
    p = (((_AT_P0 * z + _AT_P1) * z + _AT_P2) * z + _AT_P3) * z + _AT_P4
    q = ((((z + _AT_Q0) * z + _AT_Q1) * z + _AT_Q2) * z + _AT_Q3) * z + _AT_Q4
    r = y0 + ((xr * (z * p / q) + xr) + mb)
    return r if x >= 0.0 else -r


@njit(inline="always")
def _turn_angle_sel(sn, cs):
    """``_turn_angle`` for ``cs > -0.9`` without branches: the same odd Taylor series where
    ``|tan(phi/2)| < 0.15``, else ``2 _atan_sel(tan(phi/2))``."""
    x = sn / (1.0 + cs)
    x2 = x * x
    tay = (
        2.0
        * x
        * (
            1.0
            - x2
            * (
                1.0 / 3.0
                - x2 * (1.0 / 5.0 - x2 * (1.0 / 7.0 - x2 * (1.0 / 9.0 - x2 * (1.0 / 11.0))))
            )
        )
    )
    return tay if abs(x) < 0.15 else 2.0 * _atan_sel(x)


@njit(inline="always")
def _lane_row(pk, z, lp, acc, k, nl):
    """Assemble row ``k`` of every lane's BGN system and eliminate it (the forward loop body of
    ``_solve_curve``). A lane's last row (``k == m_l - 1``) gets the Woodbury corner, its rows
    beyond are identity rows. Row 0 is a select, not a branch: one copy of the body is compiled
    (one per case took ~4x the compile time). Turning-angle curvature only (``turn``; without
    it the curves take ``_solve_curve``)."""
    r = k + 1
    kp = k - 1  # (row -1 of z: see ``_lane_forward``)
    kf = float(k)
    first = k == 0
    for l in range(nl):
        pxs = pk[_ip(r - 1, PK_XS, l)]
        pys = pk[_ip(r - 1, PK_XS + 1, l)]
        xsi = pk[_ip(r, PK_XS, l)]
        ysi = pk[_ip(r, PK_XS + 1, l)]
        qxs = pk[_ip(r + 1, PK_XS, l)]
        qys = pk[_ip(r + 1, PK_XS + 1, l)]
        px = pk[_ip(r - 1, PK_X, l)]
        py = pk[_ip(r - 1, PK_X + 1, l)]
        xi = pk[_ip(r, PK_X, l)]
        yi = pk[_ip(r, PK_X + 1, l)]
        qx = pk[_ip(r + 1, PK_X, l)]
        qy = pk[_ip(r + 1, PK_X + 1, l)]
        xpi = pk[_ip(r, PK_XP, l)]
        ypi = pk[_ip(r, PK_XP + 1, l)]
        dtp = lp[_il(LP_DTP, l)]
        ba = lp[_il(LP_BA, l)]
        klast = lp[_il(LP_LAST, l)]
        # the previous segment (row 0: the closing one, in row -1)
        hm = z[_iz(kp, Z_H, l)]
        ihm = -z[_iz(kp, Z_C, l)]
        tax = z[_iz(kp, Z_TB, l)]
        tay = z[_iz(kp, Z_TB + 1, l)]
        h = _norm(qxs - xsi, qys - ysi)
        ih = 1.0 / h
        nx = 0.5 * (qys - pys)
        ny = -0.5 * (qxs - pxs)
        ell = 0.5 * (hm + h)
        de = dtp * ell
        tbx = (qxs - xsi) * ih
        tby = (qys - ysi) * ih
        sn = tax * tby - tay * tbx
        cs = tax * tbx + tay * tby
        bad = 1.0 if cs <= -0.9 else 0.0
        phi = _turn_angle_sel(sn, cs)
        npf = (nx * nx + ny * ny) * phi
        rr = 1.0 / (npf * de)
        gg = -(nx * (tbx - tax) + ny * (tby - tay)) * ell * de * rr
        lo = not (gg > 0.5)
        hi = gg > 2.0
        curved = abs(phi) > 1e-6
        g_ = (0.5 if lo else (2.0 if hi else gg)) if curved else 1.0
        wn = (0.5 if lo else 2.0) if curved else 1.0
        w = gg * npf * rr if (curved and not lo and not hi) else wn / de
        lap = ihm + ih
        a = lap + w * nx * nx
        b = w * nx * ny
        d = lap + w * ny * ny
        Dx = (qx - xi) * ih - (xi - px) * ihm
        Dy = (qy - yi) * ih - (yi - py) * ihm
        gw = ba * (nx * (xi - xpi) + ny * (yi - ypi)) * w
        r0x = Dx + nx * gw
        r0y = Dy + ny * gw
        r1x = g_ * nx
        r1y = g_ * ny
        r2y = 0.0
        r3x = 0.0
        gam = -(a + d) * 0.5 if first else z[_iz(kp, Z_GAM, l)]
        r2x = gam if first else 0.0
        r3y = gam if first else 0.0
        a = a - gam if first else a
        d = d - gam if first else d
        # the lane's last row: the Woodbury corner (c_end = -1/h of the closing segment)
        ce = -ih if kf == klast else 0.0
        r2x += ce
        r3y += ce
        a -= ce * ce / gam
        d -= ce * ce / gam
        pad = kf > klast
        # the elimination of the coupling to row k - 1 (none in row 0 and in the padding)
        cp = 0.0 if (pad or first) else z[_iz(kp, Z_C, l)]
        c2 = cp * cp
        g0 = z[_iz(kp, Z_G, l)]
        g1 = z[_iz(kp, Z_G + 1, l)]
        g2 = z[_iz(kp, Z_G + 2, l)]
        a -= c2 * g0
        b -= c2 * g1
        d -= c2 * g2
        cg0 = cp * g0
        cg1 = cp * g1
        cg2 = cp * g2
        yx = z[_iz(kp, 0, l)]
        yy = z[_iz(kp, 1, l)]
        r0x -= cg0 * yx + cg1 * yy
        r0y -= cg1 * yx + cg2 * yy
        yx = z[_iz(kp, 2, l)]
        yy = z[_iz(kp, 3, l)]
        r1x -= cg0 * yx + cg1 * yy
        r1y -= cg1 * yx + cg2 * yy
        yx = z[_iz(kp, 4, l)]
        yy = z[_iz(kp, 5, l)]
        r2x -= cg0 * yx + cg1 * yy
        r2y -= cg1 * yx + cg2 * yy
        yx = z[_iz(kp, 6, l)]
        yy = z[_iz(kp, 7, l)]
        r3x -= cg0 * yx + cg1 * yy
        r3y -= cg1 * yx + cg2 * yy
        if pad:
            a = 1.0
            b = 0.0
            d = 1.0
        idet = 1.0 / (a * d - b * b)
        z[_iz(k, 0, l)] = 0.0 if pad else r0x
        z[_iz(k, 1, l)] = 0.0 if pad else r0y
        z[_iz(k, 2, l)] = 0.0 if pad else r1x
        z[_iz(k, 3, l)] = 0.0 if pad else r1y
        z[_iz(k, 4, l)] = 0.0 if pad else r2x
        z[_iz(k, 5, l)] = 0.0 if pad else r2y
        z[_iz(k, 6, l)] = 0.0 if pad else r3x
        z[_iz(k, 7, l)] = 0.0 if pad else r3y
        z[_iz(k, Z_G, l)] = d * idet
        z[_iz(k, Z_G + 1, l)] = -b * idet
        z[_iz(k, Z_G + 2, l)] = a * idet
        z[_iz(k, Z_C, l)] = -ih
        z[_iz(k, Z_H, l)] = h
        z[_iz(k, Z_TB, l)] = tbx
        z[_iz(k, Z_TB + 1, l)] = tby
        acc[_il(ACC_BAD, l)] += bad
        z[_iz(k, Z_GAM, l)] = gam


@njit
def _lane_forward(pk, z, lp, acc, m, nl):
    """The forward elimination of ``_solve_curve`` for ``nl`` lanes of up to ``m`` markers;
    ``acc[ACC_BAD]`` counts each lane's rows with a turning angle in the arctan2 branch
    (``cs <= -0.9``, all rows, padding included)."""
    # row -1: zero but for the closing segment's length, -1/length and unit vector
    for q in range(NZ * NL):
        z[q] = 0.0
    for l in range(nl):
        acc[_il(ACC_BAD, l)] = 0.0
        ex = pk[_ip(1, PK_XS, l)] - pk[_ip(0, PK_XS, l)]
        ey = pk[_ip(1, PK_XS + 1, l)] - pk[_ip(0, PK_XS + 1, l)]
        h0 = _norm(ex, ey)
        ih0 = 1.0 / h0
        z[_iz(-1, Z_H, l)] = h0
        z[_iz(-1, Z_C, l)] = -ih0
        z[_iz(-1, Z_TB, l)] = ex * ih0
        z[_iz(-1, Z_TB + 1, l)] = ey * ih0
    for k in range(m):
        _lane_row(pk, z, lp, acc, k, nl)


@njit
def _lane_pack(X, Xp, offsets, has_prev, lanes, lm, m, nl, pk):
    """Pack the curves ``lanes[:nl]`` (``lm`` markers each) into the rows 0 to m + 2 of ``pk``:
    row r = marker (r - 1) mod m_l; Xp = X where the curve has no previous step."""
    for l in range(nl):
        o0 = offsets[lanes[l]]
        ml = lm[l]
        be = has_prev[lanes[l]] == 0
        j = ml - 1
        for r in range(m + 3):
            i = o0 + j
            x = X[i, 0]
            y = X[i, 1]
            pk[_ip(r, PK_X, l)] = x
            pk[_ip(r, PK_X + 1, l)] = y
            pk[_ip(r, PK_XP, l)] = x if be else Xp[i, 0]
            pk[_ip(r, PK_XP + 1, l)] = y if be else Xp[i, 1]
            j = j + 1 if j < ml - 1 else 0


@njit(inline="always")
def _extrap_row(pk, lp, r, l):
    """X* = X + om ((X - Xp) . nu) nu (``_extrap``) for packed row ``r``, lane ``l``."""
    om = lp[_il(LP_OM, l)]
    nx = pk[_ip(r + 1, PK_X + 1, l)] - pk[_ip(r - 1, PK_X + 1, l)]
    ny = pk[_ip(r - 1, PK_X, l)] - pk[_ip(r + 1, PK_X, l)]
    nn = nx * nx + ny * ny
    xi = pk[_ip(r, PK_X, l)]
    yi = pk[_ip(r, PK_X + 1, l)]
    pr = om * (nx * (xi - pk[_ip(r, PK_XP, l)]) + ny * (yi - pk[_ip(r, PK_XP + 1, l)])) / nn
    pk[_ip(r, PK_XS, l)] = xi + pr * nx if om != 0.0 else xi
    pk[_ip(r, PK_XS + 1, l)] = yi + pr * ny if om != 0.0 else yi


@njit
def _lane_extrap(pk, lp, m, nl):
    """X* (``_extrap_row``) for the packed rows 1 to m + 1."""
    for r in range(1, m + 2):
        for l in range(nl):
            _extrap_row(pk, lp, r, l)


@njit
def _lane_len_area(pk, lp, acc, m, nl):
    """Each lane's sums of ``_curve_len_area`` (the same terms in the same order) into
    ``acc[ACC_LEN:ACC_LEN+3]``."""
    for l in range(nl):
        acc[_il(ACC_LEN, l)] = 0.0
        acc[_il(ACC_LEN + 1, l)] = 0.0
        acc[_il(ACC_LEN + 2, l)] = 0.0
    for r in range(1, m + 1):
        rf = float(r)
        for l in range(nl):
            x0 = pk[_ip(r, PK_X, l)]
            y0 = pk[_ip(r, PK_X + 1, l)]
            x1 = pk[_ip(r + 1, PK_X, l)]
            y1 = pk[_ip(r + 1, PK_X + 1, l)]
            ex = x1 - x0
            ey = y1 - y0
            ln = np.sqrt(ex * ex + ey * ey)  # (** 2 would compile to a loop)
            ar = 0.5 * (x0 * y1 - x1 * y0)
            ex = pk[_ip(r + 1, PK_XP, l)] - pk[_ip(r, PK_XP, l)]
            ey = pk[_ip(r + 1, PK_XP + 1, l)] - pk[_ip(r, PK_XP + 1, l)]
            lnp = np.sqrt(ex * ex + ey * ey)
            real = rf <= lp[_il(LP_LAST, l)] + 1.0
            acc[_il(ACC_LEN, l)] += ln if real else 0.0
            acc[_il(ACC_LEN + 1, l)] += lnp if real else 0.0
            acc[_il(ACC_LEN + 2, l)] += ar if real else 0.0


@njit
def _lane_back(z, m, nl):
    """Back substitution of ``_solve_curve`` for every lane (in the scratch)."""
    e = m - 1
    for l in range(nl):
        g0 = z[_iz(e, Z_G, l)]
        g1 = z[_iz(e, Z_G + 1, l)]
        g2 = z[_iz(e, Z_G + 2, l)]
        for q in range(4):
            rx = z[_iz(e, 2 * q, l)]
            ry = z[_iz(e, 2 * q + 1, l)]
            z[_iz(e, 2 * q, l)] = g0 * rx + g1 * ry
            z[_iz(e, 2 * q + 1, l)] = g1 * rx + g2 * ry
    for k in range(m - 2, -1, -1):
        for l in range(nl):
            g0 = z[_iz(k, Z_G, l)]
            g1 = z[_iz(k, Z_G + 1, l)]
            g2 = z[_iz(k, Z_G + 2, l)]
            c = z[_iz(k, Z_C, l)]
            for q in range(4):
                rx = z[_iz(k, 2 * q, l)] - c * z[_iz(k + 1, 2 * q, l)]
                ry = z[_iz(k, 2 * q + 1, l)] - c * z[_iz(k + 1, 2 * q + 1, l)]
                z[_iz(k, 2 * q, l)] = g0 * rx + g1 * ry
                z[_iz(k, 2 * q + 1, l)] = g1 * rx + g2 * ry


@njit
def _lane_correct(pk, z, lp, acc, lm, m, nl):
    """Woodbury correction of every lane (``_solve_curve``'s last loop; lane ``l`` has
    ``lm[l]`` markers): the corrected base and ``f``-coefficient displacements into the
    ``PK_V`` fields of ``pk`` (every row, the cyclic ones too) and the area sums into ``acc``."""
    for l in range(nl):
        e = lm[l] - 1
        s = z[_iz(e, Z_C, l)] / z[_iz(0, Z_GAM, l)]
        h00 = 1.0 + z[_iz(0, 4, l)] + s * z[_iz(e, 4, l)]
        h10 = z[_iz(0, 5, l)] + s * z[_iz(e, 5, l)]
        h01 = z[_iz(0, 6, l)] + s * z[_iz(e, 6, l)]
        h11 = 1.0 + z[_iz(0, 7, l)] + s * z[_iz(e, 7, l)]
        idet = 1.0 / (h00 * h11 - h01 * h10)
        v0x = z[_iz(0, 0, l)] + s * z[_iz(e, 0, l)]
        v0y = z[_iz(0, 1, l)] + s * z[_iz(e, 1, l)]
        acc[_il(0, l)] = (h11 * v0x - h01 * v0y) * idet
        acc[_il(1, l)] = (-h10 * v0x + h00 * v0y) * idet
        v1x = z[_iz(0, 2, l)] + s * z[_iz(e, 2, l)]
        v1y = z[_iz(0, 3, l)] + s * z[_iz(e, 3, l)]
        acc[_il(2, l)] = (h11 * v1x - h01 * v1y) * idet
        acc[_il(3, l)] = (-h10 * v1x + h00 * v1y) * idet
    for k in range(m):
        kf = float(k)
        for l in range(nl):
            w0x = acc[_il(0, l)]
            w0y = acc[_il(1, l)]
            w1x = acc[_il(2, l)]
            w1y = acc[_il(3, l)]
            r2x = z[_iz(k, 4, l)]
            r2y = z[_iz(k, 5, l)]
            r3x = z[_iz(k, 6, l)]
            r3y = z[_iz(k, 7, l)]
            d0x = z[_iz(k, 0, l)] - (r2x * w0x + r3x * w0y)
            d0y = z[_iz(k, 1, l)] - (r2y * w0x + r3y * w0y)
            vx = z[_iz(k, 2, l)] - (r2x * w1x + r3x * w1y)
            vy = z[_iz(k, 3, l)] - (r2y * w1x + r3y * w1y)
            pk[_ip(k + 1, PK_V, l)] = d0x
            pk[_ip(k + 1, PK_V + 1, l)] = d0y
            pk[_ip(k + 1, PK_V + 2, l)] = vx
            pk[_ip(k + 1, PK_V + 3, l)] = vy
            ux = pk[_ip(k + 1, PK_X, l)] + d0x
            uy = pk[_ip(k + 1, PK_X + 1, l)] + d0y
            real = kf <= lp[_il(LP_LAST, l)]
            if k > 0:
                pux = acc[_il(11, l)]
                puy = acc[_il(12, l)]
                pvx = acc[_il(13, l)]
                pvy = acc[_il(14, l)]
                t0 = pux * uy - puy * ux
                t1 = pux * vy - puy * vx + pvx * uy - pvy * ux
                t2 = pvx * vy - pvy * vx
                acc[_il(4, l)] += t0 if real else 0.0
                acc[_il(5, l)] += t1 if real else 0.0
                acc[_il(6, l)] += t2 if real else 0.0
            else:
                acc[_il(4, l)] = 0.0
                acc[_il(5, l)] = 0.0
                acc[_il(6, l)] = 0.0
                acc[_il(7, l)] = ux
                acc[_il(8, l)] = uy
                acc[_il(9, l)] = vx
                acc[_il(10, l)] = vy
            acc[_il(11, l)] = ux if real else acc[_il(11, l)]
            acc[_il(12, l)] = uy if real else acc[_il(12, l)]
            acc[_il(13, l)] = vx if real else acc[_il(13, l)]
            acc[_il(14, l)] = vy if real else acc[_il(14, l)]
    for l in range(nl):
        pux = acc[_il(11, l)]
        puy = acc[_il(12, l)]
        pvx = acc[_il(13, l)]
        pvy = acc[_il(14, l)]
        ux0 = acc[_il(7, l)]
        uy0 = acc[_il(8, l)]
        vx0 = acc[_il(9, l)]
        vy0 = acc[_il(10, l)]
        acc[_il(4, l)] += pux * uy0 - puy * ux0
        acc[_il(5, l)] += pux * vy0 - puy * vx0 + pvx * uy0 - pvy * ux0
        acc[_il(6, l)] += pvx * vy0 - pvy * vx0
        # the displacements of the cyclic rows: row 0 is marker m_l - 1, rows m_l + 1 to
        # m + 2 repeat the markers from 0 on (as the packed X)
        ml = lm[l]
        for q in range(4):
            pk[_ip(0, PK_V + q, l)] = pk[_ip(ml, PK_V + q, l)]
        for r in range(ml + 1, m + 3):
            for q in range(4):
                pk[_ip(r, PK_V + q, l)] = pk[_ip(r - ml, PK_V + q, l)]


@njit
def _solve_lanes(
    X,
    Xp,
    offsets,
    has_prev,
    lanes,
    nl,
    m,
    lom,
    laa,
    lbb,
    dt,
    turn,
    alpha,
    Xs,
    V,
    scr,
    pk,
    z,
    lp,
    acc,
    cw,
    lens,
    unpack,
    pa,
):
    """Solve the BGN systems of the ``nl`` (<= NL) closed curves ``lanes[:nl]`` (of at most
    ``m`` markers each) at once, with per-curve ``om``, ``aa``, ``bb`` (``lom``, ``laa``,
    ``lbb`` (>= nl,)); writes the area coefficients ``cw[c, CW_A0:CW_A2+1]`` and X* and the
    corrected displacements (the quantities ``_solve_curve`` computes, equal up to rounding)
    into the packed ``pk`` (fields ``PK_XS``, ``PK_V``) and the displacements into ``pa``
    (>= (m + 3) NPA NL,), where ``_lane_post`` reads them after the closure; with ``unpack``
    also into ``Xs``, ``V``; with ``lens`` ``cw[c, CW_LEN:CW_LAREA+1]``, ``_curve_len_area``'s
    (bit for bit). Flat scratch: ``pk`` (>= (m + 3) NPK NL,), ``z`` (>= (m + 1) NZ NL,), ``lp`` (NLP NL,),
    ``acc`` (NACC NL,).

    Returns True when the batch was solved in lanes; False when it was solved per curve
    (``_solve_curve``: a turning angle in its arctan2 branch, or no turning-angle curvature),
    which writes ``Xs`` and ``V`` (always) and leaves ``pk`` undefined."""
    lm = np.empty(nl, np.int64)
    for l in range(nl):
        lm[l] = offsets[lanes[l] + 1] - offsets[lanes[l]]
        lp[_il(LP_DTP, l)] = dt / laa[l]
        lp[_il(LP_BA, l)] = lbb[l] / laa[l]
        lp[_il(LP_OM, l)] = lom[l]
        lp[_il(LP_LAST, l)] = lm[l] - 1.0
    _lane_pack(X, Xp, offsets, has_prev, lanes, lm, m, nl, pk)
    _lane_extrap(pk, lp, m, nl)
    if lens:
        _lane_len_area(pk, lp, acc, m, nl)
        for l in range(nl):
            c = lanes[l]
            cw[c, CW_LEN] = acc[_il(ACC_LEN, l)]
            cw[c, CW_LENP] = acc[_il(ACC_LEN + 1, l)]
            cw[c, CW_LAREA] = acc[_il(ACC_LEN + 2, l)]
    for l in range(nl):  # row 0 is the lane's last marker again
        pk[_ip(0, PK_XS, l)] = pk[_ip(lm[l], PK_XS, l)]
        pk[_ip(0, PK_XS + 1, l)] = pk[_ip(lm[l], PK_XS + 1, l)]
    nbad = 1.0
    if turn:  # (else, and in the arctan2 branch: per curve)
        _lane_forward(pk, z, lp, acc, m, nl)
        nbad = 0.0
        for l in range(nl):
            nbad += acc[_il(ACC_BAD, l)]
    if nbad > 0.0:
        for l in range(nl):
            c = lanes[l]
            cw[c, CW_A0], cw[c, CW_A1], cw[c, CW_A2] = _solve_curve(
                X, Xp, offsets[c], lm[l], 0.0, 0.0, lom[l], laa[l], lbb[l], dt, turn, alpha, Xs,
                V, scr,
            )  # fmt: skip
        return False
    _lane_back(z, m, nl)
    _lane_correct(pk, z, lp, acc, lm, m, nl)
    for l in range(nl):
        c = lanes[l]
        if unpack:
            o0 = offsets[c]
            for k in range(lm[l]):
                i = o0 + k
                Xs[i, 0] = pk[_ip(k + 1, PK_XS, l)]
                Xs[i, 1] = pk[_ip(k + 1, PK_XS + 1, l)]
                for q in range(4):
                    V[i, q] = pk[_ip(k + 1, PK_V + q, l)]
        cw[c, CW_A0] = 0.5 * acc[_il(4, l)]
        cw[c, CW_A1] = 0.5 * acc[_il(5, l)]
        cw[c, CW_A2] = 0.5 * acc[_il(6, l)]
    # the displacements for _lane_post, out of the cache-resident pk (a row of pa is 4
    # contiguous lines)
    for r in range(m + 3):
        for q in range(4):
            for l in range(NL):
                pa[_ia(r, PA_V + q, l)] = pk[_ip(r, PK_V + q, l)]
    return True


#: fields of the per-lane sums ``ps`` (NPS, NL) of ``_lane_post``: those of ``_curve_scan``
#: (squared strain, smallest and largest segment, length, largest squared and squared normal
#: displacement, the reversed-segment flag), the box of the new markers, and the previous
#: segment (vector, length, squared length) and displacement carried along the rows
PS_ST2 = 0
PS_SMIN = 1
PS_SMAX = 2
PS_PER = 3
PS_DMAX2 = 4
PS_DN2 = 5
PS_BAD = 6
PS_BOX = 7
PS_AX = 11
PS_HA = 13
PS_HA2 = 14
PS_DX = 15
NPS = 17


@njit(inline="always")
def _lane_u(pk, pa, r, l, f):
    """The new marker ``U = X + V0 + f V1`` of row ``r``, lane ``l`` (X from ``pk``, V from
    ``pa``; the expression of ``_run_chunk``'s per-curve pass)."""
    ux = pk[_ip(r, PK_X, l)] + pa[_ia(r, PA_V, l)] + f * pa[_ia(r, PA_V + 2, l)]
    uy = pk[_ip(r, PK_X + 1, l)] + pa[_ia(r, PA_V + 1, l)] + f * pa[_ia(r, PA_V + 3, l)]
    return ux, uy


@njit
def _lane_post(pk, pa, lp, ps, m, nl, f):
    """``_curve_scan(U, X, Xs, ..., full=True)`` and the box of the new markers
    ``U = X + V0 + f V1`` for every lane of a batch solved by ``_solve_lanes``, from the
    packed X and X* in ``pk`` (``_lane_pack``, ``_lane_extrap``) and V in ``pa``, vectorised
    over the lanes: the same terms in the same order, so the same values bit for bit (the
    maxima and minima are order independent, the length is summed row by row). Results per
    lane in ``ps`` (NPS NL,) (``PS_*``; the strain squared); U of rows 1 to m into the
    ``PK_V`` fields of ``pk`` (for the commit)."""
    for l in range(nl):
        u0x, u0y = _lane_u(pk, pa, 0, l, f)
        u1x, u1y = _lane_u(pk, pa, 1, l, f)
        ax = u1x - u0x
        ay = u1y - u0y
        ha2 = ax * ax + ay * ay
        ps[_il(PS_AX, l)] = ax
        ps[_il(PS_AX + 1, l)] = ay
        ps[_il(PS_HA, l)] = np.sqrt(ha2)
        ps[_il(PS_HA2, l)] = ha2
        ps[_il(PS_DX, l)] = u1x - pk[_ip(1, PK_X, l)]
        ps[_il(PS_DX + 1, l)] = u1y - pk[_ip(1, PK_X + 1, l)]
        ps[_il(PS_ST2, l)] = 0.0
        ps[_il(PS_SMIN, l)] = np.inf
        ps[_il(PS_SMAX, l)] = 0.0
        ps[_il(PS_PER, l)] = 0.0
        ps[_il(PS_DMAX2, l)] = 0.0
        ps[_il(PS_DN2, l)] = 0.0
        ps[_il(PS_BAD, l)] = 0.0
        ps[_il(PS_BOX, l)] = np.inf
        ps[_il(PS_BOX + 1, l)] = np.inf
        ps[_il(PS_BOX + 2, l)] = -np.inf
        ps[_il(PS_BOX + 3, l)] = -np.inf
    for k in range(m):
        r = k + 1
        kf = float(k)
        for l in range(nl):
            real = kf <= lp[_il(LP_LAST, l)]
            uxr, uyr = _lane_u(pk, pa, r, l, f)
            uxq, uyq = _lane_u(pk, pa, r + 1, l, f)
            xq = pk[_ip(r + 1, PK_X, l)]
            yq = pk[_ip(r + 1, PK_X + 1, l)]
            ax = ps[_il(PS_AX, l)]
            ay = ps[_il(PS_AX + 1, l)]
            ha = ps[_il(PS_HA, l)]
            ha2 = ps[_il(PS_HA2, l)]
            dx = ps[_il(PS_DX, l)]
            dy = ps[_il(PS_DX + 1, l)]
            bx = uxq - uxr
            by = uyq - uyr
            hb2 = bx * bx + by * by
            hb = np.sqrt(hb2)
            dx1 = uxq - xq
            dy1 = uyq - yq
            sx = dx1 - dx
            sy = dy1 - dy
            t1 = (sx * sx + sy * sy) / hb2
            cr = ax * by - ay * bx
            ell = 0.5 * (ha + hb)
            dd = dx * dx + dy * dy
            t2 = dd * (cr * cr) / (ha2 * hb2 * ell * ell)
            ox = pk[_ip(r + 1, PK_XS, l)] - pk[_ip(r, PK_XS, l)]
            oy = pk[_ip(r + 1, PK_XS + 1, l)] - pk[_ip(r, PK_XS + 1, l)]
            rev = not (bx * ox + by * oy > 0.0)
            cx = xq - pk[_ip(r - 1, PK_X, l)]
            cy = yq - pk[_ip(r - 1, PK_X + 1, l)]
            cn = dx * cy - dy * cx
            t3 = cn * cn / (cx * cx + cy * cy)
            st2 = ps[_il(PS_ST2, l)]
            st2 = t1 if (real and t1 > st2) else st2
            ps[_il(PS_ST2, l)] = t2 if (real and t2 > st2) else st2
            v = ps[_il(PS_SMIN, l)]
            ps[_il(PS_SMIN, l)] = hb if (real and hb < v) else v
            v = ps[_il(PS_SMAX, l)]
            ps[_il(PS_SMAX, l)] = hb if (real and hb > v) else v
            ps[_il(PS_PER, l)] += hb if real else 0.0
            v = ps[_il(PS_DMAX2, l)]
            ps[_il(PS_DMAX2, l)] = dd if (real and dd > v) else v
            v = ps[_il(PS_DN2, l)]
            ps[_il(PS_DN2, l)] = t3 if (real and t3 > v) else v
            v = ps[_il(PS_BAD, l)]
            ps[_il(PS_BAD, l)] = 1.0 if (real and rev) else v
            v = ps[_il(PS_BOX, l)]
            ps[_il(PS_BOX, l)] = uxr if (real and uxr < v) else v
            v = ps[_il(PS_BOX + 1, l)]
            ps[_il(PS_BOX + 1, l)] = uyr if (real and uyr < v) else v
            v = ps[_il(PS_BOX + 2, l)]
            ps[_il(PS_BOX + 2, l)] = uxr if (real and uxr > v) else v
            v = ps[_il(PS_BOX + 3, l)]
            ps[_il(PS_BOX + 3, l)] = uyr if (real and uyr > v) else v
            pk[_ip(r, PK_V, l)] = uxr  # (for the commit)
            pk[_ip(r, PK_V + 1, l)] = uyr
            ps[_il(PS_AX, l)] = bx
            ps[_il(PS_AX + 1, l)] = by
            ps[_il(PS_HA, l)] = hb
            ps[_il(PS_HA2, l)] = hb2
            ps[_il(PS_DX, l)] = dx1
            ps[_il(PS_DX + 1, l)] = dy1


@njit(inline="always")
def _lane_able(offsets, shift, c):
    """Whether curve ``c`` is solved in a lane batch (``_lane_plan``)."""
    m = offsets[c + 1] - offsets[c]
    return shift[c, 0] == 0.0 and shift[c, 1] == 0.0 and m >= LANE_M_MIN and m <= LANE_M_MAX


@njit
def _lane_plan(offsets, shift, lanes, bounds, bm):
    """Batches for ``_solve_lanes``: the closed curves of ``LANE_M_MIN`` to ``LANE_M_MAX``
    markers in ascending marker count (counting sort; ascending curve index within a count)
    in ``lanes`` (n,); batch ``b`` is ``lanes[bounds[b]:bounds[b + 1]]``, at most NL curves
    whose largest marker count ``bm[b]`` is at most ``LANE_PAD`` times the smallest plus 2.
    Returns ``(nb, mmax)``: the number of batches and the largest ``bm`` (0 if none)."""
    n = offsets.size - 1
    cnt = np.zeros(LANE_M_MAX + 2, np.int64)
    for c in range(n):
        if _lane_able(offsets, shift, c):
            cnt[offsets[c + 1] - offsets[c] + 1] += 1
    for mm in range(LANE_M_MAX + 1):
        cnt[mm + 1] += cnt[mm]
    nlane = cnt[LANE_M_MAX + 1]
    for c in range(n):  # cnt[m]: the next slot of marker count m
        if _lane_able(offsets, shift, c):
            m = offsets[c + 1] - offsets[c]
            lanes[cnt[m]] = c
            cnt[m] += 1
    nb = 0
    mmax = 0
    s = 0
    while s < nlane:
        c0 = lanes[s]
        m0 = offsets[c0 + 1] - offsets[c0]
        e = s + 1
        mb = m0
        while e < nlane and e - s < NL:
            me = offsets[lanes[e] + 1] - offsets[lanes[e]]
            if me > LANE_PAD * m0 + 2.0:
                break
            mb = me
            e += 1
        bounds[nb] = s
        bm[nb] = mb
        mmax = max(mmax, mb)
        nb += 1
        s = e
    bounds[nb] = nlane
    return nb, mmax


@njit
def _curve_flags(
    cw, c, f, st_, smin, smax, per, bx0, by0, bx1, by1, m, closed, h_lo, h_hi, n_min, r_max,
    area_min, area_round, roundness,
):  # fmt: skip
    """Per-curve values of a trial step into ``cw[c]``: strain and segment ratio (the BDF2
    switch), the remesh / small-loop flag, the area (the closure's quadratic in ``f``), the
    length and the box of the new markers."""
    cw[c, CW_DISP] = st_
    cw[c, CW_RATIO] = smax / smin
    cw[c, CW_FLAG] = 0.0
    if smax > h_hi or (smin < h_lo and m > n_min) or smax > r_max * smin:
        cw[c, CW_FLAG] = F_REMESH
    ar = cw[c, CW_A0] + cw[c, CW_A1] * f + cw[c, CW_A2] * f * f
    cw[c, CW_AREA] = ar
    cw[c, CW_PER] = per
    cw[c, CW_BOX] = bx0
    cw[c, CW_BOX + 1] = by0
    cw[c, CW_BOX + 2] = bx1
    cw[c, CW_BOX + 3] = by1
    if closed:
        ar = abs(ar)
        if ar < area_min:
            cw[c, CW_FLAG] = F_SMALL_LOOP
        elif ar < area_round and 4.0 * np.pi * ar >= roundness * per * per:
            cw[c, CW_FLAG] = F_SMALL_LOOP


@njit
def _plan_chunk(offsets, shift, lanes, bounds, bm, pbase):
    """``_lane_plan`` and each batch's start ``pbase`` (nb + 1,) in the rows ``_run_chunk``
    keeps for ``_lane_post`` (``(bm[b] + 3) NPA NL`` values each). Returns
    ``(nb, largest bm)``."""
    nb, mmax = _lane_plan(offsets, shift, lanes, bounds, bm)
    pbase[0] = 0
    for b in range(nb):
        pbase[b + 1] = pbase[b] + (bm[b] + 3) * NPA * NL
    return nb, mmax


@njit
def _lane_finish(
    X, Xp, W, offsets, has_prev, lanes, m, pk, pa, lp, ps, lm, cw, cinc, f, check_far, local, red,
    h_lo, h_hi, n_min, r_max, area_min, area_round, roundness,
):  # fmt: skip
    """``_run_chunk``'s pass after the closure for one batch solved in lanes (``lanes`` (nl,),
    at most ``m`` markers, ``pa`` its rows of displacements): X and X* packed again (the same
    values as in the solve), ``_lane_post``, then per curve the optimistic commit (X <- U,
    Xp <- X, the old Xp into W), ``cinc`` and ``cw`` (``_curve_flags``). ``red`` (3,)
    accumulates the reversed-segment flag (1.0), the largest squared displacement (NaN
    propagates) and the largest squared normal displacement (0 unless ``check_far``).
    Scratch: ``pk``, ``lp``, ``ps``, ``lm`` (NL,)."""
    nl = lanes.shape[0]
    for q in range(nl):
        c = lanes[q]
        lm[q] = offsets[c + 1] - offsets[c]
        lp[_il(LP_OM, q)] = cw[c, CW_OM]
        lp[_il(LP_LAST, q)] = lm[q] - 1.0
    _lane_pack(X, Xp, offsets, has_prev, lanes, lm, m, nl, pk)
    _lane_extrap(pk, lp, m, nl)
    _lane_post(pk, pa, lp, ps, m, nl, f)
    for q in range(nl):
        c = lanes[q]
        o0 = offsets[c]
        mc = lm[q]
        if ps[_il(PS_BAD, q)] != 0.0:
            red[0] = 1.0
        dmc = ps[_il(PS_DMAX2, q)]
        if not (dmc <= red[1]):  # (NaN propagates)
            red[1] = dmc
        dnc2 = ps[_il(PS_DN2, q)] if check_far else 0.0
        if dnc2 > red[2]:
            red[2] = dnc2
        if local:
            cinc[c] = np.sqrt(dnc2)
        for k in range(mc):
            i = o0 + k
            ux_ = pk[_ip(k + 1, PK_V, q)]
            uy_ = pk[_ip(k + 1, PK_V + 1, q)]
            W[i, 0] = Xp[i, 0]
            W[i, 1] = Xp[i, 1]
            Xp[i, 0] = X[i, 0]
            Xp[i, 1] = X[i, 1]
            X[i, 0] = ux_
            X[i, 1] = uy_
        _curve_flags(
            cw, c, f, np.sqrt(ps[_il(PS_ST2, q)]), ps[_il(PS_SMIN, q)], ps[_il(PS_SMAX, q)],
            ps[_il(PS_PER, q)], ps[_il(PS_BOX, q)], ps[_il(PS_BOX + 1, q)],
            ps[_il(PS_BOX + 2, q)], ps[_il(PS_BOX + 3, q)], mc, True, h_lo, h_hi, n_min, r_max,
            area_min, area_round, roundness,
        )  # fmt: skip


@njit
def _uncommit(X, Xp, W, M):
    """Undo the optimistic commit of a rejected step: X <- Xp, Xp <- W."""
    for i in range(M):
        X[i, 0] = Xp[i, 0]
        X[i, 1] = Xp[i, 1]
        Xp[i, 0] = W[i, 0]
        Xp[i, 1] = W[i, 1]


@njit
def _run_chunk(
    X,
    Xp,
    offsets,
    shift,
    has_prev,
    S,
    Sp,
    csign,
    chas_prev,
    cfg,
    out,
    cvan,
    strain,
    clim,
    cused,
    cinc,
    carea,
    cper,
    cbox,
    W,
    V,
    Xs,
    scr,
    cw,
    pka,
    lanes,
    bounds,
    bm,
    pbase,
    plan,
):
    """Advance the front and the signed circles by up to ``cfg[C_NSTEPS]`` steps of ``cfg[C_DT]``.

    Arrays are updated in place: ``X`` (M, 2) current markers, ``Xp`` (M, 2) markers one step
    earlier (valid where ``has_prev[c]``), ``S``/``Sp`` (k,) squared circle radii now / one step
    earlier, ``csign`` (k,) +1 cluster / -1 hole, ``chas_prev`` (k,). ``shift`` (n, 2) is
    ``L * winding``. ``out`` (N_OUT,) receives steps done, stop flag, the last ``f = mu (n_g -
    ng_eq)``, the displacement used, the curve that raised the flag and the last step size.
    ``cvan`` (k,) (circle scheme 1): -1 for a living circle; a circle that vanishes gets
    ``S = 0`` and ``cvan`` = its vanishing time since the chunk's start, and is skipped after.
    ``strain`` (2, n): the per-curve step strain and segment ratio of (X, Xp) that switch
    BDF2 on or off, read when ``cfg[C_STRAIN_IN]`` is 1 (else computed) and written on
    return, valid for the returned X, Xp when ``out[O_STRAIN_OK]`` is 1; shape (2, 0)
    disables both.
    ``clim``, ``cused``, ``cinc`` (n,) or (0,): per-curve displacement limits (local contact
    checks; size 0 switches them off). A step is not committed when it would make some curve's
    normal displacement of this chunk, ``cused[c]`` (accumulated here from the caller's value),
    exceed ``clim[c]``; ``cinc[c]`` receives each curve's largest normal marker displacement
    of the last step tried (committed or not); the chunk stops (``F_BUDGET``) when one more
    step like the last would exceed some limit.
    ``carea``, ``cper`` (n,), ``cbox`` (n, 4): per-curve raw signed area (the closure's
    quadratic ``ca0 + ca1 f + ca2 f^2``), length and box (xmin, ymin, xmax, ymax) of the
    unwrapped markers of the last committed step (``out[O_SUMMARY]`` = 1); left as they were
    when no step is committed.
    Workspaces (contents ignored, reused across calls by ``StepperState``): ``W``, ``Xs``
    (>= M, 2) the trial markers and X*, ``V`` (>= M, 4) the corrected displacements,
    ``scr`` (>= max curve size, NSCR) the per-curve elimination scratch, ``cw`` (>= n, NCW)
    per-curve values.
    Lane batches of the solve (``_plan_chunk`` of ``offsets``, ``shift``): ``lanes`` (n,),
    ``bounds`` (n + 1,), ``bm`` (n,) as ``_lane_plan``, ``pbase`` (n + 1,) each batch's start
    in ``pka`` (>= ``pbase[nb]``,), the rows of every batch that ``_lane_post`` reads after the
    closure (``_solve_lanes``' ``pa``), ``plan`` = (nb, largest ``bm``).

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
    step_max = cfg[C_STEP_MAX]
    area_round = cfg[C_AREA_ROUND]
    roundness = cfg[C_ROUND]
    check_far = np.isfinite(step_max)
    local = check_far and clim.shape[0] == n and n > 0
    scheme = int(cfg[C_CSCHEME])
    lens = scheme == 1 and k_circ > 0  # the lane solve sums the curves' lengths and areas
    Snew = np.empty(k_circ)
    tvv = np.empty(k_circ)

    U = W
    # lane batches of the solve (``_plan_chunk``) and their scratch
    nb = 0
    lmax = 0
    if turn:  # (the lane solve has the turning-angle curvature only)
        nb = plan[0]
        lmax = plan[1]
    bok = np.zeros(nb, np.bool_)  # batch solved in lanes (else per curve)
    ps = np.empty(NPS * NL)
    pk = np.empty((lmax + 3) * NPK * NL)
    zl = np.empty((lmax + 1) * NZ * NL)
    lmb = np.empty(NL, np.int64)
    red = np.empty(3)
    lp = np.empty(NLP * NL)
    acc = np.empty(NACC * NL)
    lom = np.empty(NL)
    laa = np.empty(NL)
    lbb = np.empty(NL)
    cs0 = np.empty(k_circ)
    cs1 = np.empty(k_circ)
    # per-curve step strain and segment ratio of (X, Xp) (the BDF2 switch): from ``strain``
    # (2, n) when the caller passes the values the previous chunk ended with, else computed
    use_in = cfg[C_STRAIN_IN] != 0.0 and strain.shape[1] == n
    for c in range(n):
        if use_in:
            cw[c, CW_DISP] = strain[0, c]
            cw[c, CW_RATIO] = strain[1, c]
        else:
            cw[c, CW_DISP], cw[c, CW_RATIO] = _step_strain(
                X, Xp, offsets[c], offsets[c + 1] - offsets[c], shift[c, 0], shift[c, 1]
            )
    strain_ok = True  # the strain columns of cw are those of the current X, Xp

    out[O_STEPS] = 0.0
    out[O_FLAG] = F_DONE
    out[O_F] = np.nan
    out[O_DISP] = 0.0
    out[O_CURVE] = -1.0
    out[O_DT_PREV] = dt_prev
    out[O_DISP_DONE] = 0.0
    out[O_NEAR] = 0.0
    out[O_RATE] = 0.0
    out[O_SUMMARY] = 0.0
    disp_used = 0.0
    for step in range(n_steps):
        if scheme == 1 and n == 0:
            # circles alone: exact closure at every RK4 stage, vanishing in the r-form
            f = _circles_coupled(S, csign, cvan, dt, step * dt, target, lin, 0.0, 0.0, 0.0, 0.0)
            if not np.isfinite(f):
                out[O_FLAG] = F_UNSTABLE
                break
            dt_prev = dt
            out[O_STEPS] = step + 1.0
            out[O_F] = f
            out[O_DT_PREV] = dt_prev
            out[O_SUMMARY] = 1.0
            continue
        omega = dt / dt_prev if dt_prev > 0.0 else 0.0
        use2 = bdf2 and omega > 0.0 and omega <= 2.0
        a_c = 1.0
        b_c = 0.0
        if use2:
            a_c = (1.0 + 2.0 * omega) / (1.0 + omega)
            b_c = omega * omega / (1.0 + omega)
        # ------------------------------------------------------------ per-curve solves
        # BDF2 on a curve only while the last step changed its geometry little (segment
        # strain and displacement / radius of curvature below x_safe) and its markers are
        # nearly equidistributed (max/min segment <= q_safe)
        for b in range(nb):
            s_ = bounds[b]
            nl = bounds[b + 1] - s_
            for q in range(nl):
                c = lanes[s_ + q]
                if (
                    use2
                    and has_prev[c] != 0
                    and omega * cw[c, CW_DISP] <= x_safe
                    and cw[c, CW_RATIO] <= q_safe
                ):
                    lom[q] = omega
                    laa[q] = a_c
                    lbb[q] = b_c
                else:
                    lom[q] = 0.0
                    laa[q] = 1.0
                    lbb[q] = 0.0
            ok = _solve_lanes(
                X, Xp, offsets, has_prev, lanes[s_ : s_ + nl], nl, bm[b], lom, laa, lbb, dt,
                turn, alpha, Xs, V, scr, pk, zl, lp, acc, cw, lens, False, pka[pbase[b] :],
            )  # fmt: skip
            bok[b] = ok
            for q in range(nl):
                cw[lanes[s_ + q], CW_LANE] = 1.0 if ok else 0.0
                cw[lanes[s_ + q], CW_OM] = lom[q]
        for c in range(n):
            if nb > 0 and _lane_able(offsets, shift, c):
                continue
            cw[c, CW_LANE] = 0.0
            o0 = offsets[c]
            m = offsets[c + 1] - o0
            wx = shift[c, 0]
            wy = shift[c, 1]
            second = (
                use2
                and has_prev[c] != 0
                and omega * cw[c, CW_DISP] <= x_safe
                and cw[c, CW_RATIO] <= q_safe
            )
            if second:
                aa = a_c
                bb = b_c
                om = omega
            else:
                aa = 1.0
                bb = 0.0
                om = 0.0
            cw[c, CW_A0], cw[c, CW_A1], cw[c, CW_A2] = _solve_curve(
                X, Xp, o0, m, wx, wy, om, aa, bb, dt, turn, alpha, Xs, V, scr
            )

        # ------------------------------------------------------------ signed circles
        q0 = -target
        q1 = lin
        q2 = 0.0
        for c in range(n):
            q0 += cw[c, CW_A0]
            q1 += cw[c, CW_A1]
            q2 += cw[c, CW_A2]
        q0p = q0
        q1p = q1
        n_alive = 0
        for j in range(k_circ):
            if scheme == 1 and cvan[j] >= 0.0:
                cs0[j] = 0.0
                cs1[j] = 0.0
                continue
            n_alive += 1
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
        if scheme == 1 and n_alive > 0:
            # the circles on their own over the step (closure's instantaneous g, polygons by
            # their length and turning), then the exact closure for the polygons' f
            for j in range(k_circ):
                Snew[j] = S[j]
                tvv[j] = cvan[j]
            # the curves' length now and a step earlier, turning and area (the lane-solved
            # curves' from their batch, as ``_polygon_len_turn_area`` sums them)
            P0 = 0.0
            Pm = 0.0
            Kp = 0.0
            Ap0 = 0.0
            for c in range(n):
                wx = shift[c, 0]
                wy = shift[c, 1]
                if nb > 0 and _lane_able(offsets, shift, c):
                    pc = cw[c, CW_LEN]
                    pmc = cw[c, CW_LENP]
                    ac = cw[c, CW_LAREA]
                else:
                    pc, pmc, ac = _curve_len_area(
                        X, Xp, offsets[c], offsets[c + 1], wx, wy, has_prev[c]
                    )
                P0 += pc
                Pm += pmc
                Ap0 += ac
                if wx == 0.0 and wy == 0.0:
                    Kp += 2.0 * np.pi if ac > 0.0 else -2.0 * np.pi
            P1 = (P0 - Pm) / dt_prev if dt_prev > 0.0 else 0.0
            _circles_coupled(Snew, csign, tvv, dt, step * dt, target, lin, P0, P1, Kp, Ap0)
            q0 = q0p
            q1 = q1p
            for j in range(k_circ):
                q0 += csign[j] * np.pi * Snew[j]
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
            if scheme == 0 and S[j] + cs0[j] + cs1[j] * f < 0.0:
                neg = True
        if neg and not allow_neg:
            out[O_FLAG] = F_CIRCLE_VANISH
            break
        dmax = 0.0
        dnmax2 = 0.0
        strain_ok = False  # the strain columns of cw now describe the trial step U
        # the curves solved in lanes: scan and box of the new markers from the packed rows (in
        # the order of the solve: the last-first order measured 2-13 % slower on fronts of
        # 2e5-3e5 markers)
        red[0] = 0.0
        red[1] = 0.0
        red[2] = 0.0
        for b in range(nb):
            if bok[b]:
                s_ = bounds[b]
                _lane_finish(
                    X, Xp, W, offsets, has_prev, lanes[s_ : bounds[b + 1]], bm[b], pk,
                    pka[pbase[b] :], lp, ps, lmb, cw, cinc, f, check_far, local, red, h_lo,
                    h_hi, n_min, r_max, area_min, area_round, roundness,
                )  # fmt: skip
        bad = red[0] != 0.0
        dmax = red[1]
        dnmax2 = red[2]
        for c in range(n):
            if cw[c, CW_LANE] != 0.0:
                continue
            o0 = offsets[c]
            o1 = offsets[c + 1]
            m = o1 - o0
            wx = shift[c, 0]
            wy = shift[c, 1]
            bx0 = np.inf
            by0 = np.inf
            bx1 = -np.inf
            by1 = -np.inf
            for i in range(o0, o1):
                ux_ = X[i, 0] + V[i, 0] + f * V[i, 2]
                uy_ = X[i, 1] + V[i, 1] + f * V[i, 3]
                U[i, 0] = ux_
                U[i, 1] = uy_
                bx0 = min(bx0, ux_)
                bx1 = max(bx1, ux_)
                by0 = min(by0, uy_)
                by1 = max(by1, uy_)
            st_, smin, smax, per, dmc, dnc2, badc = _curve_scan(U, X, Xs, o0, m, wx, wy, True)
            if badc:
                bad = True
            if not (dmc <= dmax):  # (NaN propagates)
                dmax = dmc
            if not check_far:
                dnc2 = 0.0
            if dnc2 > dnmax2:
                dnmax2 = dnc2
            if local:
                cinc[c] = np.sqrt(dnc2)
            # commit this curve optimistically while its rows are in cache: X <- U, Xp <- X,
            # the old Xp kept in W (``_uncommit`` restores both if the step is rejected)
            for i in range(o0, o1):
                ux_ = W[i, 0]
                uy_ = W[i, 1]
                W[i, 0] = Xp[i, 0]
                W[i, 1] = Xp[i, 1]
                Xp[i, 0] = X[i, 0]
                Xp[i, 1] = X[i, 1]
                X[i, 0] = ux_
                X[i, 1] = uy_
            _curve_flags(
                cw, c, f, st_, smin, smax, per, bx0, by0, bx1, by1, m, wx == 0.0 and wy == 0.0,
                h_lo, h_hi, n_min, r_max, area_min, area_round, roundness,
            )  # fmt: skip
        dnmax = np.sqrt(dnmax2)
        if bad or not np.isfinite(dmax):
            _uncommit(X, Xp, W, M)
            out[O_FLAG] = F_UNSTABLE
            break
        if dnmax > step_max:
            # one step would move a marker (normally) farther than allowed between two
            # proximity checks
            _uncommit(X, Xp, W, M)
            out[O_FLAG] = F_TOO_FAR
            out[O_DISP] = dnmax
            break
        # with a proximity budget the displacement is counted along the normals (tangential
        # sliding cannot cause contact) and never exceeds the budget: a step that would is
        # not committed (the caller checks, then goes on with a fresh budget)
        inc = dnmax if check_far else np.sqrt(dmax)
        if check_far and disp_used + inc > budget:
            _uncommit(X, Xp, W, M)
            out[O_FLAG] = F_BUDGET
            out[O_NEAR] = 1.0
            break
        if local:
            over = -1
            for c in range(n):
                if cused[c] + cinc[c] > clim[c]:
                    over = c
                    break
            if over >= 0:
                _uncommit(X, Xp, W, M)
                out[O_FLAG] = F_BUDGET
                out[O_NEAR] = 1.0
                out[O_CURVE] = over
                break
        # commit (the markers were committed curve by curve above)
        for c in range(n):
            has_prev[c] = 1
            carea[c] = cw[c, CW_AREA]
            cper[c] = cw[c, CW_PER]
            for q in range(4):
                cbox[c, q] = cw[c, CW_BOX + q]
        out[O_SUMMARY] = 1.0
        strain_ok = True
        for j in range(k_circ):
            if scheme == 1:
                if cvan[j] >= 0.0:
                    continue
                snew = Snew[j]
                cvan[j] = tvv[j]
            else:
                snew = S[j] + cs0[j] + cs1[j] * f
            Sp[j] = S[j]
            S[j] = snew
            chas_prev[j] = 1
        dt_prev = dt
        disp_used += inc
        out[O_STEPS] = step + 1.0
        out[O_F] = f
        out[O_DISP] = disp_used
        out[O_DISP_DONE] = disp_used
        out[O_RATE] = inc / dt
        out[O_DT_PREV] = dt_prev
        near = check_far and disp_used + inc > budget
        if local:
            for c in range(n):
                cused[c] += cinc[c]
                if cused[c] + cinc[c] > clim[c]:
                    near = True
        out[O_NEAR] = 1.0 if near else 0.0
        if neg:
            out[O_FLAG] = F_CIRCLE_VANISH
            break
        # remesh and small-loop flags of the committed state (small loops first)
        flag = F_DONE
        for c in range(n):
            if cw[c, CW_FLAG] == F_SMALL_LOOP:
                flag = F_SMALL_LOOP
                out[O_CURVE] = c
                break
        if flag == F_DONE:
            for c in range(n):
                if cw[c, CW_FLAG] == F_REMESH:
                    flag = F_REMESH
                    out[O_CURVE] = c
                    break
        if flag != F_DONE:
            out[O_FLAG] = flag
            break
        if disp_used >= budget or near:
            out[O_FLAG] = F_BUDGET
            break
    if strain.shape[1] == n:
        for c in range(n):
            strain[0, c] = cw[c, CW_DISP]
            strain[1, c] = cw[c, CW_RATIO]
    out[O_STRAIN_OK] = 1.0 if strain_ok else 0.0


# ---------------------------------------------------------------------------------------------
# High-order circle integration (circle scheme 1, used by Simulation(vanish="ode")).
#
# A signed circle obeys dS/ds = 2 (sg sqrt(S) g - 1), S = r^2, g = mu (n_g - ng_eq). Within a
# step the circles are integrated on their own with the closure's *instantaneous* g (an index-1
# DAE: interpolating g in time from the step levels is unstable once circles dominate the
# closure, the root of the end-level closure then oscillates with ratio ~ -1.7):
#   area:      g = (Kp + 2 pi sum sign) / (P(s) + 2 pi sum r),
#   reservoir: g = (target - Ap - pi sum sign S) / lin,   dAp/ds = g P(s) - Kp,
# where the polygons enter through their total length P(s) (linear through the previous and
# current level) and their total turning Kp = 2 pi (#CCW - #CW closed loops; the turning-angle
# curvature makes the discrete total turning exact). RK4 substeps in S (substep <= CSUB * S /
# |dS/ds|); a circle about to vanish is taken to r = 0 in the r-form dt/dr = r / (sg r g - 1),
# smooth where S(t) is not (S has a (tv - t)^{3/2} term). The polygons' f then solves the exact
# end-level closure with the circles' end areas, so the closure is exact at every step end.
# ---------------------------------------------------------------------------------------------
CSUB = 0.1  # RK4 substep in units of the time scale S / |dS/ds|
NR = 16  # RK4 steps in r for the final approach to a vanishing
S_TINY = 1e-15  # relative: a circle below this fraction of the largest is gone


@njit(inline="always")
def _dS_r(r, sg, g):
    """dS/ds from the radius ``r = sqrt(S)`` (the area closure's g needs r anyway)."""
    return 2.0 * (sg * r * g - 1.0)


@njit
def _dS(S, sg, g):
    r = np.sqrt(S) if S > 0.0 else 0.0
    return _dS_r(r, sg, g)


@njit
def _closure_g(S, csign, act, na, Ap, s, target, lin, P0, P1, Kp):
    """The closure's instantaneous g (see the block comment above) with the living circles
    ``act[:na]``."""
    if lin > 0.0:
        a = 0.0
        for q in range(na):
            j = act[q]
            a += csign[j] * S[j]
        return (target - Ap - np.pi * a) / lin
    num = Kp
    den = P0 + P1 * s
    for q in range(na):
        j = act[q]
        num += 2.0 * np.pi * csign[j]
        den += 2.0 * np.pi * (np.sqrt(S[j]) if S[j] > 0.0 else 0.0)
    return num / den if den > 0.0 else 0.0


@njit
def _coupled_rates(S, csign, act, na, Ap, s, target, lin, P0, P1, Kp, out, rt):
    """Fills ``out[act[:na]]`` with dS/ds; returns (g, dAp/ds). ``rt`` (k,) scratch: under
    the area closure the radii of the sum in g, reused for the rates (one square root per
    circle; the same values as ``_closure_g`` and ``_dS``)."""
    if lin > 0.0:
        g = _closure_g(S, csign, act, na, Ap, s, target, lin, P0, P1, Kp)
        for q in range(na):
            j = act[q]
            out[j] = _dS(S[j], csign[j], g)
        return g, g * (P0 + P1 * s) - Kp
    num = Kp
    den = P0 + P1 * s
    for q in range(na):
        j = act[q]
        r = np.sqrt(S[j]) if S[j] > 0.0 else 0.0
        rt[j] = r
        num += 2.0 * np.pi * csign[j]
        den += 2.0 * np.pi * r
    g = num / den if den > 0.0 else 0.0
    for q in range(na):
        j = act[q]
        out[j] = _dS_r(rt[j], csign[j], g)
    return g, g * (P0 + P1 * s) - Kp


#: the r-form's scalar state: t, Ap, then for the slow circles G = int g, G1 = int G,
#: G2 = int G1, H = int G^2, J = int (t - s0) G (from the start of the final approach) and
#: As = pi sum sign S
NY = 8
#: moments of the slow circles at the start: Ns = sum sign, Rs = sum r, U1 = sum 1/r,
#: W2 = sum sign/r^2, U3 = sum 1/r^3, W4 = sum sign/r^4, U5 = sum 1/r^5, As = pi sum sign S
NMOM = 8


@njit
def _slow_dr(r0, sg, tau, G, G1, G2, H, J):
    """Displacement of a slow circle over ``tau``: r(t) = r0 + sg G - int dt / r expanded to
    third order in the displacement (u = 1 / r0), from the integrals of g carried by
    ``_rform``:
    dr = sg G - u tau + u^2 (sg G1 - u tau^2/2) + u^4 (sg G2 - u tau^3/6)
         - u^3 (H - 2 sg u J + u^2 tau^3/3)."""
    u = 1.0 / r0
    u2 = u * u
    t2 = tau * tau
    return (
        sg * G
        - u * tau
        + u2 * (sg * G1 - 0.5 * u * t2)
        + u2 * u2 * (sg * G2 - u * t2 * tau / 6.0)
        - u2 * u * (H - 2.0 * sg * u * J + u2 * t2 * tau / 3.0)
    )


@njit
def _slow_sum_r(mom, tau, G, G1, G2, H, J):
    """Sum of the slow circles' radii after ``tau``: ``_slow_dr`` summed with the moments."""
    t2 = tau * tau
    return (
        mom[1]
        + mom[0] * G
        - mom[2] * tau
        + mom[3] * G1
        - 0.5 * mom[4] * t2
        + mom[5] * G2
        - 0.5 * mom[6] * t2 * tau
        - mom[4] * H
        + 2.0 * mom[5] * J
    )


@njit
def _rform(S, csign, v, fi, m, mom, Ap0, s0, target, lin, P0, P1, Kp, Sw, kk, Y, ka, y, rt):
    """Final approach of circle ``v`` to r = 0: RK4 in r_v on the time, the polygon area, the
    carried circles ``fi[:m]`` (S each; ``Sw[fi]`` receives their S at r_v = 0) and the slow
    circles (all other living ones) through their moments ``mom`` (NMOM,) at the start: their
    radii follow ``_slow_dr`` (sum: ``_slow_sum_r``; third order in the displacement, relative
    error O((t / tau)^4) for a circle of time scale tau), their area dAs/dt = 2 pi (g Rs - Ns).
    ``rt`` (k,) scratch for the carried circles' radii (area closure).
    ``y`` (NY,) receives the end state (t, Ap, G, G1, G2, H, J, As). Returns the elapsed time,
    -1 when ``v`` is not clearly shrinking on the way."""
    r0 = np.sqrt(S[v])
    hr = -r0 / NR
    for q in range(m):
        j = fi[q]
        Sw[j] = S[j]
    sv = csign[v]
    Ns = mom[0]
    num = Kp + 2.0 * np.pi * (sv + Ns)
    for q in range(m):
        num += 2.0 * np.pi * csign[fi[q]]
    ys = np.empty(NY)
    y[0] = s0
    y[1] = Ap0
    for e in range(2, NY - 1):
        y[e] = 0.0
    y[NY - 1] = mom[7]
    for i in range(NR):
        r = r0 + i * hr
        for st in range(4):
            c = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
            rr = r + c * hr
            if st == 0:
                for q in range(m):
                    Y[fi[q]] = Sw[fi[q]]
                for e in range(NY):
                    ys[e] = y[e]
            else:
                for q in range(m):
                    j = fi[q]
                    Y[j] = Sw[j] + c * hr * kk[st - 1, j]
                for e in range(NY):
                    ys[e] = y[e] + c * hr * ka[st - 1, e]
            ts = ys[0]
            tau = ts - s0
            Rs = _slow_sum_r(mom, tau, ys[2], ys[3], ys[4], ys[5], ys[6])
            if lin > 0.0:
                a = sv * rr * rr
                for q in range(m):
                    j = fi[q]
                    a += csign[j] * Y[j]
                g = (target - ys[1] - np.pi * a - ys[7]) / lin
            else:
                den = rr + Rs
                for q in range(m):
                    j = fi[q]
                    rj = np.sqrt(Y[j]) if Y[j] > 0.0 else 0.0
                    rt[j] = rj
                    den += rj
                den = P0 + P1 * ts + 2.0 * np.pi * den
                g = num / den if den > 0.0 else 0.0
            dv = sv * rr * g - 1.0
            if dv > -0.05:
                return -1.0
            T = rr / dv
            if lin > 0.0:
                for q in range(m):
                    j = fi[q]
                    kk[st, j] = _dS(Y[j], csign[j], g) * T
            else:
                for q in range(m):
                    j = fi[q]
                    kk[st, j] = _dS_r(rt[j], csign[j], g) * T
            ka[st, 0] = T
            ka[st, 1] = (g * (P0 + P1 * ts) - Kp) * T
            ka[st, 2] = g * T
            ka[st, 3] = ys[2] * T
            ka[st, 4] = ys[3] * T
            ka[st, 5] = ys[2] * ys[2] * T
            ka[st, 6] = tau * ys[2] * T
            ka[st, 7] = 2.0 * np.pi * (g * Rs - Ns) * T
        for e in range(NY):
            y[e] += hr * (ka[0, e] + 2.0 * ka[1, e] + 2.0 * ka[2, e] + ka[3, e]) / 6.0
        for q in range(m):
            j = fi[q]
            Sw[j] += hr * (kk[0, j] + 2.0 * kk[1, j] + 2.0 * kk[2, j] + kk[3, j]) / 6.0
    return y[0] - s0


#: up to this many living circles a vanishing circle's final approach (r-form) carries all
#: circles; above, only those with a time scale S / |dS/dt| below Q_FAST times the vanishing
#: one's, the others (slow) by their moments (``_rform``)
K_COUPLED = 64
Q_FAST = 100.0


@njit
def _compact(act, na, cvan):
    """Drop the vanished circles (``cvan >= 0``) from ``act[:na]`` keeping the order."""
    n = 0
    for q in range(na):
        j = act[q]
        if cvan[j] < 0.0:
            act[n] = j
            n += 1
    return n


@njit
def _circles_coupled(S, csign, cvan, dt, t0, target, lin, P0, P1, Kp, Ap0):
    """Advance the living circles (``cvan < 0``) over ``dt`` in place, coupled through the
    closure's instantaneous g; a circle that vanishes gets ``S = 0`` and ``cvan = t0 + tv``.
    Returns g at the end.

    RK4 substeps in S over the living circles (a compact list); a circle about to vanish is
    taken to r = 0 by the r-form ``_rform``, which carries all circles up to ``K_COUPLED``
    living ones and above only the fast ones (time scale < ``Q_FAST`` times the vanishing
    circle's) plus the moments of the slow rest; the slow circles are then updated by
    ``_slow_dr`` (third order in their displacement). For circles alone under the area
    closure the total area is projected back after such a vanishing (a uniform normal
    displacement, a correction of the order of that expansion's error)."""
    k = S.shape[0]
    act = np.empty(k, np.int64)
    na = 0
    smax = 0.0
    a_start = 0.0  # sum sign S: the circles-alone area invariant
    for j in range(k):
        if cvan[j] < 0.0:
            act[na] = j
            na += 1
            smax = max(smax, S[j])
            a_start += csign[j] * S[j]
    tried = np.zeros(k, np.bool_)
    d = np.zeros(k)
    kk = np.zeros((4, k))
    Y = np.zeros(k)
    Sw = np.zeros(k)
    rt = np.zeros(k)
    fi = np.empty(k, np.int64)
    ka = np.zeros((4, NY))
    ka4 = np.zeros(4)
    mom = np.zeros(NMOM)
    yend = np.zeros(NY)
    s = 0.0
    Ap = Ap0
    tiny = S_TINY * smax
    alone = lin == 0.0 and P0 == 0.0 and P1 == 0.0 and Kp == 0.0
    for _ in range(10000000):
        rem = dt - s
        if rem <= 0.0 or na == 0:
            break
        hmax = rem
        _coupled_rates(S, csign, act, na, Ap, s, target, lin, P0, P1, Kp, d, rt)
        v = -1
        tau_v = np.inf
        gone = False
        for q in range(na):
            j = act[q]
            if d[j] == 0.0:
                continue
            if d[j] < 0.0 and S[j] <= tiny:
                # below round-off (1e-15 of the largest area): gone now
                cvan[j] = t0 + s + S[j] / (-d[j])
                S[j] = 0.0
                gone = True
                continue
            tau = S[j] / abs(d[j])
            if d[j] < 0.0 and not tried[j] and tau < 2.0 * rem and tau < tau_v:
                v = j
                tau_v = tau
            hmax = min(hmax, CSUB * tau)
        if gone:
            na = _compact(act, na, cvan)
            continue
        if v >= 0:
            m = 0
            for e in range(NMOM):
                mom[e] = 0.0
            for q in range(na):
                j = act[q]
                if j == v:
                    continue
                if na <= K_COUPLED or S[j] < Q_FAST * tau_v * abs(d[j]):
                    fi[m] = j
                    m += 1
                else:
                    rj = np.sqrt(S[j])
                    uj = 1.0 / rj
                    u2 = uj * uj
                    mom[0] += csign[j]
                    mom[1] += rj
                    mom[2] += uj
                    mom[3] += csign[j] * u2
                    mom[4] += u2 * uj
                    mom[5] += csign[j] * u2 * u2
                    mom[6] += u2 * u2 * uj
                    mom[7] += np.pi * csign[j] * S[j]
            tv = _rform(
                S, csign, v, fi, m, mom, Ap, s, target, lin, P0, P1, Kp, Sw, kk, Y, ka, yend, rt
            )
            if tv >= 0.0 and tv <= rem:
                n_slow = na - 1 - m
                if n_slow > 0:  # (the same test as the selection above, before S changes)
                    for q in range(na):
                        j = act[q]
                        if j != v and not (S[j] < Q_FAST * tau_v * abs(d[j])):
                            rj = np.sqrt(S[j])
                            rj += _slow_dr(
                                rj, csign[j], tv, yend[2], yend[3], yend[4], yend[5], yend[6]
                            )
                            S[j] = rj * rj if rj > 0.0 else 0.0
                for q in range(m):
                    j = fi[q]
                    S[j] = Sw[j]
                S[v] = 0.0
                cvan[v] = t0 + s + tv
                Ap = yend[1]
                s = s + tv
                na = _compact(act, na, cvan)
                if alone and n_slow > 0:
                    a_now = 0.0
                    rs = 0.0
                    for q in range(na):
                        j = act[q]
                        a_now += csign[j] * S[j]
                        if S[j] > 0.0:
                            rs += np.sqrt(S[j])
                    if rs > 0.0:
                        dI = a_start - a_now
                        for q in range(na):
                            j = act[q]
                            if S[j] > 0.0:
                                S[j] += csign[j] * dI * np.sqrt(S[j]) / rs
                continue
            tried[v] = True
            continue
        h = hmax
        # (stage 0 repeats the rates computed above: reusing them made the compiled and the
        # cached code round differently, tests/test_reproducible.py)
        for st in range(4):
            c = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
            if st == 0:
                for q in range(na):
                    j = act[q]
                    Y[j] = S[j]
                As = Ap
            else:
                for q in range(na):
                    j = act[q]
                    Y[j] = S[j] + c * h * kk[st - 1, j]
                As = Ap + c * h * ka4[st - 1]
            _, ka4[st] = _coupled_rates(
                Y, csign, act, na, As, s + c * h, target, lin, P0, P1, Kp, kk[st], rt
            )
        for q in range(na):
            j = act[q]
            S[j] += h * (kk[0, j] + 2.0 * kk[1, j] + 2.0 * kk[2, j] + kk[3, j]) / 6.0
        Ap += h * (ka4[0] + 2.0 * ka4[1] + 2.0 * ka4[2] + ka4[3]) / 6.0
        s = dt if h >= rem else s + h
    return _closure_g(S, csign, act, na, Ap, dt, target, lin, P0, P1, Kp)


@njit
def _curve_len_area(X, Xp, o0, o1, wx, wy, hp):
    """Length of one curve's ``X[o0:o1]`` and of ``Xp[o0:o1]`` (of X again unless ``hp``), and its
    raw signed area (without the winding term)."""
    p = 0.0
    pm = 0.0
    a = 0.0
    for i in range(o0, o1):
        if i == o1 - 1:
            j = o0
            ex = wx
            ey = wy
        else:
            j = i + 1
            ex = 0.0
            ey = 0.0
        x0 = X[i, 0]
        y0 = X[i, 1]
        x1 = X[j, 0] + ex
        y1 = X[j, 1] + ey
        ln = np.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
        p += ln
        a += 0.5 * (x0 * y1 - x1 * y0)
        if hp != 0:
            pm += np.sqrt((Xp[j, 0] + ex - Xp[i, 0]) ** 2 + (Xp[j, 1] + ey - Xp[i, 1]) ** 2)
        else:
            pm += ln
    return p, pm, a


@njit
def _polygon_len_turn_area(X, Xp, offsets, shift, has_prev):
    """Total length now and one step earlier (``Xp`` where ``has_prev``, else now), total turning
    2 pi (#CCW - #CW closed loops) and total raw signed area of the curves (per-curve sums of
    ``_curve_len_area``, added in curve order)."""
    P = 0.0
    Pm = 0.0
    Kp = 0.0
    A = 0.0
    for c in range(offsets.size - 1):
        wx = shift[c, 0]
        wy = shift[c, 1]
        p, pm, a = _curve_len_area(X, Xp, offsets[c], offsets[c + 1], wx, wy, has_prev[c])
        P += p
        Pm += pm
        A += a
        if wx == 0.0 and wy == 0.0:
            Kp += 2.0 * np.pi if a > 0.0 else -2.0 * np.pi
    return P, Pm, Kp, A
