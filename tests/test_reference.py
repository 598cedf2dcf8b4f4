"""Reference solutions against closed forms and independent numerics (fixed-step RK4, quad,
finite-difference curvature of perturbed shapes)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from sharpfront import Params
from sharpfront import reference as ref

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)  # ng_eq = 0.05, mu ~ 0.808


def rk4(f, y0, t_end, dt):
    """Plain fixed-step RK4; returns (t, y) arrays."""
    n = int(round(t_end / dt))
    y = np.array(y0, float)
    ys = [y.copy()]
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ys.append(y.copy())
    return np.arange(n + 1) * dt, np.array(ys)


def reservoir_rhs(p, signs, background=0):
    def f(R):
        A = background * p.L**2 + math.pi * np.sum(signs * R * R)
        md = p.mu * (p.eps - p.ng_eq - A / p.L**2)
        return signs * md - 1.0 / R

    return f


# ---------------------------------------------------------------------------- single circle
def test_single_circle_vanishing_matches_quadrature():
    R_u = P.equilibrium_radii()[0]
    for R0 in (1.0, 3.0, 0.98 * R_u):
        sol = ref.single_circle(P, R0, 1e4)
        tv = sol.vanish_times[0]
        # independent quadrature written out here: t = int_0^R0 R dR / (a R^3 - b R + 1)
        tq = quad(
            lambda R: R / (P.mu * math.pi / P.L**2 * R**3 - P.mu * (P.eps - P.ng_eq) * R + 1),
            0, R0, epsrel=1e-13, limit=200,
        )[0]  # fmt: skip
        assert tv == pytest.approx(tq, rel=1e-9)
        assert ref.single_circle_vanish_time(P, R0) == pytest.approx(tq, rel=1e-12)
        assert sol.status == "all_vanished"
    assert ref.single_circle_vanish_time(P, 1.01 * R_u) == math.inf


def test_single_circle_grows_to_stable_radius_rk4():
    R0, T = 8.0, 400.0
    sol = ref.single_circle(P, R0, T)
    t, y = rk4(reservoir_rhs(P, np.array([1.0])), [R0], T, 0.04)
    got = sol.radii(t[::250])[:, 0]
    np.testing.assert_allclose(got, y[::250, 0], rtol=1e-9)
    assert np.isinf(sol.vanish_times[0]) and sol.status == "finished"
    # n_g from the reservoir
    assert sol.ng(T) == pytest.approx(P.eps - math.pi * sol.radii(T)[0] ** 2 / P.L**2, rel=1e-14)
    # relaxes to the stable root of Params (rate lambda_0 ~ 0.011 here, so wait ~ 40 e-folds)
    long = ref.single_circle(P, R0, 4000.0)
    assert long.radii(4000.0)[0] == pytest.approx(P.equilibrium_radii()[1], rel=1e-10)


def test_single_circle_area_closure_constant():
    sol = ref.single_circle(P, 7.0, 100.0, closure="area")
    np.testing.assert_allclose(sol.radii(np.linspace(0, 100, 11))[:, 0], 7.0, rtol=1e-12)
    assert sol.mu_delta(50.0) == pytest.approx(1 / 7.0, rel=1e-12)


# ---------------------------------------------------------------------------- two / many circles
def test_two_circles_area_closure_vanishing_time_by_quadrature():
    R1, R2 = 10.0, 8.0
    sol = ref.two_circles(P, R1, R2, 1000.0)
    S = R1**2 + R2**2

    def dt_dr(r):  # along the orbit R1^2 + R2^2 = S, parametrised by the smaller radius
        return 1.0 / (2.0 / (r + math.sqrt(S - r * r)) - 1.0 / r)

    tq = quad(dt_dr, R2, 0.0, epsrel=1e-13, limit=400)[0]
    assert np.isinf(sol.vanish_times[0])
    assert sol.vanish_times[1] == pytest.approx(tq, rel=1e-9)
    ts = np.linspace(0, sol.vanish_times[1] * 0.999, 50)
    r = sol.radii(ts)
    np.testing.assert_allclose(np.sum(r * r, axis=1), S, rtol=1e-10)
    # after the vanishing the survivor has all the area and stays put (mu delta = 1/R)
    assert sol.radii(999.0)[0] == pytest.approx(math.sqrt(S), rel=1e-10)
    assert sol.radii(999.0)[1] == 0.0


def test_two_circles_reservoir_rk4():
    R1, R2, T = 9.0, 6.0, 60.0
    sol = ref.two_circles(P, R1, R2, T, closure="reservoir")
    t, y = rk4(reservoir_rhs(P, np.array([1.0, 1.0])), [R1, R2], T, 0.005)
    np.testing.assert_allclose(sol.radii(t[::600]), y[::600], rtol=1e-8)
    md = sol.mu_delta(30.0)
    assert md == pytest.approx(
        P.mu * (P.eps - P.ng_eq - math.pi * np.sum(y[6000] ** 2) / 1e4), rel=1e-8
    )


def test_many_circles_area_closure_events(rng):
    r0 = rng.uniform(3.0, 8.0, 6)
    sol = ref.circles(P, r0, 500.0, closure="area")
    vt = sol.vanish_times
    # smaller circles vanish first, one at a time
    fin = np.isfinite(vt)
    assert fin.sum() >= 2
    assert np.all(np.argsort(vt[fin]) == np.argsort(r0[fin]))
    assert np.argmax(r0) in np.flatnonzero(~fin)
    ts = np.linspace(0, 500, 301)
    r = sol.radii(ts)
    np.testing.assert_allclose(np.sum(r * r, axis=1), np.sum(r0 * r0), rtol=1e-9)
    # the multiplier is N/sum(R) over the circles alive at each time
    alive = r > 0
    md = sol.mu_delta(ts)
    np.testing.assert_allclose(md, alive.sum(1) / r.sum(1), rtol=1e-12)
    # independent RK4 in s = R^2; a step in which some s crosses 0 is redone up to the
    # (linearly interpolated) crossing, where that circle is removed
    dt = 4e-3
    s = r0**2
    t, gone = 0.0, np.full(6, np.inf)

    def f(s_, a):
        rr = np.sqrt(np.maximum(s_, 0))
        return np.where(a, 2 * (rr * a.sum() / rr[a].sum() - 1), 0.0)

    def step(s_, a, h):
        k1 = f(s_, a)
        k2 = f(s_ + 0.5 * h * k1, a)
        k3 = f(s_ + 0.5 * h * k2, a)
        k4 = f(s_ + h * k3, a)
        return s_ + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    while t < vt[fin].max() + 1:
        a = s > 0
        s2 = step(s, a, dt)
        newly = a & (s2 <= 0)
        if np.any(newly):
            frac = np.where(newly, s / np.where(newly, s - s2, 1.0), np.inf)
            j = int(np.argmin(frac))
            h = dt * frac[j]
            s2 = step(s, a, h)
            s2[j] = 0.0
            gone[j] = t + h
            t += h
        else:
            t += dt
        s = s2
    np.testing.assert_allclose(gone[fin], vt[fin], atol=1e-4)


def test_area_closure_mu_delta_formula():
    assert ref.area_closure_mu_delta([2.0, 3.0, 5.0]) == pytest.approx(0.3)
    assert ref.area_closure_mu_delta([10.0, 4.0], [1, -1]) == 0.0
    with pytest.raises(ValueError, match="signs"):
        ref.area_closure_mu_delta([1.0], [2])


def test_holes_in_precipitate_reservoir():
    """Holes in a box-filling precipitate: dr/dt = -mu delta - 1/r, A = L^2 - pi sum r^2."""
    r0 = np.array([10.0, 4.0])
    sg = np.array([-1.0, -1.0])
    sol = ref.circles(P, r0, 30.0, closure="reservoir", signs=sg, background=1)
    t, y = rk4(reservoir_rhs(P, sg, background=1), r0, 30.0, 0.002)
    np.testing.assert_allclose(sol.radii(t[::1500]), y[::1500], rtol=1e-8)
    assert sol.area(0.0) == pytest.approx(1e4 - math.pi * 116, rel=1e-14)


# ---------------------------------------------------------------------------- holes in a cluster
def test_hole_area_closure_closed_form():
    R0, r0 = 30.0, 5.0
    h = ref.hole_in_cluster(P, R0, r0, 100.0, offset=3.0, closure="area")
    assert h.fate == "shrinks"
    assert h.t_event == pytest.approx(r0 * r0 / 2, rel=1e-10)
    ts = np.linspace(0, 12.4, 20)
    R, r = ref.hole_area_closure_exact(R0, r0, ts)
    np.testing.assert_allclose(h.radii(ts), np.column_stack([R, r]), rtol=1e-9)
    np.testing.assert_allclose(h.ng(ts), P.ng_eq, rtol=1e-14)


@pytest.mark.parametrize(
    "R0,r0,d,fate",
    [(30.0, 5.0, 10.0, "shrinks"), (40.0, 15.0, 22.0, "escapes"), (40.0, 15.0, 0.0, "shrinks")],
)
def test_hole_reservoir_fate_and_time_rk4(R0, r0, d, fate):
    h = ref.hole_in_cluster(P, R0, r0, 1000.0, offset=d)
    assert h.fate == fate

    def f(y):
        R, r = y
        md = P.mu * (P.eps - P.ng_eq - math.pi * (R * R - r * r) / P.L**2)
        return np.array([md - 1 / R, -md - 1 / r])

    dt = 4e-3
    y, t = np.array([R0, r0]), 0.0
    while True:
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y2 = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if fate == "escapes" and y2[0] - y2[1] - d <= 0:
            g0, g1 = y[0] - y[1] - d, y2[0] - y2[1] - d
            t_ev = t + dt * g0 / (g0 - g1)
            break
        if fate == "shrinks" and y2[1] <= 0.5:
            # finish with the local law d(r^2)/dt = -2 (1 + mu delta r), mu delta frozen:
            # remaining time int_0^r r dr / (1 + m r) = r^2/2 - m r^3/3 + O(m^2 r^4)
            R, r = y2
            m = P.mu * (P.eps - P.ng_eq - math.pi * (R * R - r * r) / P.L**2)
            t_ev = t + dt + r * r / 2 - m * r**3 / 3
            break
        y, t = y2, t + dt
    assert h.t_event == pytest.approx(t_ev, abs=2e-5)


def test_concentric_hole_never_escapes_under_reservoir(rng):
    """docs/theory.md: d(R - r)/dt = 2 mu delta + (1/r - 1/R) > 0 whenever R - r < Delta L / pi."""
    for _ in range(20):
        R0 = rng.uniform(5, 49)
        r0 = rng.uniform(0.02, 0.98) * R0
        h = ref.hole_in_cluster(P, R0, r0, 2e4)
        assert h.fate == "shrinks"


# ---------------------------------------------------------------------------- linear modes
def _polar_curvature(R, k, a, n=4096):
    """Curvature of r = R + a cos k theta from the exact polar formula (numerical derivatives)."""
    th = 2 * np.pi * np.arange(n) / n
    r = R + a * np.cos(k * th)
    kk = np.fft.fftfreq(n, 1.0 / n)
    rt = np.real(np.fft.ifft(1j * kk * np.fft.fft(r)))
    rtt = np.real(np.fft.ifft(-(kk**2) * np.fft.fft(r)))
    K = (r * r + 2 * rt * rt - r * rtt) / (r * r + rt * rt) ** 1.5
    return th, r, rt, K


@pytest.mark.parametrize("k", [1, 2, 3, 6])
def test_circle_mode_rate_from_curvature(k):
    R, a = 12.0, 1e-6
    th, r, rt, K = _polar_curvature(R, k, a)
    md = 1.0 / R  # area closure, one circle: mu delta = 1/R
    vn = md - K
    drdt = vn * np.sqrt(r * r + rt * rt) / r  # radial speed of a polar curve
    a_dot = 2 * np.mean(drdt * np.cos(k * th))
    lam = -a_dot / a
    assert lam == pytest.approx(ref.circle_mode_rate(k, R), rel=1e-5, abs=1e-9)
    assert ref.circle_mode_rate(k, R, closure="reservoir") == ref.circle_mode_rate(k, R)


def test_circle_radial_mode_reservoir():
    R_u, R_s = P.equilibrium_radii()
    for R, stable in ((R_s, True), (R_u, False)):
        h = 1e-5 * R
        lam_fd = -(P.growth_rate(R + h) - P.growth_rate(R - h)) / (2 * h)
        lam = ref.circle_mode_rate(0, R, closure="reservoir", params=P)
        assert lam == pytest.approx(lam_fd, rel=1e-7)
        assert (lam > 0) == stable
    # zero exactly at R_min
    assert ref.circle_mode_rate(0, P.r_min, closure="reservoir", params=P) == pytest.approx(
        0, abs=1e-15
    )
    with pytest.raises(ValueError, match="area"):
        ref.circle_mode_rate(0, 5.0, closure="area")


def test_circle_mode_amplitude_reservoir():
    R0, k = 10.0, 3
    ts = np.array([0.0, 20.0, 80.0])
    got = ref.circle_mode_amplitude(P, R0, k, ts, closure="reservoir")

    def f(y):  # y = (R, log a)
        R = y[0]
        md = P.mu * (P.eps - P.ng_eq - math.pi * R * R / P.L**2)
        return np.array([md - 1 / R, -(k * k - 1) / (R * R)])

    t, y = rk4(f, [R0, 0.0], 80.0, 0.005)
    np.testing.assert_allclose(got, np.exp(y[[0, 4000, 16000], 1]), rtol=1e-8)
    np.testing.assert_allclose(
        ref.circle_mode_amplitude(P, R0, k, ts, closure="area"), np.exp(-8 * ts / 100), rtol=1e-14
    )


@pytest.mark.parametrize("q", [1, 2, 5])
def test_stripe_mode_rate_from_curvature(q):
    L, a, n = P.L, 1e-6, 2048
    x = L * np.arange(n) / n
    kq = 2 * np.pi * q / L
    h = a * np.cos(kq * x)
    kk = 2 * np.pi * np.fft.fftfreq(n, L / n)
    hx = np.real(np.fft.ifft(1j * kk * np.fft.fft(h)))
    hxx = np.real(np.fft.ifft(-(kk**2) * np.fft.fft(h)))
    K = -hxx / (1 + hx * hx) ** 1.5  # upper rim, precipitate below
    md = 0.0  # area closure: delta = 0 for wrapping rims (total turning zero)
    dhdt = (md - K) * np.sqrt(1 + hx * hx)
    lam = -2 * np.mean(dhdt * np.cos(kq * x)) / a
    assert lam == pytest.approx(ref.stripe_mode_rate(q, L), rel=1e-6)
    # total curvature of the wrapping rim is zero, so mu delta = 0 exactly under area closure
    ds = np.sqrt(1 + hx * hx) * L / n
    assert abs(np.sum(K * ds)) < 1e-15


def test_stripe_q0_and_width():
    assert ref.stripe_mode_rate(0, P.L, mode="shift") == 0.0
    lam = ref.stripe_mode_rate(0, P.L, closure="reservoir", params=P)
    assert lam == pytest.approx(2 * P.mu / P.L)
    with pytest.raises(ValueError, match="area"):
        ref.stripe_mode_rate(0, P.L, closure="area")
    # exact width law against RK4 of dw/dt = 2 mu (Delta - w/L)
    t, y = rk4(lambda w: 2 * P.mu * (P.eps - P.ng_eq - w / P.L), [5.0], 200.0, 0.01)
    np.testing.assert_allclose(ref.stripe_width(P, 5.0, t[::2000]), y[::2000, 0], rtol=1e-10)
    assert ref.stripe_width(P, 5.0, 1e5) == pytest.approx(P.L * (P.eps - P.ng_eq), rel=1e-12)
    np.testing.assert_array_equal(ref.stripe_width(P, 5.0, [1.0, 2.0], closure="area"), [5.0, 5.0])


# ---------------------------------------------------------------------------- invalid input
@pytest.mark.parametrize(
    "call,exc,match",
    [
        (lambda: ref.circles(P, [1.0], 10.0, closure="bad"), ValueError, "closure"),
        (lambda: ref.circles(P, [-1.0], 10.0), ValueError, "radii"),
        (lambda: ref.circles(P, [1.0], -1.0), ValueError, "t_end"),
        (lambda: ref.circles(P, [1.0, 2.0], 1.0, signs=[1, 0]), ValueError, "signs"),
        (lambda: ref.circles("P", [1.0], 1.0), TypeError, "params"),
        (lambda: ref.hole_in_cluster(P, 10.0, 5.0, 1.0, offset=6.0), ValueError, "inside"),
        (lambda: ref.hole_in_cluster(P, 10.0, 5.0, 1.0, offset=-1.0), ValueError, "offset"),
        (lambda: ref.circle_mode_rate(-1, 5.0), ValueError, "k"),
        (lambda: ref.circle_mode_rate(2.0, 5.0), TypeError, "k"),
        (lambda: ref.circle_mode_rate(2, 0.0), ValueError, "R"),
        (lambda: ref.stripe_mode_rate(1, 100.0, mode="bad"), ValueError, "mode"),
        (lambda: ref.stripe_width(P, 200.0, 1.0), ValueError, "w0"),
        (
            lambda: ref.circle_mode_amplitude(P, 3.0, 2, [0.0, 1e4], closure="reservoir"),
            ValueError,
            "vanishes",
        ),
        (lambda: ref.hole_area_closure_exact(10.0, 2.0, 3.0), ValueError, "t"),
    ],
)
def test_invalid(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


# ---------------------------------------------------------------------------- docs/theory.md §3
@pytest.mark.parametrize("n_star", [0.05, 0.2, 0.5, 0.9])
def test_mobility_integrals_closed_form(n_star):
    """Both halves of int sqrt(-2 Phi) dn equal n*^(3/2) J times the interval, J = (3 sqrt3 - 2)/(5 sqrt3)."""
    C = 1.0
    m = 1 - n_star
    ng_eq = n_star**3 / (C * m**3)

    def Phi(n):  # primitive of phi at ng_eq, written out piecewise
        if n <= n_star:
            return n**3 / 3 - n_star * n**2 / 2
        w = n - n_star
        return -(n_star**3) / 6 + C * ng_eq * (m * w * w / 2 - w**3 / 3)

    J = (3 * math.sqrt(3) - 2) / (5 * math.sqrt(3))
    dil = quad(lambda n: math.sqrt(max(-2 * Phi(n), 0.0)), 0, n_star, epsabs=0, epsrel=1e-13)[0]
    den = quad(lambda n: math.sqrt(max(-2 * Phi(n), 0.0)), n_star, 1, epsabs=0, epsrel=1e-13)[0]
    assert dil == pytest.approx(n_star**2.5 * J, rel=1e-10)
    assert den == pytest.approx(n_star**1.5 * m * J, rel=1e-10)
    assert 1 / (6 * J) == pytest.approx(5 * (9 + 2 * math.sqrt(3)) / 138, rel=1e-15)
    # the potential is the same function of the scaled distance from either stable state
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(
        [Phi(n_star * x) for x in u], [Phi(1 - m * x) for x in u], rtol=1e-12, atol=1e-15
    )
    if ng_eq < 0.99:  # a valid Params exists: the mobility from these integrals is Params.mu
        p = Params(n_star=n_star, C=C, eps=0.99, L=10.0)
        assert C * m**3 / 6 / (dil + den) == pytest.approx(p.mu, rel=1e-10)


def test_ng_peaks_at_vanishings_area_closure():
    """Fig. 1 fine structure: under the area closure mu delta = N / sum R rises as a circle
    shrinks to nothing (sum R drops like sqrt(t_v - t)) and falls by 1/sum R when it vanishes."""
    r0 = np.array([4.0, 9.0, 11.0])
    sol = ref.circles(P, r0, 200.0)
    tv = sol.vanish_times[0]
    assert np.isfinite(tv)
    eps_t = 1e-6 * tv
    before, after = sol.mu_delta(tv - eps_t), sol.mu_delta(tv + eps_t)
    S = sol.radii(tv + eps_t).sum()
    assert before - after == pytest.approx(1.0 / S, rel=1e-3)
    ts = np.linspace(0.5 * tv, tv - eps_t, 50)
    assert np.all(np.diff(sol.mu_delta(ts)) > 0)  # rising into the vanishing
