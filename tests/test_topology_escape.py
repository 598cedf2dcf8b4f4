"""Default near-contact refinement of hole escapes (``Topology(escape_fraction=0.005)``): the
escape time against the two-circle ODE at the gap d, and the budget rule (hole-escape pairs
only; scenes without holes are unaffected)."""

import numpy as np
import pytest

from sharpfront.front import FrontState
from sharpfront.topology import Topology

L = 100.0
H = 1.0


def circle(c, r, n, cw=False):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def test_escape_time_matches_ode_at_gap_d_by_default():
    """R0 = 30, r0 = 15, offset 8, h = d = 0.5, reservoir eps = 0.1: the ODE gap reaches d at
    t = 48.2028. Default hook: the escape is logged with the gap in [0.99 d, d) and within
    1e-3 relative of that time (measured 1.1e-4; 1.5e-2 without the refinement, where the gap
    at detection was 0.45 = 0.9 d)."""
    from scipy.optimize import brentq

    from sharpfront import Params, reference, scenes
    from sharpfront.simulation import Simulation

    h = 0.5
    p = Params(n_star=0.2, C=0.3125, eps=0.1, L=L)
    R0, r0, off = 30.0, 15.0, 8.0
    sol = reference.hole_in_cluster(p, R0, r0, 400.0, offset=off, closure="reservoir")

    def gap(t):
        rr = sol.radii(t)
        return rr[0] - rr[1] - off

    t_d = brentq(lambda t: gap(t) - h, 0.0, sol.t_event, xtol=1e-12)
    f = scenes.cluster_with_hole(p.L, R0, r0, offset=(off, 0.0), spacing=h)
    sim = Simulation(f, p, closure="reservoir", spacing=h, topology=Topology(), model="polygons")
    assert sim.run(52.0).success
    k = sim.event_log.kind.index("hole_escape")
    g = float(sim.event_log.info[k].split("gap=")[1].split()[0])
    assert (1 - 2 * 0.005) * h <= g < h
    assert abs(sim.event_log.time[k] / t_d - 1.0) <= 1e-3


def hole_scene(gap_d, r=10.0):
    a = circle((50.0, 50.0), 30.0, 1200)
    hole = circle((50.0 + 30.0 - r - gap_d * H, 50.0), r, 400, cw=True)
    return FrontState.from_curves([a, hole], L)


def test_escape_budget_only_for_approaching_opposite_loops():
    """A hole's rim approaching its cluster's rim (gap 1.3 d, then 1.005 d): no surgery, and the
    budget becomes escape_fraction * d once the gap has shrunk since the previous check; the
    first sighting, a widening gap (a neck just made by a merge) and escape_fraction=None keep
    the ordinary check_fraction * d; two clusters at the same gap too."""
    top = Topology()
    assert not top.needs_surgery(hole_scene(1.3), H)
    assert top.max_step_displacement(H) == 0.25 * H  # first sighting: no record yet
    near = hole_scene(1.005)
    assert not top.needs_surgery(near, H)
    assert top.max_step_displacement(H) == pytest.approx(0.005 * H)
    assert not top.needs_surgery(near, H)  # a re-check of the same front keeps the state
    assert top.max_step_displacement(H) == pytest.approx(0.005 * H)
    assert not top.needs_surgery(hole_scene(1.2), H)  # widening
    assert top.max_step_displacement(H) == 0.25 * H
    off = Topology(escape_fraction=None)
    for g in (1.3, 1.005):
        assert not off.needs_surgery(hole_scene(g), H)
        assert off.max_step_displacement(H) == 0.25 * H
    r = 10.0
    two = Topology()
    for g in (1.3, 1.005):
        b = circle((30.0, 50.0), r, 400)
        c = circle((30.0 + 2 * r + g * H, 50.0), r, 400)
        assert not two.needs_surgery(FrontState.from_curves([b, c], L), H)
        assert two.max_step_displacement(H) == 0.25 * H


def test_escape_fraction_validation():
    with pytest.raises(ValueError, match="escape_fraction"):
        Topology(escape_fraction=0.3)
    with pytest.raises(ValueError, match="escape_fraction"):
        Topology(escape_fraction=0.0)
    with pytest.raises(TypeError, match="escape_fraction"):
        Topology(escape_fraction="0.01")
