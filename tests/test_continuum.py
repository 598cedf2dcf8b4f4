"""Continuum Ginzburg-Landau solver (sharpfront.continuum)."""

import numpy as np
import pytest

from sharpfront import Params
from sharpfront.continuum import (
    MAX_STIFFNESS_DT,
    ContinuumSolver,
    circle_field,
    front_profile,
    initial_upquench,
    planar_front_speed,
    reaction,
    reaction_stiffness,
    slab_field,
)
from sharpfront.trackers import SeriesTracker

P02 = Params(n_star=0.2, C=0.3125, eps=0.3, L=32.0)  # the paper's Fig. 2 model, ng_eq = 0.05


def test_conservation_round_off(rng):
    n0 = initial_upquench(P02, 32, rng, mean=0.23, amplitude=0.05, smoothing=2.0)
    s = ContinuumSolver(P02, 32)
    r = s.run(n0, 60.0)
    assert r.success and r.n_steps > 50
    assert np.max(np.abs(r.mass + r.ng - P02.eps)) < 1e-13
    assert np.ptp(r.ng) > 1e-3  # n_g really moved
    # with n_g held fixed the mass is not conserved (the option does what it says)
    s = ContinuumSolver(P02, 32, fixed_ng=0.06)
    r = s.run(n0, 60.0)
    assert np.all(r.ng == 0.06) and np.ptp(r.mass) > 1e-3


def test_uniform_field_is_the_ode_second_order():
    """A uniform field obeys dn/dt = phi(n, eps - n): compare with a tight solve_ivp solution."""
    from scipy.integrate import solve_ivp

    p = Params(n_star=0.2, C=1.0, eps=0.5, L=8.0)
    n0 = 0.26
    ref = solve_ivp(
        lambda t, y: reaction(y, p.eps - y[0], p), (0, 20.0), [n0], rtol=1e-12, atol=1e-14
    ).y[0, -1]
    errs = []
    for dt in (0.4, 0.2, 0.1):
        s = ContinuumSolver(p, 4, dim=1, dt=dt)
        r = s.run(np.full(4, n0), 20.0)
        errs.append(abs(r.final[0] - ref))
    assert errs[-1] < 1e-4
    assert 3.3 < errs[0] / errs[1] < 4.7 and 3.3 < errs[1] / errs[2] < 4.7  # BDF2: order 2
    s = ContinuumSolver(p, 4, dim=1, dt=0.1, scheme="imex-euler")
    e1 = abs(s.run(np.full(4, n0), 20.0).final[0] - ref)
    s = ContinuumSolver(p, 4, dim=1, dt=0.05, scheme="imex-euler")
    e2 = abs(s.run(np.full(4, n0), 20.0).final[0] - ref)
    assert 1.7 < e1 / e2 < 2.3  # Euler: order 1


def test_front_profile_is_stationary():
    p = Params(n_star=0.3, C=1.0, eps=0.5, L=8.0)
    x = np.linspace(-30, 30, 6001)
    n = front_profile(p, x)
    h = x[1] - x[0]
    nxx = (n[2:] - 2 * n[1:-1] + n[:-2]) / h**2
    res = nxx + reaction(n[1:-1], p.ng_eq, p)
    assert abs(front_profile(p, np.array([0.0]))[0] - 0.5) < 1e-12
    # phi has a kink at n*, so n''' jumps there and the 3-point stencil is only O(h) nearby
    away = np.abs(n[1:-1] - p.n_star) > 0.02
    assert np.max(np.abs(res[away])) < 1e-6
    # at the kink: O(h) stencil error (about h J / 6) with the jump of n''' = -phi'(n) n_x,
    # J = |n* - C ng_eq (1 - n*)| |n_x(n*)|, |n_x(n*)| = sqrt(n*^3 / 3)
    J = abs(p.n_star - p.C * p.ng_eq * (1 - p.n_star)) * np.sqrt(p.n_star**3 / 3)
    assert np.max(np.abs(res)) < h * J / 3
    assert np.all(np.diff(n) <= 0) and n[0] > 1 - 1e-3 and n[-1] < 1e-3
    # a slab built from it hardly moves at n_g = ng_eq
    q = p.replace(L=200.0)
    s = ContinuumSolver(q, 800, dim=1, fixed_ng=p.ng_eq)
    n0 = slab_field(q, 800, 100.0)
    r = s.run(n0, 50.0)
    assert np.max(np.abs(r.final - n0)) < 2e-4


def test_planar_front_speed_gives_mu():
    r"""Symmetric difference (v(+d) - v(-d)) / (2 d) = mu (1 + O(d^2)).

    At d = 0.1 ng_eq (n* = 0.3, C = 1) the one-sided speed is ~2 % off mu d (the planar speed is
    nonlinear in d), while the symmetric difference cancels the O(d) term; validation/mobility.py
    measured its O(d^2) remainder as ~0.09 (d/ng_eq)^2 ~ 1e-3 and the grid error at dx = 0.25 as
    a few 1e-4, so 3e-3 is a checkable bound that the one-sided estimate fails.
    """
    p = Params(n_star=0.3, C=1.0, eps=0.5, L=100.0)
    d = 0.1 * p.ng_eq
    vp, info = planar_front_speed(p, p.ng_eq + d, dx=0.25)
    vm, _ = planar_front_speed(p, p.ng_eq - d, dx=0.25)
    assert info["N"] * 0.25 == pytest.approx(info["L"])
    sym = (vp - vm) / (2 * d) / p.mu
    assert abs(sym - 1) < 3e-3
    assert vp / (p.mu * d) - 1 < -0.01 and vm / (-p.mu * d) - 1 > 0.01  # one-sided: > 1 % off


def test_width_scale_keeps_mobility_and_shrinks_nonlinearity():
    p = Params(n_star=0.3, C=1.0, eps=0.5, L=100.0)
    d = 0.1 * p.ng_eq
    vp, _ = planar_front_speed(p, p.ng_eq + d, dx=0.125, width_scale=0.5)
    vm, _ = planar_front_speed(p, p.ng_eq - d, dx=0.125, width_scale=0.5)
    assert abs((vp - vm) / (2 * d) / p.mu - 1) < 3e-3
    one_sided = vp / (p.mu * d) - 1
    assert -0.015 < one_sided < -0.005  # about half of the e = 1 value (-2 %)


def test_step_rule_guard_raises():
    s = ContinuumSolver(P02, 16)
    lam = s.stiffness0
    assert lam == pytest.approx(reaction_stiffness(P02, P02.eps, 1.0, (-0.05, 1.05)))
    assert s.dt * lam == pytest.approx(0.25)
    ContinuumSolver(P02, 16, dt=MAX_STIFFNESS_DT / lam)  # at the limit: accepted
    with pytest.raises(ValueError, match=r"dt = .* too large.*allowed range"):
        ContinuumSolver(P02, 16, dt=1.01 * MAX_STIFFNESS_DT / lam)
    # the rescaled model is stiffer by 1 / e^2
    s2 = ContinuumSolver(P02, 16, width_scale=0.5)
    assert s2.stiffness0 == pytest.approx(4 * lam, rel=1e-12) or s2.stiffness0 < 4 * lam


def test_unguarded_large_step_fails_silently():
    """The failure the guard prevents: lambda dt beyond 4/3 at the dilute state gives a wrong,
    non-diverging answer (dilute phase below zero, wrong n_g)."""
    p = P02.replace(L=200.0)
    n0 = slab_field(p, 400, 50.0, dim=1)
    good = ContinuumSolver(p, 400, dim=1).run(n0, 3000.0)
    bad = ContinuumSolver(p, 400, dim=1, dt=7.5, guard=False).run(n0, 3000.0)
    assert good.success and bad.success  # no blow-up either way
    assert good.final.min() > -1e-6
    assert bad.final.min() < -0.02
    assert abs(bad.ng[-1] - good.ng[-1]) > 0.01


def test_runtime_guard_halves_step():
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=32.0)
    s = ContinuumSolver(p, 32, dim=1)
    dt0 = s.dt
    n0 = np.full(32, 0.1)
    n0[:4] = -2.0  # far outside [0, 1]: stiffness 0.2 + 4 = 4.2
    r = s.run(n0, 10.0)
    assert r.success and r.dt_changes and s.dt < dt0
    lam = reaction_stiffness(p, p.eps - n0.mean(), 1.0, (-2.0, 1.0))
    assert r.dt_changes[0][1] * lam <= 0.25 + 1e-12


def test_determinism_and_restart(rng):
    seed = 7
    a = initial_upquench(P02, 32, np.random.default_rng(seed))
    b = initial_upquench(P02, 32, np.random.default_rng(seed))
    c = initial_upquench(P02, 32, np.random.default_rng(seed + 1))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert abs(a.mean() - 0.23) < 1e-12 and abs(a.std() - 0.05) < 1e-12
    r1 = ContinuumSolver(P02, 32).run(a, 30.0)
    r2 = ContinuumSolver(P02, 32).run(b, 30.0)
    assert np.array_equal(r1.final, r2.final) and np.array_equal(r1.ng, r2.ng)
    # restart from a snapshot reproduces the uninterrupted run bit for bit
    s = ContinuumSolver(P02, 32, dt=0.5)
    full = s.run(a, 40.0).final
    s = ContinuumSolver(P02, 32, dt=0.5)
    s.run(a, 20.0)
    s2 = ContinuumSolver.from_snapshot_arrays(s.snapshot_arrays(), P02, dt=0.5)
    assert np.array_equal(s2.run(None, 40.0).final, full)


def test_snapshots_and_trackers_hit_times():
    n0 = circle_field(P02, 32, 8.0)
    s = ContinuumSolver(P02, 32, dt=0.7)
    tr = SeriesTracker(2.5)
    r = s.run(n0, 10.0, snapshot_times=[1.0, 3.3, 10.0], trackers=[tr])
    assert sorted(r.snapshots) == [1.0, 3.3, 10.0]
    d = tr.as_arrays()
    assert np.allclose(d["t"], [0, 2.5, 5, 7.5, 10])
    assert np.all(d["clusters"] == 1) and np.all(d["holes"] == 0)
    assert abs(d["area"][0] - np.pi * 64) < 1.0
    assert np.allclose(d["ng"] + d["mass"], P02.eps)
    assert r.t[-1] == 10.0


def test_bad_input(rng):
    with pytest.raises(ValueError, match="N ="):
        ContinuumSolver(P02, 15)
    with pytest.raises(TypeError, match="N must be"):
        ContinuumSolver(P02, 16.0)
    with pytest.raises(ValueError, match="dim"):
        ContinuumSolver(P02, 16, dim=3)
    with pytest.raises(ValueError, match="scheme"):
        ContinuumSolver(P02, 16, scheme="rk4")
    with pytest.raises(ValueError, match="width_scale"):
        ContinuumSolver(P02, 16, width_scale=0.0)
    with pytest.raises(ValueError, match="fixed_ng"):
        ContinuumSolver(P02, 16, fixed_ng=-0.1)
    with pytest.raises(ValueError, match="dt ="):
        ContinuumSolver(P02, 16, dt=-1.0)
    with pytest.raises(TypeError, match="params"):
        ContinuumSolver({"n_star": 0.2}, 16)
    with pytest.raises(ValueError, match="mean"):
        initial_upquench(P02, 16, rng, mean=0.35)
    with pytest.raises(TypeError, match="rng"):
        initial_upquench(P02, 16, 42)
    with pytest.raises(ValueError, match="radius"):
        circle_field(P02, 16, 20.0)
    s = ContinuumSolver(P02, 16)
    with pytest.raises(ValueError, match="shape"):
        s.run(np.zeros((8, 8)), 1.0)
    with pytest.raises(ValueError, match="n0 is required"):
        s.run(None, 1.0)
    with pytest.raises(ValueError, match="t_end"):
        s.run(np.zeros((16, 16)), -1.0)


def test_model_params_outside_coexistence():
    """Beyond the coexistence window (eps < ng_eq) Params refuses, the continuum model runs and
    the precipitate evaporates into the uniform gas n = 0, n_g = eps."""
    from sharpfront.continuum import ModelParams

    with pytest.raises(ValueError):
        Params.from_physical(2.0, 8 / 9, 1.0, 0.25, 64.0)
    p = ModelParams.from_physical(2.0, 8 / 9, 1.0, 0.25, 64.0)
    assert p.n_star == pytest.approx(0.5625) and p.ng_eq > p.eps
    assert p.mu == pytest.approx(Params(0.5625, 9.0, 0.5, 64.0).mu / 9.0)
    r = ContinuumSolver(p, 128, dim=1).run(slab_field(p, 128, 12.0), 200.0)
    assert r.final.max() < 1e-3 and abs(r.ng[-1] - p.eps) < 1e-3
    with pytest.raises(ValueError, match="n_star"):
        ModelParams(1.2, 1.0, 0.25, 10.0)
    with pytest.raises(ValueError, match="force_ratio"):
        ModelParams.from_physical(0.9, 8 / 9, 1.0, 0.25, 10.0)


def test_observables_1d_slabs():
    p = Params(n_star=0.3, C=1.0, eps=0.5, L=200.0)
    n0 = np.maximum(slab_field(p, 800, 40.0, center=50.0), slab_field(p, 800, 30.0, center=150.0))
    s = ContinuumSolver(p, 800, dim=1)
    s.set_state(n0)
    o = s.observables()
    assert o["clusters"] == 2 and o["holes"] == 0
    assert abs(o["area"] - 70.0) <= 2 * s.dx
    assert o["ng"] + o["mass"] == pytest.approx(p.eps, abs=1e-14)
