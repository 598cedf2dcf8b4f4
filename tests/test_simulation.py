"""Simulation API: exact solutions, periodicity, events, restart, bad input, statuses."""

import math

import naive_geometry as naive
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sharpfront import Params
from sharpfront.front import FrontState
from sharpfront.simulation import Simulation
from sharpfront.trackers import CallbackTracker, SeriesTracker

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=100.0)  # mu = 0.808, ng_eq = 0.05


def _circle_front(R, h, center=(50.0, 50.0), L=100.0):
    m = int(round(2 * np.pi * R / h))
    return FrontState.from_curves([naive.loop(center, R, m)], L)


def test_circle_reservoir_against_ode():
    """Single cluster, reservoir closure: R(t) within 1e-4 relative of the ODE
    dR/dt = mu (eps - ng_eq - pi R^2/L^2) - 1/R (default step rule)."""
    fr = _circle_front(20.0, 0.5)
    sim = Simulation(fr, P, closure="reservoir", spacing=0.5, model="polygons")
    T = [25.0, 50.0, 100.0, 200.0]
    res = sim.run(200.0, snapshot_times=T)
    assert res.success and res.status == "finished"
    R0 = math.sqrt(fr.precipitate_area() / math.pi)
    sol = solve_ivp(
        lambda t, y: [P.growth_rate(y[0])],
        (0, 200),
        [R0],
        rtol=1e-12,
        atol=1e-12,
        dense_output=True,
    )
    for t in T:
        R = math.sqrt(res.snapshots[t].precipitate_area() / math.pi)
        assert abs(R / sol.sol(t)[0] - 1) <= 1e-4, (t, R, sol.sol(t)[0])
    # exact closure: A/L^2 + n_g = eps at every record
    np.testing.assert_allclose(res.area / P.L**2 + res.ng, P.eps, rtol=0, atol=1e-14)
    assert sol.sol(200.0)[0] > R0 + 4  # the test is not vacuous: the cluster grew


def test_cluster_with_concentric_hole_area_closure():
    """Area closure, cluster R with a concentric hole r: f = 0 and R^2, r^2 fall at rate 2."""
    h = 0.25
    R0, r0 = 12.0, 5.0
    outer = naive.loop((50.0, 50.0), R0, int(2 * np.pi * R0 / h))
    hole = naive.loop((50.0, 50.0), r0, int(2 * np.pi * r0 / h), cw=True)
    fr = FrontState.from_curves([outer, hole], P.L)
    sim = Simulation(fr, P, closure="area", spacing=h, model="polygons")
    a0 = fr.signed_areas()
    res = sim.run(8.0, snapshot_times=[8.0])
    a = res.snapshots[8.0].signed_areas()
    # exact: each |area| decreases by 2 pi t
    np.testing.assert_allclose(np.abs(a), np.abs(a0) - 2 * np.pi * 8.0, rtol=2e-4)
    assert res.area[-1] == pytest.approx(res.area[0], rel=1e-13)
    assert res.ng[-1] == pytest.approx(P.ng_eq, abs=1e-4 / P.mu)  # f = 0


def test_single_circle_area_closure_gibbs_thomson():
    fr = _circle_front(10.0, 0.3)
    sim = Simulation(fr, P, closure="area", spacing=0.3, model="polygons")
    res = sim.run(20.0)
    R = math.sqrt(res.area[-1] / math.pi)
    assert res.ng[-1] == pytest.approx(P.ng_eq + 1.0 / (P.mu * R), rel=1e-4)


def test_circle_across_boundary_same_as_centred():
    """A circle straddling the corner evolves exactly like the same circle in the middle."""
    h = 0.4
    R = 9.0
    m = int(round(2 * np.pi * R / h))
    a = FrontState.from_curves([naive.loop((50.0, 50.0), R, m, modes=[(3, 0.1, 0.0)])], P.L)
    b = FrontState.from_curves([naive.loop((1.0, 2.0), R, m, modes=[(3, 0.1, 0.0)])], P.L)
    ra = Simulation(a, P, closure="reservoir", spacing=h, model="polygons").run(
        30.0, snapshot_times=[30.0]
    )
    rb = Simulation(b, P, closure="reservoir", spacing=h, model="polygons").run(
        30.0, snapshot_times=[30.0]
    )
    np.testing.assert_allclose(rb.ng, ra.ng, rtol=1e-12)
    pa = ra.snapshots[30.0].points
    pb = rb.snapshots[30.0].points + np.array([49.0, 48.0])
    np.testing.assert_allclose(pb, pa, atol=1e-9)


def test_two_competing_circles_vanishing_time():
    """The smaller circle's vanishing time agrees with the two-circle ODE to <= 1e-3 relative
    (default step rule; the loop is handed to the exact circle law when small)."""
    h = 0.3
    a = naive.loop((25.0, 50.0), 8.0, int(2 * np.pi * 8 / h))
    b = naive.loop((70.0, 50.0), 14.0, int(2 * np.pi * 14 / h))
    fr = FrontState.from_curves([a, b], P.L)
    sim = Simulation(fr, P, closure="area", spacing=h, small_loops="demote", model="polygons")
    res = sim.run(80.0)
    assert res.success
    r0 = np.sqrt(np.abs(fr.signed_areas()) / np.pi)

    def rhs(t, y):
        S1, r2 = y
        r1 = math.sqrt(max(S1, 0.0))
        f = 2.0 / (r1 + r2)  # area closure: sum of 2 pi R (f - 1/R) = 0
        return [2 * (r1 * f - 1), f - 1 / r2]

    ev = lambda t, y: y[0]  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(rhs, (0, 200), [r0[0] ** 2, r0[1]], rtol=1e-12, atol=1e-14, events=ev)
    t_ode = sol.t_events[0][0]
    kinds = sim.event_log.kind
    assert kinds == ["demote", "vanish"]
    t_sim = sim.event_log.times("vanish")[0]
    assert abs(t_sim / t_ode - 1) <= 1e-3, (t_sim, t_ode)
    assert res.clusters[-1] == 1 and res.area[-1] == pytest.approx(res.area[0], rel=1e-12)


def test_small_loop_without_topology_stops_cleanly():
    fr = FrontState.from_curves(
        [naive.loop((20.0, 20.0), 3.0, 40), naive.loop((60.0, 60.0), 15.0, 200)], P.L
    )
    sim = Simulation(fr, P, closure="area", model="polygons")
    res = sim.run(100.0)
    assert res.status == "topology" and not res.success
    assert "loop id 0" in res.message
    assert np.all(np.isfinite(sim.front.points))
    assert res.t[-1] < 100.0


def test_touching_clusters_without_topology_stop():
    """Two growing clusters (reservoir closure) meet: the crossing check stops the run."""
    fr = FrontState.from_curves(
        [naive.loop((40.0, 50.0), 9.0, 120), naive.loop((60.5, 50.0), 9.0, 120)], P.L
    )
    sim = Simulation(fr, P, closure="reservoir", model="polygons")
    res = sim.run(200.0)
    assert res.status == "topology" and "touch or cross" in res.message
    assert np.all(np.isfinite(sim.front.points))


def test_trackers_snapshots_and_restart_bit_for_bit():
    h = 0.5
    fr = FrontState.from_curves([naive.ellipse_arclength((50.0, 50.0), 12.0, 6.0, 113)], P.L)
    opts = dict(closure="reservoir", spacing=h, model="polygons")
    sim = Simulation(fr, P, **opts)
    tr = SeriesTracker(2.0)
    saved = {}
    grab = CallbackTracker(lambda m, t: saved.update(m.snapshot_arrays()), [4.0])
    res = sim.run(10.0, trackers=[tr, grab], snapshot_times=[4.0, 10.0])
    data = tr.as_arrays()
    np.testing.assert_allclose(data["t"], np.arange(0.0, 10.1, 2.0))
    assert set(res.snapshots) == {4.0, 10.0}
    assert saved["t"] == 4.0
    # restart from the state saved at t = 4 (same interrupts after it): same state at t = 10,
    # bit for bit
    arrays = {k: np.array(v) for k, v in saved.items()}
    sim3 = Simulation.from_snapshot_arrays(arrays, P, closure="reservoir", model="polygons")
    sim3.run(10.0, trackers=[SeriesTracker(2.0)])
    np.testing.assert_array_equal(sim3.front.points, sim.front.points)
    assert sim3.ng == sim.ng and sim3.t == sim.t and sim3.step_count == sim.step_count


def test_circles_only_and_mixed():
    """Signed circles alone follow the circle ODE; the cluster circle shrinks, a hole circle
    in a box-filling precipitate too (area closure couples them)."""
    fr = FrontState.empty(P.L, background=1)
    circles = {
        "centers": [[20, 20], [60, 60]],
        "radii": [5.0, 8.0],
        "ids": [0, 1],
        "sign": [-1, -1],
    }
    sim = Simulation(fr, P, closure="area", circles=circles, dt=0.01, model="polygons")
    res = sim.run(5.0)
    r = sim.circles["radii"]

    def rhs(t, y):
        f = -2.0 / (y[0] + y[1])  # holes: sum 2 pi r (-f - 1/r) = 0
        return [-f - 1 / y[0], -f - 1 / y[1]]

    sol = solve_ivp(rhs, (0, 5), [5.0, 8.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r, sol.y[:, -1], rtol=1e-5)
    assert res.holes[-1] == 2 and res.area[-1] == pytest.approx(res.area[0], rel=1e-13)


def test_stripe_wrapping_conserves_and_decays():
    L = P.L
    curves, w = naive.stripe_rims(L, 30.0, 70.0, 200, amp_lo=2.0, q=1)
    fr = FrontState.from_curves(curves, L, winding=w)
    sim = Simulation(fr, P, closure="area", model="polygons")
    res = sim.run(50.0, snapshot_times=[50.0])
    assert res.success
    assert res.area[-1] == pytest.approx(4000.0, rel=1e-13)
    y = res.snapshots[50.0].curve(0)[:, 1]
    amp = 0.5 * np.ptp(y)
    assert amp == pytest.approx(2.0 * math.exp(-((2 * math.pi / L) ** 2) * 50.0), rel=0.02)


def test_bad_inputs():
    good = _circle_front(5.0, 0.5)
    with pytest.raises(ValueError, match="NaN"):
        FrontState(np.full((4, 2), np.nan), [0, 4], 100.0)
    with pytest.raises(ValueError, match="fewer than 3"):
        FrontState(np.zeros((2, 2)), [0, 2], 100.0)
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    eight = FrontState.from_curves([np.c_[50 + 5 * np.sin(2 * t), 50 + 5 * np.sin(t)]], P.L)
    with pytest.raises(ValueError, match="self-intersecting or overlapping"):
        Simulation(eight, P, model="polygons")
    overlap = FrontState.from_curves(
        [naive.loop((50, 50), 5.0, 60), naive.loop((55, 50), 5.0, 60)], P.L
    )
    with pytest.raises(ValueError, match="self-intersecting or overlapping"):
        Simulation(overlap, P, model="polygons")
    nested_wrong = FrontState.from_curves(
        [naive.loop((50, 50), 10.0, 100), naive.loop((50, 50), 4.0, 40)], P.L
    )  # a "hole" running CCW inside a cluster
    with pytest.raises(ValueError, match="not a valid initial state"):
        Simulation(nested_wrong, P, model="polygons")
    with pytest.raises(ValueError, match="dt"):
        Simulation(good, P, dt=0.0, model="polygons")
    with pytest.raises(ValueError, match="dt"):
        Simulation(good, P, dt=-1.0, model="polygons")
    with pytest.raises(ValueError, match="closure"):
        Simulation(good, P, closure="volume", model="polygons")
    with pytest.raises(ValueError, match="params.L"):
        Simulation(good, P.replace(L=50.0), model="polygons")
    with pytest.raises(TypeError, match="params"):
        Simulation(good, {"L": 100.0}, model="polygons")
    with pytest.raises(ValueError, match="spacing"):
        Simulation(good, P, spacing=-1.0, model="polygons")
    sim = Simulation(good, P, model="polygons")
    sim.run(1.0)
    with pytest.raises(ValueError, match="t_end"):
        sim.run(0.5)
    with pytest.raises(ValueError, match="radii"):
        Simulation(
            good,
            P,
            circles={"centers": [[1, 1]], "radii": [-1.0], "ids": [7], "sign": [1]},
            model="polygons",
        )


def test_huge_step_never_nan():
    """A step 10^5 x the explicit limit: the run finishes or reports 'unstable', never NaN."""
    fr = FrontState.from_curves([naive.flower((50.0, 50.0), 10.0, 6, 0.4, 200)], P.L)
    h = fr.perimeters()[0] / 200
    sim = Simulation(fr, P, closure="area", dt=1e5 * h * h / 2, model="polygons")
    res = sim.run(5e5 * h * h)
    assert res.status in ("finished", "unstable")
    assert np.all(np.isfinite(sim.front.points)) and np.isfinite(sim.ng)
    assert res.area[-1] == pytest.approx(res.area[0], rel=1e-12)


def _fit_mode(points, k, center):
    d = points - center
    th = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1])
    A = np.c_[np.ones_like(th), np.cos(k * th), np.sin(k * th)]
    c = np.linalg.lstsq(A, r, rcond=None)[0]
    return c[0], math.hypot(c[1], c[2])


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_circle_mode_decay_rate(closure):
    """Mode k = 4 on a circle decays at (k^2 - 1)/R^2 within 1 % under either closure."""
    k = 4
    R = 20.0 if closure == "area" else P.equilibrium_radii()[1]
    h = 0.4
    m = int(round(2 * np.pi * R / h))
    pts = naive.loop((50.0, 50.0), R, 40 * m, modes=[(k, 1e-3, 0.0)])
    fr = FrontState.from_curves([naive.arclength_resample(pts, m)], P.L)
    lam = (k * k - 1) / R**2
    ts = np.linspace(0, 2 / lam, 9)
    res = Simulation(fr, P, closure=closure, spacing=h, dt=0.02 / lam, model="polygons").run(
        ts[-1], snapshot_times=ts
    )
    fits = [_fit_mode(res.snapshots[t].points, k, res.snapshots[t].points.mean(0)) for t in ts]
    rate = -np.polyfit(ts, np.log([f[1] for f in fits]), 1)[0]
    Rm = np.mean([f[0] for f in fits])
    assert rate == pytest.approx((k * k - 1) / Rm**2, rel=0.01)


def test_stripe_mode_decay_rate_reservoir():
    q = 2
    L = P.L
    w = L * P.supersaturation
    curves, wnd = naive.stripe_rims(L, 50 - w / 2, 50 + w / 2, 100, amp_lo=0.01, q=q, amp_hi=0.0)
    fr = FrontState.from_curves(curves, L, winding=wnd)
    lam = (2 * np.pi * q / L) ** 2
    ts = np.linspace(0, 2 / lam, 9)
    res = Simulation(fr, P, closure="reservoir", dt=0.02 / lam, model="polygons").run(
        ts[-1], snapshot_times=ts
    )
    amps = []
    for t in ts:
        p = res.snapshots[t].curve(0)
        kx = 2 * np.pi * q / L
        A = np.c_[np.ones(len(p)), np.cos(kx * p[:, 0]), np.sin(kx * p[:, 0])]
        c = np.linalg.lstsq(A, p[:, 1], rcond=None)[0]
        amps.append(math.hypot(c[1], c[2]))
    rate = -np.polyfit(ts, np.log(amps), 1)[0]
    assert rate == pytest.approx(lam, rel=0.01)


@pytest.mark.parametrize("bdf2", [True, False])
def test_flower_relaxes_at_large_steps(bdf2):
    """Flower k = 6, a = 0.4 at dt = 100 h^2/2: becomes round, area exact, spacing ratio <= 3,
    perimeter monotone (strictly for backward Euler, the energy-stable variant)."""
    h = 0.5
    fr = FrontState.from_curves([naive.flower((50.0, 50.0), 12.0, 6, 0.4, 200)], P.L)
    sim = Simulation(
        fr, P, closure="area", spacing=h, dt=100 * h * h / 2, bdf2=bdf2, model="polygons"
    )
    rec = []

    def cb(m, t):
        f = m.front
        p = f.curve(0)
        s = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
        rec.append((f.perimeters()[0], s.max() / s.min(), m.n_remesh))

    res = sim.run(100.0, trackers=[CallbackTracker(cb, 12.5)])
    assert res.success
    Ps = np.array([r[0] for r in rec])
    remeshed = np.diff([r[2] for r in rec]) > 0
    dP = np.diff(Ps) / Ps[:-1]
    assert np.max(dP[~remeshed]) < (1e-12 if not bdf2 else 1e-5)
    assert max(r[1] for r in rec) <= 3.0
    assert res.area[-1] == pytest.approx(res.area[0], rel=1e-13)
    p = sim.front.points
    r = np.hypot(*(p - p.mean(0)).T)
    assert np.max(np.abs(r / r.mean() - 1)) < 1e-4


def test_growing_cluster_is_refined():
    """A cluster growing from R = 8 to ~25 (reservoir) gets markers added: spacing stays in
    the band [h/2, 2h] and the ratio <= 2."""
    h = 0.5
    fr = _circle_front(8.0, h)
    sim = Simulation(fr, P, closure="reservoir", spacing=h, model="polygons")
    res = sim.run(600.0)
    p = sim.front.points
    s = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
    assert res.success and sim.n_remesh >= 1
    assert math.sqrt(res.area[-1] / math.pi) > 20.0
    assert 0.5 * h <= s.min() and s.max() <= 2 * h and s.max() / s.min() <= 2.0
    np.testing.assert_allclose(res.area / P.L**2 + res.ng, P.eps, atol=1e-14)


def test_with_topology_hook_merge_and_vanish():
    """With sharpfront.topology.Topology: a small loop is handed to the circle law and vanishes,
    two growing clusters merge; the closure stays exact throughout."""
    from sharpfront.topology import Topology

    fr = FrontState.from_curves(
        [
            naive.loop((40.0, 50.0), 9.0, 120),
            naive.loop((60.5, 50.0), 9.0, 120),
            naive.loop((20.0, 20.0), 2.5, 30),
        ],
        P.L,
    )
    sim = Simulation(fr, P, closure="reservoir", topology=Topology(validate=True), model="polygons")
    res = sim.run(60.0)
    assert res.success
    kinds = sim.event_log.kind
    assert "merge" in kinds and "vanish" in kinds
    assert res.clusters[-1] == 1
    np.testing.assert_allclose(res.area / P.L**2 + res.ng, P.eps, atol=1e-14)


def test_polygon_holes_in_box_filling_precipitate():
    """Two polygon holes (CW) in a precipitate filling the box, area closure: the hole radii
    follow the hole ODE dr/dt = -f - 1/r with sum 2 pi r (-f - 1/r) = 0 (relative 1e-4)."""
    h = 0.25
    holes = [
        naive.loop((25.0, 25.0), 5.0, 126, cw=True),
        naive.loop((70.0, 60.0), 8.0, 201, cw=True),
    ]
    fr = FrontState.from_curves(holes, P.L, background=1)
    r0 = np.sqrt(np.abs(fr.signed_areas()) / np.pi)
    sim = Simulation(fr, P, closure="area", spacing=h, model="polygons")
    res = sim.run(5.0, snapshot_times=[5.0])
    assert res.success and res.holes[-1] == 2 and res.clusters[-1] == 0
    assert res.area[0] == pytest.approx(P.L**2 - np.pi * np.sum(r0**2), rel=1e-13)
    assert res.area[-1] == pytest.approx(res.area[0], rel=1e-13)

    def rhs(t, y):
        f = -2.0 / (y[0] + y[1])
        return [-f - 1 / y[0], -f - 1 / y[1]]

    sol = solve_ivp(rhs, (0, 5), r0, rtol=1e-12, atol=1e-12)
    r = np.sqrt(np.abs(res.snapshots[5.0].signed_areas()) / np.pi)
    np.testing.assert_allclose(r, sol.y[:, -1], rtol=1e-4)
    assert r[0] < r0[0] and r[1] > r0[1]  # the small hole shrinks, the large one grows


def _coarsening_sim(N, seed=7):
    """N random circles (R 2.5 ... 4.5, area fraction 0.2, h = 1), area closure, the
    Topology hook with its default per-curve checks, polygons only."""
    from sharpfront import scenes
    from sharpfront.topology import Topology

    rng = np.random.default_rng(seed)
    radii = rng.uniform(2.5, 4.5, N)
    L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    return Simulation(front, p, closure="area", spacing=1.0, topology=Topology(), model="polygons")


def test_coarsening_wastes_no_steps_and_checks_once_per_step(monkeypatch):
    """Cost guard of the run loop with local contact checks (100 clusters, t = 0 -> 20, 80+
    events): a compiled step is computed and thrown away (too far for a curve's limit) at
    most twice (before the curves about to pass their limits were checked ahead of the
    step: 13 of 54 chunks), and there are at most 0.75 local checks per step (before: 1.07;
    now 0.6: the chunk's flagged curves and the ones the next step would carry past their
    limits go into one check). The area closure holds to 1e-12."""
    import sharpfront.stepper as stepper
    from sharpfront.topology import Topology

    calls = {"chunks": 0, "wasted": 0, "checks": 0}
    adv, chk = stepper.StepperState.advance, Topology.check_local

    def advance(self, *a, **k):
        r = adv(self, *a, **k)
        calls["chunks"] += 1
        calls["wasted"] += r[0] == 0
        return r

    def check_local(self, *a, **k):
        calls["checks"] += 1
        return chk(self, *a, **k)

    monkeypatch.setattr(stepper.StepperState, "advance", advance)
    monkeypatch.setattr(Topology, "check_local", check_local)
    sim = _coarsening_sim(100)
    A0 = sim.area
    r = sim.run(20.0)
    assert r.success and len(sim.event_log) > 80
    assert calls["wasted"] <= 2, calls
    assert calls["checks"] <= 0.75 * r.n_steps, (calls, r.n_steps)
    assert abs(sim.area - A0) <= 1e-12 * A0


def test_step_strain_kept_across_events_is_exact(monkeypatch):
    """The stepper's per-curve step strain (the BDF2 switch) is carried over for the curves
    an event keeps instead of being recomputed: a run that throws it away after every
    change of the front gives the same event log and the same final state, bit for bit."""
    runs = []
    for drop in (False, True):
        sim = _coarsening_sim(40, seed=3)
        spliced = [0]
        orig = Simulation._set_front

        def set_front(self, *a, _orig=orig, _drop=drop, _n=spliced, **k):
            _orig(self, *a, **k)
            if getattr(self.state, "_strain", None) is not None:
                _n[0] += 1
                if _drop:
                    self.state._strain = None

        monkeypatch.setattr(Simulation, "_set_front", set_front)
        sim.run(15.0)
        monkeypatch.undo()
        runs.append((sim, spliced[0]))
    (a, n_a), (b, n_b) = runs
    assert n_a > 10 and n_b == n_a  # the kept strain was used after many events
    assert list(a.event_log.rows()) == list(b.event_log.rows())
    assert np.array_equal(a.state.X, b.state.X) and np.array_equal(a.state.Xp, b.state.Xp)
    assert np.array_equal(a.state.S, b.state.S) and a._f == b._f and a.t == b.t


def test_due_after_chunk_keeps_curves_by_id():
    """The curves a chunk flags are carried by id through the event handling (a demote
    drops curves and shifts indices) and merged with the predicted ones."""
    sim = _coarsening_sim(12, seed=1)
    sim.run(0.5)
    sim._lc_sync()
    n = sim._ids.size
    ids = sim._ids
    sim._disp_rate = 1.0
    sim._lc_U = np.full(n, 1.0)
    sim._lc_U0 = np.zeros(n)
    sim._lc_lim = np.full(n, 10.0)
    sim._lc_rate = np.zeros(n)
    flagged = np.array([ids[3], ids[7], 10**9])  # the last one is gone
    assert sim._due_after_chunk(flagged, 0.5).tolist() == [3, 7]
    sim._lc_rate[5] = 20.0  # 1 + 1.5 * 20 * 0.5 > 10: predicted
    sim._lc_rate[6] = 20.0
    sim._lc_U0[6] = 1.0  # ... unless checked since it last moved
    assert sim._due_after_chunk(flagged, 0.5).tolist() == [3, 5, 7]
    assert sim._due_after_chunk(None, 0.5).tolist() == [5]


def test_observables_perimeter_is_the_curves_total():
    """The observables' total perimeter is the sum of the front's curve lengths (those are
    checked against numpy in tests/test_geometry.py)."""
    sim = _coarsening_sim(12, seed=2)
    assert sim.observables()["perimeter"] == pytest.approx(
        float(np.sum(sim.front.perimeters())), rel=1e-13
    )


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_loop_meeting_its_periodic_image_becomes_a_band(closure):
    """A long cluster whose ends face each other across the periodic boundary (gap 0.5 <
    d = 0.8) merges with its own image into the two rims of a band (windings +-1); the
    box-area multiple after the change is fixed by the area before it (taken from the
    pre-surgery arrays only when the front wraps afterwards), so the closure holds to 1e-12."""
    from sharpfront.topology import Topology

    L = 60.0
    t = np.linspace(0, 2 * np.pi, 240, endpoint=False)
    ell = np.c_[30 + 29.75 * np.cos(t), 30 + 6 * np.sin(t)]
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=L)
    sim = Simulation(
        FrontState.from_curves([ell], L),
        p,
        closure=closure,
        spacing=0.8,
        topology=Topology(),
        model="polygons",
    )
    cons = (lambda s: s.area) if closure == "area" else (lambda s: s.area / L**2 + s.ng)
    c0 = cons(sim)
    r = sim.run(5.0)
    assert r.success and sim.event_log.kind[0] == "wrap"
    assert sorted(sim.front.winding[:, 0].tolist()) == [-1, 1]
    assert abs(cons(sim) - c0) <= 1e-12 * abs(c0)
    assert sim.area == pytest.approx(float(np.sum(sim.front.signed_areas())) % L**2, rel=1e-12)


def test_per_curve_summary_shortcuts_change_nothing(monkeypatch):
    """The stepper's per-curve summary (areas within round-off) only selects candidates: the
    vanishing test after a chunk, the step rule's smallest radius, Topology.apply's
    vanishing stage (``areas=``), the local checks' boxes (``summary=``) and the summary
    carried over an event. A run with every
    summary declared invalid (all the exact O(M) paths) gives the same event log, state
    and step count bit for bit; the shortcuts were taken many times."""
    import sharpfront.stepper as stepper
    from sharpfront.topology import Topology

    runs = []
    for off in (False, True):
        sim = _coarsening_sim(40, seed=3)
        used = {"hint": 0, "summary": 0}
        adv, app, chk = stepper.StepperState.advance, Topology.apply, Topology.check_local

        def advance(self, *a, _adv=adv, _off=off, **k):
            r = _adv(self, *a, **k)
            if _off:
                self.summary_ok = False
            return r

        def apply(self, *a, _app=app, _off=off, _u=used, **k):
            _u["hint"] += k.get("areas") is not None
            if _off:
                k["areas"] = None
            return _app(self, *a, **k)

        def check_local(self, *a, _chk=chk, _u=used, **k):
            _u["summary"] += k.get("summary") is not None
            return _chk(self, *a, **k)

        monkeypatch.setattr(stepper.StepperState, "advance", advance)
        monkeypatch.setattr(Topology, "apply", apply)
        monkeypatch.setattr(Topology, "check_local", check_local)
        if off:
            carry = Simulation._carry

            def no_summary(st, old, keep, *a, _carry=carry, **k):
                old.summary_ok = False  # the replaced state's summary is not carried
                return _carry(st, old, keep, *a, **k)

            monkeypatch.setattr(Simulation, "_carry", staticmethod(no_summary))
        r = sim.run(15.0)
        monkeypatch.undo()
        assert r.success
        runs.append((sim, used["hint"], used["summary"]))
    (a, n_a, s_a), (b, n_b, s_b) = runs
    assert n_a > 10 and n_b == 0 and len(a.event_log) > 20
    assert s_a > 10 and s_b == 0  # local checks given the summary (no O(M) box pass)
    assert list(a.event_log.rows()) == list(b.event_log.rows())
    assert np.array_equal(a.state.X, b.state.X) and np.array_equal(a.state.Xp, b.state.Xp)
    assert np.array_equal(a.state.S, b.state.S) and a._f == b._f and a.t == b.t
    assert a.step_count == b.step_count


def test_summary_carried_over_events_describes_the_markers(monkeypatch):
    """After every event the replacing state's per-curve summary (kept curves: the old
    values, new curves: computed) agrees with the exact sums of its markers (numpy
    reference of tests/naive_geometry.py): areas and perimeters to 1e-12 relative, boxes
    exactly; and the history Xp of the replacing state is the old one for kept curves and
    the new markers for new curves (numpy reference)."""
    sim = _coarsening_sim(40, seed=3)
    seen = {"carried": 0, "checked": 0, "remesh": 0}
    orig, orig_remesh = Simulation._set_front, Simulation._remesh

    def set_front(self, front, keep_prev=None, **k):
        old = self.state
        orig(self, front, keep_prev=keep_prev, **k)
        st = self.state
        if keep_prev is not None and k.get("prev") is None:
            kp = np.asarray(keep_prev)
            for c in range(kp.size):
                o0, o1 = st.offsets[c], st.offsets[c + 1]
                if kp[c] >= 0:
                    p0, p1 = old.offsets[kp[c]], old.offsets[kp[c] + 1]
                    assert np.array_equal(st.Xp[o0:o1], old.Xp[p0:p1])
                else:
                    assert np.array_equal(st.Xp[o0:o1], st.X[o0:o1])
            seen["checked"] += 1
        check(self)

    def remesh(self, *a, **k):
        r = orig_remesh(self, *a, **k)
        if r:
            seen["remesh"] += 1
            check(self)
        return r

    def check(self):
        st = self.state
        if st.summary_ok:
            seen["carried"] += 1
            fr = self._front_view(copy=True)
            ref_a, ref_p = np.empty(fr.n_curves), np.empty(fr.n_curves)
            for c in range(fr.n_curves):
                P, W = fr.curve(c), fr.L * fr.winding[c]
                ref_a[c] = naive.shoelace(P, W)
                nxt, _ = naive.closing_neighbours(P, W)
                ref_p[c] = np.sum(np.hypot(*(nxt - P).T))
            assert np.allclose(st.curve_area, ref_a, rtol=1e-12, atol=1e-9)
            assert np.allclose(st.curve_perimeter, ref_p, rtol=1e-12, atol=0)
            for c in range(fr.n_curves):
                p = fr.curve(c)
                assert np.array_equal(st.curve_box[c], [*p.min(axis=0), *p.max(axis=0)])

    monkeypatch.setattr(Simulation, "_set_front", set_front)
    monkeypatch.setattr(Simulation, "_remesh", remesh)
    assert sim.run(15.0).success
    assert seen["carried"] > 10 and seen["checked"] > 10 and seen["remesh"] > 2, seen


def test_topology_subclass_with_the_older_apply_signature():
    """A Topology subclass whose ``apply`` has no ``areas`` keyword (written against the
    older signature) is called without it, and the run is the same bit for bit."""
    from sharpfront.topology import Topology

    class OldApply(Topology):
        def apply(self, front, t, log, spacing=None, contacts=True):
            return super().apply(front, t, log, spacing, contacts)

    runs = []
    for topo in (Topology(), OldApply()):
        sim = _coarsening_sim(30, seed=5)
        sim.topology = topo
        assert sim.run(10.0).success
        runs.append(sim)
    a, b = runs
    assert len(a.event_log) > 10
    assert list(a.event_log.rows()) == list(b.event_log.rows())
    assert np.array_equal(a.state.X, b.state.X) and a.t == b.t
    with pytest.raises(ValueError, match="areas must have shape"):
        Topology().apply(a.front, a.t, a.event_log, spacing=1.0, areas=np.zeros(3))
