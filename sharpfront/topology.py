r"""Topology events of the polygon front: detection and area-conserving surgery.

The :class:`Topology` hook is called by :class:`sharpfront.Simulation` between chunks of
compiled steps. It finds, with the periodic spatial hash of :mod:`sharpfront._spatial`, every
place where two pieces of front come closer than the *contact distance* :math:`d` (segments of
different curves, distant parts of one curve, or a curve and its own periodic image), and every
closed loop about to vanish, and performs each as a small surgery:

* **Contact** — the *reconnection (exchange) move*. For the closest facing pair of segments, the
  contact *zone* is grown along both strands (every segment closer than :math:`d` to the other
  strand); the two zone strips are cut out and the four loose ends reconnected crosswise
  (start of strip A to end of strip B and start of B to end of A). Joining two curves gives a
  merge (two clusters, also across the periodic boundary; two holes; a hole escaping through its
  cluster's rim; a band breaking into a loop); cutting one curve in two gives a pinch-off, a
  merger enclosing empty plate (a new hole), or a loop that grew round the box becoming two
  wrapping rims. Windings add (a split distributes them) so wrapping falls out of the move.
* **Area** — the move changes the precipitate area by the signed area :math:`\Delta` of the small
  polygon between the removed strips (exactly computable); :math:`-\Delta` is restored by
  sequential normal moves of markers near the new junctions, each of which changes the area
  *linearly*, :math:`\delta a = \tfrac12\,\delta\times(p_{k+1}-p_{k-1})`, so the total is
  restored to round-off.
* **Vanishing** — a closed loop with :math:`|a| < \pi r_v^2` that is nearly round (isoperimetric
  ratio :math:`4\pi|a|/P^2 \ge` ``roundness``), or with :math:`|a| < \pi r_f^2`
  (``r_f`` = the forced radius), or with fewer than ``min_markers`` markers, is removed from the
  polygons and returned as a signed circle of radius :math:`\sqrt{|a|/\pi}` at its centroid (same
  area, so conservation is exact); the Simulation integrates the exact circle law through the
  vanishing. Logged as ``"demote"`` (same id).

Every event is logged (time, kind, parents, children, x, y). Children of a contact surgery get
new ids from ``front.next_id``. See docs/topology.md for the defaults and their justification.
"""

from __future__ import annotations

import math

import numpy as np

from sharpfront.events import EventLog
from sharpfront.front import FrontState

__all__ = ["ContactRefusedError", "Topology", "empty_circles"]


def empty_circles() -> dict:
    """An empty signed-circle set ``{"centers": (0, 2), "radii": (0,), "ids": (0,), "sign": (0,)}``."""
    return {
        "centers": np.zeros((0, 2)),
        "radii": np.zeros(0),
        "ids": np.zeros(0, np.int64),
        "sign": np.zeros(0, np.int64),
    }


def _check_opt_pos(name, value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number > 0 or None, got {type(value).__name__}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} = {value!r} is out of range; allowed range: {name} > 0")
    return v


def _shoelace(p, close_to):
    """Half the shoelace sum of polyline p (K, 2) closed by the edge p[-1] -> close_to
    (compiled, bit for bit the numpy sum: :func:`sharpfront._events_kernels.shoelace`)."""
    from sharpfront._events_kernels import _shoelace_kernel

    P = np.ascontiguousarray(p, dtype=np.float64)
    return float(_shoelace_kernel(P, float(close_to[0]), float(close_to[1]), np.empty(P.shape[0])))


def _curve_area(p, W):
    """Signed area of one curve (front.py formula), p (m, 2), W = L * winding (2,)."""
    return _shoelace(p, p[0] + W) + 0.5 * float(p[0, 0] * W[1] - p[0, 1] * W[0])


def _curve_areas(front: FrontState, table) -> np.ndarray:
    """Signed area of every curve, vectorised, shape (n,)."""
    n = front.n_curves
    if n == 0:
        return np.zeros(0)
    a, b = table["a"], table["b"]
    cr = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    s = np.add.reduceat(cr, front.offsets[:-1]) * 0.5
    p0 = front.points[front.offsets[:-1]]
    W = front.L * front.winding
    return s + 0.5 * (p0[:, 0] * W[:, 1] - p0[:, 1] * W[:, 0])


def _precipitate_area(front: FrontState) -> float:
    """``front.precipitate_area()``, vectorised over curves."""
    from sharpfront import _spatial

    if front.n_curves == 0:
        return front.L * front.L * front.background
    s = float(np.sum(_curve_areas(front, _spatial.segment_table(front))))
    L2 = front.L * front.L
    return s % L2 if front.wraps else s + L2 * front.background


class _Curve:
    """One curve during a surgery pass: markers (m, 2), winding (2,), id."""

    __slots__ = ("p", "w", "id")

    def __init__(self, p, w, cid):
        self.p = p
        self.w = np.asarray(w, np.int64)
        self.id = int(cid)


class _SegTable:
    """The segment table of ``front`` (:func:`sharpfront._spatial.segment_table`), built
    only as far as it is read: a surgery reads the rows of the few curves it reconnects
    (:meth:`rows`, from a table of that curve alone: the same per-curve values, bit for bit,
    since every row depends on its own curve only) and the curve of a segment
    (:meth:`curve_of`); indexing (``table["a"]`` etc.) builds the whole table (O(M), once),
    as the fallback, the global detection and the refusal check need."""

    __slots__ = ("front", "_full", "_rows")

    def __init__(self, front, full=None):
        self.front = front
        self._full = full
        self._rows = {}

    def full(self) -> dict:
        """The table of all segments (built on first use)."""
        if self._full is None:
            from sharpfront import _spatial

            self._full = _spatial.segment_table(self.front)
        return self._full

    def __getitem__(self, key):
        return self.full()[key]

    def curve_of(self, i) -> int:
        """The curve of segment (marker) ``i``."""
        if self._full is not None:
            return int(self._full["curve"][i])
        return int(np.searchsorted(self.front.offsets, i, side="right")) - 1

    def rows(self, c):
        """``(s0, s1, length, perimeter)`` of curve ``c``: arc intervals and lengths of its
        segments, shapes (m_c,), and its length."""
        c = int(c)
        t = self._full
        if t is not None:
            o0, o1 = int(self.front.offsets[c]), int(self.front.offsets[c + 1])
            return t["s0"][o0:o1], t["s1"][o0:o1], t["length"][o0:o1], float(t["perimeter"][c])
        r = self._rows.get(c)
        if r is None:
            from sharpfront._spatial import _segment_table_kernel

            # the table of curve c alone (what segment_table of a front of that curve gives:
            # the same kernel on the same arrays)
            f = self.front
            o0, o1 = int(f.offsets[c]), int(f.offsets[c + 1])
            m = o1 - o0
            pts = np.ascontiguousarray(f.points[o0:o1], dtype=np.float64)
            shift = np.ascontiguousarray(f.L * f.winding[c : c + 1], dtype=np.float64)
            b, length, s0, s1 = np.empty((m, 2)), np.empty(m), np.empty(m), np.empty(m)
            perim = np.zeros(1)
            _segment_table_kernel(
                pts, np.array([0, m], np.int64), shift.reshape(1, 2), b, length, s0, s1,
                np.empty(m, np.int64), perim,
            )  # fmt: skip
            r = (s0, s1, length, float(perim[0]))
            self._rows[c] = r
        return r


class Topology:
    r"""Topology hook: detection (O(M) spatial hash) and area-conserving surgery.

    Parameters
    ----------
    contact_distance : float, optional
        :math:`d`: two pieces of front closer than this merge. Default: the marker spacing
        ``h`` passed to :meth:`needs_surgery`. Justification (docs/topology.md): a gap narrower
        than one marker spacing is below the resolution of either curve, and in the continuum
        model, whose interface width is O(1) or more in these units (10-90 % width ~ 25 at
        n* = 0.2), fronts at such a distance already overlap; it is far below any radius of
        interest (loops smaller than a few ``h`` are handed to the circle law).
    vanish_radius : float, optional
        :math:`r_v`: closed loops with :math:`|a| < \pi r_v^2` go to the circle law. Given
        explicitly, every such loop is handed off at once. Default (None): loops below
        :math:`\pi (1.5 h)^2` are always handed off (the Simulation's own small-loop threshold),
        loops below :math:`\pi \max(2d, 1.5h)^2` when nearly round.
    roundness : float
        Isoperimetric ratio :math:`4\pi|a|/P^2` above which a small loop counts as round,
        ``0 < roundness <= 1`` (default 0.9).
    min_markers : int
        Closed loops with fewer markers are handed off regardless of size (default 5, ``>= 3``).
    arc_factor : float
        Two segments of one curve count as *distant parts* only when the arc length between
        them is at least ``arc_factor * d`` (default 2, which no pair of a round loop reaches
        while its chord is below d; ``>= 1``).
    spread : float
        The area defect of a reconnection is restored by markers within ``spread`` times the
        zone length (at least 4 marker spacings) of each new junction (default 3, ``> 0``).
    check_fraction : float
        :meth:`max_step_displacement` is ``check_fraction * d`` (default 0.25, ``0 < . <= 0.5``):
        smaller values check more often and locate contact times more precisely.
    approach_fraction : float, optional
        Near-contact refinement, ``0 < approach_fraction <= check_fraction`` (default None:
        off). When set, :meth:`needs_surgery` also finds the smallest gap :math:`g` in
        :math:`[d, (1 + 2\,\mathrm{check\_fraction})\,d)` between facing fronts, and the next
        :meth:`max_step_displacement` is :math:`\max(\mathrm{approach\_fraction}\,d,\
        (g - d)/2)` when that is smaller than ``check_fraction * d``: a contact is then found
        while the gap is at least :math:`(1 - 2\,\mathrm{approach\_fraction})\,d` (instead of
        :math:`(1 - 2\,\mathrm{check\_fraction})\,d`), so contact times are located more
        tightly, at the price of more checks near every close approach. The state is kept on
        the hook: use one hook per Simulation.
    escape_fraction : float, optional
        The same near-contact refinement applied by default to *hole-escape* approaches only:
        facing pairs of two closed loops of opposite orientation (a hole's rim and its
        cluster's outer rim, or an island and the rim of the hole round it) whose gap shrank
        since the previous check, default 0.005, ``0 < escape_fraction <= check_fraction``;
        None switches it off. It locates escape
        times (claim 5 of the paper) to ~1e-4 at the price of shorter steps during each escape
        approach only (a scene without holes pays nothing; docs/topology.md section 7).
        Ignored when ``approach_fraction`` (all approaches) is set.
    local_checks : bool
        Per-curve contact checks (default True; False: the global check of
        :meth:`needs_surgery` with :meth:`max_step_displacement`; docs/topology.md section 2):
        each curve
        :math:`c` carries the sum :math:`U_c` of its largest normal marker displacement per
        step and a limit :math:`\Lambda_c`; only the curves whose limit is due are re-checked
        (:meth:`check_local`), against every segment within :math:`R` =
        ``local_radius * d``. The Simulation keeps :math:`U` and :math:`\Lambda`.
    local_radius : float
        :math:`R / d` of the local checks (default 3, ``> 1``).
    validate : bool
        Run :func:`sharpfront.validity.check_front` after every apply and raise
        ``RuntimeError`` on a problem (tests and stress runs).
    max_events : int
        Safety cap on surgeries in one :meth:`apply` call (default 100000).
    """

    def __init__(
        self,
        contact_distance=None,
        vanish_radius=None,
        roundness: float = 0.9,
        min_markers: int = 5,
        arc_factor: float = 2.0,
        spread: float = 3.0,
        check_fraction: float = 0.25,
        approach_fraction=None,
        escape_fraction=0.005,
        validate: bool = False,
        max_events: int = 100_000,
        local_checks: bool = True,
        local_radius: float = 3.0,
    ):
        self.contact_distance = _check_opt_pos("contact_distance", contact_distance)
        self.vanish_radius = _check_opt_pos("vanish_radius", vanish_radius)
        if not (isinstance(roundness, (int, float)) and 0.0 < float(roundness) <= 1.0):
            raise ValueError(f"roundness = {roundness!r}; allowed range: 0 < roundness <= 1")
        if isinstance(min_markers, bool) or not isinstance(min_markers, (int, np.integer)):
            raise TypeError(f"min_markers must be an int >= 3, got {type(min_markers).__name__}")
        if min_markers < 3:
            raise ValueError(f"min_markers = {min_markers!r}; allowed range: min_markers >= 3")
        if not (isinstance(arc_factor, (int, float)) and float(arc_factor) >= 1.0):
            raise ValueError(f"arc_factor = {arc_factor!r}; allowed range: arc_factor >= 1")
        if not (isinstance(spread, (int, float)) and float(spread) > 0.0):
            raise ValueError(f"spread = {spread!r}; allowed range: spread > 0")
        if not (isinstance(check_fraction, (int, float)) and 0.0 < float(check_fraction) <= 0.5):
            raise ValueError(
                f"check_fraction = {check_fraction!r}; allowed range: 0 < check_fraction <= 0.5"
            )
        self.check_fraction = float(check_fraction)
        self.approach_fraction = self._check_fraction_opt("approach_fraction", approach_fraction)
        self.escape_fraction = self._check_fraction_opt("escape_fraction", escape_fraction)
        self._budget = None  # near-contact displacement budget from the last check
        self._escape_prev = {}  # smallest gap per pair of loop ids (hole escapes), last check
        self._escape_out = np.zeros(0)  # the approaching gaps found at the last check
        self._last = None  # the last detection, reused by apply on the same front
        self._work = {}  # workspace of check_local's tables (views valid until the next)
        self.kept = None  # after apply: input curve of each output curve (-1: new), (n_out,)
        if isinstance(max_events, bool) or not isinstance(max_events, (int, np.integer)):
            raise TypeError("max_events must be an int >= 1")
        if max_events < 1:
            raise ValueError(f"max_events = {max_events!r}; allowed range: max_events >= 1")
        if not isinstance(local_checks, (bool, np.bool_)):
            raise TypeError(f"local_checks must be a bool, got {type(local_checks).__name__}")
        self.local_checks = bool(local_checks)
        if not (
            isinstance(local_radius, (int, float))
            and not isinstance(local_radius, bool)
            and math.isfinite(local_radius)
            and float(local_radius) > 1.0
        ):
            raise ValueError(
                f"local_radius = {local_radius!r}; allowed range: finite local_radius > 1"
            )
        self.local_radius = float(local_radius)
        self.roundness = float(roundness)
        self.min_markers = int(min_markers)
        self.arc_factor = float(arc_factor)
        self.spread = float(spread)
        self.validate = bool(validate)
        self.max_events = int(max_events)
        self._spacing = None

    def _check_fraction_opt(self, name, value):
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name} must be a real number or None, got {type(value).__name__}")
        if not 0.0 < float(value) <= self.check_fraction:
            raise ValueError(
                f"{name} = {value!r}; allowed range: "
                f"0 < {name} <= check_fraction = {self.check_fraction!r}"
            )
        return float(value)

    def __repr__(self) -> str:
        return (
            f"Topology(contact_distance={self.contact_distance!r}, "
            f"vanish_radius={self.vanish_radius!r}, roundness={self.roundness!r}, "
            f"min_markers={self.min_markers!r})"
        )

    # ------------------------------------------------------------------ parameters
    def distances(self, spacing: float) -> tuple[float, float, float]:
        """Resolved ``(d, r_round, r_forced)`` for marker spacing ``spacing`` (see class doc)."""
        h = _check_opt_pos("spacing", spacing)
        if h is None:
            raise ValueError("spacing must be given (spacing > 0)")
        d = self.contact_distance if self.contact_distance is not None else h
        if self.vanish_radius is not None:
            return d, self.vanish_radius, self.vanish_radius
        rf = 1.5 * h
        return d, max(2.0 * d, rf), rf

    def max_step_displacement(self, spacing: float) -> float:
        """How far a marker may move between two checks: ``check_fraction * d`` (default d/4).

        Two facing fronts then close their gap by at most ``2 check_fraction d`` (d/2) between
        checks, so no crossing goes unseen and a contact is found while the gap is still
        ``>= d / 2``.
        """
        b = self.check_fraction * self.distances(spacing)[0]
        if self._budget is not None:
            b = min(b, self._budget)
        return b

    def _resolve_spacing(self, front, spacing):
        if spacing is not None:
            return float(spacing)
        if self._spacing is not None:
            return self._spacing
        if front.n_markers == 0:
            return 1.0
        from sharpfront import _spatial

        return float(np.median(_spatial.segment_table(front)["length"]))

    # ------------------------------------------------------------------ detection
    def vanish_due(self, front: FrontState, spacing: float, areas, perimeters) -> np.ndarray:
        """Indices of the closed loops due for the circle law (O(curves) given the signed
        ``areas`` and ``perimeters``, shape (n_curves,)): the test of :meth:`needs_surgery`."""
        _, r_round, r_forced = self.distances(spacing)
        return self._vanish_candidates(
            front, np.asarray(areas), {"perimeter": np.asarray(perimeters)}, r_round, r_forced
        )

    def _vanish_due_subset(self, front, r_round, r_forced, approx=None):
        """The loops of ``front`` due for the circle law, found without the whole front's
        segment table: ``(due, areas, perimeters)``, ``due`` sorted indices (k,), ``areas``
        and ``perimeters`` (n,) exact (as :func:`_curve_areas` and the segment table give
        them) at ``due`` and NaN elsewhere.

        The compiled areas (:mod:`sharpfront._geometry_kernels`, another summation order)
        select the loops that can be due (area below the larger hand-off radius with a
        relative margin of 1e-6, far above their round-off difference from the table's
        values, ~1e-15; or too few markers); the test of :meth:`_vanish_candidates` is then
        made with the exact values of those loops, from a front of those loops alone.
        ``approx`` (n,): signed areas within round-off of the exact ones (e.g. the stepper's
        per-curve summary; 0 where unknown, which makes the loop a candidate) used for the
        selection instead of the O(M) compiled pass.
        """
        from sharpfront import _spatial
        from sharpfront._geometry_kernels import _signed_areas

        n = front.n_curves
        off = front.offsets
        if approx is not None:
            # selection, exact values and test in one compiled call (the same arithmetic as
            # below: tests/test_topology.py::test_vanish_due_subset_matches_the_whole_table)
            from sharpfront._surgery_kernels import vanish_due_from_areas

            due, a_due, p_due = vanish_due_from_areas(
                front, approx, r_round, r_forced, self.roundness, self.min_markers
            )
            areas, perim = np.full(n, np.nan), np.full(n, np.nan)
            areas[due] = a_due
            perim[due] = p_due
            return due, areas, perim
        shift = front.L * front.winding.astype(np.float64)
        a0 = np.abs(_signed_areas(front.points, off, shift))
        sizes = off[1:] - off[:-1]
        r2 = max(r_round, r_forced) ** 2
        # the roundness test only narrows the area test: no perimeters needed to select
        cand = np.flatnonzero(
            (a0 < math.pi * r2 * (1.0 + 1e-6) + 1e-9) | (sizes < self.min_markers)
        )
        if cand.size:  # closed loops only (the winding of the few candidates)
            w = front.winding[cand]
            cand = cand[(w[:, 0] == 0) & (w[:, 1] == 0)]
        areas, perim = np.full(n, np.nan), np.full(n, np.nan)
        if cand.size == 0:
            return cand, areas, perim
        # the candidate loops alone, as a front (same markers, so the same table values)
        start, size = off[cand], sizes[cand]
        sub_off = np.zeros(cand.size + 1, np.int64)
        np.cumsum(size, out=sub_off[1:])
        idx = np.repeat(start - sub_off[:-1], size) + np.arange(int(sub_off[-1]))
        sub = FrontState._trusted(
            front.points[idx],
            sub_off,
            front.L,
            front.winding[cand],
            front.ids[cand],
            front.background,
            front.next_id,
        )
        tab = _spatial.segment_table(sub)
        a_sub = _curve_areas(sub, tab)
        d_sub = self._vanish_candidates(sub, a_sub, tab, r_round, r_forced)
        due = cand[d_sub]
        areas[due] = a_sub[d_sub]
        perim[due] = tab["perimeter"][d_sub]
        return due, areas, perim

    def _vanish_candidates(self, front, areas, table, r_round, r_forced):
        """Sorted indices of the closed loops due for the circle law: area below
        ``pi r_forced^2``, or below ``pi r_round^2`` and isoperimetric ratio at least
        ``roundness``, or fewer than ``min_markers`` markers. Elementwise on the loops that
        pass the area or size bound (few), so O(n) with small constants."""
        off = front.offsets
        sizes = off[1:] - off[:-1]
        absA = np.abs(areas)
        r2 = max(r_forced, r_round) ** 2
        k = np.flatnonzero((absA < math.pi * r2) | (sizes < self.min_markers))
        if k.size == 0:
            return k
        k = k[~np.any(front.winding[k] != 0, axis=1)]
        a, m = absA[k], sizes[k]
        P = np.asarray(table["perimeter"])[k]
        iso = np.where(P > 0, 4.0 * math.pi * a / np.maximum(P, 1e-300) ** 2, 0.0)
        due = (
            (a < math.pi * r_forced**2)
            | ((a < math.pi * r_round**2) & (iso >= self.roundness))
            | (m < self.min_markers)
        )
        return k[due]

    def needs_surgery(self, front: FrontState, spacing: float) -> bool:
        """Whether a contact or a vanishing loop is due (O(M) spatial hash).

        Parameters
        ----------
        front : FrontState
        spacing : float
            Target marker spacing ``h`` (sets the default contact distance).

        Returns
        -------
        bool
        """
        from sharpfront import _spatial

        if not isinstance(front, FrontState):
            raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
        d, r_round, r_forced = self.distances(spacing)
        self._spacing = float(spacing)
        # a re-check of the very front seen last (e.g. after a rejected step) keeps the
        # hole-escape approach state as it was
        if self.escape_fraction is not None:
            seen = self._recall(front, d)
            same_front = seen is not None and seen[1] is not None
        else:
            same_front = False
        self._budget = None
        if front.n_curves == 0:
            return False
        table = _spatial.segment_table(front)
        areas = _curve_areas(front, table)
        if self._vanish_candidates(front, areas, table, r_round, r_forced).size:
            self._remember(front, d, table, None)  # apply reuses the table
            return True
        frac = self.approach_fraction
        escape_only = False
        if frac is None and self.escape_fraction is not None:
            closed = ~np.any(front.winding != 0, axis=1)
            if np.any(closed & (areas < 0)) and np.any(closed & (areas > 0)):
                frac, escape_only = self.escape_fraction, True
        if frac is None:
            pairs = _spatial.close_segment_pairs(
                front, d, self.arc_factor * d, antiparallel_only=True, table=table
            )
            self._remember(front, d, table, pairs)
            return bool(pairs[0].size)
        d_far = (1.0 + 2.0 * self.check_fraction) * d
        if escape_only:
            # one more half-window, so that an approaching pair is seen at least once before
            # its gap enters [d, d_far) (the gap closes by <= 2 check_fraction d per check)
            d_far = (1.0 + 4.0 * self.check_fraction) * d
        pairs = _spatial.close_segment_pairs(
            front, d_far, self.arc_factor * d, antiparallel_only=True, table=table
        )
        near = pairs[3] < d
        self._remember(front, d, table, tuple(x[near] for x in pairs))
        if np.any(near):
            self._escape_prev = {}
            return True
        dist = pairs[3]
        if escape_only:
            dist = self._escape_approach(front, table, areas, pairs, d, same_front)
        if dist.size == 0:
            return False
        g = float(dist.min())
        b = max(frac * d, 0.5 * (g - d))
        if b < self.check_fraction * d:
            self._budget = b
        return False

    def local_slack_max(self, spacing: float) -> float:
        """The largest displacement a local check grants a curve: :math:`(R - d/2)/2`."""
        d = self.distances(spacing)[0]
        return 0.5 * (self.local_radius * d - 0.5 * d)

    def check_local(self, front: FrontState, spacing: float, curves, U, lim, summary=None) -> bool:
        r"""Local contact check of ``curves``; updates the per-curve limits ``lim`` in place.

        Every segment pair within :math:`R` = ``local_radius * d`` with a segment on one of
        ``curves`` (set :math:`Q`) is measured (all directions; distant parts of one curve as
        in :meth:`needs_surgery`); then, with :math:`U` the per-curve cumulative normal
        displacement,

        .. math::

            \Lambda_x = U_x + (R - d/2)/2 \quad (x \in Q), \qquad
            \Lambda_z = \min(\Lambda_z,\ U_z + (g_{xy} - d/2)/2),\ z \in \{x, y\}

        for every pair found (gap :math:`g_{xy}`). As long as no curve moves past its limit,
        no pair comes closer than :math:`d/2` before one of its curves is checked again, so a
        contact (facing pair at :math:`g < d`) is found at :math:`g \ge d/2`. Hole-escape
        pairs (facing pairs of two closed loops of opposite orientation) keep the refinement
        of ``escape_fraction`` (``approach_fraction``: every facing pair): at
        :math:`g \ge (1 + 2\,\mathrm{check\_fraction}) d` their slack is at most
        :math:`(g - d)/2`, and while such a pair approaches inside that window it is
        :math:`\max(\mathrm{frac}\, d, (g - d)/2)`. Slacks are floored at
        :math:`10^{-3} d` (a refused reconnection can leave a pair below :math:`d/2`).

        Parameters
        ----------
        front : FrontState
        spacing : float
            Marker spacing ``h``.
        curves : array_like of int
            :math:`Q`, curve indices.
        U, lim : ndarray, shape (n_curves,)
            Cumulative displacements (read) and limits (updated).
        summary : tuple of ndarray, optional
            ``(box, area, perimeter)`` of every curve of ``front``, shapes (n, 4), (n,), (n,)
            (the stepper's per-curve summary, ``StepperState.curve_box``, ``curve_area``,
            ``curve_perimeter`` with ``summary_ok``): handed to
            :func:`sharpfront._spatial.local_check`, which then skips its O(M) box and area
            pass; the areas and lengths used for the vanishing test are then those values
            (equal to the markers' sums up to rounding).

        Returns
        -------
        bool
            Whether a surgery is due (a contact from :math:`Q`, or a vanishing loop anywhere):
            :meth:`apply` then reuses this detection.
        """
        from sharpfront import _spatial

        if not isinstance(front, FrontState):
            raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
        d, r_round, r_forced = self.distances(spacing)
        self._spacing = float(spacing)
        self._budget = None
        n = front.n_curves
        U = np.asarray(U, dtype=np.float64)
        if U.shape != (n,) or not isinstance(lim, np.ndarray) or lim.shape != (n,):
            raise ValueError(f"U and lim must be float arrays of shape ({n},) (one per curve)")
        if n == 0:
            return False
        Q = np.asarray(curves, dtype=np.int64).ravel()
        if Q.size > 1 and not bool(np.all(Q[1:] > Q[:-1])):
            Q = np.unique(Q)  # (the Simulation passes sorted unique indices)
        if Q.size and (Q[0] < 0 or Q[-1] >= n):
            raise ValueError(f"curves must be curve indices in [0, {n}); got {Q[[0, -1]]}")
        if lim.dtype != np.float64 or not lim.flags.c_contiguous:
            raise ValueError(f"lim must be a contiguous float64 array of shape ({n},)")
        R = self.local_radius * d
        # no table of all segments: boxes and areas in one O(M) compiled pass (a few ns per
        # marker; skipped for the curves of `summary`), then the pairs from the segments of Q
        # and of the curves whose boxes come within R of theirs, reduced to the limits in the
        # pair loop itself (O(those markers) + O(curves)); only the facing pairs below the
        # escape window come back. One compiled call also sets the limits of Q first and
        # counts the loops that may be due for the circle law
        frac = self.approach_fraction
        esc_mode = 0
        window = d
        if frac is not None or self.escape_fraction is not None:
            esc_mode = 2 if frac is not None else 1
            frac = frac if frac is not None else self.escape_fraction
            window = (1.0 + 2.0 * self.check_fraction) * d
        floor = 1e-3 * d
        r2 = max(r_forced, r_round) ** 2
        (ci, cj, cs, cg, ca, cb), areas, perims, n_van = _spatial._local_check_core(
            front,
            np.ascontiguousarray(Q),
            U,
            lim,
            0.5 * (R - 0.5 * d),
            R,
            d,
            self.arc_factor * d,
            esc_mode,
            window,
            floor,
            _spatial._summary_args(summary, None, n),
            math.pi * r2,
            self.min_markers,
            self._work,
        )
        if esc_mode and cg.size:
            # the escape refinement inside the window [d, window): per pair of loops (few)
            k = np.flatnonzero(cg >= d)
            if esc_mode == 1 and k.size:
                # two closed loops of opposite orientation (looked up for these pairs only)
                x, y = ca[k], cb[k]
                wx, wy = front.winding[x], front.winding[y]
                closed = (wx[:, 0] == 0) & (wx[:, 1] == 0) & (wy[:, 0] == 0) & (wy[:, 1] == 0)
                k = k[(x != y) & closed & (np.sign(areas[x]) * np.sign(areas[y]) < 0)]
            if k.size:
                ia, ib = front.ids[ca[k]], front.ids[cb[k]]
                lo, hi = np.minimum(ia, ib), np.maximum(ia, ib)
                g = cg[k]
                srt = np.lexsort((g, hi, lo))
                k, lo, hi, g = k[srt], lo[srt], hi[srt], g[srt]
                first = np.flatnonzero(np.r_[True, (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])])
                prev = self._escape_prev
                for q in first:  # one entry per pair of loops (few)
                    key = (int(lo[q]), int(hi[q]))
                    gk = float(g[q])
                    if key in prev and gk < prev[key]:
                        grp = k[q : (first[first > q][0] if np.any(first > q) else k.size)]
                        b = max(frac * d, 0.5 * (gk - d))
                        sl = np.maximum(np.minimum(0.5 * (cg[grp] - 0.5 * d), b), floor)
                        np.minimum.at(lim, ca[grp], U[ca[grp]] + sl)
                        np.minimum.at(lim, cb[grp], U[cb[grp]] + sl)
                    prev[key] = gk
        if (
            n_van
            and self._vanish_candidates(front, areas, {"perimeter": perims}, r_round, r_forced).size
        ):
            # apply reuses this detection; its segment table is built as far as the
            # surgery reads it (the rows of the curves it reconnects), not here (O(M))
            self._remember(front, d, None, None)
            return True
        if cg.size:
            near = cg < d  # facing pairs only come back
            if np.any(near):
                self._remember(front, d, None, (ci[near], cj[near], cs[near], cg[near]))
                return True
        return False

    def _escape_approach(self, front, table, areas, pairs, d, same_front=False):
        """Gaps of the hole-escape pairs that are *approaching*, shape (k,).

        Facing segment pairs of two closed loops of opposite orientation are grouped by the
        loops' ids; a group counts when its smallest gap is below
        ``(1 + 2 check_fraction) d`` and smaller than the same group's gap at the previous
        check (a neck just made by a merge has its two rims at ~d but widens: no
        refinement). The groups' gaps are kept for the next check; a re-check of the same
        front (``same_front``) returns the previous answer and keeps the records.
        """
        if same_front:
            return self._escape_out
        ca, cb = table["curve"][pairs[0]], table["curve"][pairs[1]]
        closed = ~np.any(front.winding != 0, axis=1)
        sel = (ca != cb) & closed[ca] & closed[cb] & (areas[ca] * areas[cb] < 0)
        prev = self._escape_prev
        self._escape_prev = {}
        self._escape_out = np.zeros(0)
        if not np.any(sel):
            return self._escape_out
        ia, ib = front.ids[ca[sel]], front.ids[cb[sel]]
        lo, hi = np.minimum(ia, ib), np.maximum(ia, ib)
        g = pairs[3][sel]
        srt = np.lexsort((g, hi, lo))
        lo, hi, g = lo[srt], hi[srt], g[srt]
        first = np.flatnonzero(np.r_[True, (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])])
        out = []
        window = (1.0 + 2.0 * self.check_fraction) * d
        for k in first:  # one entry per pair of loops (few)
            key = (int(lo[k]), int(hi[k]))
            gk = float(g[k])
            self._escape_prev[key] = gk
            if gk < window and key in prev and gk < prev[key]:
                out.append(gk)
        self._escape_out = np.asarray(out, float)
        return self._escape_out

    def _remember(self, front, d, table, pairs):
        """Keep the last detection (with a copy of the markers, in the hook's workspace) for
        the next :meth:`apply`."""
        m = front.points.shape[0]
        w = self._work
        if w.get("pts_m", -1) < m:
            w["pts_m"] = max(m, int(1.25 * w.get("pts_m", 0)))
            w["pts"] = np.empty((w["pts_m"], 2))
        pts = w["pts"][:m]
        np.copyto(pts, front.points)
        self._last = (
            pts,
            front.offsets.copy(),
            front.winding.copy(),
            d,
            table,
            pairs,
        )

    def _recall(self, front, d):
        """The detection of :meth:`needs_surgery` if ``front`` is the front it saw, else None."""
        last = self._last
        if last is None:
            return None
        pts, off, w, d0, table, pairs = last
        if (
            d0 == d
            and pts.shape == front.points.shape
            and np.array_equal(off, front.offsets)
            and np.array_equal(w, front.winding)
            and np.array_equal(pts, front.points)
        ):
            return table, pairs
        return None

    # ------------------------------------------------------------------ surgery
    def apply(
        self,
        front: FrontState,
        t: float,
        log: EventLog,
        spacing=None,
        contacts=True,
        areas=None,
        summary=None,
    ):
        """Perform every due surgery; log each event.

        Parameters
        ----------
        front : FrontState
        t : float
            Current time (for the log).
        log : EventLog
            Receives one row per event.
        spacing : float, optional
            Marker spacing; default the one last passed to :meth:`needs_surgery`, else the
            median segment length.
        contacts : bool
            ``False``: only the vanishing loops are handled (the caller checks contacts
            itself right after, e.g. the Simulation after a small-loop stop).
        areas : ndarray, shape (n_curves,), optional
            The signed areas of ``front``'s curves within round-off (e.g. the stepper's
            per-curve summary). Only used to select the loops that may be due for the circle
            law (with a relative margin of 1e-6); the test itself uses exact values. Without
            it that selection costs one O(M) pass.
        summary : tuple of ndarray, optional
            ``(box, area, perimeter)`` of ``front``'s curves, shapes (n, 4), (n,), (n,) (the
            stepper's per-curve summary, see :meth:`check_local`): the re-detection after a
            contact pass (the compiled local query from the curves it made) then takes the
            kept curves' boxes from it instead of an O(M) pass over the markers (the same
            pairs: a box only selects candidates).

        Returns
        -------
        new_front : FrontState
            The front after surgery; untouched curves keep their ids and markers bit for bit.
            Which ones: afterwards ``self.kept`` (n_out,) int64 holds, for each curve of
            ``new_front``, the index of the unchanged input curve it is, or -1 for a curve the
            surgery made.
        circles : dict
            New signed circles ``{"centers": (k, 2), "radii": (k,), "ids": (k,), "sign": (k,)}``
            (loops handed to the circle law; same ids as the loops they replace).
        """
        from sharpfront import _spatial

        if not isinstance(front, FrontState):
            raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
        if not isinstance(log, EventLog):
            raise TypeError(f"log must be an EventLog, got {type(log).__name__}")
        a_in = None
        if areas is not None:
            a_in = np.asarray(areas, dtype=np.float64)
            if a_in.shape != (front.n_curves,):
                raise ValueError(
                    f"areas must have shape ({front.n_curves},) (one per curve of front), "
                    f"got {a_in.shape}"
                )
        s_in = None
        if summary is not None:
            s_in = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in summary)
            n0 = front.n_curves
            if len(s_in) != 3 or [x.shape for x in s_in] != [(n0, 4), (n0,), (n0,)]:
                raise ValueError(
                    f"summary must be (box, area, perimeter) of shapes ({n0}, 4), ({n0},), ({n0},)"
                )
        h = self._resolve_spacing(front, spacing)
        d, r_round, r_forced = self.distances(h)
        L = front.L
        wraps0 = front.wraps
        A0 = _precipitate_area(front) if wraps0 else None  # only needed if wrapping ends
        circ = {"centers": [], "radii": [], "ids": [], "sign": []}
        next_id = [int(front.next_id)]
        n_events = 0
        failed: set = set()
        # the detection of the last check when it saw this front (O(M) comparison); not
        # needed with no contact stage and the areas given (the vanishing stage then uses
        # neither its table nor its pairs)
        known = self._recall(front, d) if contacts or a_in is None else None
        # the segment table of the current `front` while it is known (reused for the
        # vanishing stage when no contact pass changed the front), built lazily
        table_now = None
        if known is not None:
            table_now = _SegTable(front, known[0])
            known = (table_now, known[1])
        if not contacts or (known is not None and known[1] is None):
            known = None
        kept = np.arange(front.n_curves, dtype=np.int64)  # input curve of each curve, -1: new
        fresh = None  # curves made by the last pass (None: query all)
        # zones refused by `_reconnect`'s move bound, valid for one segment table
        refused: list = [None, []]
        while contacts:
            # ---- contacts: one pass handles every disjoint contact, then re-detect
            if front.n_curves == 0:
                break
            if known is not None:  # the detection needs_surgery just did on this front
                table, (ci, cj, cs, cd) = known
                known = None
            else:
                # after a pass every contact left involves a curve it created (the others
                # were reconnected or refused): query only from those
                if fresh is not None and self.local_checks:
                    sub = None
                    if s_in is not None:  # the kept curves' rows (the new ones are measured)
                        k0 = np.maximum(kept, 0)
                        sub = (s_in[0][k0], s_in[1][k0], s_in[2][k0], kept >= 0)
                    ci, cj, cs, cd = self._contacts_from(front, fresh, d, sub)
                    if ci.size == 0:
                        break  # no table of all segments needed (O(M))
                    table = table_now if table_now is not None else _SegTable(front)
                    table_now = table
                else:
                    table = table_now if table_now is not None else _SegTable(front)
                    table_now = table
                    ci, cj, cs, cd = _spatial.close_segment_pairs(
                        front,
                        d,
                        self.arc_factor * d,
                        antiparallel_only=True,
                        table=table.full(),
                        curves=fresh,
                    )
            if ci.size == 0:
                break
            if refused[0] is not table:
                refused[0], refused[1] = table, []
            order = np.argsort(cd, kind="stable").tolist()
            # the curves of every pair at once (table.curve_of, vectorised)
            off_now = front.offsets
            cur_i = (np.searchsorted(off_now, ci, side="right") - 1).tolist()
            cur_j = (np.searchsorted(off_now, cj, side="right") - 1).tolist()
            touched = np.zeros(front.n_curves, bool)
            new_curves: list[_Curve] = []
            did = 0
            # the reconnection move on every pair first (closest first); the contacts it
            # refuses go to the morphological fallback afterwards, if their curves are still
            # untouched (another pair of the same curves may have been reconnected meanwhile)
            deferred: dict = {}
            n_refused: dict = {}  # refusals of the move per pair of curves
            for stage in (0, 1):
                for k in order if stage == 0 else list(deferred):
                    i, j = int(ci[k]), int(cj[k])
                    a, b = cur_i[k], cur_j[k]
                    if touched[a] or touched[b]:
                        continue
                    key = (
                        int(front.ids[a]),
                        int(front.ids[b]),
                        i - int(front.offsets[a]),
                        j - int(front.offsets[b]),
                    )
                    if key in failed:
                        continue
                    if stage == 0:
                        ab = (min(a, b), max(a, b))
                        if n_refused.get(ab, 0) >= _MOVE_TRIES:
                            # the move refused this pair of curves often enough: growing
                            # zone after zone along a zigzag costs O(m^2) apiece
                            deferred[k] = f"move refused {_MOVE_TRIES} times"
                            continue
                        res = self._reconnect(front, table, i, j, cs[k], d, h, refused[1])
                        if isinstance(res, str):
                            n_refused[ab] = n_refused.get(ab, 0) + 1
                            deferred[k] = res
                            continue
                    else:
                        res = self._fallback(
                            front, table, i, j, cs[k], d, h, refused[1], touched, deferred[k]
                        )
                    if res is None:
                        failed.add(key)
                        continue
                    pieces, kind, where, info = res[:4]
                    # the fallback may replace further loops of the contact group
                    consumed = res[4] if len(res) > 4 else (a, b)
                    touched[list(consumed)] = True
                    children = []
                    for pc in pieces:
                        pc.id = next_id[0]
                        next_id[0] += 1
                        children.append(pc.id)
                        new_curves.append(pc)
                    parents = tuple(int(front.ids[c]) for c in dict.fromkeys(consumed))
                    x, y = (float(v) - L * math.floor(float(v) / L) for v in where)
                    info = (info + f" gap={float(cd[k])!r}").strip()
                    log.append(t, kind, parents, children, x, y, info)
                    did += 1
                    n_events += 1
                    if n_events >= self.max_events:
                        break
                if n_events >= self.max_events:
                    break
            if did == 0:
                break
            front = self._drop(front, ~touched, next_id[0], new_curves)
            kept = np.concatenate([kept[~touched], np.full(len(new_curves), -1, np.int64)])
            table_now = None
            fresh = np.arange(front.n_curves - len(new_curves), front.n_curves)
            if n_events >= self.max_events:
                break
        # ---- vanishing loops -> circles
        hint = None
        if a_in is not None and front.n_curves:
            # areas of the kept input curves; 0 (a candidate) for the curves made here
            hint = np.where(kept >= 0, a_in[np.maximum(kept, 0)], 0.0)
        if front.n_curves:
            if hint is not None:
                # the candidates from the areas given, exact values and test on those only
                # (the same values as from the whole table: same loops, radii and log)
                due, areas, perim = self._vanish_due_subset(front, r_round, r_forced, hint)
            elif table_now is not None:
                table = table_now
                areas, perim = _curve_areas(front, table), table["perimeter"]
                due = self._vanish_candidates(front, areas, table, r_round, r_forced)
            else:
                # no segment table of this front yet: the loops that may be due (compiled
                # areas and perimeters, with a margin far above their round-off), then the
                # exact values and test on those loops only (the same formulas as on the
                # whole table, so the same loops, radii and log), not the whole front
                due, areas, perim = self._vanish_due_subset(front, r_round, r_forced)
            if due.size:
                cen = self._centroids(front, due)
                n_mark = (front.offsets[due + 1] - front.offsets[due]).tolist()
                # (Python floats and ints of the same values, converted once)
                a_l, p_l, id_l = areas[due].tolist(), perim[due].tolist(), front.ids[due].tolist()
                for q, (a, P, cid, cq) in enumerate(zip(a_l, p_l, id_l, cen.tolist())):
                    circ["centers"].append(cq)
                    circ["radii"].append(math.sqrt(abs(a) / math.pi))
                    circ["ids"].append(cid)
                    circ["sign"].append(1 if a > 0 else -1)
                    log.append(
                        t,
                        "demote",
                        (cid,),
                        (cid,),
                        cq[0],
                        cq[1],
                        f"area={a!r} iso={4 * math.pi * abs(a) / P**2:.4f} markers={n_mark[q]}",
                    )
                keepmask = np.ones(front.n_curves, bool)
                keepmask[due] = False
                front = self._drop(front, keepmask, next_id[0])
                kept = kept[keepmask]
        # ---- background after a change of wrapping state
        if wraps0 and not front.wraps:
            raw = float(np.sum(_curve_areas(front, _spatial.segment_table(front))))
            raw += sum(s * math.pi * r * r for s, r in zip(circ["sign"], circ["radii"]))
            target = A0
            bg = 0 if abs(raw - target) <= abs(raw + L * L - target) else 1
            front = FrontState(
                front.points, front.offsets, L, front.winding, front.ids, bg, front.next_id
            )
        circles = empty_circles()
        if circ["radii"]:
            circles = {
                "centers": np.asarray(circ["centers"], float).reshape(-1, 2),
                "radii": np.asarray(circ["radii"], float),
                "ids": np.asarray(circ["ids"], np.int64),
                "sign": np.asarray(circ["sign"], np.int64),
            }
        self.kept = kept
        if self.validate:
            from sharpfront.validity import check_front

            probs = check_front(front)
            if probs:
                raise RuntimeError("front invalid after topology surgery: " + "; ".join(probs))
        return front, circles

    # ------------------------------------------------------------------ helpers
    def _contacts_from(self, front, curves, d, summary=None):
        """The contacts (facing segment pairs closer than ``d``) with a segment on one of
        ``curves`` (sorted indices): ``(i, j, shift, dist)`` as from
        :func:`sharpfront._spatial.close_segment_pairs` on the whole table restricted to
        ``curves``, from the compiled local query of the per-curve checks
        (:func:`sharpfront._spatial.local_check` with radius ``d``, which returns the same
        pairs and distances, canonical order) instead of a hash of all segments.
        ``summary``: ``(box, area, perimeter, valid)`` of ``front``'s curves, handed to the
        query (its O(M) box pass then skips the valid curves; the same pairs)."""
        from sharpfront import _spatial

        n = front.n_curves
        Q = np.ascontiguousarray(np.unique(np.asarray(curves, np.int64)))
        if Q.size == 0:
            e = np.zeros(0, np.int64)
            return e, e, np.zeros((0, 2), np.int64), np.zeros(0)
        U = np.zeros(n)
        lim = np.full(n, np.inf)  # limits are not kept here (the Simulation's checks follow)
        kw = {}
        if summary is not None:
            kw = {"summary": summary[:3], "valid": summary[3]}
        (ci, cj, cs, cg, _, _), _, _ = _spatial.local_check(
            front, d, Q, U, lim, d, self.arc_factor * d, 0, d, 1e-3 * d, work=self._work, **kw
        )
        near = cg < d
        return ci[near], cj[near], cs[near], cg[near]

    @staticmethod
    def _assemble(curves, L, background, next_id) -> FrontState:
        if not curves:
            return FrontState(
                np.zeros((0, 2)), np.zeros(1, np.int64), L, background=background, next_id=next_id
            )
        pts = [c.p for c in curves]
        sizes = [c.p.shape[0] for c in curves]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        return FrontState(
            np.concatenate(pts),
            offsets,
            L,
            np.array([c.w for c in curves], np.int64).reshape(-1, 2),
            np.array([c.id for c in curves], np.int64),
            background,
            next_id,
        )

    @staticmethod
    def _drop(front, keepmask, next_id, extra=()) -> FrontState:
        """The front without the curves where ``keepmask`` (n,) is False, followed by the
        curves ``extra`` (list of :class:`_Curve`); vectorised over the kept curves."""
        from sharpfront._events_kernels import _compact_kernel

        # the kept curves' markers, offsets, windings and ids in one compiled pass (copies),
        # with room for the new curves at the end
        extra_m = sum(c.p.shape[0] for c in extra)
        pts, off_k, winding, ids, removed, id_max = _compact_kernel(
            np.ascontiguousarray(front.points, dtype=np.float64),
            np.ascontiguousarray(front.offsets, dtype=np.int64),
            np.ascontiguousarray(front.winding, dtype=np.int64),
            np.ascontiguousarray(front.ids, dtype=np.int64),
            np.ascontiguousarray(keepmask, dtype=np.uint8),
            extra_m,
            len(extra),
        )
        nk = off_k.size - 1
        if not extra:
            # a subset of a valid front is valid: no O(M) re-validation (ids stay unique)
            return FrontState._trusted(pts, off_k, front.L, winding, ids, front.background, next_id)
        k0 = int(off_k[-1])
        k = k0
        sizes = []
        for q, c in enumerate(extra):
            m = c.p.shape[0]
            pts[k : k + m] = c.p
            k += m
            sizes.append(k)
            winding[nk + q] = c.w.reshape(2)
            ids[nk + q] = c.id
        offsets = np.concatenate([off_k, np.asarray(sizes, np.int64)])
        # the kept curves are valid; the new pieces are checked here (O(their markers)):
        # >= 3 markers each, finite, ids above every old one (unique), windings summing to
        # those of the curves they replace (total winding stays zero)
        ok = (
            all(c.p.shape[0] >= 3 for c in extra)
            and bool(np.all(np.isfinite(pts[k0:])))
            and (nk == 0 or min(c.id for c in extra) > int(id_max))
            and len({c.id for c in extra}) == len(extra)
            and next_id > max(c.id for c in extra)
            and np.array_equal(removed, winding[nk:].sum(axis=0))
        )
        if ok:
            return FrontState._trusted(
                pts, offsets, front.L, winding, ids, front.background, next_id
            )
        return FrontState(pts, offsets, front.L, winding, ids, front.background, next_id)

    @staticmethod
    def _centroids(front, idx):
        """Area centroids of the closed loops ``idx``, wrapped into the box, shape (k, 2)
        (compiled: :func:`sharpfront._events_kernels.loop_centroids`)."""
        from sharpfront._events_kernels import loop_centroids

        return loop_centroids(front.points, front.offsets, idx, front.L)

    def _reconnect(self, front, table, i, j, shift, d, h, refused=None):
        """The reconnection move at the segment pair (i, j + L*shift): ``(pieces, kind, where,
        info)``; None when the pair is no contact (or lies in a zone refused in this pass);
        a str (the reason) when the move refuses the contact: :meth:`apply` then hands the
        pair to :meth:`_fallback` once every other pair of the pass has been tried.
        ``refused`` (list) is the memo of this pass (same segment table)."""
        if refused is None:
            refused = []
        return self._reconnect_move(front, table, i, j, shift, d, h, refused)

    def _fallback(self, front, table, i, j, shift, d, h, refused, touched, reason):
        """The morphological fallback (:mod:`sharpfront._surgery_boolean`) for a contact the
        move refused (``reason``): ``(pieces, kind, where, info, consumed)``, ``consumed`` the
        curve indices replaced (the contact's curves and any loop added to the group), or
        None. Raises :class:`ContactRefusedError` when it refuses too and the gap is below
        ``REFUSED_GAP * d``. ``touched`` (n,) bool: the curves already replaced in this pass.
        """
        from sharpfront import _surgery_boolean as sb

        a = table.curve_of(i)
        b = table.curve_of(j)
        key = ("morph", min(a, b), max(a, b))
        if key in refused:
            return None
        S = np.asarray(shift, np.int64)
        group, shifts = ([a], [np.zeros(2)]) if a == b else ([a, b], [np.zeros(2), S])
        try:
            wa = front.winding[a]
            if a == b and np.any(S != 0) and (S[0] * wa[1] != S[1] * wa[0] or not np.any(wa)):
                # (a band meeting a lift of itself along its winding is a self-contact on
                # the universal cover, which the fallback's band path handles)
                raise sb.Refusal("a loop meeting its own periodic image")
            rings, winds, consumed, info = sb.resolve(
                front, table, group, shifts, d, h, self.arc_factor, touched, reason=reason
            )
        except sb.Refusal as exc:
            refused.append(key)
            _raise_if_too_close(front, table, i, j, S, d, f"{reason}; fallback: {exc}")
            return None
        L = front.L
        out = []
        for p, w in zip(rings, winds):
            sh = L * np.floor(p[0] / L)
            out.append(_Curve(p - sh, w, -1))
        kind = _classify_morph(front, consumed, out, L)
        pa0 = front.points[i]
        pb0 = front.points[j] + L * S
        where = 0.5 * (pa0 + pb0)
        return out, kind, where, info, consumed

    def _reconnect_move(self, front, table, i, j, shift, d, h, refused=None):
        """One reconnection at the segment pair (i, j + L*shift); None if it cannot be done.

        ``refused`` (list, appended to): the zones this pass has refused on the same segment
        table, as ``(a, b, start_a, len_a, start_b, len_b)``; a pair inside one is refused at
        once."""
        L = front.L
        off = front.offsets
        a = table.curve_of(i)
        b = table.curve_of(j)
        S = np.asarray(shift, np.int64)
        ma = int(off[a + 1] - off[a])
        mb = int(off[b + 1] - off[b])
        wa = front.winding[a]
        wb = front.winding[b]
        fa, fb = int(off[a]), int(off[b])
        pa, pb = front.points[fa : fa + ma], front.points[fb : fb + mb]
        # a pair inside a zone already refused (by the move bound below) in this pass (same
        # segment table) is refused at once: growing the same long zone again from each of
        # its hundreds of pairs cost ~0.5 s apiece
        if refused is None:
            refused = []
        for z in refused:
            if len(z) != 6:
                continue
            a_, b_, lo_a, n_a, lo_b, n_b = z
            if a_ == a and b_ == b and (i - fa - lo_a) % ma <= n_a and (j - fb - lo_b) % mb <= n_b:
                return None

        def coords(p, m, w, lo, hi, base):
            """Lifted marker coordinates at the lifted local indices ``lo .. hi - 1``, shape
            (hi - lo, 2): ``p[i mod m] + L * ((i // m) * w) + base``, one slice per lap (the
            same values as that formula elementwise: the zero lift term is left out, which
            changes nothing once ``base`` is added)."""
            if hi <= lo:
                return np.zeros((0, 2)) + base
            k0, k1 = lo // m, (hi - 1) // m
            parts = []
            for k in range(k0, k1 + 1):
                q = p[max(lo, k * m) - k * m : min(hi, (k + 1) * m) - k * m]
                if k:
                    q = q + L * (k * w)
                parts.append(q + base)
            return parts[0] if len(parts) == 1 else np.concatenate(parts)

        same = a == b
        la = i - fa
        same_lift = False
        baseB = L * S.astype(float)
        D = None
        if same:
            m = ma
            lb = j - fa
            if np.any(wa != 0):
                # same lift of a wrapping curve when S is a multiple of the winding
                for k0 in range(-3, 4):
                    if np.array_equal(S, k0 * wa):
                        lb = lb + k0 * m
                        if lb < la:
                            la, lb = lb, la
                        baseB = np.zeros(2)
                        same_lift = True
                        break
            else:
                same_lift = not np.any(S != 0)
            D = lb - la
            if not (0 < D < m):
                return "strand order"
        base_a = np.zeros(2)
        # arc positions of lifted segments
        s0a, s1a, len_a, Pa = table.rows(a)

        def arcs(s0, s1, P, m, lidx):
            k = np.floor_divide(lidx, m)
            r = lidx - k * m
            return s0[r] + k * P, s1[r] + k * P

        # ---- grow the zone with windows of doubling size
        K = 8
        closed_a = not np.any(wa != 0)
        while True:
            if same:
                # windows limited so the two chains keep >= 1 marker each
                KA = min(K, m)
                KB = KA
            else:
                KA = min(K, ma)
                KB = min(K, mb)
            ia = np.arange(la - KA, la + KA + 1)
            lbb = lb if same else j - fb
            ib = np.arange(lbb - KB, lbb + KB + 1)
            # segment ends: the markers of the window and one more (the same values as
            # coordinates of ia and ia + 1 taken apart)
            CA = coords(pa, ma, wa, ia[0], ia[-1] + 2, base_a)
            A0, A1 = CA[:-1], CA[1:]
            if same:
                CB = coords(pa, ma, wa, ib[0], ib[-1] + 2, baseB)
            else:
                CB = coords(pb, mb, wb, ib[0], ib[-1] + 2, baseB)
            B0, B1 = CB[:-1], CB[1:]
            nA, nB = ia.size, ib.size
            from sharpfront._surgery_kernels import _window_min_kernel

            # each segment's distance to the other strand (pairs of one lift of one curve
            # closer than arc_factor * d along it skipped): compiled, no (nA, nB) matrices
            # (the kernel of window_min_distances on the window arrays, contiguous float64)
            dA, dB = np.empty(ia.size), np.empty(ib.size)
            if same and same_lift:
                sa0, sa1 = arcs(s0a, s1a, Pa, ma, ia)
                sb0, sb1 = arcs(s0a, s1a, Pa, ma, ib)
                _window_min_kernel(
                    A0, A1, B0, B1, sa0, sa1, sb0, sb1, float(Pa), float(self.arc_factor * d),
                    2 if closed_a else 1, dA, dB,
                )  # fmt: skip
            else:
                za, zb = np.zeros(ia.size), np.zeros(ib.size)
                _window_min_kernel(A0, A1, B0, B1, za, za, zb, zb, 0.0, 0.0, 0, dA, dB)
            c0A, c0B = KA, KB  # window index of la, lb
            if not (dA[c0A] < d and dB[c0B] < d):
                return None
            bA = 0
            while c0A - bA - 1 >= 0 and dA[c0A - bA - 1] < d:
                bA += 1
            fA = 0
            while c0A + fA + 1 < nA and dA[c0A + fA + 1] < d:
                fA += 1
            bB = 0
            while c0B - bB - 1 >= 0 and dB[c0B - bB - 1] < d:
                bB += 1
            fB = 0
            while c0B + fB + 1 < nB and dB[c0B + fB + 1] < d:
                fB += 1
            hit_edge = (
                (bA == KA and KA < (m if same else ma))
                or (fA == KA and KA < (m if same else ma))
                or (bB == KB and KB < (m if same else mb))
                or (fB == KB and KB < (m if same else mb))
            )
            if hit_edge and K < 4 * max(ma, mb):
                if closed_a and not np.any(wb != 0) and K >= (m // 2 if same else max(ma, mb)):
                    # the windows cover every marker of the loop(s) and the zone still runs
                    # into their edges: it holds a whole loop (a zigzag loop thinner than d),
                    # which no reconnection resolves (each doubling costs O(K^2))
                    return "zone covers a whole loop"
                K *= 2
                continue
            break
        zone = (bA, fA, bB, fB)  # as grown (the memo of refused zones covers all of it)

        def refuse(why):
            """Remember the whole grown zone as refused in this pass, return the reason."""
            gA, hA, gB, hB = zone
            zb = ((lb if same else j - fb) - gB) % (ma if same else mb)
            refused.append((a, b, (la - gA) % ma, gA + hA + 1, zb, gB + hB + 1))
            return why

        # ---- trim so every chain keeps markers
        if same:
            # chain1: markers la+fA+1 .. lb-bB  (count D - fA - bB)
            # chain2: markers lb+fB+1 .. la-bA+m (count m - D - fB - bA)
            fA, bB = _trim_pair(fA, bB, D - 3)
            fB, bA = _trim_pair(fB, bA, m - D - 3)
        else:
            fA, bA = _trim_pair(fA, bA, ma - 2)
            fB, bB = _trim_pair(fB, bB, mb - 2)
        # ---- the four loose ends (window coordinates)
        lbb = lb if same else j - fb
        pp, mm, ww = (pa, ma, wa) if same else (pb, mb, wb)
        P_start = coords(pa, ma, wa, la - bA, la - bA + 1, base_a)[0]
        P_end = coords(pa, ma, wa, la + fA + 1, la + fA + 1 + 1, base_a)[0]
        Q_start = coords(pp, mm, ww, lbb - bB, lbb - bB + 1, baseB)[0]
        Q_end = coords(pp, mm, ww, lbb + fB + 1, lbb + fB + 1 + 1, baseB)[0]
        # the two new junction edges join strand ends that lay within ~d of the other strand:
        # a much longer edge means the zone was mis-grown (e.g. across a fold); refuse it
        seg_max = float(max(len_a.max(), (len_a if same else table.rows(b)[2]).max()))
        j_max = 2.0 * (d + seg_max)
        if max(np.hypot(*(Q_end - P_start)), np.hypot(*(P_end - Q_start))) > j_max:
            return refuse("junction edge too long")
        # removed strips (window coordinates), for the exact area defect
        stripA = coords(pa, ma, wa, la - bA, la + fA + 2, base_a)
        stripB = coords(pp, mm, ww, lbb - bB, lbb + fB + 2, baseB)
        poly = np.concatenate([stripA[:1], stripB[::-1], stripA[:0:-1]])
        # poly = P_start, Q_end, ..., Q_start, P_end, ..., (A interior reversed) -> P_start
        defect = _shoelace(poly, poly[0])
        where = 0.5 * (
            coords(pa, ma, wa, la, la + 1, base_a)[0] + coords(pp, mm, ww, lbb, lbb + 1, baseB)[0]
        )
        zone_len = max(
            float(np.sum(np.hypot(*np.diff(stripA, axis=0).T))),
            float(np.sum(np.hypot(*np.diff(stripB, axis=0).T))),
        )
        # ---- build the new curves
        if not same:
            chainA = coords(pa, ma, wa, la + fA + 1, la - bA + ma + 1, base_a)
            # chain B placed so that P_start(lifted once round A) -> Q_end is the short edge
            shiftB = chainA[-1] - P_start
            chainB = coords(pb, mb, wb, lbb + fB + 1, lbb - bB + mb + 1, baseB) + shiftB
            newp = np.concatenate([chainA, chainB])
            end = newp[-1] + (P_end - Q_start)
            W = (end - newp[0]) / L
            Wi = np.rint(W).astype(np.int64)
            if np.max(np.abs(W - Wi)) > 1e-6:
                return refuse("non-integer winding")
            pieces = [(newp, Wi, [chainA.shape[0] - 1, chainA.shape[0], newp.shape[0] - 1, 0])]
        else:
            ch1 = coords(pa, ma, wa, la + fA + 1, lb - bB + 1, base_a)
            end1 = ch1[-1] + (P_end - Q_start)
            ch2 = coords(pa, ma, wa, lb + fB + 1, la - bA + m + 1, base_a)
            end2 = ch2[-1] + (Q_end - P_start)
            pieces = []
            for ch, end in ((ch1, end1), (ch2, end2)):
                W = (end - ch[0]) / L
                Wi = np.rint(W).astype(np.int64)
                if np.max(np.abs(W - Wi)) > 1e-6:
                    return refuse("non-integer winding")
                pieces.append((ch, Wi, [ch.shape[0] - 1, 0]))
        # ---- drop degenerate pieces (< 3 markers; their area is counted in the defect)
        kept = [(p, w, jn) for (p, w, jn) in pieces if p.shape[0] >= 3]
        for p, w, _ in pieces:
            if p.shape[0] < 3 and np.any(w != 0):
                return refuse("degenerate wrapping piece")  # a wrapping curve cannot degenerate
        if not kept:
            return refuse("no piece left")
        # exact change of the precipitate area (mod L^2: the sum of curve areas may jump by a
        # multiple of L^2 when the wrapping state changes; the background fix-up handles that)
        area_a = _curve_area(pa, L * wa)
        area_b = area_a if same else _curve_area(pb, L * wb)
        old = area_a + (0.0 if same else area_b)
        new = sum(_curve_area(p, L * w) for (p, w, _) in kept)
        L2 = L * L
        defect_f = new - old
        defect_f -= L2 * round(defect_f / L2)
        if abs(defect_f - defect) > 1e-6 * max(abs(defect), h * h):
            # the local polygon and the curve-area formula must agree; if not, do nothing
            return refuse("area defect mismatch")
        # ---- restore the precipitate area: -defect spread near the junctions
        before = [p.copy() for (p, _, _) in kept]
        _compensate(kept, -defect_f, max(self.spread * zone_len, 4.0 * h), L)
        # a contact's strip holds at most ~ its length times d, spread over a comparable
        # length: the markers move by a fraction of d (<= 0.27 d over 10^3 stress scenes).
        # A larger move means the zone swallowed most of a loop (e.g. a zigzag loop thinner
        # than d everywhere: pieces of 3 markers asked to absorb the whole area, which made
        # segments of hundreds of units); refuse such a surgery
        # ... and a junction edge that crosses the other one or a segment next to it (zone ends
        # paired across a zigzag of the strands: an X-shaped reconnection) is refused too
        for (p, w, jn), q in zip(kept, before):
            big = float(np.max(np.hypot(*(p - q).T))) > d
            if big or _junction_crosses(p, L * w, jn):
                return refuse("area move > d" if big else "junction edges cross")
        # checked before it is committed: no piece may cross itself or another piece (a
        # crossing made by the cut or by the area move; O(piece markers))
        if _pieces_cross(kept, before, L):
            return refuse("a new piece crosses itself")
        out = []
        for p, w, _ in kept:
            sh = L * np.floor(p[0] / L)
            out.append(_Curve(p - sh, w, -1))
        kind, info = _classify(front, a, b, same, out, S, L, (area_a, area_b))
        return out, kind, where, info


def _pieces_cross(pieces, before, L):
    """Whether the surgery made a crossing: a junction edge or a segment with a marker moved
    by the area restoration that crosses any segment of the new pieces (on the torus; one
    compiled call, :func:`sharpfront._surgery_kernels.new_segments_cross`, which queries the
    hash of the pieces' segments from the new segments only: the same answer as every
    crossing pair of :func:`sharpfront._spatial.crossing_segment_pairs` filtered for new
    segments, ``tests/naive_local_checks.py::naive_pieces_cross``).

    ``pieces``: ``[(p (m, 2), w (2,), junction), ...]`` with ``junction`` the marker indices
    whose consecutive pairs are the junction edges; ``before``: the markers before the area
    move, same shapes. Crossings between two untouched segments were there before the surgery
    (parents that overlap, e.g. an initial scene) and do not count."""
    from sharpfront._surgery_kernels import new_segments_cross

    pts = np.concatenate([p for p, _, _ in pieces])
    bef = np.concatenate(before)
    off = np.zeros(len(pieces) + 1, np.int64)
    off[1:] = np.cumsum([p.shape[0] for p, _, _ in pieces])
    w = np.array([np.asarray(w, np.int64) for _, w, _ in pieces], np.int64).reshape(-1, 2)
    jn = [int(off[q]) + int(e) for q, (_, _, j) in enumerate(pieces) for e in list(j)[0::2]]
    return new_segments_cross(pts, bef, off, w, L, np.array(jn, np.int64))


def _classify_morph(front, consumed, out, L):
    """Event kind of a morphological resolution of the loops ``consumed`` into ``out``:
    ``hole_escape`` when a hole of a cluster group is gone (opened into the plate outside),
    ``merge`` when there are fewer loops, ``merge_hole`` when a hole was made, ``split`` when
    there are more loops, else ``other`` (the loops reshaped)."""
    par = [_curve_area(front.curve(c), L * front.winding[c]) for c in consumed]
    ch = [_curve_area(c.p, L * c.w) for c in out]
    npos_p = sum(1 for x in par if x > 0)
    nneg_p = len(par) - npos_p
    npos_c = sum(1 for x in ch if x > 0)
    nneg_c = len(ch) - npos_c
    if npos_p and nneg_p and nneg_c < nneg_p and npos_c >= 1:
        return "hole_escape"
    if len(ch) < len(par):
        return "merge"
    if nneg_c > nneg_p and npos_p >= nneg_p:
        return "merge_hole"
    if len(ch) > len(par):
        return "split"
    return "other"


#: Reconnection moves tried per pair of curves in one pass after which their remaining
#: contact pairs go straight to the morphological fallback.
_MOVE_TRIES = 3


class ContactRefusedError(RuntimeError):
    """A contact that neither the reconnection move nor its morphological fallback could
    resolve, with its gap below ``REFUSED_GAP * d`` (it kept approaching after the refusal)."""


#: A refused contact whose gap is below this fraction of d stops the run (see
#: :class:`ContactRefusedError`): contacts are found at gaps >= d/2 (docs/topology.md section
#: 2), so a refused pair this close went on approaching (or crossed from the start).
REFUSED_GAP = 0.25


def _raise_if_too_close(front, table, i, j, S, d, why):
    """Raise :class:`ContactRefusedError` naming the curve ids and the gap when segment i and
    segment j (shifted by ``L * S``) are closer than ``REFUSED_GAP * d``."""
    from sharpfront._spatial import segment_distance

    sh = front.L * np.asarray(S, float)
    g = float(
        segment_distance(
            table["a"][i : i + 1],
            table["b"][i : i + 1],
            table["a"][j : j + 1] + sh,
            table["b"][j : j + 1] + sh,
        )[0]
    )
    if g < REFUSED_GAP * d:
        ia = int(front.ids[int(table["curve"][i])])
        ib = int(front.ids[int(table["curve"][j])])
        raise ContactRefusedError(
            f"contact between curve ids {ia} and {ib} (segments {i}, {j}) at gap {g:.4g} "
            f"(< {REFUSED_GAP} d = {REFUSED_GAP * d:.4g}) cannot be resolved: {why}"
        )


def _junction_crosses(p, lw, junction, window=8):
    """Whether a junction edge of a new piece crosses the other junction edge or one of the
    ``window`` segments on either side of it. ``p`` (m, 2) lifted markers, ``lw`` (2,) the
    lift of the closing edge (L * winding), ``junction``: marker indices, consecutive pairs
    (k, k + 1 mod m) being the junction edges (compiled:
    :func:`sharpfront._events_kernels.junction_crosses`)."""
    from sharpfront._events_kernels import junction_crosses

    return junction_crosses(p, lw, junction, window)


def _trim_pair(x, y, limit):
    """Reduce x, y >= 0 (the larger first) until x + y <= max(limit, 0)."""
    limit = max(int(limit), 0)
    while x + y > limit:
        if x >= y and x > 0:
            x -= 1
        elif y > 0:
            y -= 1
        else:
            break
    return x, y


def _compensate(pieces, target, radius, L):
    r"""Change the total signed area of ``pieces`` by ``target``, exactly.

    First one smooth simultaneous normal displacement of the markers within arc distance
    ``radius`` of the junctions (tent weights :math:`\max(1 - s / r, 0.05)` in the arc
    distance :math:`s` from the nearest junction, junction markers excluded; every marker of
    a piece of at most 6 markers): :math:`p_k \mathrel{+}= \alpha w_k \hat n_k` along the
    unit normal of the chord :math:`p_{k+1} - p_{k-1}`, :math:`\alpha` the root of the exact
    quadratic :math:`B\alpha + C\alpha^2 =` ``target``; the region is doubled (the whole of
    every piece at most) while that move exceeds a third of the shortest segment (a larger
    one folds the curve at concave corners, where the normals converge). The round-off
    residual (or, should no root exist, the whole target) then goes through exact
    single-marker moves: moving marker ``k`` along the normal of its chord
    :math:`c = p_{k+1} - p_{k-1}` by :math:`\delta` changes the area by exactly
    :math:`\tfrac12 \delta \times c`, so every move realises its share.

    Compiled (:func:`sharpfront._events_kernels.compensate`, sixth session), bit for bit the
    numpy code it replaced (``tests/naive_topology.py::compensate``). ``pieces``:
    ``[(p (m, 2) float64, changed in place, w (2,), junction), ...]``.
    """
    from sharpfront._events_kernels import _compensate_trusted

    if target == 0.0:
        return
    _compensate_trusted(pieces, target, radius, L)


def _sequential_moves(pieces, cand, target, L):
    """Exact single-marker normal moves realising ``target`` (see :func:`_compensate`)."""
    wsum = sum(c[2] for c in cand)
    remaining = target
    for n_pass in range(3):
        for q, k, wt in cand:
            p, w, _ = pieces[q]
            m = p.shape[0]
            prev = p[k - 1] if k > 0 else p[m - 1] - L * w
            nxt = p[k + 1] if k + 1 < m else p[0] + L * w
            c = nxt - prev
            cc = float(c @ c)
            if cc == 0.0:
                continue
            share = remaining if n_pass else target * wt / wsum
            alpha = 2.0 * share / cc
            delta = alpha * np.array([c[1], -c[0]])
            # exact area change of this move (recomputed, not assumed)
            old = _local_terms(prev, p[k], nxt)
            p[k] = p[k] + delta
            new = _local_terms(prev, p[k], nxt)
            remaining -= new - old
            if n_pass:
                break
        if abs(remaining) <= 1e-15 * max(abs(target), 1.0):
            break


def _local_terms(prev, x, nxt):
    """Half shoelace terms involving marker x: (prev x x + x x next) / 2."""
    return 0.5 * (prev[0] * x[1] - prev[1] * x[0] + x[0] * nxt[1] - x[1] * nxt[0])


def _classify(front, a, b, same, out, S, L, parent_areas=None):
    """Event kind and info for a reconnection of curves a, b into ``out``; ``parent_areas``:
    the signed areas of a and b when the caller has them (``_curve_area`` of their markers)."""
    wa = front.winding[a]
    wb = front.winding[b]
    if parent_areas is None:
        parent_areas = (
            _curve_area(front.curve(a), L * wa),
            _curve_area(front.curve(b), L * wb),
        )
    wrap_out = [bool(np.any(c.w != 0)) for c in out]
    across = bool(np.any(S != 0))
    info = "across boundary" if across else ""
    if not same:
        pa, pb = parent_areas
        if np.any(wa != 0) or np.any(wb != 0):
            kind = "unwrap" if not any(wrap_out) else "merge"
            return kind, (info + " rims").strip()
        if pa > 0 and pb > 0:
            return "merge", info
        if pa < 0 and pb < 0:
            return "merge", (info + " holes").strip()
        return "hole_escape", info
    if any(wrap_out) and not np.any(wa != 0):
        return "wrap", info
    if np.any(wa != 0):
        return ("split" if any(not w for w in wrap_out) else "other"), (info + " rim").strip()
    signs = [np.sign(_curve_area(c.p, L * c.w)) for c in out]
    parent = parent_areas[0]
    if len(out) == 2 and parent > 0 and signs.count(-1) == 1:
        return "merge_hole", info
    return "split", info
