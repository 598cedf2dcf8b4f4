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
