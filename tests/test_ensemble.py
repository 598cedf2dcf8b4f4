"""Tests of the circle ensemble (sharpfront.ensemble) against independent references."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sharpfront import CircleEnsemble, Params
from sharpfront.ensemble import EnsembleSettings

sys.path.insert(0, str(Path(__file__).parent))
from naive_ensemble import naive_merge, reference_vanishing_times  # noqa: E402

P = Params(n_star=0.2, C=0.3125, eps=0.3, L=2000.0)


# ---------------------------------------------------------------------- exact solutions
def test_two_clusters_area_closure_exact():
    # Two clusters, area closure: g = 2/(R1+R2); with A = R1^2 + R2^2 fixed the system
    # reduces to one ODE. Vanishing time of the small one from an independent quadrature.
    from scipy.integrate import quad

    R1, R2 = 3.0, 5.0
    A = R1 * R1 + R2 * R2

    # dR1/dt = 2/(R1+R2) - 1/R1 with R2 = sqrt(A - R1^2); t_v = int_0^R1 dR / (1/R - g)
    def dtdr(r):
        r2 = math.sqrt(A - r * r)
        return 1.0 / (1.0 / r - 2.0 / (r + r2)) if r > 0 else 0.0

    t_exact, _ = quad(dtdr, 0.0, R1, epsabs=1e-13, epsrel=1e-13, limit=200)
    res = CircleEnsemble([R1, R2], P, closure="area").run(n_stop=1)
    assert res.status == "n_stop"
    assert res.events.n_vanish == 1
    assert res.events.vanish_id[0] == 0
    # default settings: ~3e-8 measured (RK4 time steps before the final approach dominate)
    assert abs(res.events.vanish_t[0] - t_exact) / t_exact < 1e-7
    # survivor holds all the area
    assert abs(res.area[-1] - math.pi * A) / (math.pi * A) < 1e-13
    # convergence: 10x smaller steps, 4x more approach substeps -> fourth order, ~5e-12
    fine = CircleEnsemble([R1, R2], P, closure="area", eta=0.001, n_sub=8).run(n_stop=1)
    assert abs(fine.events.vanish_t[0] - t_exact) / t_exact < 1e-10


def test_single_cluster_reservoir_vanishes_like_quadrature():
    # One subcritical cluster in the reservoir closure: dR/dt = mu(Delta - pi R^2/L^2) - 1/R.
    from scipy.integrate import quad

    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=200.0)
    R0 = p.equilibrium_radii()[0] * 0.9

    def dtdr(r):
        return -1.0 / p.growth_rate(r) if r > 0 else 0.0

    t_exact, _ = quad(dtdr, 0.0, R0, epsabs=1e-13, epsrel=1e-13, limit=200)
    res = CircleEnsemble([R0], p, closure="reservoir").run(t_end=10 * t_exact)
    assert res.status == "empty"
    assert abs(res.events.vanish_t[0] - t_exact) / t_exact < 1e-8
    assert abs(res.ng[-1] - p.eps) < 1e-15


def test_single_cluster_reservoir_relaxes_to_stable_equilibrium():
    p = Params(n_star=0.2, C=0.3125, eps=0.3, L=200.0)
    Rs = p.equilibrium_radii()[1]
    res = CircleEnsemble([0.7 * Rs], p, closure="reservoir").run(t_end=2e5)
    assert res.status == "finished"
    assert abs(res.mean_radius[-1] - Rs) / Rs < 1e-9


# ---------------------------------------------------------------------- accuracy vs DOP853
@pytest.mark.slow
@pytest.mark.parametrize("closure", ["area", "reservoir"])
@pytest.mark.parametrize("seed", [1, 3])  # seed 3: 2.6e-6 in the area closure before the
def test_event_times_match_dop853(closure, seed):  # moment-matched count (docs/ensemble.md §3)
    R = np.random.default_rng(seed).uniform(5, 15, 1000)
    ref, _ = reference_vanishing_times(R, P, closure, n_stop=10)
    res = CircleEnsemble(R, P, closure=closure).run(n_stop=10)
    assert res.status == "n_stop"
    mine = np.sort(res.events.vanish_t)
    assert mine.size == ref.size == 990
    for k in (500, 100, 10):
        i = 1000 - k - 1
        assert abs(mine[i] - ref[i]) / ref[i] <= 1e-6, (k, mine[i], ref[i])
        assert abs(res.time_of_count(k) - ref[i]) / ref[i] <= 1e-6
    # vanishing order = ascending initial radius (radii never cross)
    np.testing.assert_array_equal(res.events.vanish_id[:100], np.argsort(R)[:100])


@pytest.mark.parametrize("closure", ["area", "reservoir"])
def test_conservation_to_roundoff(closure, rng):
    R = rng.uniform(5, 15, 5000)  # batch mode first, then event mode
    p = P.replace(L=4000.0)
    e = CircleEnsemble(R, p, closure=closure, n_event=500)
    res = e.run(n_stop=20)
    assert res.status == "n_stop"
    A0 = math.pi * math.fsum((R * R).tolist())
    if closure == "area":
        assert res.stats["max_area_conservation_error"] <= 1e-12
        assert np.max(np.abs(res.area - A0)) / A0 <= 1e-12
    else:
        inv = res.area / p.box_area + res.ng
        assert np.max(np.abs(inv - p.eps)) / p.eps <= 1e-12
        assert res.stats["conservation_error"] <= 1e-12
    assert res.stats["max_removed_S_over_mean"] <= 1e-12
    assert res.events.n_vanish == 5000 - 20


def test_batch_mode_close_to_reference():
    # batch mode (n_event=0) on a small system: looser, but checks its event location
    R = np.random.default_rng(3).uniform(5, 15, 400)
    ref, _ = reference_vanishing_times(R, P, "area", n_stop=40)
    res = CircleEnsemble(R, P, closure="area", n_event=0).run(n_stop=40)
    mine = np.sort(res.events.vanish_t)
    i = 400 - 200 - 1
    assert abs(mine[i] - ref[i]) / ref[i] < 1e-3
    assert mine.size == ref.size


# ---------------------------------------------------------------------- protocol & results
def test_snapshots_land_exactly_and_restart_is_bitwise(rng):
    from sharpfront.trackers import Geometric, SeriesTracker

    R = rng.uniform(5, 15, 300)
    times = np.geomspace(20.0, 2000.0, 7)
    tr = SeriesTracker(Geometric(50.0, 2.0))
    e = CircleEnsemble(R, P)
    res = e.run(t_end=3000.0, snapshot_times=times, trackers=[tr])
    assert res.status == "finished"
    assert sorted(res.snapshots) == pytest.approx(list(times), rel=0, abs=0)
    for t in times:
        assert res.snapshots[t].shape == res.snapshot_ids[t].shape
    data = tr.as_arrays()
    assert set(data) >= {"t", "ng", "clusters", "holes", "area", "perimeter", "mean_radius"}
    # restart from a mid-run snapshot: same future
    e1 = CircleEnsemble(R, P)
    e1.run(t_end=500.0)
    snap = e1.snapshot_arrays()
    e1.run(t_end=3000.0)
    e2 = CircleEnsemble.from_snapshot_arrays(snap, P)
    e2.run(t_end=3000.0)
    np.testing.assert_array_equal(e1.radii, e2.radii)
    np.testing.assert_array_equal(e1.ids, e2.ids)
    assert e1.t == e2.t == 3000.0


def test_event_log_and_observables(rng):
    R = rng.uniform(5, 15, 50)
    e = CircleEnsemble(R, P)
    res = e.run(n_stop=5)
    log = e.event_log
    assert log.count("vanish") == 45
    assert all(len(p) == 1 for p in log.parents)
    assert np.all(np.diff(log.time) >= 0)
    o = e.observables()
    assert o["clusters"] == 5 and o["holes"] == 0
    assert o["mean_radius"] == pytest.approx(np.mean(e.radii), rel=1e-14)
    assert res.initial["n"] == 50
    assert res.initial["mean_radius"] == pytest.approx(R.mean())
    assert sum(res.initial["hist_scaled_R"]) == 50


# ---------------------------------------------------------------------- coalescence
def test_initial_overlaps_merge_like_naive(rng):
    L = 100.0
    p = P.replace(L=L)
    c = rng.uniform(0, L, (60, 2))
    r = rng.uniform(1.0, 4.0, 60)
    e = CircleEnsemble(r, p, centers=c, coalescence=True, contact_distance=0.5)
    nc, nr = naive_merge(c, r, L, 0.5)
    assert e.n == nr.size
    np.testing.assert_allclose(np.sort(e.radii), np.sort(nr), rtol=1e-12)
    assert math.fsum((e.radii**2).tolist()) == pytest.approx(math.fsum((r * r).tolist()), 1e-14)
    with pytest.raises(ValueError, match="initial_overlap"):
        CircleEnsemble(
            r, p, centers=c, coalescence=True, contact_distance=0.5, initial_overlap="raise"
        )


def test_merge_across_periodic_boundary():
    L = 100.0
    p = P.replace(L=L)
    c = np.array([[0.5, 50.0], [98.5, 50.0]])  # 2.0 apart through the boundary
    e = CircleEnsemble([1.0, 1.0], p, centers=c, coalescence=True)
    assert e.n == 1
    assert e.radii[0] == pytest.approx(math.sqrt(2.0))
    # midpoint of x = 0.5 and x = 98.5 = -1.5 through the boundary is x = -0.5 = 99.5
    np.testing.assert_allclose(e.centers[0], [99.5, 50.0], rtol=0, atol=1e-12)
    log = e.event_log
    assert log.kind == ["initial_merge"]
    assert log.children[0] == (2,)


def test_coalescence_run_conserves_area(rng):
    L = 400.0
    p = P.replace(L=L)
    n = 800
    r = rng.uniform(2.0, 6.0, n)
    c = rng.uniform(0, L, (n, 2))
    e = CircleEnsemble(r, p, centers=c, coalescence=True)
    A0 = math.fsum((e.radii**2).tolist())
    res = e.run(n_stop=80)
    assert res.status == "n_stop"
    assert abs(math.fsum((e.radii**2).tolist()) - A0) / A0 < 1e-12
    assert res.events.n_merge > res.stats["initial_merges"]
    from sharpfront.neighbours import contact_pairs

    assert contact_pairs(e.centers, e.radii, L, 0.0).shape[0] == 0


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"radii": [1.0, -1.0]}, ValueError, "radii"),
        ({"radii": [1.0, np.nan]}, ValueError, "radii"),
        ({"radii": [[1.0, 2.0]]}, ValueError, "shape"),
        ({"radii": ["a"]}, TypeError, "radii"),
        ({"closure": "volume"}, ValueError, "closure"),
        ({"centers": [[1.0, 2.0]]}, ValueError, "centers"),
        ({"centers": [[1.0, 2.0], [3.0, 2000.0]]}, ValueError, "box"),
        ({"coalescence": True}, ValueError, "centers"),
        ({"contact_distance": -1.0}, ValueError, "contact_distance"),
        ({"eta": 0.0}, ValueError, "eta"),
        ({"n_sub": 1.5}, TypeError, "n_sub"),
        ({"radii": [1500.0], "closure": "reservoir"}, ValueError, "eps"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = {"radii": [1.0, 2.0], "params": P}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        CircleEnsemble(**args)


def test_bad_run_arguments():
    e = CircleEnsemble([1.0, 2.0], P)
    with pytest.raises(ValueError, match="t_end"):
        e.run()
    with pytest.raises(ValueError, match="t_end"):
        e.run(t_end=-1.0)
    with pytest.raises(ValueError, match="n_stop"):
        e.run(n_stop=-2)
    with pytest.raises(TypeError, match="settings"):
        CircleEnsemble([1.0], P, settings={"eta": 0.1})
    assert EnsembleSettings().n_sub >= 1


# ---------------------------------------------------------------------- in-step path kernels
@pytest.mark.parametrize("R0", [0.9, 1.7, 2.6])
def test_doomed_path_quadratic_g_matches_reference(R0):
    from naive_ensemble import naive_doomed_path

    from sharpfront._ensemble_kernels import _doomed_path

    g0, g1, g2, h = 0.11, -0.004, 3e-4, 1.5
    tv, rh, re = _doomed_path(R0, g0, g1, 32, h, g2)
    tv_ref, rh_ref, re_ref = naive_doomed_path(R0, lambda t: g0 + g1 * t + g2 * t * t, h)
    if tv_ref <= h:
        assert abs(tv - tv_ref) <= 1e-7 * tv_ref
    else:
        assert tv > h  # survivors report a time past the step end
    for mine, ref in ((rh, rh_ref), (re, re_ref)):
        if math.isnan(ref):
            assert mine == 0.0
        else:
            assert abs(mine - ref) <= 1e-7 * R0


@pytest.mark.parametrize("R0", [1.0, 2.2])
def test_doomed_path_area_staircase_matches_reference(R0):
    from naive_ensemble import naive_doomed_path

    from sharpfront._ensemble_kernels import _doomed_path_area

    # area closure inside a step: g = N(tau) / D(tau), N drops at the given vanishing times
    # (jumps of 2.5 % of g, as at N = 40). RK4 steps across a jump are only first order in
    # the substep, so this checks convergence and a fine-resolution bound.
    n0, d0, d1, d2, h = 40.0, 380.0, -0.6, 0.01, 2.0
    tvs = np.array([0.3, 0.7, 1.1, 1.6])

    def g(t):
        return (n0 - np.searchsorted(tvs, t, side="right")) / (d0 + d1 * t + d2 * t * t)

    tv_ref, rh_ref, re_ref = naive_doomed_path(R0, g, h, jumps=tvs)
    errs = {}
    for m in (64, 256):
        tv, rh, re = _doomed_path_area(R0, n0, tvs, d0, d1, d2, m, h)
        e = []
        if tv_ref <= h:
            e.append(abs(tv - tv_ref) / tv_ref)
        else:
            assert tv > h
        for mine, ref in ((rh, rh_ref), (re, re_ref)):
            if math.isnan(ref):
                assert mine == 0.0
            else:
                e.append(abs(mine - ref) / R0)
        errs[m] = max(e)
    assert errs[256] <= 1e-5
    assert errs[256] <= 0.5 * errs[64]


@pytest.mark.parametrize("R0", [1.0, 2.2])
def test_doomed_path_area_linear_count_matches_reference(R0):
    # the moment-matched linear count c(tau) = ca + cb tau used by the batch corrector: smooth,
    # so the RK4-in-R path converges at its full order against the naive reference
    from naive_ensemble import naive_doomed_path

    from sharpfront._ensemble_kernels import _doomed_path_area

    ca, cb, d0, d1, d2, h = 40.0, -1.3, 380.0, -0.6, 0.01, 2.0

    def g(t):
        return (ca + cb * t) / (d0 + d1 * t + d2 * t * t)

    ref = naive_doomed_path(R0, g, h)
    errs = {}
    for m in (16, 64):
        tv, rh, re = _doomed_path_area(R0, ca, np.empty(0), d0, d1, d2, m, h, cb)
        e = []
        if ref[0] <= h:
            e.append(abs(tv - ref[0]) / ref[0])
        else:
            assert tv > h  # survivors report a time past the step end
        for mine, r in ((rh, ref[1]), (re, ref[2])):
            if math.isnan(r):
                assert mine == 0.0
            else:
                e.append(abs(mine - r) / R0)
        errs[m] = max(e)
    # measured: 2.6e-8 -> 7.5e-10 (R0 = 1), 3.5e-8 -> 9.8e-11 (R0 = 2.2)
    assert errs[64] <= 2e-9
    assert errs[16] / errs[64] >= 16.0  # at least second order in the substep


# ---------------------------------------------------------------------- blocked passes
@pytest.mark.parametrize("n", [0, 1, 7, 2048, 2049, 40000])
def test_canonical_sums_match_fsum_and_projection(n, rng):
    from sharpfront._ensemble_kernels import _project_and_sums, _sums

    S = rng.uniform(0.0, 200.0, n)
    S[::5] = 0.0  # vanished entries count as R = 0
    s, r = _sums(S)
    assert abs(s - math.fsum(S.tolist())) <= 1e-15 * max(1.0, abs(s))
    assert abs(r - math.fsum(np.sqrt(S).tolist())) <= 1e-13 * max(1.0, abs(r))
    if n:
        target = 1.001 * s
        s2, r2 = _project_and_sums(S, target, s, r)
        # the sums returned by the projection are the canonical sums of the result, bit for bit
        assert (s2, r2) == _sums(S)
        assert abs(s2 - target) <= 1e-15 * target
        assert abs(math.fsum(S.tolist()) - target) <= 2e-15 * target


def test_batch_results_independent_of_thread_count():
    numba = pytest.importorskip("numba")
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    R = np.random.default_rng(11).uniform(5, 15, 30000)
    p = P.replace(L=float(math.sqrt(math.pi * np.sum(R * R) / 0.1)))
    runs = [CircleEnsemble(R, p, threads=k).run(n_stop=3000) for k in (1, 2)]
    np.testing.assert_array_equal(runs[0].events.vanish_t, runs[1].events.vanish_t)
    np.testing.assert_array_equal(runs[0].ng, runs[1].ng)
    assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # restored after run
