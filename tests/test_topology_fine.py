"""Topology surgery when the marker spacing is much smaller than the contact distance (h << d).

Regression for the hole-escape cascade of ``validation/workprecision_tracker.py``
(``case_hole_escape(0.25, 4.0)``: h = 0.25, d = 1): the area defect of a long contact zone was
restored by sequential single-marker moves along the current chord normals, which zigzag once
the per-marker move is comparable to the spacing; the zigzags were new self-contacts, the
re-detection cut them into a cascade of splits, and a mis-grown zone left a 67-long segment
that made the spatial hash raise. The defect is now restored by one smooth simultaneous normal
displacement (exact quadratic), and a junction edge longer than 2 (d + longest segment) is
refused.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sharpfront.events import EVENT_KINDS, EventLog
from sharpfront.front import FrontState
from sharpfront.topology import Topology
from sharpfront.validity import check_front


def circle(c, r, n, cw=False):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def total_area(front, circles):
    return front.precipitate_area() + float(np.sum(circles["sign"] * np.pi * circles["radii"] ** 2))


def one_surgery(front, h, d):
    """One apply; returns (new front, circles, log rows) after the common checks."""
    top = Topology(contact_distance=d)
    assert top.needs_surgery(front, h)
    A0 = total_area(front, {"sign": np.zeros(0), "radii": np.zeros(0)})
    log = EventLog()
    g, circ = top.apply(front, 0.0, log, spacing=h)
    assert abs(total_area(g, circ) - A0) <= 1e-12 * max(A0, 1.0)
    assert check_front(g) == []
    assert not top.needs_surgery(g, h)
    return g, circ, list(log.rows())


def max_move(before, after):
    """Largest distance from a marker of ``after`` to the polygon ``before`` (its vertices,
    densely resampled), i.e. how far the surgery moved kept markers."""
    q = np.vstack([before, before[:1]])
    t = np.linspace(0, 1, 20, endpoint=False)
    dense = (q[:-1, None, :] * (1 - t)[None, :, None] + q[1:, None, :] * t[None, :, None]).reshape(
        -1, 2
    )
    from scipy.spatial import cKDTree

    return float(cKDTree(dense).query(after)[0].max())


def test_hole_escape_fine_spacing_regression():
    """The state of the failing run at detection (t = 207.2): cluster R = 41.66 with 1760
    markers, hole r = 20.91 with 450, gap 0.751 < d = 1, spacing 0.25 (markers 0.15 / 0.29)."""
    L = 200.0
    R, nR = 1760 * 0.14873132610326478 / (2 * math.pi), 1760
    r, nr = 450 * 0.291963198143124 / (2 * math.pi), 450
    gap = 0.7510605916595453
    c = np.array([100.0, 100.0])
    hole_c = c + np.array([R - r - gap, 0.0])
    f = FrontState.from_curves([circle(c, R, nR), circle(hole_c, r, nr, cw=True)], L)
    g, circ, rows = one_surgery(f, 0.25, 1.0)
    assert [row[1] for row in rows] == ["hole_escape"]
    assert g.n_curves == 1 and circ["radii"].size == 0
    seg = np.hypot(*np.diff(np.vstack([g.points, g.points[:1]]), axis=0).T)
    assert seg.max() <= 2.0 * (1.0 + 0.3)  # the two junction edges span the gap (~ d)
    # the area defect (~7.9) is spread smoothly: no kept marker moves by more than the gap
    # closes in a few steps (the old sequential moves reached 1.05, i.e. 7 spacings)
    assert max_move(np.vstack([f.curve(0), f.curve(1)]), g.points) < 0.2


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    h_over_d=st.sampled_from([1 / 8, 1 / 4, 1 / 2]),
    R=st.floats(6.0, 30.0),
    r_frac=st.floats(0.15, 0.8),
    gap=st.floats(0.02, 0.9),
    kind=st.sampled_from(["hole", "cluster"]),
    phase=st.floats(0.0, 2 * math.pi),
    jitter=st.floats(0.7, 1.3),
)
def test_fine_spacing_contact_is_one_clean_event(h_over_d, R, r_frac, gap, kind, phase, jitter):
    """Spacing much smaller than the contact distance (h = d/8 ... d/2): a hole at gap < d
    from its cluster's rim, or two clusters at gap < d, give exactly one event (hole_escape /
    merge), a valid front with no contact left, and the area conserved to 1e-12."""
    d = 1.0
    h = h_over_d * d
    L = 4.0 * R + 20.0
    r = max(r_frac * R, 2.0)
    c = np.array([L / 2, L / 2])
    u = np.array([math.cos(phase), math.sin(phase)])
    nR = max(8, int(2 * math.pi * R / (h * jitter)))
    nr = max(8, int(2 * math.pi * r / (h / jitter)))
    if kind == "hole":
        if R - r - gap < 0.5:
            r = R - gap - 0.5
            nr = max(8, int(2 * math.pi * r / (h / jitter)))
        curves = [circle(c, R, nR), circle(c + (R - r - gap) * u, r, nr, cw=True)]
        expect = "hole_escape"
    else:
        curves = [circle(c, R, nR), circle(c + (R + r + gap) * u, r, nr)]
        expect = "merge"
    f = FrontState.from_curves(curves, L)
    g, circ, rows = one_surgery(f, h, d)
    assert [row[1] for row in rows] == [expect]
    assert g.n_curves == 1 and circ["radii"].size == 0


def _jittered_scene(seed):
    """``naive_topology.random_scene`` at h = d/8 ... d/2 with its jittered polygons (jitter
    ~5 % of the radius, i.e. many spacings: zigzag loops with self-contacts everywhere)."""
    import naive_topology as naive

    rng = np.random.default_rng(seed)
    h = [1 / 8, 1 / 4, 1 / 2][seed % 3]
    mo = float(rng.choice([0.0, 0.2, 0.4]))
    f, _ = naive.random_scene(rng, L=60.0, h=h, d=1.0, max_overlap=mo)
    return f, h


@pytest.mark.parametrize("seed", [259, 18])
def test_zigzag_contacts_give_a_valid_front(seed):
    """Regression (third session): at h << d the zone ends of a contact between zigzag strands
    could be paired across a zig, so the two junction edges crossed (an X-shaped merge whose
    crossing later splits carried along: "segments 998 and 1000 of curve 5 intersect"), and a
    zone that swallowed a whole thin loop left 3-marker pieces asked to absorb its area
    (segments of hundreds of units, the spatial hash raised). Such reconnections are refused
    (junction edges crossing each other or a nearby segment; any marker moved by more than d
    by the area restoration) and, since the fourth session, resolved by the morphological
    fallback instead (the third session left them as contacts). After one apply the front is
    valid, no contact is left, the area is kept and every event names its curves."""
    f, h = _jittered_scene(seed)
    assert check_front(f) == []
    top = Topology(contact_distance=1.0)
    log = EventLog()
    A0 = f.precipitate_area()
    g, circ = top.apply(f, 0.0, log, spacing=h)
    assert len(log.kind) >= 1
    assert check_front(g) == []
    assert not top.needs_surgery(g, h)
    assert abs(total_area(g, circ) - A0) <= 1e-12 * max(A0, 1.0)
    for kind, par, ch in zip(log.kind, log.parents, log.children):
        assert kind in EVENT_KINDS and len(par) >= 1
        assert kind == "demote" or len(ch) >= 1


def test_junction_crossing_helper():
    """``_junction_crosses`` on a square with a folded junction edge and on a clean one."""
    from sharpfront.topology import _junction_crosses

    sq = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    dense = np.concatenate(
        [np.linspace(sq[k], sq[(k + 1) % 4], 5, endpoint=False) for k in range(4)]
    )
    assert not _junction_crosses(dense, np.zeros(2), [19, 0])
    bad = dense.copy()
    bad[0] = [2.0, -1.0]  # edge 19 -> 0 now crosses edge 1 -> 2
    assert _junction_crosses(bad, np.zeros(2), [19, 0])
