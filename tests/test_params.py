"""Params against the formulas of docs/theory.md and independent numerics."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from sharpfront import NU, Params, coexistence_window, naive_coexistence_window


def test_nu_constant():
    assert NU == pytest.approx(5 * (9 + 2 * math.sqrt(3)) / 138, rel=1e-15)
    assert NU == pytest.approx(0.4516, abs=1e-4)


@pytest.mark.parametrize("n_star", [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9])
@pytest.mark.parametrize("C", [0.3125, 1.0, 10.0])
def test_ng_eq_is_area_rule(n_star, C):
    """int_0^1 phi(n, ng_eq) dn = 0 (the area rule), by quadrature."""
    p = (
        Params(n_star=n_star, C=C, eps=0.999, L=100.0)
        if n_star**3 / (C * (1 - n_star) ** 3) < 0.999
        else None
    )
    if p is None:
        pytest.skip("no coexistence at these parameters")

    def phi(n):
        return (n - n_star) * (n if n <= n_star else C * p.ng_eq * (1 - n))

    integral = quad(phi, 0, 1, points=[n_star], epsabs=1e-15, epsrel=1e-13)[0]
    assert abs(integral) < 1e-14
    assert p.ng_eq == pytest.approx(n_star**3 / (C * (1 - n_star) ** 3), rel=1e-14)


def _front_mobility_by_quadrature(n_star, C):
    """mu from the solvability condition of the 1-D travelling front.

    v = d/d(ng) int phi dn / int n_x^2 dx, and int n_x^2 dx = int_0^1 sqrt(-2 Phi(n)) dn for the
    stationary front at ng_eq, Phi the primitive of phi (docs/theory.md section 2).
    """
    ng_eq = n_star**3 / (C * (1 - n_star) ** 3)

    def phi(n):
        return (n - n_star) * (n if n <= n_star else C * ng_eq * (1 - n))

    def Phi(n):
        return quad(phi, 0, n, points=[n_star] if n > n_star else None, epsabs=1e-16)[0]

    denom = quad(
        lambda n: math.sqrt(max(-2 * Phi(n), 0.0)), 0, 1, points=[n_star], epsabs=1e-14, limit=200
    )[0]
    dnum = quad(lambda n: (n - n_star) * C * (1 - n), n_star, 1)[0]
    return dnum / denom


@pytest.mark.parametrize("n_star", [0.1, 0.2, 0.3, 0.5, 0.8])
def test_mu_matches_front_solvability(n_star):
    C = 1.0 if n_star < 0.5 else 100.0  # keep ng_eq < eps
    p = Params(n_star=n_star, C=C, eps=0.99, L=100.0)
    assert _front_mobility_by_quadrature(n_star, p.C) == pytest.approx(p.mu, rel=1e-8)


def test_front_speed_from_profile_shooting():
    """Independent check of mu: the speed of the travelling front n'' + v n' + phi = 0 found by
    shooting at small supersaturation, divided by delta, tends to mu (finite-delta slope -3.6)."""
    n_star, C = 0.3, 1.0
    p = Params(n_star=n_star, C=C, eps=0.9, L=100.0)

    def speed(delta):
        ng = p.ng_eq + delta

        def phi(n):
            return (n - n_star) * (n if n <= n_star else C * ng * (1 - n))

        # Heteroclinic from n=1 (x -> -inf) to n=0 (x -> +inf); shoot from near n=1.
        lam_dense = None

        def miss(v):
            # linearisation at n = 1: n = 1 - a e^{k x}, k^2 + v k - C ng (1 - n*) = 0, k > 0
            nonlocal lam_dense
            k = (-v + math.sqrt(v * v + 4 * C * ng * (1 - n_star))) / 2
            a = 1e-7
            y0 = [1 - a, -a * k]

            def rhs(x, y):
                return [y[1], -v * y[1] - phi(y[0])]

            def hit_zero(x, y):
                return y[0]

            def turn(x, y):
                return y[1]

            hit_zero.terminal = True
            turn.terminal = True
            turn.direction = 1
            sol = solve_ivp(rhs, [0, 400], y0, events=[hit_zero, turn], rtol=1e-11, atol=1e-14)
            if sol.t_events[0].size:
                return -1.0  # overshoot: crosses zero
            return 1.0

        lo, hi = -0.5, 0.5
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if miss(mid) < 0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    d = 1e-3
    v_plus, v_minus = speed(d), speed(-d)
    mu_est = (v_plus - v_minus) / (2 * d)
    # Bisection sign convention aside, |mu_est| must match mu to the finite-delta curvature.
    assert abs(mu_est) == pytest.approx(p.mu, rel=2e-3)


def test_equilibrium_radii_are_roots_and_stability():
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=500.0)
    radii = p.equilibrium_radii()
    assert len(radii) == 2
    for R in radii:
        assert abs(p.growth_rate(R)) < 1e-12 * p.mu
    r_unstable, r_stable = radii
    # Independent root finding with brentq on the rate.
    r_star = p.r_spinodal
    assert brentq(p.growth_rate, 0.1, r_star) == pytest.approx(r_unstable, rel=1e-12)
    assert brentq(p.growth_rate, r_star, p.L) == pytest.approx(r_stable, rel=1e-12)
    # Stability by the sign of d(rate)/dR.
    h = 1e-6 * r_stable
    assert p.growth_rate(r_stable + h) < 0 < p.growth_rate(r_stable - h)
    assert p.growth_rate(r_unstable + h) > 0 > p.growth_rate(r_unstable - h)
    assert p.is_stable_radius(r_stable) and not p.is_stable_radius(r_unstable)
    assert r_stable > p.r_min > r_unstable


def test_r_min_is_double_root_at_threshold():
    """At the smallest eps allowing a cluster, the two equilibria merge at R_min."""
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=400.0)
    q = p.replace(eps=p.eps_min_single_cluster * (1 + 1e-12))
    radii = q.equilibrium_radii()
    assert len(radii) == 2
    assert radii[0] == pytest.approx(q.r_min, rel=1e-5)
    assert radii[1] == pytest.approx(q.r_min, rel=1e-5)
    assert p.replace(eps=p.eps_min_single_cluster * (1 - 1e-9)).equilibrium_radii() == ()
    assert not p.replace(eps=p.eps_min_single_cluster * (1 - 1e-9)).single_cluster_exists


@pytest.mark.parametrize("L", [100.0, 200.0, 400.0, 800.0, 1600.0])
def test_r_min_scaling_and_eps_independence(L):
    p = Params(n_star=0.3, C=1.0, eps=0.5, L=L)
    assert p.r_min == pytest.approx((L**2 / (2 * math.pi * p.mu)) ** (1 / 3), rel=1e-14)
    # Minimum over eps of the stable root, by scanning eps: never below r_min, approaches it.
    stable = [p.replace(eps=e).equilibrium_radii()[-1] for e in np.linspace(0.5, 0.9, 5)]
    assert min(stable) > p.r_min
    assert p.replace(eps=0.7).r_min == p.r_min


def test_coexistence_window_paper_example():
    lo, hi = coexistence_window(8 / 9, 1.0, 0.25)
    assert lo == 1.0
    assert hi == pytest.approx(1.5, abs=0.03)
    assert naive_coexistence_window(8 / 9)[1] == pytest.approx(9.0, rel=1e-12)
    assert naive_coexistence_window(1.0)[1] == math.inf


@pytest.mark.parametrize("C,eps", [(1.0, 0.25), (10.0, 0.25), (0.3125, 0.3)])
def test_coexistence_window_edge_matches_eps_equals_ng_eq(C, eps):
    b = 8 / 9
    hi = coexistence_window(b, C, eps)[1]
    Params.from_physical(hi * (1 - 1e-9), b, C, eps, 100.0)  # inside: fine
    with pytest.raises(ValueError, match="eps"):
        Params.from_physical(hi * (1 + 1e-9), b, C, eps, 100.0)


def test_from_physical():
    p = Params.from_physical(1.2, 8 / 9, 1.0, 0.25, 100.0)
    assert p.n_star == pytest.approx((1 - 1 / 1.2) * 9 / 8, rel=1e-15)
    with pytest.raises(ValueError, match="force_ratio"):
        Params.from_physical(0.9, 8 / 9, 1.0, 0.25, 100.0)
    with pytest.raises(ValueError, match="force_ratio"):
        Params.from_physical(20.0, 8 / 9, 1.0, 0.25, 100.0)
    with pytest.raises(ValueError, match="b"):
        Params.from_physical(1.2, -1.0, 1.0, 0.25, 100.0)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"n_star": float("nan")}, "n_star"),
        ({"n_star": 0.0}, "n_star"),
        ({"n_star": 1.0}, "n_star"),
        ({"n_star": -0.1}, "n_star"),
        ({"C": 0.0}, "C"),
        ({"C": -1.0}, "C"),
        ({"C": float("inf")}, "C"),
        ({"eps": 0.0}, "eps"),
        ({"eps": 1.0}, "eps"),
        ({"eps": float("nan")}, "eps"),
        ({"L": 0.0}, "L"),
        ({"L": -5.0}, "L"),
        ({"L": float("inf")}, "L"),
        ({"eps": 0.04}, "eps"),  # eps <= ng_eq = 0.05
    ],
)
def test_invalid_params(kwargs, name):
    base = {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 500.0}
    base.update(kwargs)
    with pytest.raises(ValueError, match=name) as info:
        Params(**base)
    assert "allowed" in str(info.value) or "need" in str(info.value)


def test_invalid_types():
    with pytest.raises(TypeError, match="L"):
        Params(0.2, 0.3125, 0.3, "big")
    with pytest.raises(TypeError, match="n_star"):
        Params(True, 0.3125, 0.3, 100.0)


def test_frozen_and_summary():
    p = Params(0.2, 0.3125, 0.3, 500.0)
    with pytest.raises(AttributeError):
        p.L = 3.0
    s = p.summary()
    assert s["mu"] == p.mu and s["ng_eq"] == pytest.approx(0.05)
