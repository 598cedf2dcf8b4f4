"""Per-event-batch bookkeeping (seventh session, BATCH): the fused compiled observables, the
batched event-log appends and the carried per-curve state, against the references of
tests/naive_batch.py (the sixth session's code paths, kept as plain numpy)."""

import math

import naive_batch as naive
import naive_geometry as ng
import numpy as np
import pytest

from sharpfront import Params, scenes
from sharpfront._geometry_kernels import _areas_perimeters, _perimeters, _signed_areas
from sharpfront.front import FrontState
from sharpfront.simulation import Simulation
from sharpfront.topology import Topology


def _random_front(rng, n=60, L=200.0):
    """Perturbed loops of 3..40 markers with large (unwrapped) coordinates, some CW."""
    curves = []
    for _ in range(n):
        m = int(rng.integers(3, 41))
        c = ng.loop(rng.uniform(-L, 2 * L, 2), rng.uniform(0.5, 6.0), m, cw=rng.random() < 0.3)
        curves.append(c + rng.normal(0.0, 0.05, c.shape))
    return FrontState.from_curves(curves, L)


def _stripe_front(L=40.0):
    curves, w = ng.stripe_rims(L, 10.0, 25.0, 50, amp_lo=1.0, q=2, amp_hi=0.5)
    return FrontState.from_curves(curves, L, winding=w)


@pytest.mark.parametrize("kind", ["random", "stripe", "empty"])
def test_fused_areas_perimeters_are_the_two_passes_bit_for_bit(kind, rng):
    """One pass, two running sums: the same values as _signed_areas and _perimeters (==),
    and within rounding of the plain numpy sums."""
    if kind == "random":
        fr = _random_front(rng)
    elif kind == "stripe":
        fr = _stripe_front()
    else:
        fr = FrontState.empty(10.0)
    sh = fr.L * fr.winding.astype(np.float64)
    n = fr.n_curves
    a, p = np.full(n, np.nan), np.full(n, np.nan)
    _areas_perimeters(fr.points, fr.offsets, sh, a, p)
    assert np.array_equal(a, _signed_areas(fr.points, fr.offsets, sh))
    assert np.array_equal(p, _perimeters(fr.points, fr.offsets, sh))
    a_ref, p_ref = naive.areas_perimeters_numpy(fr.points, fr.offsets, sh)
    scale = np.abs(fr.points).max(initial=1.0) ** 2 * np.diff(fr.offsets)
    assert np.all(np.abs(a - a_ref) <= 1e-14 * scale)
    np.testing.assert_allclose(p, p_ref, rtol=1e-13)


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        va, vb = a[k], b[k]
        assert type(va) is type(vb), k
        assert va == vb or (math.isnan(va) and math.isnan(vb)), (k, va, vb)


def test_observables_are_the_reference_bit_for_bit_in_a_coarsening_run():
    """Every recorded observable of a coarsening run with mergers, circles (demoted loops,
    vanishing) is the sixth session's numpy value (==), at every call."""
    rng = np.random.default_rng(44)
    radii = rng.uniform(2.5, 4.5, 60)
    L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
    sim = Simulation(front, Params(0.2, 0.3125, 0.3, L), closure="area", spacing=1.0,
                     topology=Topology(), model="polygons")  # fmt: skip
    seen = []
    orig = sim.observables

    def checked():
        ob = orig()
        _same(ob, naive.observables_reference(sim))
        seen.append((ob["n_circles"], ob["clusters"]))
        return ob

    sim.observables = checked
    res = sim.run(60.0)
    assert res.success
    assert len(seen) == res.t.size
    assert any(k > 0 for k, _ in seen) and len(sim.event_log) > 10  # circles and events seen
    assert sim.event_log.count("merge") >= 1 and sim.event_log.count("vanish") >= 1


@pytest.mark.parametrize("scene", ["stripe", "hole_circles", "empty"])
def test_observables_bands_holes_and_no_cluster(scene):
    """Bands (wrapping rims), hole circles and an empty box: counts, NaN mean radius."""
    P = Params(0.2, 0.3125, 0.3, 40.0)
    circles = None
    if scene == "stripe":
        fr = _stripe_front()
    elif scene == "hole_circles":
        fr = scenes.cluster_with_hole(40.0, 12.0, 4.0, spacing=0.8)
        circles = {
            "centers": [[5.0, 5.0], [35.0, 5.0]],
            "radii": [1.5, 2.0],
            "ids": [10, 11],
            "sign": [-1, 1],
        }
    else:
        fr = FrontState.empty(40.0, background=1)
        circles = {"centers": [[5.0, 5.0]], "radii": [1.5], "ids": [3], "sign": [-1]}
    sim = Simulation(fr, P, closure="area", spacing=0.8, circles=circles, model="polygons")
    ob = sim.observables()
    _same(ob, naive.observables_reference(sim))
    if scene == "stripe":
        assert ob["bands"] == 2 and ob["clusters"] == 0 and math.isnan(ob["mean_radius"])
    elif scene == "hole_circles":
        assert (ob["clusters"], ob["holes"], ob["bands"]) == (2, 2, 0)
    else:
        assert (ob["clusters"], ob["holes"], ob["n_markers"]) == (0, 1, 0)
        assert math.isnan(ob["mean_radius"])
        assert ob["area"] == pytest.approx(40.0**2 - math.pi * 1.5**2, rel=1e-15)


def _front_pieces(rng, n, L=200.0):
    fr = _random_front(rng, n, L)
    return fr.points, fr.offsets, np.zeros((n, 2))


@pytest.mark.parametrize("flags", [7, 1, 4, 3])
def test_carry_state_kernel_against_numpy(flags, rng):
    """The one-pass carry of a replacing state (previous markers, has_prev, strain rows,
    per-curve summary) against the curve-by-curve numpy reference; the new curves' areas
    and lengths are the exact compiled sums (== _signed_areas / _perimeters)."""
    from sharpfront._geometry_kernels import _carry_state_kernel

    n_old = 30
    Xo, offo, sho = _front_pieces(rng, n_old)
    old_prev = Xo + rng.normal(0.0, 0.01, Xo.shape)
    old_has = rng.integers(0, 2, n_old).astype(np.int64)
    old_strain = rng.random((2, n_old))
    summary = (rng.random(n_old), rng.random(n_old), rng.random((n_old, 4)))
    # new front: a subset of the old curves in order, then new curves (-1)
    kept = np.sort(rng.choice(n_old, 22, replace=False))
    Xn, offn, _ = _front_pieces(rng, 5)
    curves = [Xo[offo[k] : offo[k + 1]] for k in kept] + [
        Xn[offn[c] : offn[c + 1]] for c in range(5)
    ]
    new = FrontState.from_curves(curves, 200.0)
    X, off = new.points, new.offsets
    sh = np.zeros((new.n_curves, 2))
    keep = np.concatenate([kept, np.full(5, -1)]).astype(np.int64)
    n = keep.size
    Xp, hp = np.full_like(X, np.nan), np.full(n, -7, np.int64)
    strain, ca, cp, cb = np.full((2, n), np.nan), np.full(n, np.nan), np.full(n, np.nan), (
        np.full((n, 4), np.nan))  # fmt: skip
    got = _carry_state_kernel(
        keep, flags, X, off, sh, old_prev, offo, old_has, Xp, hp, old_strain, strain,
        *summary, ca, cp, cb,
    )  # fmt: skip
    assert got == kept.size
    ref = naive.carry_state_numpy(keep, X, off, old_prev, offo, old_has, old_strain, summary)
    if flags & 1:
        assert np.array_equal(Xp, ref[0]) and np.array_equal(hp, ref[1])
    else:
        assert np.all(np.isnan(Xp)) and np.all(hp == -7)  # not written
    if flags & 2:
        assert np.array_equal(strain, ref[2])
    else:
        assert np.all(np.isnan(strain))
    if flags & 4:
        new_c = keep < 0
        assert np.array_equal(ca[~new_c], ref[3][~new_c])
        assert np.array_equal(cp[~new_c], ref[4][~new_c])
        assert np.array_equal(cb, ref[5])
        assert np.array_equal(ca[new_c], _signed_areas(X, off, sh)[new_c])
        assert np.array_equal(cp[new_c], _perimeters(X, off, sh)[new_c])
        a_np, p_np = naive.areas_perimeters_numpy(X, off, sh)
        np.testing.assert_allclose(ca[new_c], a_np[new_c], rtol=1e-12)
        np.testing.assert_allclose(cp[new_c], p_np[new_c], rtol=1e-13)
    else:
        assert np.all(np.isnan(ca)) and np.all(np.isnan(cb))
    # a kept curve of another size than its old curve: -1
    bad = keep.copy()
    bad[0] = int(np.argmax(np.diff(offo) != off[1] - off[0]))
    assert np.diff(offo)[bad[0]] != off[1] - off[0]
    assert (
        _carry_state_kernel(
            bad,
            flags,
            X,
            off,
            sh,
            old_prev,
            offo,
            old_has,
            Xp,
            hp,
            old_strain,
            strain,
            *summary,
            ca,
            cp,
            cb,
        )  # fmt: skip
        == -1
    )


def test_extend_columns_is_appends_row_by_row():
    """One batched extend records exactly the rows (and conversions) of one append per row;
    bad input raises ValueError naming the problem and records nothing."""
    from sharpfront.events import EventLog

    a, b = EventLog(), EventLog()
    rows = [
        (1.5, "vanish", (np.int64(3),), (), np.float64(0.25), 2.0, ""),
        (np.float64(2.0), "hole_vanish", [4], [], 1.0, np.nan, ""),
        (3, "merge", (5, 6), (7,), 0.5, 0.75, ""),
    ]
    for r in rows:
        a.append(*r)
    b.extend_columns(*[[r[i] for r in rows] for i in range(6)])
    for col in ("time", "kind", "parents", "children", "x", "info"):
        assert getattr(a, col) == getattr(b, col), col
    assert np.array_equal(a.y, b.y, equal_nan=True)
    assert [type(v) for r in b.rows() for v in (r[0], r[4], r[5])] == [float] * 9
    assert b.parents == [(3,), (4,), (5, 6)] and b.children == [(), (), (7,)]
    c = EventLog()
    c.extend_columns([1.0, 2.0], "vanish", [(1,), (2,)], info="x")
    assert c.kind == ["vanish", "vanish"] and c.info == ["x", "x"]
    assert np.isnan(c.x).all() and c.children == [(), ()]
    with pytest.raises(ValueError, match="kind = 'melt'"):
        c.extend_columns([1.0], ["melt"], [(1,)])
    with pytest.raises(ValueError, match="different lengths"):
        c.extend_columns([1.0, 2.0], "vanish", [(1,)])
    assert len(c) == 2


def test_batched_vanishing_log_is_the_per_circle_log(monkeypatch):
    """vanish="ode": the batched log of the circles a chunk removed is the sixth session's
    one-append-per-circle log, row for row (same times, ids, places), and the runs agree."""
    logs = []
    for ref in (False, True):
        rng = np.random.default_rng(7)
        radii = rng.uniform(2.5, 4.5, 40)
        L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
        front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
        sim = Simulation(front, Params(0.2, 0.3125, 0.3, L), closure="area", spacing=1.0,
                         topology=Topology(), model="polygons")  # fmt: skip
        if ref:
            monkeypatch.setattr(Simulation, "_log_vanished", naive.log_vanished_reference)
        assert sim.run(40.0).success
        monkeypatch.undo()
        logs.append((list(sim.event_log.rows()), sim.state.X.copy(), sim.t))
    (a, Xa, ta), (b, Xb, tb) = logs
    assert sum(r[1] == "vanish" for r in a) >= 5
    assert a == b and np.array_equal(Xa, Xb) and ta == tb


@pytest.mark.parametrize("seed", range(4))
def test_loop_kernels_are_the_numpy_expressions(seed):
    """The run loop's compiled per-chunk tests give the indices and values of the numpy
    expressions they replace (==), including infinite limits, zero rates and ties."""
    from sharpfront import _loop_kernels as lk

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    U = rng.random(n)
    U0 = np.where(rng.random(n) < 0.3, U, U * rng.random(n))
    lim = U + rng.normal(0.0, 0.3, n)
    lim[rng.random(n) < 0.1] = -np.inf
    lim[rng.random(n) < 0.1] = np.inf
    tie = rng.random(n) < 0.05
    lim[tie] = U[tie]  # ties lim == U
    rate = np.where(rng.random(n) < 0.3, 0.0, rng.random(n))
    area = rng.normal(0.0, 20.0, n)
    sizes = rng.integers(3, 30, n)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    closed = rng.random(n) < 0.8
    thr, mm, dt = 7.5, 6, float(rng.random())
    due, cap, pred, amin, cand = naive.loop_tests_numpy(
        U, U0, lim, rate, 1.5, dt, area, off, closed, thr, mm
    )
    out = np.empty(n, np.int64)
    assert np.array_equal(out[: lk._index_le(lim, U, out)], due)
    some, v = lk._slack_over_rate(np.where(np.isfinite(lim), lim, 1.0), U0, rate)
    lim_f = np.where(np.isfinite(lim), lim, 1.0)
    ref = naive.loop_tests_numpy(U, U0, lim_f, rate, 1.5, dt, area, off, closed, thr, mm)[1]
    assert some == ref[0] and (not some or v == ref[1])
    assert np.array_equal(out[: lk._index_predicted(U, rate, lim, U0, 1.5, dt, out)], pred)
    some, v = lk._min_abs_where(area, closed)
    assert some == amin[0] and (not some or v == amin[1])
    k = lk._index_vanish_candidates(area, off, closed, thr, mm, out)
    assert np.array_equal(out[:k], cand)
    # nothing positive / nothing closed
    assert not lk._slack_over_rate(lim_f, U0, np.zeros(n))[0]
    assert not lk._min_abs_where(area, np.zeros(n, bool))[0]
