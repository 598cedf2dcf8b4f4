"""Plain-numpy reference implementations of the geometry, stepper and remesh kernels.

Slow and obviously correct: dense linear algebra, brute-force pair loops. Used only by tests.
"""

from __future__ import annotations

import numpy as np


def closing_neighbours(p, W):
    """Next and previous marker of every marker of one curve (with the closing shift W)."""
    nxt = np.roll(p, -1, axis=0)
    nxt[-1] = p[0] + W
    prv = np.roll(p, 1, axis=0)
    prv[0] = p[-1] - W
    return nxt, prv


def signed_areas(front):
    return front.signed_areas()


def perimeters(front):
    return front.perimeters()


def vertex_geometry(front):
    """Unit normals, BGN curvature, lumped weights (see sharpfront.geometry.vertex_geometry)."""
    N, K, w = [], [], []
    for c in range(front.n_curves):
        p = front.curve(c)
        W = front.L * front.winding[c]
        nxt, prv = closing_neighbours(p, W)
        hb = np.linalg.norm(nxt - p, axis=1)
        ha = np.linalg.norm(p - prv, axis=1)
        chord = nxt - prv
        n = 0.5 * np.c_[chord[:, 1], -chord[:, 0]]
        D = (nxt - p) / hb[:, None] - (p - prv) / ha[:, None]
        N.append(n / np.linalg.norm(n, axis=1)[:, None])
        K.append(-np.sum(n * D, axis=1) / np.sum(n * n, axis=1))
        w.append(0.5 * (ha + hb))
    if not N:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    return np.concatenate(N), np.concatenate(K), np.concatenate(w)


def _segments(front):
    a, b, cur = [], [], []
    for c in range(front.n_curves):
        p = front.curve(c)
        nxt, _ = closing_neighbours(p, front.L * front.winding[c])
        a.append(p)
        b.append(nxt)
        cur.append(np.full(len(p), c))
    return np.concatenate(a), np.concatenate(b), np.concatenate(cur)


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _seg_hit(a, b, c, d):
    d1, d2 = _cross(a, b, c), _cross(a, b, d)
    d3, d4 = _cross(c, d, a), _cross(c, d, b)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True

    def on(p, q, r):
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(
            p[1], q[1]
        )

    return (
        (d1 == 0 and on(a, b, c))
        or (d2 == 0 and on(a, b, d))
        or (d3 == 0 and on(c, d, a))
        or (d4 == 0 and on(c, d, b))
    )


def segment_intersections(front):
    """Brute force over all segment pairs and all 9 periodic images; set of (i, j), i < j."""
    A, B, cur = _segments(front)
    L = front.L
    sizes = front.curve_sizes()
    out = set()
    for i in range(len(A)):
        for j in range(i + 1, len(A)):
            if cur[i] == cur[j]:
                m = sizes[cur[i]]
                if j - i == 1 or j - i == m - 1:
                    continue
            # minimum image of j's start relative to i's start, then all neighbours of it
            s = -L * np.round((A[j] - A[i]) / L)
            for ix in (-1, 0, 1):
                for iy in (-1, 0, 1):
                    sh = s + L * np.array([ix, iy])
                    if _seg_hit(A[i], B[i], A[j] + sh, B[j] + sh):
                        out.add((i, j))
    return out


# ---------------------------------------------------------------------- stepper reference
def bgn_curve_system(X, Xp, W, dt, omega, second, alpha=0.0, turning=True):
    """Dense matrix and the two right-hand sides of one curve's BGN step (unknown dX).

    Returns ``A (2m, 2m)``, ``rb (2m,)``, ``rf (2m,)`` such that ``dX = A^-1 (rb + f rf)``.
    """
    m = len(X)
    if second:
        a = (1 + 2 * omega) / (1 + omega)
        b = omega**2 / (1 + omega)
        # extrapolate the normal part of the last displacement only
        nx_, pv_ = closing_neighbours(X, W)
        ch = nx_ - pv_
        nu = np.c_[ch[:, 1], -ch[:, 0]]
        nu /= np.linalg.norm(nu, axis=1)[:, None]
        Xs = X + omega * np.sum((X - Xp) * nu, axis=1)[:, None] * nu
    else:
        a, b = 1.0, 0.0
        Xs = X.copy()
    dtp = dt / a
    nxt_s, prv_s = closing_neighbours(Xs, W)
    nxt, prv = closing_neighbours(X, W)
    hp = np.linalg.norm(nxt_s - Xs, axis=1)  # h_{j+1/2}
    hm = np.roll(hp, 1)  # h_{j-1/2}
    chord = nxt_s - prv_s
    n = 0.5 * np.c_[chord[:, 1], -chord[:, 0]]
    ell = 0.5 * (hp + hm)
    # turning-angle consistency factor gamma = K_BGN / (phi / ell) on X*
    ta = (Xs - prv_s) / hm[:, None]
    tb = (nxt_s - Xs) / hp[:, None]
    phi = np.arctan2(ta[:, 0] * tb[:, 1] - ta[:, 1] * tb[:, 0], np.sum(ta * tb, axis=1))
    kb = -np.sum(n * (tb - ta), axis=1) / np.sum(n * n, axis=1)
    gam = np.ones(m)
    if turning:
        big = np.abs(phi) > 1e-6
        gam[big] = np.clip(kb[big] * ell[big] / phi[big], 0.5, 2.0)
    A = np.zeros((2 * m, 2 * m))
    wrap = np.any(W != 0)
    for j in range(m):
        blk = (1 / hm[j] + 1 / hp[j]) * np.eye(2) + gam[j] * np.outer(n[j], n[j]) / (dtp * ell[j])
        if wrap and alpha > 0:
            t = np.array([-n[j, 1], n[j, 0]])
            blk += alpha * ell[j] / dtp * np.outer(t, t) / (n[j] @ n[j])
        A[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] += blk
        k = (j + 1) % m
        A[2 * j : 2 * j + 2, 2 * k : 2 * k + 2] += -np.eye(2) / hp[j]
        A[2 * k : 2 * k + 2, 2 * j : 2 * j + 2] += -np.eye(2) / hp[j]
    D = (nxt - X) / hp[:, None] - (X - prv) / hm[:, None]
    g = (b / a) * np.sum(n * (X - Xp), axis=1) if second else np.zeros(m)
    rb = (D + n * (gam * g / (dtp * ell))[:, None]).ravel()
    rf = (gam[:, None] * n).ravel()
    return A, rb, rf


def shoelace(P, W):
    nxt, _ = closing_neighbours(P, W)
    return 0.5 * (
        np.sum(P[:, 0] * nxt[:, 1] - P[:, 1] * nxt[:, 0]) + P[0, 0] * W[1] - P[0, 1] * W[0]
    )


def bgn_step(
    curves,
    windings,
    L,
    dt,
    target,
    lin,
    prev=None,
    omega=0.0,
    circles=None,
    alpha=0.0,
    turning=True,
):
    """One step of the coupled scheme with a dense solve per curve and the closure solved by
    bisection-free sampling of the quadratic: A(f) is evaluated at three values of f, the exact
    quadratic through them is solved (independent of the kernel's coefficient formulas).

    circles: optional (S, Sp, sign, has_prev) arrays. Returns (new curves, f, new S).
    """
    sols = []
    second_all = prev is not None and 0 < omega <= 2
    for c, X in enumerate(curves):
        W = L * np.asarray(windings[c], float)
        Xp = prev[c] if prev is not None else X
        A, rb, rf = bgn_curve_system(X, Xp, W, dt, omega, second_all, alpha, turning)
        ub = np.linalg.solve(A, rb).reshape(-1, 2)
        uf = np.linalg.solve(A, rf).reshape(-1, 2)
        sols.append((X + ub, uf, W))

    def circle_new(f):
        if circles is None:
            return np.zeros(0), np.zeros(0)
        S, Sp, sign, hp_ = circles
        out = np.empty_like(S)
        for j in range(S.size):
            sec = second_all and hp_[j]
            a, b, om = (
                ((1 + 2 * omega) / (1 + omega), omega**2 / (1 + omega), omega)
                if sec
                else (1.0, 0.0, 0.0)
            )
            sst = S[j] + om * (S[j] - Sp[j])
            r = np.sqrt(max(sst, 0.0))
            out[j] = S[j] + (dt / a) * 2 * (sign[j] * r * f - 1) + (b / a) * (S[j] - Sp[j])
        return out, sign

    def F(f):
        tot = sum(shoelace(U + f * V, W) for U, V, W in sols)
        Sn, sg = circle_new(f)
        tot += np.pi * np.sum(sg * Sn)
        return tot + lin * f - target

    f0, f1, f2 = -1.0, 0.0, 1.0
    y0, y1, y2 = F(f0), F(f1), F(f2)
    a2 = (y0 - 2 * y1 + y2) / 2
    a1 = (y2 - y0) / 2
    a0 = y1
    roots = np.roots([a2, a1, a0]) if a2 != 0 else np.array([-a0 / a1])
    roots = roots[np.isreal(roots)].real
    f = roots[np.argmin(np.abs(roots + a0 / a1))]
    new = [U + f * V for U, V, W in sols]
    Sn, _ = circle_new(f)
    return new, f, Sn


# ---------------------------------------------------------------------- remesh reference
def _hermite(p, W, k, u):
    m = len(p)
    p1 = p[k]
    p2 = p[k + 1] if k + 1 < m else p[0] + W
    p0 = p[k - 1] if k > 0 else p[m - 1] - W
    p3 = p[k + 2] if k + 2 < m else p[k + 2 - m] + W
    seg = np.linalg.norm(p2 - p1)
    t1 = (p2 - p0) * seg / np.linalg.norm(p2 - p0)
    t2 = (p3 - p1) * seg / np.linalg.norm(p3 - p1)
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * p1 + h10 * t1 + h01 * p2 + h11 * t2


def remesh_curve(p, W, h, h_lo, h_hi, n_min, r_max=np.inf):
    """Pure-python version of the remesh kernel for one curve (before area restoration)."""
    m = len(p)
    nxt, _ = closing_neighbours(p, W)
    s = np.linalg.norm(nxt - p, axis=1)
    if not (np.any(s > h_hi) or (np.any(s < h_lo) and m > n_min) or s.max() > r_max * s.min()):
        return p.copy(), False
    P = s.sum()
    m_new = max(n_min, int(np.round(P / h)))
    cum = np.r_[0.0, np.cumsum(s)]
    out = []
    for r in range(m_new):
        target = r * P / m_new
        k = min(int(np.searchsorted(cum, target, side="right")) - 1, m - 1)
        u = min(max((target - cum[k]) / s[k], 0.0), 1 - 1e-15)
        out.append(_hermite(p, W, k, u))
    return np.array(out), True


def restore_area(p, W, target):
    """Displace along the unnormalised vertex normals so the signed area equals ``target``
    (scalar root found by the secant method on the exact area, independent of the kernel)."""
    nxt, prv = closing_neighbours(p, W)
    chord = nxt - prv
    n = 0.5 * np.c_[chord[:, 1], -chord[:, 0]]
    lam0, lam1 = 0.0, 1e-3
    g0 = shoelace(p, W) - target
    g1 = shoelace(p + lam1 * n, W) - target
    for _ in range(50):
        if g1 == g0:
            break
        lam2 = lam1 - g1 * (lam1 - lam0) / (g1 - g0)
        lam0, g0 = lam1, g1
        lam1 = lam2
        g1 = shoelace(p + lam1 * n, W) - target
        if abs(g1) < 1e-14 * max(1.0, abs(target)):
            break
    return p + lam1 * n


# ---------------------------------------------------------------------- test shapes (inline)
def loop(center, radius, m, *, cw=False, modes=(), phase0=0.0):
    """Star-shaped loop r(theta) = radius (1 + sum a_k cos(k theta + phi_k)), CCW unless ``cw``.

    ``modes``: iterable of (k, a_k, phi_k).
    """
    th = phase0 + np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    r = np.full(m, float(radius))
    for k, a, ph in modes:
        r = r + radius * a * np.cos(k * th + ph)
    p = np.c_[center[0] + r * np.cos(th), center[1] + r * np.sin(th)]
    return p[::-1].copy() if cw else p


def ellipse(center, a, b, m):
    th = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    return np.c_[center[0] + a * np.cos(th), center[1] + b * np.sin(th)]


def stripe_rims(L, y_lo, y_hi, m, amp_lo=0.0, q=1, amp_hi=0.0):
    """Rims of a horizontal band y_lo < y < y_hi (precipitate inside), with cosine modes."""
    x = np.linspace(0.0, L, m, endpoint=False)
    lower = np.c_[x, y_lo + amp_lo * np.cos(2 * np.pi * q * x / L)]
    xu = x[::-1]
    upper = np.c_[xu, y_hi + amp_hi * np.cos(2 * np.pi * q * xu / L)]
    return [lower, upper], [[1, 0], [-1, 0]]


def arclength_resample(p, m):
    """Resample a closed polyline (dense input) to ``m`` markers equally spaced in arc length."""
    q = np.vstack([p, p[:1]])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
    u = np.linspace(0.0, s[-1], m, endpoint=False)
    return np.c_[np.interp(u, s, q[:, 0]), np.interp(u, s, q[:, 1])]


def flower(center, radius, k, a, m):
    """Flower r = radius (1 + a cos k theta), markers equidistributed in arc length."""
    return arclength_resample(loop(center, radius, 50 * m, modes=[(k, a, 0.0)]), m)


def ellipse_arclength(center, a, b, m):
    return arclength_resample(ellipse(center, a, b, 50 * m), m)
