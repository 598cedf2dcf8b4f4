"""The compiled stepper against the dense numpy reference, exact conservation, stability."""

import math

import naive_geometry as naive
import naive_stepper
import numpy as np
import pytest

from sharpfront.front import FrontState
from sharpfront.stepper import Flag, StepperState, default_dt


def _state(curves, windings, L, S=(), sign=()):
    fr = FrontState.from_curves(curves, L, winding=windings)
    st = StepperState(
        fr.points,
        fr.offsets,
        L * fr.winding.astype(float),
        np.array(S, float),
        np.array(sign, float),
    )
    return fr, st


def _curves_of(st):
    return [st.X[st.offsets[c] : st.offsets[c + 1]].copy() for c in range(st.offsets.size - 1)]


KW = dict(h_lo=0.0, h_hi=1e9, area_min=0.0)


def _scene(rng):
    L = 40.0
    a = naive.loop((5.0, 6.0), 4.0, 23, modes=[(2, 0.2, 0.1), (3, 0.05, 0.0)])
    b = naive.loop((25.0, 25.0), 6.0, 31, modes=[(4, 0.1, 0.0)])
    hole = naive.loop((25.0, 25.0), 2.0, 12, cw=True)
    rims, w = naive.stripe_rims(L, 12.0, 18.0, 19, amp_lo=0.8, q=1)
    curves = [a + rng.normal(0, 0.02, a.shape), b, hole, *rims]
    windings = [[0, 0], [0, 0], [0, 0], *w]
    return L, curves, windings


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_one_step_matches_dense_reference(closure, rng):
    L, curves, windings = _scene(rng)
    S = np.array([4.0, 1.5])
    sign = np.array([1.0, -1.0])
    fr, st = _state(curves, windings, L, S, sign)
    raw0 = float(np.sum(fr.signed_areas()) + np.pi * np.sum(sign * S))
    lin = 0.0 if closure == "area" else L * L / 0.8
    target = raw0 if closure == "area" else raw0 + 3.0  # reservoir: some imbalance
    dt = 0.3
    steps, flag, f, _, _ = st.advance(dt, 1, target=target, lin=lin, alpha=1e-6, **KW)
    assert steps == 1 and flag == Flag.DONE
    new, f0, Sn = naive.bgn_step(
        curves, windings, L, dt, target, lin, circles=(S, S, sign, np.zeros(2, bool)), alpha=1e-6
    )
    assert f == pytest.approx(f0, rel=1e-9, abs=1e-12)
    for X, X0 in zip(_curves_of(st), new):
        np.testing.assert_allclose(X, X0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(st.S, Sn, rtol=1e-12)


def test_bdf2_step_matches_dense_reference(rng):
    L, curves, windings = _scene(rng)
    S = np.array([4.0, 1.5])
    sign = np.array([1.0, -1.0])
    fr, st = _state(curves, windings, L, S, sign)
    target = float(np.sum(fr.signed_areas()) + np.pi * np.sum(sign * S))
    st.advance(0.2, 1, target=target, lin=0.0, **KW)  # first step: backward Euler
    prev = _curves_of(st)
    prevS = st.S.copy()
    X1 = [c.copy() for c in _curves_of(st)]
    # second step with a different size: variable-step BDF2, omega = 0.3 / 0.2
    Xm1 = [st.Xp[st.offsets[c] : st.offsets[c + 1]].copy() for c in range(len(curves))]
    Sm1 = st.Sp.copy()
    steps, flag, f, _, _ = st.advance(
        0.3, 1, target=target, lin=0.0, x_safe=np.inf, q_safe=np.inf, **KW
    )
    assert steps == 1
    new, f0, Sn = naive.bgn_step(
        X1,
        windings,
        L,
        0.3,
        target,
        0.0,
        prev=Xm1,
        omega=1.5,
        circles=(prevS, Sm1, sign, np.ones(2, bool)),
        alpha=1e-6,
    )
    assert f == pytest.approx(f0, rel=1e-9)
    for X, X0 in zip(_curves_of(st), new):
        np.testing.assert_allclose(X, X0, atol=1e-9)
    np.testing.assert_allclose(st.S, Sn, rtol=1e-12)
    del prev


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_conservation_round_off_1e5_steps(closure, rng):
    """A/L^2 + n_g (reservoir) or A (area) stays fixed to 1e-12 relative over 10^5 steps."""
    L = 30.0
    mu, ng_eq, eps = 3.0, 0.05, 0.3
    a = naive.loop((8.0, 8.0), 6.0, 24, modes=[(2, 0.3, 0.0)])
    fr, st = _state([a], [[0, 0]], L)
    L2 = L * L
    if closure == "area":
        target, lin = float(np.sum(fr.signed_areas())), 0.0
    else:
        target, lin = L2 * (eps - ng_eq), L2 / mu
    vals = []
    f = 0.0
    for _ in range(10):
        steps, flag, f, _, _ = st.advance(0.05, 10_000, target=target, lin=lin, **KW)
        assert steps == 10_000 and flag == Flag.DONE
        A = float(np.sum(FrontState(st.X, st.offsets, L).signed_areas()))
        vals.append(A / L2 + ng_eq + f / mu if closure == "reservoir" else A)
    vals = np.array(vals)
    ref = eps if closure == "reservoir" else target
    assert np.max(np.abs(vals - ref)) <= 1e-12 * abs(ref)
    assert np.all(np.isfinite(st.X))


def test_regular_polygon_is_stationary_under_area_closure():
    m, r = 64, 5.0
    fr, st = _state([naive.loop((10.0, 10.0), r, m)], [[0, 0]], 40.0)
    target = float(fr.signed_areas()[0])
    steps, flag, f, _, _ = st.advance(10.0, 50, target=target, lin=0.0, **KW)
    np.testing.assert_allclose(st.X, fr.points, atol=1e-11)
    # f balances the scheme's curvature: the turning angle per unit length, (2 pi/m) / h
    h = 2 * r * math.sin(math.pi / m)
    assert f == pytest.approx((2 * math.pi / m) / h, rel=1e-12)
    # without the turning correction: the BGN curvature 1/(r cos(pi/m))
    st2 = _state([naive.loop((10.0, 10.0), r, m)], [[0, 0]], 40.0)[1]
    _, _, f2, _, _ = st2.advance(10.0, 5, target=target, lin=0.0, turning=False, **KW)
    assert f2 == pytest.approx(1.0 / (r * math.cos(math.pi / m)), rel=1e-12)


def test_large_step_stability_flower():
    """Flower k=6, a=0.4 at dt = 1000 x h^2/2 for 200 steps: finite, no reversed segments,
    area kept, perimeter decreasing, spacing ratio <= 3."""
    m = 192
    fr, st = _state([naive.flower((20.0, 20.0), 8.0, 6, 0.4, m)], [[0, 0]], 40.0)
    h = float(np.mean(fr.perimeters()) / m)
    target = float(fr.signed_areas()[0])
    dt = 1000 * h * h / 2
    P = [fr.perimeters()[0]]
    for _ in range(20):
        steps, flag, f, _, _ = st.advance(dt, 10, target=target, lin=0.0, **KW)
        assert flag == Flag.DONE and steps == 10
        cur = FrontState(st.X, st.offsets, 40.0)
        P.append(cur.perimeters()[0])
        assert abs(cur.signed_areas()[0] - target) < 1e-12 * target
    assert np.all(np.diff(P) < 0)
    seg = np.linalg.norm(np.diff(np.vstack([st.X, st.X[:1]]), axis=0), axis=1)
    assert seg.max() / seg.min() < 3.0


def test_flags_remesh_small_loop_and_bad_dt():
    fr, st = _state([naive.loop((10.0, 10.0), 3.0, 32)], [[0, 0]], 40.0)
    target = float(fr.signed_areas()[0])
    h = 2 * np.pi * 3.0 / 32
    steps, flag, *_ = st.advance(
        0.1, 10, target=target, lin=0.0, h_lo=0.0, h_hi=0.5 * h, area_min=0.0
    )
    assert steps == 1 and flag == Flag.REMESH
    steps, flag, f, d, curve = st.advance(
        0.1, 10, target=target, lin=0.0, h_lo=0.0, h_hi=1e9, area_min=100.0
    )
    assert flag == Flag.SMALL_LOOP and curve == 0
    with pytest.raises(ValueError, match="dt"):
        st.advance(0.0, 1, target=target, lin=0.0, **KW)
    with pytest.raises(ValueError, match="n_steps"):
        st.advance(0.1, 0, target=target, lin=0.0, **KW)


def test_circle_vanish_flag_does_not_commit():
    fr, st = _state([naive.loop((10.0, 10.0), 5.0, 32)], [[0, 0]], 40.0, [0.01], [1.0])
    target = float(fr.signed_areas()[0]) + np.pi * 0.01
    X0 = st.X.copy()
    steps, flag, *_ = st.advance(1.0, 5, target=target, lin=0.0, **KW)
    assert steps == 0 and flag == Flag.CIRCLE_VANISH
    np.testing.assert_array_equal(st.X, X0)


def test_default_dt_rule():
    assert default_dt(0.5, math.inf) == pytest.approx(25.0)
    assert default_dt(0.5, 10.0) == pytest.approx(0.5)
    assert default_dt(0.5, 0.1) == pytest.approx(0.125)
    assert default_dt(0.5, 10.0, f=-100.0) == pytest.approx(0.005)  # h / |f|


@pytest.mark.parametrize("m", [12, 40])
def test_turning_correction_gives_exact_area_rate(m):
    """With f = 0 a closed loop loses area at exactly 2 pi (discrete Gauss-Bonnet) up to the
    O(dt) error of one backward-Euler step; without the correction the rate is off by
    2 m tan(pi/m) / (2 pi) - 1 = O(1/m^2)."""
    fr, _ = _state([naive.loop((0.0, 0.0), 3.0, m)], [[0, 0]], 100.0)
    A0 = fr.signed_areas()[0]
    errs = {}
    for turning in (True, False):
        for dt in (1e-3, 5e-4):
            st = _state([naive.loop((0.0, 0.0), 3.0, m)], [[0, 0]], 100.0)[1]
            # lin huge, target 0: f = -A/lin ~ 1e-28, i.e. zero
            st.advance(dt, 1, target=0.0, lin=1e30, turning=turning, **KW)
            A1 = FrontState(st.X, st.offsets, 100.0).signed_areas()[0]
            errs[turning, dt] = (A1 - A0) / dt / (-2 * np.pi) - 1
    # corrected: error O(dt), halves with dt, below 1e-3 relative at dt = 1e-3
    assert abs(errs[True, 1e-3]) < 1e-3
    assert errs[True, 1e-3] / errs[True, 5e-4] == pytest.approx(2.0, rel=0.05)
    # uncorrected: the O(1/m^2) bias of the BGN curvature on a regular polygon
    bias = 2 * m * math.tan(math.pi / m) / (2 * math.pi) - 1
    assert errs[False, 5e-4] == pytest.approx(bias, rel=0.05)


def test_too_far_flag():
    """step_max limits the normal displacement of one step (the step is not committed)."""
    fr, st = _state([naive.loop((10.0, 10.0), 3.0, 32)], [[0, 0]], 40.0)
    target = float(fr.signed_areas()[0]) * 1.5  # area closure to a larger area: fast growth
    X0 = st.X.copy()
    steps, flag, f, d, _ = st.advance(1.0, 3, target=target, lin=0.0, step_max=0.1, **KW)
    assert steps == 0 and flag == Flag.TOO_FAR and d > 0.1
    np.testing.assert_array_equal(st.X, X0)
    # (the area closure imposes the jump in one step whatever dt); at the current area the
    # loop hardly moves and the steps pass
    t0 = float(fr.signed_areas()[0])
    steps, flag, *_ = st.advance(0.01, 3, target=t0, lin=0.0, step_max=0.1, **KW)
    assert steps == 3 and flag == Flag.DONE


def test_displacement_budget_is_never_exceeded(rng):
    """With a proximity budget (finite step_max) the committed steps' normal displacements
    (numpy reference, naive_speed) sum to at most ``budget``; the chunk stops with BUDGET
    either before a step that would exceed it (not committed) or when one more step like the
    last would; the reported displacement and rate are those of the committed steps."""
    import naive_speed

    L, curves, windings = _scene(rng)
    fr, st = _state(curves, windings, L)
    target = float(np.sum(fr.signed_areas()))
    for budget in (0.05, 0.13, 0.3):
        ref = st.copy()
        steps, flag, f, disp, _ = st.advance(
            0.02, 400, target=target, lin=0.0, budget=budget, step_max=budget, **KW
        )
        assert flag == Flag.BUDGET and 2 <= steps < 400
        # redo the committed steps one by one without a budget: the same states
        incs = []
        for _ in range(steps):
            X0 = ref.X.copy()
            ref.advance(0.02, 1, target=target, lin=0.0, **KW)
            incs.append(naive_speed.normal_displacement(X0, ref.X, ref.offsets, ref.shift))
        np.testing.assert_array_equal(ref.X, st.X)
        assert sum(incs) <= budget
        assert disp == pytest.approx(sum(incs), rel=1e-12) and st.disp_done == disp
        assert st.disp_rate == pytest.approx(incs[-1] / 0.02, rel=1e-12)
        assert st.near_budget and sum(incs) + incs[-1] > budget
        # the next step (same dt) does exceed the budget or comes close to it: not vacuous
        X0 = ref.X.copy()
        ref.advance(0.02, 1, target=target, lin=0.0, **KW)
        assert sum(incs) + naive_speed.normal_displacement(X0, ref.X, ref.offsets, ref.shift) > (
            0.8 * budget
        )
    # a remaining budget smaller than the next step: nothing committed, flag BUDGET
    X0 = st.X.copy()
    steps, flag, f, disp, _ = st.advance(
        0.02, 5, target=target, lin=0.0, budget=1e-9, step_max=0.3, **KW
    )
    assert steps == 0 and flag == Flag.BUDGET and st.near_budget and st.disp_done == 0.0
    np.testing.assert_array_equal(st.X, X0)


def test_reused_strain_gives_identical_steps(rng):
    """``reuse_strain`` (the run loop's chunk-to-chunk reuse of the per-curve BDF2 switch data)
    changes nothing: one-step chunks with and without it, and a multi-step chunk, give the
    same markers bit for bit; after ``Xp`` is replaced the cache is not used."""
    L, curves, windings = _scene(rng)
    fr, a = _state(curves, windings, L)
    target = float(np.sum(fr.signed_areas()))
    b, c = a.copy(), a.copy()
    kw = dict(target=target, lin=0.0, **KW)
    for _ in range(12):
        a.advance(0.05, 1, reuse_strain=True, **kw)
        b.advance(0.05, 1, **kw)
    c.advance(0.05, 12, **kw)
    assert a._strain is not None and a._strain[1] is a.X  # the cache was live
    np.testing.assert_array_equal(a.X, b.X)
    np.testing.assert_array_equal(a.X, c.X)
    # replacing Xp (as the Simulation's remesh does) invalidates the cache
    a.Xp = a.X - 0.5 * (a.X - a.Xp)
    b.Xp = b.X - 0.5 * (b.X - b.Xp)
    assert a._strain[2] is not a.Xp  # stale: recomputed, not read
    a.advance(0.05, 1, reuse_strain=True, **kw)
    b.advance(0.05, 1, **kw)
    np.testing.assert_array_equal(a.X, b.X)


def test_curve_summary_describes_returned_markers(rng):
    """``curve_area``/``curve_perimeter``/``curve_box`` after a chunk are those of the returned
    markers (numpy reference), also when the chunk's last step tried was not committed (it
    stopped on the budget); a call that commits nothing keeps them; a fresh state has none."""
    import naive_stepper

    L, curves, windings = _scene(rng)
    fr, st = _state(curves, windings, L, [4.0], [1.0])
    assert not st.summary_ok
    target = float(np.sum(fr.signed_areas())) + np.pi * 4.0
    kw = dict(target=target, lin=0.0, **KW)

    def check(s):
        a, p, b = naive_stepper.curve_summary(s.X, s.offsets, s.shift)
        scale = np.abs(s.X).max() * p  # size of the shoelace terms
        np.testing.assert_allclose(s.curve_area, a, rtol=0, atol=1e-13 * scale.max())
        np.testing.assert_allclose(s.curve_perimeter, p, rtol=1e-13)
        np.testing.assert_array_equal(s.curve_box, b)

    steps, flag, *_ = st.advance(0.05, 3, **kw)
    assert steps == 3 and st.summary_ok
    check(st)
    # BDF2 steps, then a budget rejection after some committed steps
    steps, flag, *_ = st.advance(0.05, 400, budget=0.2, step_max=0.2, **kw)
    assert flag == Flag.BUDGET and 1 <= steps < 400 and st.summary_ok
    check(st)
    # the trial step was not committed, the markers moved only by the committed ones
    area0 = st.curve_area.copy()
    steps, flag, *_ = st.advance(0.05, 5, budget=1e-9, step_max=0.3, **kw)
    assert steps == 0 and st.summary_ok
    np.testing.assert_array_equal(st.curve_area, area0)
    check(st)
    cp = st.copy()
    assert cp.summary_ok and cp.curve_area is not st.curve_area
    check(cp)
    # reservoir closure, one step: area sum + lin f matches the target exactly (the closure)
    lin = L * L / 0.8
    st2 = _state(curves, windings, L)[1]
    steps, flag, f, *_ = st2.advance(0.1, 1, target=target + 5.0, lin=lin, **KW)
    assert steps == 1 and st2.summary_ok
    check(st2)
    assert np.sum(st2.curve_area) + lin * f == pytest.approx(target + 5.0, rel=1e-13)


def test_summary_validity_follows_the_markers(rng):
    """``summary_ok`` holds only for the X array the summary was made for: replacing ``X``
    voids it; ``set_summary`` declares one for the current X (shapes checked); assigning
    False discards it and assigning True is refused (a stale summary cannot be revived)."""
    L, curves, windings = _scene(rng)
    fr, st = _state(curves, windings, L, [4.0], [1.0])
    target = float(np.sum(fr.signed_areas())) + np.pi * 4.0
    st.advance(0.05, 2, target=target, lin=0.0, **KW)
    assert st.summary_ok
    st.X = st.X.copy()  # same values, another array: the summary no longer vouches for it
    assert not st.summary_ok
    n = st.offsets.size - 1
    with pytest.raises(ValueError, match="box"):
        st.set_summary(np.zeros(n), np.zeros(n), np.zeros((n, 3)))
    a, p, b = st.curve_area.copy(), st.curve_perimeter.copy(), st.curve_box.copy()
    st.set_summary(a, p, b)
    assert st.summary_ok
    np.testing.assert_array_equal(st.curve_box, b)
    with pytest.raises(ValueError, match="summary_ok"):
        st.summary_ok = True
    st.summary_ok = False
    assert not st.summary_ok
    assert not st.copy().summary_ok


def test_rejected_step_leaves_state_bit_for_bit(rng):
    """A step that is not committed (budget, per-curve limit, too far) leaves X and Xp exactly
    as they were (the chunk commits curve by curve and undoes a rejected step)."""
    L, curves, windings = _scene(rng)
    fr, st = _state(curves, windings, L)
    target = float(np.sum(fr.signed_areas()))
    kw = dict(target=target, lin=0.0, **KW)
    st.advance(0.05, 2, **kw)  # some history (BDF2 next)
    for extra in (
        dict(budget=1e-9, step_max=0.3),
        dict(step_max=1e-9),
        dict(step_max=0.3, curve_limits=np.full(len(curves), 1e-9)),
    ):
        X0, Xp0 = st.X.copy(), st.Xp.copy()
        steps, flag, *_ = st.advance(0.05, 3, **kw, **extra)
        assert steps == 0 and flag in (Flag.BUDGET, Flag.TOO_FAR)
        np.testing.assert_array_equal(st.X, X0)
        np.testing.assert_array_equal(st.Xp, Xp0)
    # and the next committed step is the one an untouched copy takes
    ref = st.copy()
    st.advance(0.05, 1, **kw)
    ref.advance(0.05, 1, **kw)
    np.testing.assert_array_equal(st.X, ref.X)


def _lane_scene(rng, n_same=11):
    """Closed loops for the lane-parallel solve: ``n_same`` loops of 32 markers (one full batch
    and a partial one), three of 5 (turning angles where tan(phi/2) > 0.66: Cephes' reduced
    range), two of 9 and one of 3 (never in a batch), plus a wrapping stripe (never in a
    batch)."""
    L = 60.0
    curves, windings = [], []
    for j in range(n_same):
        cx, cy = 6.0 + 9.0 * (j % 6), 6.0 + 9.0 * (j // 6)
        c = naive.loop((cx, cy), 2.5 + 0.15 * j, 32, modes=[(2, 0.1, 0.3 * j), (3, 0.05, 0.0)])
        curves.append(c + rng.normal(0, 0.01, c.shape))
        windings.append([0, 0])
    for j, (m, r) in enumerate([(5, 1.0), (5, 1.3), (5, 0.8), (9, 1.2), (9, 2.0), (3, 1.0)]):
        curves.append(naive.loop((5.0 + 8.0 * j, 40.0), r, m, cw=j == 1, phase0=0.2 * j))
        windings.append([0, 0])
    rims, w = naive.stripe_rims(L, 48.0, 54.0, 40, amp_lo=0.5, q=1)
    return L, curves + list(rims), windings + list(w)


def test_lane_batches_match_dense_reference(rng):
    """A front whose loops go through the lane-parallel solve (full and partial batches of
    equal marker count, BE then variable-step BDF2) matches the dense numpy reference."""
    L, curves, windings = _lane_scene(rng)
    fr, st = _state(curves, windings, L)
    target = float(np.sum(fr.signed_areas()))
    steps, flag, f, _, _ = st.advance(0.2, 1, target=target, lin=0.0, alpha=1e-6, **KW)
    assert steps == 1 and flag == Flag.DONE
    new, f0, _ = naive.bgn_step(curves, windings, L, 0.2, target, 0.0, alpha=1e-6)
    assert f == pytest.approx(f0, rel=1e-9, abs=1e-12)
    for X, X0 in zip(_curves_of(st), new):
        np.testing.assert_allclose(X, X0, rtol=0, atol=1e-9)
    X1 = _curves_of(st)
    Xm1 = [st.Xp[st.offsets[c] : st.offsets[c + 1]].copy() for c in range(len(curves))]
    lin = L * L / 0.8
    steps, flag, f, _, _ = st.advance(
        0.3, 1, target=target + 2.0, lin=lin, alpha=1e-6, x_safe=np.inf, q_safe=np.inf, **KW
    )
    assert steps == 1
    new, f0, _ = naive.bgn_step(
        X1, windings, L, 0.3, target + 2.0, lin, prev=Xm1, omega=1.5, alpha=1e-6
    )
    assert f == pytest.approx(f0, rel=1e-9, abs=1e-12)
    for X, X0 in zip(_curves_of(st), new):
        np.testing.assert_allclose(X, X0, rtol=0, atol=1e-9)


@pytest.mark.parametrize("turn", [True, False])
def test_lane_solve_equals_per_curve_solve(turn, rng):
    """``_solve_lanes`` gives the per-curve solve's X*, displacements and area coefficients up
    to rounding, for lanes of different marker counts (padded rows) mixing backward Euler and
    BDF2, and each curve's lengths and area (numpy); a batch with a turning angle in the arctan2
    branch (cos <= -0.9), and every batch without the turning-angle curvature, is solved per
    curve (bit for bit)."""
    from sharpfront import _stepper_kernels as K

    ms = [30, 32, 35, 32, 31, 38, 32, 33]
    curves = [
        naive.loop((6.0 + 9.0 * j, 6.0), 2.5 + 0.2 * j, m, modes=[(2, 0.1, 0.3 * j)])
        for j, m in enumerate(ms)
    ]
    curves = [c + rng.normal(0, 0.01, c.shape) for c in curves]
    prev = [c + rng.normal(0, 0.02, c.shape) for c in curves]
    # a zigzag loop of 32 markers: turning angles beyond 154 degrees
    zz = naive.loop((30.0, 30.0), 3.0, 32)
    zz[5] = zz[4] + 0.9 * (zz[4] - zz[5])
    t = np.diff(np.vstack([zz, zz[:1]]), axis=0)
    t /= np.linalg.norm(t, axis=1)[:, None]
    assert np.min(np.sum(t * np.roll(t, 1, axis=0), axis=1)) <= -0.9
    X = np.vstack(curves + [zz])
    Xp = np.vstack(prev + [zz])
    offsets = np.concatenate([[0], np.cumsum(ms + [32])])
    has_prev = np.array([0, 1, 1, 1, 1, 0, 1, 1, 1], np.int64)  # (backward Euler with and without)
    lom = np.array([0.0, 1.2, 0.0, 0.8, 1.5, 0.0, 2.0, 1.0])
    laa = np.where(lom > 0, (1 + 2 * lom) / (1 + lom), 1.0)
    lbb = np.where(lom > 0, lom * lom / (1 + lom), 0.0)
    dt = 0.15
    M = X.shape[0]
    mb = 38
    pk = np.empty((mb + 3) * K.NPK * K.NL)
    zl = np.empty((mb + 1) * K.NZ * K.NL)
    lp, acc = np.empty(K.NLP * K.NL), np.empty(K.NACC * K.NL)
    pa = np.empty((mb + 3) * K.NPA * K.NL)
    for batch in (np.arange(8), np.array([8, 1, 2]), np.array([0, 4])):
        nb = batch.size
        Xs1, V1, cw1 = np.zeros((M, 2)), np.zeros((M, 4)), np.zeros((9, K.NCW))
        Xs2, V2, cw2 = np.zeros((M, 2)), np.zeros((M, 4)), np.zeros((9, K.NCW))
        scr = np.empty((mb, K.NSCR))
        m_batch = int(np.max(np.diff(offsets)[batch]))
        K._solve_lanes(
            X, Xp, offsets, has_prev, batch, nb, m_batch, lom[:nb], laa[:nb], lbb[:nb], dt, turn,
            1e-6, Xs1, V1, scr, pk, zl, lp, acc, cw1, True, True, pa,
        )  # fmt: skip
        # the curves' lengths (X, and Xp where there is a previous step) and areas (numpy)
        for c in batch:
            P = X[offsets[c] : offsets[c + 1]]
            Pp = Xp[offsets[c] : offsets[c + 1]] if has_prev[c] else P
            ln = np.sum(np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1))
            lnp = np.sum(np.linalg.norm(np.roll(Pp, -1, axis=0) - Pp, axis=1))
            ar = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
            np.testing.assert_allclose(cw1[c, K.CW_LEN : K.CW_LAREA + 1], [ln, lnp, ar], rtol=1e-13)
            got = K._curve_len_area(X, Xp, offsets[c], offsets[c + 1], 0.0, 0.0, has_prev[c])
            np.testing.assert_array_equal(cw1[c, K.CW_LEN : K.CW_LAREA + 1], got)
        for q, c in enumerate(batch):
            cw2[c, :3] = K._solve_curve(
                X, Xp, offsets[c], offsets[c + 1] - offsets[c], 0.0, 0.0, lom[q], laa[q],
                lbb[q], dt, turn, 1e-6, Xs2, V2, scr,
            )  # fmt: skip
        rows = np.concatenate([np.arange(offsets[c], offsets[c + 1]) for c in batch])
        if not turn or 8 in batch:  # (without turning angles: per curve, too)
            np.testing.assert_array_equal(V1[rows], V2[rows])
            np.testing.assert_array_equal(Xs1[rows], Xs2[rows])
            np.testing.assert_array_equal(cw1[batch, :3], cw2[batch, :3])
        else:
            np.testing.assert_allclose(Xs1[rows], Xs2[rows], rtol=0, atol=1e-13)
            scale = np.abs(V2[rows]).max()
            np.testing.assert_allclose(V1[rows], V2[rows], rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(cw1[batch, :3], cw2[batch, :3], rtol=1e-11, atol=1e-12)


def test_lane_plan_batches():
    """``_lane_plan`` puts every closed curve of 4 to 512 markers in exactly one batch, in
    ascending marker count, at most NL per batch, the largest at most 1.25 x the smallest + 2;
    wrapping, tiny and huge curves stay out."""
    from sharpfront import _stepper_kernels as K

    rng = np.random.default_rng(5)
    m = rng.integers(3, 700, 300)
    m[:40] = 32
    offsets = np.concatenate([[0], np.cumsum(m)])
    shift = np.zeros((m.size, 2))
    shift[rng.choice(m.size, 10, replace=False), 0] = 50.0
    lanes = np.empty(m.size, np.int64)
    bounds = np.empty(m.size + 1, np.int64)
    bm = np.empty(m.size, np.int64)
    nb, mmax = K._lane_plan(offsets, shift, lanes, bounds, bm)
    able = (m >= 4) & (m <= 512) & (shift[:, 0] == 0)
    got = lanes[: bounds[nb]]
    assert sorted(got.tolist()) == np.flatnonzero(able).tolist()
    assert np.all(np.diff(m[got]) >= 0)
    for b in range(nb):
        mb = m[lanes[bounds[b] : bounds[b + 1]]]
        assert 1 <= mb.size <= K.NL and bm[b] == mb.max() and mb.max() <= 1.25 * mb.min() + 2
    assert mmax == bm[:nb].max()


def test_vector_arctan_against_numpy():
    """``_atan_sel`` (branch-free Cephes atan, used by the lane solve's turning angle) is within
    2 ulp of numpy's arctan over the whole range, and odd."""
    from numba import njit

    from sharpfront import _stepper_kernels as K

    @njit(cache=False)
    def atan_all(x, out):
        for i in range(x.size):
            out[i] = K._atan_sel(x[i])

    x = np.concatenate(
        [np.linspace(-6.0, 6.0, 200001), np.geomspace(1e-12, 1e12, 20001), [0.0, 0.66, 2.4142]]
    )
    x = np.concatenate([x, -x])
    out = np.empty_like(x)
    atan_all(x, out)
    ref = np.arctan(x)
    assert np.all(np.abs(out - ref) <= 2 * np.spacing(np.abs(ref)) + 1e-300)
    np.testing.assert_array_equal(out[: x.size // 2], -out[x.size // 2 :])


_VECTOR_PROBE = """
import re, sys
import numpy as np
sys.path.insert(0, {tests!r})
from sharpfront import _stepper_kernels as K
import test_stepper as T
try:  # only to compile both solves on real batches (the test itself checks the values)
    T.test_lane_solve_equals_per_curve_solve(True, np.random.default_rng(1))
except AssertionError:
    pass
packed = re.compile(
    r"\\bv(?:fmadd|fmsub|fnmadd|fnmsub)\\w*pd\\s+[^\\n]*%[yz]mm|\\bv(?:mul|add|sub|div)pd\\s+[^\\n]*%[yz]mm"
)
counts = [len(packed.findall(a)) for f in (K._solve_lanes, K._solve_curve) for a in f.inspect_asm().values()]
print("PACKED", *counts)
"""


@pytest.mark.slow
def test_lane_solve_is_vectorised(tmp_path):
    """The lane solve's speed rests on LLVM vectorising its lane loops (results do not): in a
    fresh process (numba disables inspection of cached code) the compiled ``_solve_lanes`` holds
    packed-double AVX arithmetic on ymm/zmm registers, the per-curve ``_solve_curve`` none (so
    the pattern does not match scalar code). Skipped on a CPU without AVX2."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import llvmlite.binding as ll

    if not ll.get_host_cpu_features().get("avx2", False):
        pytest.skip("no AVX2 on this CPU")
    tests = str(Path(__file__).resolve().parent)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run(
        [sys.executable, "-c", _VECTOR_PROBE.format(tests=tests)], env=env, capture_output=True,
        text=True, timeout=600, check=True,
    )  # fmt: skip
    line = [s for s in out.stdout.splitlines() if s.startswith("PACKED")][-1]
    lanes, scalar = (int(x) for x in line.split()[1:])
    assert scalar == 0
    assert lanes >= 50, f"only {lanes} packed-double vector instructions in _solve_lanes"


def test_lane_post_equals_per_curve_scan(rng):
    """``_lane_post`` (the vectorised checks of the lane-solved curves after the closure) gives
    ``_curve_scan``'s strain, segment bounds, length, displacements and reversed-segment flag
    of the new markers ``U = X + V0 + f V1``, for lanes of different marker counts (padded
    rows), backward Euler and BDF2 (X* from the extrapolation), a reversed segment: the same
    terms, equal up to the last bits (LLVM may fuse the products of a difference like
    ``dx cy - dy cx`` into a multiply-add differently in vector and scalar code); the numpy
    reference (``naive_stepper.curve_scan``) within 1e-12, the box exactly."""
    from sharpfront import _stepper_kernels as K

    ms = [30, 32, 35, 32, 31, 38, 32, 33]
    curves = [
        naive.loop((6.0 + 9.0 * j, 6.0), 2.5 + 0.2 * j, m, modes=[(3, 0.1, 0.4 * j)])
        for j, m in enumerate(ms)
    ]
    X = np.vstack([c + rng.normal(0, 0.01, c.shape) for c in curves])
    Xp = X + rng.normal(0, 0.02, X.shape)
    offsets = np.concatenate([[0], np.cumsum(ms)])
    has_prev = np.array([0, 1, 1, 1, 1, 0, 1, 1], np.int64)
    lom = np.array([0.0, 1.2, 0.0, 0.8, 1.5, 0.0, 2.0, 1.0])
    lanes = np.arange(8)
    lm = np.array(ms, np.int64)
    m = max(ms)
    # displacements on a 2^-30 grid and f = 0.375: f V1 is exact, so numpy's X + V0 + f V1
    # is the compiled (possibly fused) one
    V = np.round(rng.normal(0, 0.05, (X.shape[0], 4)) * 2.0**30) / 2.0**30
    V[offsets[2] + 5, :2] = X[offsets[2] + 6] - X[offsets[2] + 5]  # marker 5 passes marker 6
    V[offsets[2] + 5, 2:] = 0.0
    f = 0.375
    pk = np.zeros((m + 3) * K.NPK * K.NL)
    pa = np.zeros((m + 3) * K.NPA * K.NL)
    lp = np.zeros(K.NLP * K.NL)
    ps = np.zeros(K.NPS * K.NL)
    for q in range(8):
        lp[K.LP_OM * K.NL + q] = lom[q]
        lp[K.LP_LAST * K.NL + q] = ms[q] - 1.0
    K._lane_pack(X, Xp, offsets, has_prev, lanes, lm, m, 8, pk)
    K._lane_extrap(pk, lp, m, 8)
    for q in range(8):  # pa row r holds marker (r - 1) mod m_l
        idx = offsets[q] + (np.arange(m + 3) - 1) % ms[q]
        for f_ in range(4):
            pa[(np.arange(m + 3) * K.NPA + K.PA_V + f_) * K.NL + q] = V[idx, f_]
    K._lane_post(pk, pa, lp, ps, m, 8, f)
    got = ps.reshape(K.NPS, K.NL)
    U = X + V[:, :2] + f * V[:, 2:]
    bads = []
    for q in range(8):
        o0, o1 = offsets[q], offsets[q + 1]
        rows = np.arange(1, ms[q] + 1)
        Xs = np.c_[
            pk[(rows * K.NPK + K.PK_XS) * K.NL + q], pk[(rows * K.NPK + K.PK_XS + 1) * K.NL + q]
        ]
        if lom[q] == 0.0:
            np.testing.assert_array_equal(Xs, X[o0:o1])
        XsF = np.zeros_like(X)
        XsF[o0:o1] = Xs
        st, smin, smax, per, dmax2, dn2, bad = K._curve_scan(U, X, XsF, o0, ms[q], 0.0, 0.0, True)
        lane = got[:, q]
        vals = [np.sqrt(lane[K.PS_ST2]), *lane[[K.PS_SMIN, K.PS_SMAX, K.PS_PER, K.PS_DMAX2]]]
        vals.append(lane[K.PS_DN2])
        np.testing.assert_allclose(vals, [st, smin, smax, per, dmax2, dn2], rtol=1e-14, atol=0)
        assert (lane[K.PS_BAD] != 0.0) == bad
        ref = naive_stepper.curve_scan(U[o0:o1], X[o0:o1], Xs)
        np.testing.assert_allclose(vals, ref[:6], rtol=1e-12, atol=0)
        assert ref[6] == bad
        np.testing.assert_array_equal(lane[K.PS_BOX : K.PS_BOX + 4], ref[7])
        bads.append(bad)
    assert bads == [False, False, True, False, False, False, False, False]


def test_lane_plan_is_kept_while_offsets_and_shift_hold(rng):
    """``StepperState._lane_plan`` is reused while ``offsets`` and ``shift`` hold the same
    values (also as new arrays) and recomputed when either changes (also in place)."""
    L, curves, windings = _scene(rng)
    _, st = _state(curves, windings, L)
    p1 = st._lane_plan()
    assert st._lane_plan() is p1
    st.offsets = st.offsets.copy()
    assert st._lane_plan() is p1
    st.shift[1, 0] = 1.0  # (a closed curve now counts as wrapping: no lane)
    p2 = st._lane_plan()
    assert p1[6][0] == 3 and p2[6][0] == 2  # (three closed curves of 12, 23, 31 markers)
    st.shift[1, 0] = 0.0
    assert st._lane_plan()[6][0] == 3
