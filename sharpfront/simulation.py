r"""The front-tracking simulation: stepper + exact closure + remeshing + topology hook.

:class:`Simulation` owns the state (polygon curves plus optional signed circles, coupled through
the one gas density :math:`n_g`) and the run loop. The loop asks the trackers (and the snapshot
list) for the next interrupt time, runs the compiled stepper in chunks up to it, and between
chunks remeshes, calls the topology hook, hands circles through their vanishing exactly, or
stops with a status (never with NaNs).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .events import EventLog
from .front import FrontState
from .params import Params

__all__ = ["Simulation", "SimulationResult"]

_CLOSURES = ("area", "reservoir")
#: safety factor on the last rate when predicting which curves the next step would carry past
#: their contact-check limits (measured misses: 3-26 % above the last rate)
_PREDICT = 1.5


@dataclass
class SimulationResult:
    """Outcome of :meth:`Simulation.run`.

    Attributes
    ----------
    t, ng : ndarray, shape (T,)
        Record times (start, every interrupt, every event, end) and the gas density there.
    clusters, holes : ndarray, shape (T,), int
        Number of clusters (CCW loops + cluster circles) and holes (CW loops + hole circles).
    area, perimeter : ndarray, shape (T,)
        Total precipitate area and total interface length (circles included).
    mean_radius : ndarray, shape (T,)
        Mean equivalent radius of the clusters (NaN when there is none).
    snapshots : dict[float, FrontState]
        Fronts at the requested ``snapshot_times`` (circles are in ``circle_snapshots``).
    circle_snapshots : dict[float, dict]
        Signed circles at the snapshot times.
    events : EventLog
        The simulation's event log (shared with the simulation).
    status : str
        ``"finished"``, ``"topology"`` (a topology change is due and no handler can do it),
        ``"unstable"`` (the step could not be made stable), ``"empty"``.
    message : str
    success : bool
        ``status == "finished"``.
    n_steps : int
        Steps taken during this run.
    wall_time : float
        Seconds spent in :meth:`Simulation.run`.
    """

    t: np.ndarray
    ng: np.ndarray
    clusters: np.ndarray
    holes: np.ndarray
    area: np.ndarray
    perimeter: np.ndarray
    mean_radius: np.ndarray
    snapshots: dict = field(default_factory=dict)
    circle_snapshots: dict = field(default_factory=dict)
    events: EventLog = field(default_factory=EventLog)
    status: str = "finished"
    message: str = ""
    success: bool = True
    n_steps: int = 0
    wall_time: float = 0.0


def _check_pos(name, value, allow_none=False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number > 0, got {type(value).__name__}")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} = {value!r} is out of range; allowed range: {name} > 0")
    return x


def _empty_circles():
    from .topology import empty_circles

    return empty_circles()


def _check_circles(circles, L):
    if circles is None:
        return _empty_circles()
    if not isinstance(circles, dict):
        raise TypeError("circles must be a dict with keys centers, radii, ids, sign")
    try:
        radii = np.asarray(circles["radii"], dtype=np.float64).reshape(-1)
        k = radii.size
        centers = np.asarray(circles["centers"], dtype=np.float64).reshape(k, 2)
        ids = np.asarray(circles["ids"], dtype=np.int64).reshape(k)
        sign = np.asarray(circles["sign"], dtype=np.int64).reshape(k)
    except KeyError as exc:
        raise ValueError(
            f"circles is missing the key {exc}; needs centers, radii, ids, sign"
        ) from exc
    except ValueError as exc:
        raise ValueError(f"circles arrays have inconsistent shapes: {exc}") from exc
    if not (np.all(np.isfinite(radii)) and np.all(radii > 0)):
        raise ValueError("circles['radii'] must be finite and > 0")
    if not np.all(np.isfinite(centers)):
        raise ValueError("circles['centers'] must be finite")
    if not np.all(np.isin(sign, (-1, 1))):
        raise ValueError("circles['sign'] must be +1 (cluster) or -1 (hole)")
    if np.unique(ids).size != k:
        raise ValueError("circles['ids'] must be unique")
    return {
        "centers": centers.copy(),
        "radii": radii.copy(),
        "ids": ids.copy(),
        "sign": sign.copy(),
    }


def _takes_areas(cls) -> bool:
    """Whether ``cls.apply`` (a Topology or a subclass) accepts the ``areas`` keyword (a
    subclass written against the older signature gets the call without it)."""
    import inspect

    from .topology import Topology

    f = cls.apply
    if f is Topology.apply:
        return True
    ps = inspect.signature(f).parameters.values()
    return any(p.name == "areas" or p.kind is p.VAR_KEYWORD for p in ps)


def _marker_index(offsets, curves):
    """Marker indices of ``curves`` (k,) in order, concatenated: shape (sum of sizes,)."""
    start = offsets[curves]
    size = offsets[curves + 1] - start
    first = np.cumsum(size) - size
    return np.repeat(start - first, size) + np.arange(int(size.sum()))


def _unchanged_curves(X, offsets, ids, winding, new_front) -> np.ndarray:
    """For each curve of ``new_front``: the index of the old curve with the same id, winding
    and markers (bit for bit), else -1. Vectorised over curves, shape (n_new,)."""
    n = new_front.n_curves
    keep = np.full(n, -1, np.int64)
    if n == 0 or ids.size == 0:
        return keep
    order = np.argsort(ids, kind="stable")
    pos = np.minimum(np.searchsorted(ids[order], new_front.ids), ids.size - 1)
    oc = order[pos]
    new_size = np.diff(new_front.offsets)
    cand = (ids[oc] == new_front.ids) & (np.diff(offsets)[oc] == new_size)
    cand &= np.all(winding[oc] == new_front.winding, axis=1)
    c = np.flatnonzero(cand)
    if c.size == 0:
        return keep
    same = np.all(
        X[_marker_index(offsets, oc[c])] == new_front.points[_marker_index(new_front.offsets, c)],
        axis=1,
    )
    first = np.cumsum(new_size[c]) - new_size[c]
    ok = np.logical_and.reduceat(same, first)
    keep[c[ok]] = oc[c[ok]]
    return keep


class Simulation:
    r"""Sharp-interface front tracking of all interfaces of a periodic box.

    Interfaces move along the precipitate's outward normal with
    :math:`v_n = \mu (n_g - n_g^{eq}) - K`; :math:`n_g` is fixed each step by the closure,
    solved exactly at the new time level (docs/methods.md).

    Parameters
    ----------
    front : FrontState
        Initial polygon curves (precipitate on the left). Must be free of self-intersections
        and overlaps; the box side must equal ``params.L``. Curves whose segments lie outside
        the spacing band are remeshed on entry (area-preserving).
    params : Params
    closure : {"area", "reservoir"}
        ``"area"``: the precipitate area :math:`A` is fixed and :math:`n_g` is the Lagrange
        multiplier making :math:`\oint v_n\,ds = 0`. ``"reservoir"``:
        :math:`A/L^2 + n_g = \varepsilon` at every step.
    spacing : float, optional
        Target marker spacing ``h``; default: the median segment length of ``front``.
        Segments are kept in ``[remesh_bounds[0] h, remesh_bounds[1] h]``.
    dt : float, optional
        Fixed time step; default: the rule :data:`sharpfront.stepper.DT_RULE`, re-evaluated at
        every chunk.
    topology : object, optional
        Topology hook (:class:`sharpfront.topology.Topology` protocol: ``needs_surgery``,
        ``apply``, ``max_step_displacement``). Without one, a due topology change stops the run
        with ``status == "topology"`` (or, with ``small_loops="demote"``, small round loops are
        handed to the exact circle law).
    circles : dict, optional
        Signed circles ``{"centers": (k, 2), "radii": (k,), "ids": (k,), "sign": (k,)}`` with
        ``sign`` +1 (cluster, :math:`dR/dt = f - 1/R`) or -1 (hole, :math:`dr/dt = -f - 1/r`),
        :math:`f = \mu (n_g - n_g^{eq})`.
    bdf2 : bool
        Second-order (variable-step BDF2) time stepping; ``False`` gives backward Euler.
    remesh_bounds : (float, float)
        Allowed segment lengths in units of ``spacing`` (default ``(0.5, 2.0)``).
    ratio_max : float
        A curve whose max/min segment-length ratio exceeds this is resampled (default 2).
    vanish_radius : float, optional
        A closed loop whose area falls below :math:`\pi r_v^2` is "small" (default
        ``topology.vanish_radius`` if set, else ``1.5 * spacing``).
    small_loops : {"stop", "demote"}
        What to do with a small loop when ``topology`` is None: stop, or replace it by the
        signed circle of the same area (logged as ``"demote"``; needs an isoperimetric ratio
        :math:`4\pi|a|/P^2 \ge 0.9`, else the run stops).
    model : {"polygons", "circles", "auto"}, optional
        Which model each cluster uses (:mod:`sharpfront.hybrid`): ``"polygons"``: no switching
        (circles passed in stay circles); ``"circles"`` demotes every closed loop to its equal-area
        circle (no coalescence afterwards); ``"auto"`` switches per cluster between chunks
        with ``switcher``. Default (None): ``"auto"`` where it is safe — with a ``topology``
        hook (or a ``switcher`` given) — else ``"polygons"`` (without a hook nothing can merge,
        and a promoted circle would stop the run at its first contact). Under ``"auto"`` round,
        isolated clusters are circles and whatever needs shape stays or becomes a polygon (a
        near neighbour, a merger, a loop holding another, a hole rim, a loop whose initial
        shape was imposed: ``ModelSwitcher.keep_shaped``); docs/hybrid.md gives what it costs
        in accuracy. Pass ``"polygons"`` where the polygons' own accuracy on round shapes is
        the point (a circle against its ODE, convergence studies). ``self.model`` holds the
        resolved name.
    switcher : sharpfront.hybrid.ModelSwitcher, optional
        The ``"auto"`` policy (default ``ModelSwitcher()``); runs as the first tracker.
    vanish : {"ode", "exact", "step"}
        How the signed circles are integrated and how one that reaches :math:`R = 0` is handled.
        ``"ode"`` (default): every step first integrates the circles on their own, coupled
        through the closure's instantaneous :math:`g = \mu(n_g - n_g^{eq})` (the polygons enter
        by their total length, linear in time over the step, and their total turning), by RK4
        substeps in :math:`S = R^2` and the last approach to :math:`R = 0` in the r-form
        :math:`dt/dR = R/(\mathrm{sign}\,R g - 1)` (smooth where :math:`S(t)` is not); the
        polygons' :math:`n_g` then solves the exact closure with the circles' end areas, so the
        closure stays exact at every step end. A circle that vanishes within the step leaves
        the closure at its vanishing time, which is logged; no trial step, no copy of the
        state. With no polygon left this is the exact circle ODE up to the RK4 error (measured
        ~1e-8 relative in the vanishing times). ``"exact"``: the circles take the
        stepper's linearised BDF2 step, the
        whole state is advanced to the vanishing time, located by a secant search on trial
        steps (each an O(M) step of every curve), and the step ramp restarts. ``"step"``: the
        circle is dropped from the closure of the step in which it vanishes (its area at the
        new time level is 0 either way), so one ordinary step (plus one trial step) passes
        through any number of vanishings; the closure stays exact, the logged time is the
        linear interpolation of :math:`R^2` within the step, and :math:`n_g` near the event is
        first-order accurate in the step. For coarsening runs with many vanishings.
    """

    def __init__(
        self,
        front: FrontState,
        params: Params,
        closure: str = "area",
        spacing: float | None = None,
        dt: float | None = None,
        topology=None,
        circles: dict | None = None,
        *,
        bdf2: bool = True,
        remesh_bounds: tuple[float, float] = (0.5, 2.0),
        ratio_max: float = 2.0,
        vanish_radius: float | None = None,
        small_loops: str = "stop",
        model: str | None = None,
        switcher=None,
        vanish: str = "ode",
        _restore: dict | None = None,
    ):
        from .geometry import segment_intersections
        from .hybrid import attach_model as _attach_model
        from .hybrid import resolve_model as _resolve_model

        if not isinstance(front, FrontState):
            raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
        if not isinstance(params, Params):
            raise TypeError(f"params must be a Params, got {type(params).__name__}")
        if closure not in _CLOSURES:
            raise ValueError(f"closure = {closure!r}; allowed values: 'area', 'reservoir'")
        if not math.isclose(front.L, params.L, rel_tol=1e-12):
            raise ValueError(f"front.L = {front.L!r} differs from params.L = {params.L!r}")
        if vanish not in ("ode", "exact", "step"):
            raise ValueError(f"vanish = {vanish!r}; allowed values: 'ode', 'exact', 'step'")
        self.vanish = vanish
        if small_loops not in ("stop", "demote"):
            raise ValueError(f"small_loops = {small_loops!r}; allowed values: 'stop', 'demote'")
        lo, hi = (float(b) for b in remesh_bounds)
        if not (0 < lo < 1 < hi and hi >= 2 * lo):
            raise ValueError(
                f"remesh_bounds = {remesh_bounds!r}; allowed range: 0 < lo < 1 < hi, hi >= 2 lo"
            )
        self.params = params
        self.closure = closure
        self.topology = topology
        self.bdf2 = bool(bdf2)
        self.remesh_bounds = (lo, hi)
        self.ratio_max = float(ratio_max)
        if not self.ratio_max > 1.0:
            raise ValueError(f"ratio_max = {ratio_max!r}; allowed range: ratio_max > 1")
        self.small_loops = small_loops
        self._dt_user = _check_pos("dt", dt, allow_none=True)
        if spacing is None:
            if front.n_markers:
                lens = []
                for c in range(front.n_curves):
                    p = front.curve(c)
                    q = np.roll(p, -1, axis=0)
                    q[-1] = p[0] + front.L * front.winding[c]
                    lens.append(np.hypot(*(q - p).T))
                spacing = float(np.median(np.concatenate(lens)))
            else:
                spacing = 1.0
        self.spacing = _check_pos("spacing", spacing)
        if vanish_radius is None:
            vr = getattr(topology, "vanish_radius", None) if topology is not None else None
            vanish_radius = vr if vr is not None else 1.5 * self.spacing
        self.vanish_radius = _check_pos("vanish_radius", vanish_radius)
        self.event_log = EventLog()
        circles = _check_circles(circles, front.L)
        if _restore is None:
            if front.n_markers and segment_intersections(front, 1).shape[0]:
                pairs = segment_intersections(front, 5)
                raise ValueError(
                    "front has self-intersecting or overlapping polygons (intersecting segment "
                    f"pairs, first few: {pairs.tolist()}); fix the initial curves"
                )
            from .validity import check_front

            problems = check_front(front)
            if problems:
                raise ValueError("front is not a valid initial state: " + "; ".join(problems[:5]))
            clash = np.intersect1d(front.ids, circles["ids"])
            if clash.size:
                raise ValueError(f"circle ids {clash.tolist()} clash with curve ids")
        self._set_front(front, keep_prev=None)
        self._centers = circles["centers"]
        self._cids = circles["ids"]
        self.state.S = circles["radii"] ** 2
        self.state.Sp = self.state.S.copy()
        self.state.csign = circles["sign"].astype(np.float64)
        self.state.chas_prev = np.zeros(self.state.S.size, np.int64)
        self.t = 0.0
        self.step_count = 0
        self._n_remesh = 0
        self._dt_scale = 1.0
        self._ok_chunks = 0  # good chunks since the step scale was last cut (restart state)
        self._disp_rate = 0.0  # the last step's marker displacement per unit time (restart)
        self._lc_ids = None  # local contact checks: curve ids the per-curve arrays belong to
        self._next_id = int(
            max(front.next_id, int(circles["ids"].max()) + 1 if circles["ids"].size else 0)
        )
        if _restore is not None:
            self._restore_state(_restore)
            self.model = _resolve_model(model, topology, switcher, snapshot=_restore)
            self.switcher = _attach_model(self, self.model, switcher, True)
            if self.switcher is not None:
                self.switcher.restore_state(_restore)
            return
        # entry remesh (area-preserving) so the band holds from the start
        self._remesh(force_check=True)
        self._kA = self._compute_kA(None)
        raw = self._raw_area()
        self._A_target = raw + self._kA * self.params.box_area
        self._f = self._initial_f()
        # model switching (sharpfront.hybrid): start-of-run conversions, the "auto" switcher
        self.model = _resolve_model(model, topology, switcher)
        self.switcher = _attach_model(self, self.model, switcher, False)
        if len(self.event_log):
            self._f = self._initial_f()

    # ------------------------------------------------------------------ state plumbing
    def _set_front(self, front: FrontState, keep_prev=None, owned=False, prev=None):
        """Replace the stepper state by ``front`` (circles and step history carried over).

        ``keep_prev`` (n_new,) int64: for each new curve the old curve it is unchanged from
        (-1: new), whose previous step (BDF2 history), strain and per-curve summary are
        kept (one compiled pass over the curves, :func:`sharpfront._geometry_kernels.
        _carry_state_kernel`). ``owned``: the caller hands over ``front.points``
        (C-contiguous float64, referenced by nothing it keeps), so it becomes the state's
        ``X`` without an O(M) copy. ``prev`` (M, 2): the previous markers of every curve
        (owned too; ``has_prev`` is then the caller's to set).
        """
        from .stepper import StepperState

        old = getattr(self, "state", None)
        shift = front.L * front.winding.astype(np.float64)
        X = front.points
        if owned and X.dtype == np.float64 and X.ndim == 2 and X.flags.c_contiguous:
            # no copies: the state takes the caller's arrays (O(n) construction)
            st = StepperState(np.zeros((0, 2)), front.offsets, shift, np.zeros(0), np.zeros(0))
            st.X = X
        else:
            st = StepperState(X, front.offsets, shift, np.zeros(0), np.zeros(0))
        st.Xp = prev  # None: built below
        if old is not None and keep_prev is not None:
            keep_prev = np.ascontiguousarray(keep_prev, dtype=np.int64)
            carry_prev = st.Xp is None
            if carry_prev:
                st.Xp = np.empty_like(st.X)
            cache = getattr(old, "_strain", None)
            # the step strain (the BDF2 switch) of a kept curve is that of its unchanged X,
            # Xp; a new curve has no previous step (has_prev 0), so its value is not read:
            # the stepper need not recompute it (O(M))
            strain_ok = (
                carry_prev and cache is not None and cache[1] is old.X and cache[2] is old.Xp
            )
            self._carry(st, old, keep_prev, carry_prev, strain_ok)
        if st.Xp is None:
            st.Xp = st.X.copy()
        if old is not None:
            if hasattr(st, "adopt_workspace"):
                st.adopt_workspace(old)  # the compiled step's scratch arrays (no new memory)
            st.S, st.Sp, st.csign, st.chas_prev = old.S, old.Sp, old.csign, old.chas_prev
            st.dt_prev = old.dt_prev
        self.state = st
        self._winding = front.winding.copy()
        self._ids = front.ids.copy()
        self._background = int(front.background)
        self._L = float(front.L)

    @staticmethod
    def _carry(st, old, keep, carry_prev=False, strain_ok=False) -> None:
        """What a replacing state ``st`` takes from the state ``old`` it replaces, for the
        curves ``keep[c] >= 0`` (unchanged markers, curve ``keep[c]`` of ``old``), in one
        compiled pass: with ``carry_prev`` the previous markers and ``has_prev`` (new
        curves: their own markers, 0), with ``strain_ok`` the step strain rows; and, if
        ``old``'s per-curve summary (``curve_area``, ``curve_perimeter``, ``curve_box``)
        described its markers, the summary (kept curves' rows copied, new curves'
        computed: the exact compiled sums, O(their markers)), so the O(M) passes that would
        follow an event (the step rule's smallest radius, the vanishing candidates) stay
        O(n)."""
        from ._geometry_kernels import _carry_state_kernel

        n = st.offsets.size - 1
        summ = bool(getattr(old, "summary_ok", False))
        flags = (1 if carry_prev else 0) | (2 if strain_ok else 0) | (4 if summ else 0)
        if flags == 0:
            return
        e1, e2 = np.zeros((0, 2)), np.zeros(0, np.int64)
        strain = np.empty((2, n)) if strain_ok else np.zeros((2, 0))
        ca, cp, cb = (np.empty(n), np.empty(n), np.empty((n, 4))) if summ else (
            np.zeros(0), np.zeros(0), np.zeros((0, 4)))  # fmt: skip
        kept = _carry_state_kernel(
            keep,
            flags,
            st.X,
            st.offsets,
            st.shift,
            old.Xp if carry_prev else e1,
            old.offsets,
            old.has_prev if carry_prev else e2,
            st.Xp if carry_prev else e1,
            st.has_prev if carry_prev else e2,
            old._strain[0] if strain_ok else np.zeros((2, 0)),
            strain,
            old.curve_area if summ else ca,
            old.curve_perimeter if summ else cp,
            old.curve_box if summ else cb,
            ca,
            cp,
            cb,
        )
        if kept < 0:
            raise RuntimeError("keep_prev maps curves of different sizes")
        if strain_ok:
            st._strain = (strain, st.X, st.Xp)
        if summ:
            st.set_summary(ca, cp, cb)

    @property
    def front(self) -> FrontState:
        """The current polygon front (a new :class:`FrontState`, copied arrays)."""
        return self._front_view(copy=True)

    def _front_view(self, copy: bool = False) -> FrontState:
        """The current front without re-validation (the state is valid by construction);
        ``copy=False`` shares the stepper's arrays (for read-only use between chunks)."""
        ids = self._ids
        nid = max(int(ids.max()) + 1 if ids.size else 0, self._next_id)
        if not copy:
            return FrontState._trusted(
                self.state.X,
                self.state.offsets,
                self._L,
                self._winding,
                ids,
                self._background,
                nid,
            )
        return FrontState._trusted(
            self.state.X.copy(),
            self.state.offsets.copy(),
            self._L,
            self._winding.copy(),
            ids.copy(),
            self._background,
            nid,
        )

    @property
    def circles(self) -> dict:
        """The signed circles: ``centers`` (k, 2), ``radii`` (k,), ``ids`` (k,), ``sign`` (k,)."""
        return {
            "centers": self._centers.copy(),
            "radii": np.sqrt(np.maximum(self.state.S, 0.0)),
            "ids": self._cids.copy(),
            "sign": self.state.csign.astype(np.int64),
        }

    @property
    def ng(self) -> float:
        """Gas density :math:`n_g = n_g^{eq} + f/\\mu` at the current time."""
        return self.params.ng_eq + self._f / self.params.mu

    @property
    def n_remesh(self) -> int:
        """How many curve resamplings (remeshes) this simulation has done."""
        return self._n_remesh

    @property
    def dt(self) -> float:
        """The step the next chunk will use (before the stability scale)."""
        if self._dt_user is not None:
            return self._dt_user
        from .stepper import default_dt

        f = self._f if math.isfinite(self._f) else 0.0
        return default_dt(self.spacing, self._rho(), f)

    def _closed_mask(self) -> np.ndarray:
        """Which curves are closed loops (winding 0), (n,) bool; kept until the front is
        replaced (``_winding`` is only ever replaced, never written in place)."""
        w = self._winding
        c = getattr(self, "_closed_of", None)
        if c is None or c[0] is not w:
            c = (w, ~np.any(w != 0, axis=1))
            self._closed_of = c
        return c[1]

    def _rho(self) -> float:
        """The smallest radius of a closed loop (``sqrt(|area| / pi)``) or circle, for the
        step rule. Under the switching models (``"auto"``, ``"circles"``) with
        ``vanish="ode"`` the circles are left out: circle scheme 1 integrates them by their
        own RK4 substeps (at most ``CSUB`` of each circle's time scale) with in-step
        vanishing, so the step need not follow the smallest circle (it pinned the step at
        the rule's ``h^2/2`` clip); ``"polygons"`` keeps them (its runs are unchanged). Where the stepper's per-curve summary shows a loop whose
        ``0.005 rho^2`` lies below the rule's lower clip ``h^2/2`` by far more than its
        rounding, that loop's radius is returned (the rule's step is ``h^2/2`` whatever
        the exact smallest radius, so the step is bit for bit the same) without the O(M)
        area pass."""
        from ._geometry_kernels import _signed_areas

        rho = math.inf
        # circle scheme 1 (vanish="ode") integrates the circles by their own RK4 substeps
        # inside the step: under the switching models they do not set the step
        circ = self.state.S.size and not (
            self.vanish == "ode" and getattr(self, "model", "polygons") != "polygons"
        )
        if self.state.offsets.size > 1:
            st = self.state
            closed = self._closed_mask()
            if (
                getattr(st, "summary_ok", False)
                and closed.shape == st.curve_area.shape
                and closed.any()
            ):
                from ._loop_kernels import _min_abs_where

                a_min = float(_min_abs_where(st.curve_area, closed)[1])
                # 0.005 rho^2 < h^2/2  <=>  rho^2 < 100 h^2 (margin 1e-6 relative)
                if a_min < math.pi * 100.0 * self.spacing**2 * (1.0 - 1e-6):
                    rho = math.sqrt(a_min / math.pi)
                    if circ:
                        rho = min(rho, float(np.sqrt(max(self.state.S.min(), 0.0))))
                    return rho
            a = _signed_areas(st.X, st.offsets, st.shift)  # no FrontState copy
            if np.any(closed):
                rho = float(np.sqrt(np.abs(a[closed]).min() / np.pi))
        if circ:
            rho = min(rho, float(np.sqrt(max(self.state.S.min(), 0.0))))
        return rho

    def _raw_area(self, areas=None) -> float:
        """Signed polygon areas plus the signed circles' (``areas``: the curves' signed
        areas of the current state, (n,), when the caller has them)."""
        if areas is None:
            from ._geometry_kernels import _signed_areas

            areas = _signed_areas(self.state.X, self.state.offsets, self.state.shift)
        s = float(np.sum(areas))
        return s + math.pi * float(np.sum(self.state.csign * self.state.S))

    def _compute_kA(self, A_true) -> int:
        """Integer k with A = raw + k L^2 (background when nothing wraps)."""
        L2 = self.params.box_area
        if not np.any(self._winding != 0):
            return self._background
        raw = self._raw_area()
        if A_true is None:
            return -math.floor(raw / L2)
        return int(round((A_true - raw) / L2))

    def _closure_target(self) -> tuple[float, float]:
        L2 = self.params.box_area
        if self.closure == "area":
            return self._A_target - self._kA * L2, 0.0
        p = self.params
        return L2 * (p.eps - p.ng_eq - self._kA), L2 / p.mu

    def _initial_f(self) -> float:
        """``f = mu (n_g - ng_eq)`` consistent with the closure at the current state."""
        p = self.params
        if self.closure == "reservoir":
            return p.mu * (p.eps - self.area / p.box_area - p.ng_eq)
        from .geometry import perimeters, vertex_geometry

        fr = self.front
        P = float(np.sum(perimeters(fr))) if fr.n_curves else 0.0
        Kint = 0.0
        if fr.n_curves:
            _, K, w = vertex_geometry(fr)
            Kint = float(np.sum(K * w))
        r = np.sqrt(np.maximum(self.state.S, 0.0))
        P += float(np.sum(2 * math.pi * r))
        Kint += float(np.sum(2 * math.pi * self.state.csign))
        return Kint / P if P > 0 else 0.0

    # ------------------------------------------------------------------ observables
    @property
    def area(self) -> float:
        """Total precipitate area A (polygons and circles)."""
        return self._raw_area() + self._kA * self.params.box_area

    def observables(self) -> dict:
        """``t, ng, clusters, holes, bands, area, perimeter, mean_radius, n_markers, n_circles``.

        One compiled pass over the markers (:func:`sharpfront._geometry_kernels.
        _observables_kernel`): the exact shoelace areas and lengths of the current markers
        and numpy's sums of them, bit for bit the values of the numpy expressions
        (``np.sum`` of :func:`~sharpfront.geometry.signed_areas`, etc.)."""
        from ._geometry_kernels import _observables_kernel

        st = self.state
        X = st.X
        n = st.offsets.size - 1
        k = st.S.size
        a_sum, cs_sum, P, n_cl, holes, bands, r_sum = _observables_kernel(
            X, st.offsets, st.shift, self._closed_mask(), st.S, st.csign,
            np.empty(n), np.empty(n), np.empty(n + k),
        )  # fmt: skip
        return {
            "t": self.t,
            "ng": self.ng,
            "clusters": int(n_cl),
            "holes": int(holes),
            "bands": int(bands),
            "area": (a_sum + math.pi * cs_sum) + self._kA * self.params.box_area,
            "perimeter": float(P),
            "mean_radius": r_sum / n_cl if n_cl else math.nan,
            "n_markers": int(X.shape[0]),
            "n_circles": int(k),
        }

    # ------------------------------------------------------------------ snapshots / restart
    def snapshot_arrays(self) -> dict[str, np.ndarray]:
        """Numpy arrays sufficient to restart bit-for-bit (see :meth:`from_snapshot_arrays`)."""
        st = self.state
        return {
            "points": st.X.copy(),
            "prev_points": st.Xp.copy(),
            "offsets": st.offsets.copy(),
            "winding": self._winding.copy(),
            "ids": self._ids.copy(),
            "L": np.float64(self._L),
            "background": np.int64(self._background),
            "next_id": np.int64(self._next_id),
            "has_prev": st.has_prev.copy(),
            "circle_S": st.S.copy(),
            "circle_S_prev": st.Sp.copy(),
            "circle_sign": st.csign.copy(),
            "circle_has_prev": st.chas_prev.copy(),
            "circle_centers": self._centers.copy(),
            "circle_ids": self._cids.copy(),
            "t": np.float64(self.t),
            "f": np.float64(self._f),
            "ng": np.float64(self.ng),
            "dt_prev": np.float64(st.dt_prev),
            "dt_scale": np.float64(self._dt_scale),
            "ok_chunks": np.int64(self._ok_chunks),
            "disp_rate": np.float64(self._disp_rate),
            "step_count": np.int64(self.step_count),
            "kA": np.int64(self._kA),
            "A_target": np.float64(self._A_target),
            "spacing": np.float64(self.spacing),
            # model switching (sharpfront.hybrid): the switcher's schedule
            **(self.switcher.state_arrays() if getattr(self, "switcher", None) else {}),
        }

    @classmethod
    def from_snapshot_arrays(cls, arrays, params: Params, **options) -> Simulation:
        """Rebuild a simulation from :meth:`snapshot_arrays` (same ``options`` as the original,
        except ``spacing``, which is restored from the arrays)."""
        front = FrontState(
            arrays["points"],
            arrays["offsets"],
            float(arrays["L"]),
            arrays["winding"],
            arrays["ids"],
            int(arrays["background"]),
            int(arrays["next_id"]),
        )
        options = dict(options)
        options.pop("circles", None)
        options["spacing"] = float(arrays["spacing"])
        return cls(front, params, _restore=dict(arrays), **options)

    def _restore_state(self, a):
        st = self.state
        st.Xp = np.ascontiguousarray(a["prev_points"], dtype=np.float64).copy()
        st.has_prev = np.asarray(a["has_prev"], dtype=np.int64).copy()
        st.S = np.asarray(a["circle_S"], dtype=np.float64).copy()
        st.Sp = np.asarray(a["circle_S_prev"], dtype=np.float64).copy()
        st.csign = np.asarray(a["circle_sign"], dtype=np.float64).copy()
        st.chas_prev = np.asarray(a["circle_has_prev"], dtype=np.int64).copy()
        st.dt_prev = float(a["dt_prev"])
        self._centers = np.asarray(a["circle_centers"], dtype=np.float64).reshape(-1, 2).copy()
        self._cids = np.asarray(a["circle_ids"], dtype=np.int64).copy()
        self.t = float(a["t"])
        self._f = float(a["f"])
        self._dt_scale = float(a["dt_scale"])
        self._ok_chunks = int(a["ok_chunks"]) if "ok_chunks" in a else 0
        self._disp_rate = float(a["disp_rate"]) if "disp_rate" in a else 0.0
        self.step_count = int(a["step_count"])
        self._kA = int(a["kA"])
        self._A_target = float(a["A_target"])
        self._next_id = int(a["next_id"])

    # ------------------------------------------------------------------ between-chunk actions
    def _remesh(self, force_check=False) -> bool:
        """Resample the curves whose segments left the band (areas kept to round-off)."""
        from ._geometry_kernels import _signed_areas
        from .remesh import N_MIN, _remesh, _restore_areas

        st = self.state
        if st.offsets.size <= 1:
            return False
        h = self.spacing
        lo, hi = self.remesh_bounds
        pts, prev, off, changed = _remesh(
            st.X, st.Xp, st.offsets, st.shift, h, lo * h, hi * h, N_MIN, self.ratio_max
        )
        ch = np.flatnonzero(changed)
        if ch.size == 0:
            return False
        # the areas to restore, of the changed curves only (the same per-curve sums as over
        # all curves: O(their markers), not two O(M) passes)
        n = st.offsets.size - 1
        before, before_p = np.zeros(n), np.zeros(n)
        idx = _marker_index(st.offsets, ch)
        sub_off = np.zeros(ch.size + 1, np.int64)
        np.cumsum(st.offsets[ch + 1] - st.offsets[ch], out=sub_off[1:])
        sh = np.ascontiguousarray(st.shift[ch])
        before[ch] = _signed_areas(np.ascontiguousarray(st.X[idx]), sub_off, sh)
        before_p[ch] = _signed_areas(np.ascontiguousarray(st.Xp[idx]), sub_off, sh)
        _restore_areas(pts, off, st.shift, before, changed)
        _restore_areas(prev, off, st.shift, before_p, changed)
        has_prev = st.has_prev.copy()
        front = FrontState._trusted(
            pts, off, self._L, self._winding, self._ids, self._background, self._next_id
        )
        self._set_front(front, keep_prev=None, owned=True, prev=prev)
        self.state.has_prev = has_prev
        # the per-curve summary of the curves left as they were (markers copied bit for bit)
        keep = np.where(changed == 0, np.arange(n, dtype=np.int64), -1)
        self._carry(self.state, st, keep)
        self._n_remesh += int(np.sum(changed))
        return True

    def _remove_circles(self, idx):
        keep = np.ones(self.state.S.size, bool)
        keep[idx] = False
        st = self.state
        st.S, st.Sp = st.S[keep].copy(), st.Sp[keep].copy()
        st.csign, st.chas_prev = st.csign[keep].copy(), st.chas_prev[keep].copy()
        self._centers, self._cids = self._centers[keep].copy(), self._cids[keep].copy()

    def _add_circles(self, c, trusted=False):
        """Append signed circles; ``trusted``: arrays built by the library (the Topology
        hook's hand-offs), already of the right dtypes and shapes, not re-validated."""
        if not trusted:
            c = _check_circles(c, self._L)
        if not c["radii"].size:
            return
        st = self.state
        S = c["radii"] ** 2
        st.S = np.concatenate([st.S, S])
        st.Sp = np.concatenate([st.Sp, S])
        st.csign = np.concatenate([st.csign, c["sign"].astype(np.float64)])
        st.chas_prev = np.concatenate([st.chas_prev, np.zeros(S.size, np.int64)])
        self._centers = np.vstack([self._centers, c["centers"]])
        self._cids = np.concatenate([self._cids, c["ids"]])
        self._next_id = max(self._next_id, int(c["ids"].max()) + 1)

    def demote(self, curve_index: int) -> int:
        """Replace closed loop ``curve_index`` by the signed circle of equal area (same id,
        centred at the loop's centroid) and log a ``"demote"`` event. Returns the circle id."""
        from .geometry import centroids, perimeters, signed_areas

        fr = self.front
        c = int(curve_index)
        if not 0 <= c < fr.n_curves:
            raise ValueError(f"curve_index = {curve_index!r}; allowed range: 0..{fr.n_curves - 1}")
        if np.any(fr.winding[c] != 0):
            raise ValueError(f"curve {c} wraps round the box and cannot become a circle")
        a = float(signed_areas(fr)[c])
        P = float(perimeters(fr)[c])
        cen = centroids(fr)[c] % self._L
        cid = int(fr.ids[c])
        keep = [k for k in range(fr.n_curves) if k != c]
        curves = [fr.curve(k) for k in keep]
        new = (
            FrontState.from_curves(curves, self._L, fr.winding[keep], fr.ids[keep], fr.background)
            if keep
            else FrontState.empty(self._L, fr.background)
        )
        new.next_id = fr.next_id
        mapping = np.array(keep, np.int64)
        self._set_front(new, keep_prev=mapping)
        self._add_circles(
            {
                "centers": cen[None, :],
                "radii": [math.sqrt(abs(a) / math.pi)],
                "ids": [cid],
                "sign": [1 if a > 0 else -1],
            }
        )
        self.event_log.append(
            self.t,
            "demote",
            (cid,),
            (cid,),
            cen[0],
            cen[1],
            f"area={a:.6g} iso={4 * math.pi * abs(a) / P**2:.4f}",
        )
        return cid

    @staticmethod
    def _hook_takes(cls, name) -> bool:
        """Whether ``cls.apply`` (a Topology or a subclass) accepts the keyword ``name``."""
        import inspect

        ps = inspect.signature(cls.apply).parameters.values()
        return any(p.name == name or p.kind is p.VAR_KEYWORD for p in ps)

    def _apply_topology(self, contacts: bool = True) -> None:
        from .topology import Topology

        # the area before the surgery fixes the box-area multiple when the front wraps
        # afterwards (_compute_kA): taken now if it wraps already, else from the old arrays
        # (the hook does not write into them) only if the surgery made a wrapping curve
        old = self.state
        A = self.area if np.any(self._winding != 0) else None
        kA_old = self._kA
        keep = None
        trusted = isinstance(self.topology, Topology)
        if trusted:
            # contacts=False after a small-loop stop: the check that follows finds contacts.
            # The hook only reads the front (no copy); it reports which input curve each
            # output curve is, unchanged (``kept``), so no marker comparison is needed.
            fr = self._front_view()
            st = self.state
            ok = getattr(st, "summary_ok", False) and st.curve_area.shape == self._ids.shape
            hint = {}
            memo = getattr(self, "_takes_areas", None)
            if memo is None or memo[0] is not type(self.topology):
                memo = (
                    type(self.topology),
                    _takes_areas(type(self.topology)),
                    self._hook_takes(type(self.topology), "summary"),
                )
                self._takes_areas = memo
            if ok and memo[1]:
                hint["areas"] = st.curve_area  # selects the vanishing candidates (O(n))
                if memo[2]:  # boxes for the re-detection after a contact pass (O(n))
                    hint["summary"] = (st.curve_box, st.curve_area, st.curve_perimeter)
            new_front, new_circles = self.topology.apply(
                fr, self.t, self.event_log, spacing=self.spacing, contacts=contacts, **hint
            )
            keep = self.topology.kept
            if keep is None or keep.shape != (new_front.n_curves,):
                keep = None
        else:
            fr = self.front
            self.topology.needs_surgery(fr, self.spacing)  # also tells the hook the spacing
            new_front, new_circles = self.topology.apply(fr, self.t, self.event_log)
        if keep is None:
            keep = _unchanged_curves(
                self.state.X, self.state.offsets, self._ids, self._winding, new_front
            )
        # the hook's output arrays are fresh (or the state's own, unchanged): no copy
        self._set_front(new_front, keep_prev=keep, owned=trusted)
        self._next_id = max(self._next_id, new_front.next_id)
        made = np.flatnonzero(keep < 0)
        if made.size and self._disp_rate > 0.0:
            # a reconnection's junctions (a neck, a cut) move at about their curvature: that
            # bounds the next step's displacement rate better than the last step did
            from ._geometry_kernels import _vertex_geometry

            st = self.state
            idx = _marker_index(st.offsets, made)
            sizes = np.diff(st.offsets)[made]
            off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            m = idx.size
            nrm, curv, w = np.empty((m, 2)), np.empty(m), np.empty(m)
            _vertex_geometry(np.ascontiguousarray(st.X[idx]), off, st.shift[made], nrm, curv, w)
            f = abs(self._f) if math.isfinite(self._f) else 0.0
            self._disp_rate = max(self._disp_rate, float(np.abs(curv).max()) + f)
        if A is None and np.any(self._winding != 0):
            from ._geometry_kernels import _signed_areas

            raw = float(np.sum(_signed_areas(old.X, old.offsets, old.shift)))
            raw += math.pi * float(np.sum(old.csign * old.S))
            A = raw + kA_old * self.params.box_area
        if new_circles:
            self._add_circles(new_circles, trusted=trusted)
        self._kA = self._compute_kA(A)

    def _vanish_circles(self, dt_max: float, kw: dict) -> bool:
        """Advance exactly to the first circle vanishing within the next step; log it."""
        st0 = self.state

        def trial(tau):
            st = st0.copy()
            steps, flag, f, _, _ = st.advance(tau, 1, allow_negative_circles=True, **kw)
            return st, steps, f

        S = st0.S
        st, steps, f = trial(dt_max)
        if steps == 0:
            return False
        g_hi = st.S.min()
        # secant on tau in (0, dt_max] for min S(tau) = 0 (S is nearly linear in tau)
        t_lo, g_lo = 0.0, float(S.min())
        t_hi = dt_max
        tau = dt_max
        for _ in range(40):
            tau = t_lo + (t_hi - t_lo) * g_lo / (g_lo - g_hi) if g_lo != g_hi else t_hi
            tau = min(max(tau, 1e-300), dt_max)
            st, steps, f = trial(tau)
            g = float(st.S.min())
            if abs(g) <= 1e-13 * max(float(S.max()), 1.0) or steps == 0:
                break
            if g > 0:
                t_lo, g_lo = tau, g
            else:
                t_hi, g_hi = tau, g
            if t_hi - t_lo <= 1e-15 * dt_max:
                break
        self.state = st
        self._f = f
        self.t += tau
        self.step_count += 1
        gone = np.flatnonzero(st.S <= 1e-12 * max(float(S.max()), 1.0))
        for j in gone:
            kind = "vanish" if st.csign[j] > 0 else "hole_vanish"
            self.event_log.append(
                self.t, kind, (int(self._cids[j]),), (), self._centers[j, 0], self._centers[j, 1]
            )
        self._remove_circles(gone)
        return True

    def _log_vanished(self, t0: float) -> None:
        """``vanish="ode"``: log the circles the compiled chunk removed (their ``S`` is 0 and
        they no longer enter the closure) at their vanishing times, in time order, and drop
        them from the state."""
        st = self.state
        tv = st.vanished_at
        gone = np.flatnonzero(tv >= 0.0)
        order = gone[np.argsort(tv[gone], kind="stable")]
        # one batched append (the same rows as one append per circle: t0 + tv in float64)
        self.event_log.extend_columns(
            (t0 + tv[order]).tolist(),
            ["vanish" if s > 0 else "hole_vanish" for s in st.csign[order].tolist()],
            [(i,) for i in self._cids[order].tolist()],
            None,
            self._centers[order, 0].tolist(),
            self._centers[order, 1].tolist(),
        )
        self._remove_circles(gone)

    def _vanish_in_step(self, dt: float, kw: dict, t_next: float):
        """``vanish="step"``: one step of ``dt`` with every circle that vanishes in it dropped.

        Trial steps (allowing negative :math:`R^2`) find the set of circles that vanish within
        the step; the step is then redone without them, so the closure holds exactly at the new
        level. Returns the stepper's ``(steps, flag, f, disp, curve)`` of the accepted step, or
        None when no step could be committed (the caller shrinks the step).
        """
        st0 = self.state
        k = st0.S.size
        gone = np.zeros(k, bool)
        s_end = np.full(k, np.nan)  # R^2 at the end of the first trial that saw it negative
        for _ in range(k + 1):
            st = st0.copy()
            keep = ~gone
            st.S, st.Sp = st.S[keep].copy(), st.Sp[keep].copy()
            st.csign, st.chas_prev = st.csign[keep].copy(), st.chas_prev[keep].copy()
            res = st.advance(dt, 1, allow_negative_circles=True, **kw)
            if res[0] == 0:
                return None
            neg = st.S <= 0.0
            if not np.any(neg):
                break
            idx = np.flatnonzero(keep)[neg]
            s_end[idx] = st.S[neg]
            gone[idx] = True
        else:  # pragma: no cover - each pass drops at least one circle
            return None
        steps, flag, f, disp, curve = res
        S0 = st0.S
        for j in np.flatnonzero(gone):
            frac = S0[j] / (S0[j] - s_end[j]) if S0[j] - s_end[j] > 0 else 1.0
            kind = "vanish" if st0.csign[j] > 0 else "hole_vanish"
            self.event_log.append(
                self.t + min(max(frac, 0.0), 1.0) * dt,
                kind,
                (int(self._cids[j]),),
                (),
                self._centers[j, 0],
                self._centers[j, 1],
                "located within the step (vanish='step')",
            )
        self._centers, self._cids = self._centers[~gone].copy(), self._cids[~gone].copy()
        self.state = st
        self._f = f
        t_new = self.t + dt
        self.t = t_next if abs(t_new - t_next) <= 1e-12 * max(1.0, abs(t_next)) else t_new
        self.step_count += 1
        return steps, flag, f, disp, curve

    # ------------------------------------------------------------------ the run loop
    def run(self, t_end: float, trackers=(), snapshot_times=None) -> SimulationResult:
        """Advance to ``t_end``.

        Parameters
        ----------
        t_end : float
            End time, ``>= self.t``.
        trackers : sequence of Tracker
            Called at their interrupt times (and ``on_event`` after topology events).
        snapshot_times : sequence of float, optional
            Times (in ``[t, t_end]``) at which the front is stored in ``result.snapshots``.

        Returns
        -------
        SimulationResult
        """
        from .stepper import Flag

        wall0 = _time.perf_counter()
        if isinstance(t_end, bool) or not isinstance(t_end, (int, float, np.floating, np.integer)):
            raise TypeError(f"t_end must be a real number, got {type(t_end).__name__}")
        t_end = float(t_end)
        if not math.isfinite(t_end) or t_end < self.t:
            raise ValueError(
                f"t_end = {t_end!r} is out of range; allowed range: t_end >= t = {self.t!r}"
            )
        trackers = list(trackers)
        if getattr(self, "switcher", None) is not None:
            trackers.insert(0, self.switcher)  # model switching first (sharpfront.hybrid)
        snaps = []
        if snapshot_times is not None:
            snaps = sorted(float(s) for s in np.atleast_1d(np.asarray(snapshot_times, float)))
            if snaps and (snaps[0] < self.t - 1e-12 or snaps[-1] > t_end + 1e-12):
                raise ValueError(
                    f"snapshot_times must lie in [t, t_end] = [{self.t}, {t_end}], got {snaps[0]}..{snaps[-1]}"
                )
        rec = {k: [] for k in ("t", "ng", "clusters", "holes", "area", "perimeter", "mean_radius")}
        res = SimulationResult(*(np.zeros(0) for _ in range(7)), events=self.event_log)

        def record():
            ob = self.observables()
            for k in rec:
                rec[k].append(ob[k])

        next_t = [tr.initialize(self) for tr in trackers]
        si = 0
        steps0 = self.step_count
        status, message = "finished", ""
        record()

        def due_now():
            nonlocal si
            tol = 1e-12 * max(1.0, abs(self.t))
            hit = False
            for i, tr in enumerate(trackers):
                while next_t[i] <= self.t + tol:
                    tr.handle(self, self.t)
                    next_t[i] = tr.interrupts.next(next_t[i])
                    hit = True
            while si < len(snaps) and snaps[si] <= self.t + tol:
                res.snapshots[snaps[si]] = self.front
                res.circle_snapshots[snaps[si]] = self.circles
                si += 1
                hit = True
            return hit

        if due_now():
            pass
        lo, hi = self.remesh_bounds
        area_min = math.pi * self.vanish_radius**2
        n_events_seen = len(self.event_log)

        def notify_events():
            """Trackers see the events logged since the last call; then one record."""
            nonlocal n_events_seen
            if len(self.event_log) > n_events_seen:
                for tr in trackers:
                    tr.on_event(self, n_events_seen)
                n_events_seen = len(self.event_log)
                record()

        # displacement since the last contact check: with a hook, the check runs once the
        # markers have moved up to its budget (not after every chunk), which keeps the
        # guarantee of max_step_displacement; `force` when the displacement is unknown. It also
        # runs whenever a chunk reaches t_next (interrupts, snapshots, t_end), so every run()
        # and every stored state ends checked (carried = 0): restarts stay bit-identical.
        carried, force = 0.0, False
        lc = self._local_checks_on()
        lc_round = None
        if lc:
            # the hook's round-loop hand-off stops the chunk (chunks span several steps)
            r_round = self.topology.distances(self.spacing)[1]
            lc_round = (math.pi * r_round**2, self.topology.roundness)
            self._lc_ids = None  # every curve is checked before the first step of a run
        while self.t < t_end * (1 - 1e-15) - 1e-300 and status == "finished":
            t_next = min([t_end, *next_t, *(snaps[si : si + 1])])
            if t_next <= self.t:
                t_next = t_end
            # the stops after which every curve is checked (a stored state ends checked); a
            # tracker that stores nothing (the model switcher) says so by full_contact_check
            t_full = min(
                [t_end, *(snaps[si : si + 1])]
                + [x for x, tr in zip(next_t, trackers) if getattr(tr, "full_contact_check", True)]
            )
            if t_full <= self.t:
                t_full = t_end
            M = self.state.X.shape[0]
            if M == 0 and self.state.S.size == 0:
                # nothing moves: jump
                self.t = t_next
                due_now()
                continue
            if lc:
                self._lc_sync()
                due = self._lc_index_le()  # new or unchecked curves
                if due.size:
                    st2 = self._check_topology(curves=due)
                    if st2 is not None:
                        status, message = st2
                    notify_events()
                    continue
            dt = self.dt * self._dt_scale
            if lc:
                if self._disp_rate > 0.0 and self._lc_rate.size:
                    # one step may use at most 0.9 of each curve's slack at its last check
                    some, cap = self._lc_slack_over_rate()
                    if some:
                        dt = min(dt, 0.9 * float(cap))
            elif self.topology is not None and self._disp_rate > 0.0:
                # one step may use at most 0.9 of the hook's displacement budget at the last
                # step's rate: steps are not wasted on TOO_FAR rejections
                b_full = float(self.topology.max_step_displacement(self.spacing))
                dt = min(dt, 0.9 * b_full / self._disp_rate)
            span = t_next - self.t
            # start-up / recovery ramp: dt/8 (backward Euler) then doubling steps (BDF2 with
            # step ratio 2) after a fresh start or a very short step (e.g. a circle vanishing)
            dpr = self.state.dt_prev
            ramp = dt / 8.0 if dpr == 0.0 else (2.0 * dpr if dpr < 0.5 * dt else 0.0)
            if 0.0 < ramp < span:
                n, dt_eff = 1, ramp
            else:
                ramp = 0.0
                n = max(1, math.ceil(span / dt - 1e-9))
                dt_eff = span / n
            if lc and self._disp_rate > 0.0 and self._lc_rate.size:
                # the curves the first step would carry past their limits at their last
                # rate are checked now: the compiled step would otherwise be computed, found
                # too far and thrown away (after every chunk an event stopped). A curve
                # checked since it last moved is left to the stepper (its step is too long)
                pred = self._lc_predicted(dt_eff)
                if pred.size:
                    st2 = self._check_topology(curves=pred)
                    if st2 is not None:
                        status, message = st2
                    notify_events()
                    continue
            single = False
            if lc and n > 1 and self.model == "polygons" and self.state.S.size:
                # a growing circle is not in the curves' limits: one step per chunk, so that
                # its promotion test runs after every step (as with the global check)
                r_c = np.sqrt(np.maximum(self.state.S, 0.0))
                f_c = self._f if math.isfinite(self._f) else 0.0
                if np.any(self.state.csign * f_c * r_c > 1.0):
                    n, single = 1, True
            target, lin = self._closure_target()
            if lc:
                budget = float(self.topology.local_slack_max(self.spacing))
                carried = 0.0
            elif self.topology is not None:
                budget = float(self.topology.max_step_displacement(self.spacing))
            else:
                budget = 2.0 * self.spacing
            kw = dict(
                target=target,
                lin=lin,
                h_lo=lo * self.spacing,
                h_hi=hi * self.spacing,
                area_min=area_min,
                budget=(
                    math.inf if lc else (budget - carried if self.topology is not None else budget)
                ),
                bdf2=self.bdf2,
                ratio_max=self.ratio_max,
                step_max=budget if self.topology is not None else math.inf,
            )
            t0 = self.t
            # the run loop never writes into the stepper's X/Xp between chunks (it replaces
            # the state), so the per-curve strain of the last chunk can be reused
            scheme = 1 if self.vanish == "ode" else 0
            n_lc = self.state.offsets.size - 1
            steps, flag, f, disp, curve = self.state.advance(
                dt_eff,
                n,
                circle_scheme=scheme,
                reuse_strain=True,
                curve_limits=(self._lc_lim - self._lc_U) if lc and n_lc else None,
                round_loop=lc_round,
                **kw,
            )
            lc_due = None
            if lc and n_lc:
                self._lc_U += self.state.curve_used
                inc = self.state.curve_inc
                if flag != Flag.TOO_FAR:
                    self._lc_rate = inc / dt_eff
                if steps == 0 and flag == Flag.BUDGET:
                    # the first step would pass some limits: check those curves; where a
                    # curve was just checked (no motion since), the step itself is too long
                    lc_due = np.flatnonzero(self._lc_U + inc > self._lc_lim)
                    fresh = self._lc_U[lc_due] <= self._lc_U0[lc_due]
                    if lc_due.size and np.all(fresh):
                        sl = self._lc_lim[lc_due] - self._lc_U[lc_due]
                        ratio = float(np.min(sl / np.maximum(inc[lc_due], 1e-300)))
                        self._dt_scale *= max(0.1, min(0.9, 0.8 * ratio))
                        self._ok_chunks = 0
                        lc_due = None
                elif self.state.near_budget:
                    lc_due = np.flatnonzero(self._lc_U + inc > self._lc_lim)
                if steps and lc_due is None and flag not in (Flag.SMALL_LOOP, Flag.REMESH):
                    # the vanishing-loop test of every chunk (O(curves) from the chunk's
                    # per-curve summary, exact on the few candidate loops)
                    van = self._vanish_due_now()
                    if van.size:
                        lc_due = van
                if lc_due is not None:
                    # by id: the event handling below may drop curves (indices shift)
                    lc_due = self._ids[lc_due]
            carried += (
                self.state.disp_done
            )  # the committed steps (TOO_FAR: before the rejected one)
            near = self.state.near_budget
            if steps:
                self._disp_rate = self.state.disp_rate
            if flag == Flag.TOO_FAR:  # the rejected step's rate bounds the next step
                self._disp_rate = max(self._disp_rate, disp / dt_eff)
            if steps:
                self._f = f
                self.step_count += steps
                self.t = (
                    t_next if (steps == n and not ramp and not single) else self.t + steps * dt_eff
                )
                if self.vanish == "ode" and np.any(self.state.vanished_at >= 0.0):
                    self._log_vanished(t0)
            if flag == Flag.REMESH:
                self._remesh()
            elif flag == Flag.SMALL_LOOP:
                if self.topology is not None:
                    self._apply_topology(contacts=False)
                else:
                    status, message = self._small_loop(curve)
            elif flag == Flag.CIRCLE_VANISH:
                if self.vanish == "step":
                    r2 = self._vanish_in_step(dt_eff, kw, t_next)
                    if r2 is None:
                        self._dt_scale *= 0.5  # no step could be committed: retry smaller
                    else:
                        steps = max(steps, 1)
                        carried += self.state.disp_done
                        near = near or self.state.near_budget
                        if r2[1] == Flag.REMESH:
                            self._remesh()
                        elif r2[1] == Flag.SMALL_LOOP:
                            if self.topology is not None:
                                self._apply_topology(contacts=False)
                            else:
                                status, message = self._small_loop(r2[4])
                else:
                    force = True
                    if not self._vanish_circles(dt_eff, kw):
                        self._dt_scale *= 0.5  # the trial step was rejected: retry smaller
            elif flag == Flag.TOO_FAR:
                # shrink the step so one step stays within the hook's displacement budget
                self._dt_scale *= max(0.1, min(0.9, 0.8 * budget / max(disp, 1e-300)))
                self._ok_chunks = 0
                if dt * self._dt_scale < 1e-6 * self.spacing**2:
                    status = "unstable"
                    message = (
                        f"the step needed to resolve contacts fell below 1e-6 h^2 at t = {self.t!r}"
                    )
            elif flag == Flag.UNSTABLE:
                self._dt_scale *= 0.5
                self._ok_chunks = 0
                if dt * 0.5 < 1e-6 * self.spacing**2:
                    status = "unstable"
                    message = (
                        f"the step could not be stabilised at t = {self.t!r} (dt down to "
                        f"{dt * 0.5:.3g}); state kept at the last good step"
                    )
            if flag not in (Flag.UNSTABLE, Flag.TOO_FAR) and steps:
                self._ok_chunks += 1
                if self._dt_scale < 1.0 and self._ok_chunks >= 4:
                    self._dt_scale = min(1.0, 2.0 * self._dt_scale)
                    self._ok_chunks = 0
            if lc:
                if (
                    status == "finished"
                    and steps
                    and self.model == "polygons"
                    and self.state.S.size
                ):
                    # growing circles are not in the curves' limits: their promotion test (O(k)
                    # while none grows) runs after every chunk; promoted curves are new, so
                    # they are checked before the next step
                    self._promote_touching_circles()
                if status == "finished" and (force or self.t >= t_full or lc_due is not None):
                    # at t_full (interrupts, snapshots, t_end) every curve is checked, so
                    # every stored state ends checked and restarts stay bit-identical
                    self._lc_sync()
                    q = (
                        None
                        if (force or self.t >= t_full)
                        else self._due_after_chunk(lc_due, 2.0 * dt_eff)
                    )
                    st2 = self._check_topology(curves=np.arange(self._ids.size) if q is None else q)
                    force = False
                    if st2 is not None:
                        status, message = st2
            elif status == "finished" and (
                self.topology is None
                or force
                or near
                or carried >= budget * (1.0 - 1e-9)
                or self.t >= t_next
            ):
                st2 = self._check_topology()
                carried, force = 0.0, False
                if st2 is not None:
                    status, message = st2
            notify_events()
            if status == "finished" and due_now():
                record()
        if rec["t"][-1] != self.t:
            record()
        for tr in trackers:
            tr.finalize(self)
        for k, v in rec.items():
            setattr(res, k, np.asarray(v))
        res.status = status
        res.message = message or f"reached t = {self.t!r}"
        res.success = status == "finished"
        res.n_steps = self.step_count - steps0
        res.wall_time = _time.perf_counter() - wall0
        return res

    def _small_loop(self, curve):
        from .geometry import perimeters, signed_areas

        fr = self.front
        a = float(signed_areas(fr)[curve])
        P = float(perimeters(fr)[curve])
        iso = 4 * math.pi * abs(a) / P**2
        if self.small_loops == "demote" and iso >= 0.9:
            self.demote(curve)
            return "finished", ""
        return (
            "topology",
            f"loop id {int(fr.ids[curve])} (area {a:.4g}, isoperimetric ratio {iso:.3f}) fell "
            f"below the vanishing area pi*{self.vanish_radius:.3g}^2 at t = {self.t!r} and no "
            "topology handler is set",
        )

    def _promote_touching_circles(self) -> None:
        """With a topology hook and ``model="polygons"``: while any signed circle grows, every
        circle whose boundary gap to another interface is below half the contact distance
        becomes a polygon again (:func:`sharpfront.hybrid.promote_circles`, area exact, logged
        ``"promote"``), so the hook merges it at once (at ``d/2`` the polygon, within
        O(h^2/r) of its circle, is in contact; at ``d`` the hook could hand the small round
        polygon straight back). Shrinking circles (the usual hand-off) cost O(k) here. A
        circle's growth is not part of the stepper's displacement budget."""
        st = self.state
        r = np.sqrt(np.maximum(st.S, 0.0))
        # dR/dt = f - 1/R (cluster), dr/dt = -f - 1/r (hole): growing where csign f r > 1
        if not np.any(st.csign * self._f * r > 1.0):
            return
        from .hybrid import boundary_gaps, promote_circles

        d = (
            float(self.topology.distances(self.spacing)[0])
            if hasattr(self.topology, "distances")
            else self.spacing
        )
        gaps = boundary_gaps(self.front, self.circles, cut=d)["gap"]
        idx = np.flatnonzero(gaps < 0.5 * d)
        if idx.size:
            promote_circles(self, idx, gaps=gaps[idx])
            self._kA = self._compute_kA(self.area)

    def _vanish_due_now(self) -> np.ndarray:
        """The closed loops due for the circle law now (``Topology.vanish_due`` on the exact
        compiled areas and perimeters), sorted indices (k,).

        With the stepper's per-curve summary of the current markers (``summary_ok``), the
        loops that can be due are selected from its areas (within round-off of the exact
        ones) with a relative margin of 1e-6, and the test is made on the exact areas and
        perimeters of those loops alone (the same per-curve sums, so the same loops): O(n)
        plus O(their markers) instead of two O(M) passes."""
        from ._geometry_kernels import _perimeters, _signed_areas

        st = self.state
        topo = self.topology
        if not getattr(st, "summary_ok", False) or st.curve_area.shape != self._ids.shape:
            return topo.vanish_due(
                self._front_view(),
                self.spacing,
                _signed_areas(st.X, st.offsets, st.shift),
                _perimeters(st.X, st.offsets, st.shift),
            )
        _, r_round, r_forced = topo.distances(self.spacing)
        r2 = max(r_round, r_forced) ** 2
        from ._loop_kernels import _index_vanish_candidates

        off = st.offsets
        sizes = off[1:] - off[:-1]
        closed = self._closed_mask()
        cand = np.empty(closed.size, np.int64)
        k = _index_vanish_candidates(
            st.curve_area, off, closed, math.pi * r2 * (1.0 + 1e-6) + 1e-9,
            int(topo.min_markers), cand,
        )  # fmt: skip
        cand = cand[:k]
        if cand.size == 0:
            return cand
        idx = _marker_index(off, cand)
        sub_off = np.zeros(cand.size + 1, np.int64)
        np.cumsum(sizes[cand], out=sub_off[1:])
        Xs = np.ascontiguousarray(st.X[idx])
        sh = np.ascontiguousarray(st.shift[cand])
        sub = FrontState._trusted(
            Xs, sub_off, self._L, self._winding[cand], self._ids[cand], self._background, 0
        )
        d_sub = topo.vanish_due(
            sub, self.spacing, _signed_areas(Xs, sub_off, sh), _perimeters(Xs, sub_off, sh)
        )
        return cand[d_sub]

    def _local_checks_on(self) -> bool:
        from .topology import Topology

        return isinstance(self.topology, Topology) and self.topology.local_checks

    def _lc_sync(self) -> None:
        """Align the per-curve arrays of the local contact checks with the current curves
        (by id): curves new since the last call get ``U = 0`` and an unknown limit
        (``-inf``: checked before the next step); curves gone are dropped."""
        ids = self._ids
        old = self._lc_ids
        if old is not None and (
            ids is old or (ids.shape == old.shape and np.array_equal(ids, old))
        ):
            self._lc_ids = ids
            return
        n = ids.size
        U, U0 = np.zeros(n), np.zeros(n)
        lim = np.full(n, -np.inf)
        rate = np.full(n, self._disp_rate)
        if old is not None and old.size and n:
            srt = np.argsort(old, kind="stable")
            pos = np.minimum(np.searchsorted(old[srt], ids), old.size - 1)
            src = srt[pos]
            hit = old[src] == ids
            U[hit] = self._lc_U[src[hit]]
            U0[hit] = self._lc_U0[src[hit]]
            lim[hit] = self._lc_lim[src[hit]]
            rate[hit] = self._lc_rate[src[hit]]
        self._lc_ids = ids
        self._lc_U, self._lc_U0, self._lc_lim, self._lc_rate = U, U0, lim, rate

    def _lc_aligned(self) -> bool:
        """Whether the local checks' per-curve arrays have one entry per curve each (the
        compiled tests below read them without bounds checks)."""
        n = self._lc_U.shape
        return self._lc_lim.shape == n and self._lc_U0.shape == n and self._lc_rate.shape == n

    def _lc_index_le(self) -> np.ndarray:
        """``np.flatnonzero(self._lc_lim <= self._lc_U)`` (compiled, one pass)."""
        from ._loop_kernels import _index_le

        if self._lc_lim.shape != self._lc_U.shape:
            return np.flatnonzero(self._lc_lim <= self._lc_U)  # (raises as numpy does)
        out = np.empty(self._lc_U.size, np.int64)
        return out[: _index_le(self._lc_lim, self._lc_U, out)]

    def _lc_slack_over_rate(self) -> tuple[bool, float]:
        """``(any rate > 0, min over those of (lim - U0) / rate)`` (compiled, one pass)."""
        from ._loop_kernels import _slack_over_rate

        if not self._lc_aligned():
            pos = self._lc_rate > 0.0
            s0 = self._lc_lim[pos] - self._lc_U0[pos]
            return bool(np.any(pos)), float(np.min(s0 / self._lc_rate[pos]))
        some, v = _slack_over_rate(self._lc_lim, self._lc_U0, self._lc_rate)
        return bool(some), float(v)

    def _lc_predicted(self, dt) -> np.ndarray:
        """The curves a next step of ``dt`` would carry past their limits at ``_PREDICT``
        times their last rate, and that moved since their last check: ``np.flatnonzero((U +
        _PREDICT * rate * dt > lim) & (U > U0))`` (compiled, one pass), sorted indices."""
        from ._loop_kernels import _index_predicted

        U, r, lim, U0 = self._lc_U, self._lc_rate, self._lc_lim, self._lc_U0
        if not self._lc_aligned():
            return np.flatnonzero((U + _PREDICT * r * dt > lim) & (U > U0))
        out = np.empty(U.size, np.int64)
        return out[: _index_predicted(U, r, lim, U0, _PREDICT, float(dt), out)]

    def _due_after_chunk(self, due_ids, dt_next) -> np.ndarray:
        """Curves to check after a chunk (local checks): those of ``due_ids`` (ids, (k,))
        still present, and those a next step of ``dt_next`` would carry past their limits
        at ``_PREDICT`` times their last rate: the run loop's prediction before a step, done
        here so that both go into one check (the caller passes twice the last step; a
        longer next step is caught by the check before it). Sorted indices."""
        ids = self._ids
        sel = np.zeros(ids.size, bool)
        if self._disp_rate > 0.0 and self._lc_rate.size == ids.size:
            sel[self._lc_predicted(dt_next)] = True
        if due_ids is not None and due_ids.size and ids.size:
            srt = np.argsort(ids, kind="stable")
            pos = np.minimum(np.searchsorted(ids[srt], due_ids), ids.size - 1)
            hit = ids[srt[pos]] == due_ids
            sel[srt[pos[hit]]] = True
        return np.flatnonzero(sel)

    def _lc_summary(self) -> dict:
        """``{"summary": (box, area, perimeter)}`` for :meth:`Topology.check_local` when the
        stepper's per-curve summary describes the current markers (it then skips its O(M)
        box and area pass), else ``{}``; also ``{}`` for a subclass whose ``check_local``
        has no ``summary`` keyword."""
        st = self.state
        if not (getattr(st, "summary_ok", False) and st.curve_area.shape == self._ids.shape):
            return {}
        memo = getattr(self, "_takes_summary", None)
        if memo is None or memo[0] is not type(self.topology):
            import inspect

            ps = inspect.signature(type(self.topology).check_local).parameters.values()
            ok = any(p.name == "summary" or p.kind is p.VAR_KEYWORD for p in ps)
            memo = (type(self.topology), ok)
            self._takes_summary = memo
        if not memo[1]:
            return {}
        return {"summary": (st.curve_box, st.curve_area, st.curve_perimeter)}

    def _lc_due(self, curves) -> np.ndarray:
        """The curves of a local check: those of ``curves`` (indices) below the current
        curve count, and those at their limits (``U >= lim``); sorted unique int64."""
        c = np.asarray(curves, np.int64).ravel()
        sel = self._lc_lim <= self._lc_U
        if c.size and c.min() < 0:  # (not from the run loop: kept as given)
            q = np.union1d(c, np.flatnonzero(sel))
            return q[q < self._ids.size]
        sel[c[c < sel.size]] = True
        return np.flatnonzero(sel)

    def _check_local(self, curves):
        """Local contact check of ``curves`` (Topology(local_checks=True)), surgery when
        due, then the check of the curves the surgery made."""
        topo = self.topology
        if self.model == "polygons" and self.state.S.size:
            self._promote_touching_circles()
        self._lc_sync()
        if self.state.X.shape[0] == 0:
            return None
        q = self._lc_due(curves)
        due = topo.check_local(
            self._front_view(), self.spacing, q, self._lc_U, self._lc_lim, **self._lc_summary()
        )
        self._lc_U0[q] = self._lc_U[q]
        if not due:
            return None
        self._apply_topology()
        self._lc_sync()
        if self.state.X.shape[0] == 0:
            return None
        new = np.flatnonzero(self._lc_lim <= self._lc_U)
        if new.size:
            # the curves the surgery made (apply left no contact from them; a refused
            # reconnection is found again at the next check)
            topo.check_local(
                self._front_view(), self.spacing, new, self._lc_U, self._lc_lim,
                **self._lc_summary(),
            )  # fmt: skip
            self._lc_U0[new] = self._lc_U[new]
        return None

    def _check_topology(self, curves=None):
        """Between chunks: surgery via the hook, or a cheap crossing check without one.
        ``curves``: the local contact check of those curves (``Topology(local_checks=True)``)."""
        if curves is not None and self._local_checks_on():
            return self._check_local(curves)
        if self.topology is not None and self.model == "polygons" and self.state.S.size:
            self._promote_touching_circles()
        if self.state.X.shape[0] == 0:
            return None
        if self.topology is not None:
            if self.topology.needs_surgery(self._front_view(), self.spacing):
                self._apply_topology()
            return None
        from .geometry import segment_intersections

        pairs = segment_intersections(self.front, 4)
        if pairs.shape[0]:
            return (
                "topology",
                f"interfaces touch or cross at t = {self.t!r} (segments {pairs.tolist()}) and no "
                "topology handler is set",
            )
        return None
