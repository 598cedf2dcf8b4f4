r"""Reduced mode: ensembles of circular clusters (10^3 - 10^7) with exact vanishing and coalescence.

Each cluster is one number, its squared radius :math:`S_i = R_i^2`; all clusters share the gas
density through :math:`g = \mu (n_g - n_g^{eq})`:

.. math:: \frac{dS_i}{dt} = 2 (g R_i - 1),\qquad
          g = \frac{N}{\sum_j R_j} \ \text{(area)},\qquad
          g = \mu\Big(\varepsilon - n_g^{eq} - \frac{\pi}{L^2}\sum_j S_j\Big)\ \text{(reservoir)}.

The method (derivation and measured accuracy/speed trade-off: docs/ensemble.md):

* **Event mode** (``N <= settings.n_event``, default 50): every vanishing is its own step. The final
  approach to the next vanishing (smallest cluster v; radii never cross, so it is always the
  smallest) is integrated with :math:`s = R_v` as the independent variable,
  :math:`dt/ds = s / (g s - 1)`, which is regular through :math:`s \to 0`; integrating to
  ``s = 0`` lands on the vanishing time to the accuracy of RK4 in s, and the cluster is removed
  with zero area.
* **Batch mode** (``N > n_event``): classical RK4 steps in t of size ``h = eta * mean(S)``
  (self-similar: grows with the coarsening time); the clusters that vanish inside the step are
  found by integrating the regular ODE :math:`d\tau/dR = R/(gR-1)` per cluster (no restart
  per event), they follow a cubic Hermite curve that reaches S = 0 at the located time, and
  enter the closure only while alive. Predictor-corrector: the stages use g extrapolated from the
  previous step; afterwards only these paths are re-integrated with g known at both step ends
  (quadratic in time; area closure with N <= 20000: staircase N(tau) / quadratic sum R).
* **Conservation.** Area closure: after every step the S_i are shifted by
  :math:`2\,\delta\bar g\,h\,R_i` with the scalar :math:`\delta \bar g` solved so that
  :math:`\sum S_i` equals its initial value to round-off (compensated sums). Reservoir:
  :math:`n_g` is evaluated from the closure itself, so :math:`A/L^2 + n_g = \varepsilon`
  holds to round-off at every step; clusters are only removed at S = 0.
* **Coalescence** (``coalescence=True``): after every step a periodic cell list
  (:mod:`sharpfront.neighbours`) finds circles with centre distance
  :math:`\le R_i + R_j + d_c`; they merge (summed area, area-weighted periodic centre),
  cascading until no contact is left. Contacts are detected at step ends (not located in
  time inside a step).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import asdict, dataclass, field

import numpy as np

from .events import EventLog
from .params import Params

__all__ = ["CircleEnsemble", "EnsembleEvents", "EnsembleResult", "EnsembleSettings"]

_CLOSURES = ("area", "reservoir")
# area closure: above this N the jumps of g at single vanishings (relative size 1/N) are
# below the other errors and the smooth quadratic g is used on the in-step paths (cheaper)
_STAIRS_MAX_N = 20000


# ====================================================================== settings
@dataclass(frozen=True)
class EnsembleSettings:
    """Integrator settings of :class:`CircleEnsemble` (swept by validation/bench_ensemble.py).

    Parameters
    ----------
    eta : float
        Macro step ``h = eta * mean(R^2)`` (a fraction of the coarsening time), ``0 < eta <= 0.2``.
    n_sub : int
        RK4 substeps (uniform in R_v) of each final approach to a vanishing (event mode), ``>= 1``.
    n_sub_vanish : int
        RK4 steps in R used to locate an in-step vanishing time (batch mode), ``>= 1``.
    theta : float
        Batch mode: clusters with ``S < theta * h`` are tested for vanishing inside the step,
        ``theta >= 2`` (``|dS/dt| <= 2`` while ``g >= 0``).
    n_event : int
        Event-by-event stepping when ``N <= n_event`` (exact event times), batch mode above.
    approach : float
        Event mode: the final approach starts once the predicted time to the next vanishing
        is ``<= approach * h``, ``> 0``.
    q_t : float
        Event mode: plain time steps are at most ``1/q_t`` of the predicted time to the next
        vanishing, ``>= 1``.
    approach_tol : float
        Event mode: the substeps of a final approach are doubled until two resolutions agree
        to ``approach_tol`` (in time and in S, relative to ``mean(S)``), ``> 0``.
    s_tol : float
        At a vanishing, other clusters with ``S <= s_tol * mean(S)`` (exact ties) vanish with
        it, ``0 <= s_tol < 1e-6``.
    threads : int
        Threads for the batch passes over all clusters (``>= 1``; more than numba's
        ``NUMBA_NUM_THREADS`` are capped). Results are bit-identical for every value: the
        passes work in fixed blocks whose partial sums are added in block order.
    """

    eta: float = 0.0125
    n_sub: int = 2
    n_sub_vanish: int = 4
    theta: float = 3.0
    n_event: int = 50
    approach: float = 1.0
    q_t: float = 4.0
    s_tol: float = 1e-12
    approach_tol: float = 1e-10
    threads: int = 1

    def __post_init__(self):
        def chk(name, ok, allowed):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"{name} must be a number ({allowed}), got {type(v).__name__}")
            if not (math.isfinite(v) and ok(v)):
                raise ValueError(f"{name} = {v!r} is out of range; allowed range: {allowed}")

        chk("eta", lambda v: 0 < v <= 0.2, "0 < eta <= 0.2")
        chk("theta", lambda v: v >= 2, "theta >= 2")
        chk("approach", lambda v: v > 0, "approach > 0")
        chk("q_t", lambda v: v >= 1, "q_t >= 1")
        chk("s_tol", lambda v: 0 <= v < 1e-6, "0 <= s_tol < 1e-6")
        chk("approach_tol", lambda v: v > 0, "approach_tol > 0")
        for name in ("n_sub", "n_sub_vanish", "n_event", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"{name} must be an int, got {type(v).__name__}")
        chk("n_sub", lambda v: v >= 1, "n_sub >= 1")
        chk("n_sub_vanish", lambda v: v >= 1, "n_sub_vanish >= 1")
        chk("n_event", lambda v: v >= 0, "n_event >= 0")
        chk("threads", lambda v: v >= 1, "threads >= 1")


# ====================================================================== events
class EnsembleEvents:
    """Columnar event log of an ensemble run (cheap for 10^6 events).

    Vanishings: ``vanish_t`` (k,), ``vanish_id`` (k,). Mergers: ``merge_t`` (m,),
    ``merge_parents`` (m, 2), ``merge_child`` (m,), ``merge_xy`` (m, 2), ``merge_initial`` (m,)
    (True for the overlaps merged before the run). :meth:`to_event_log` converts to the
    project's :class:`~sharpfront.events.EventLog` (kinds ``vanish``, ``coalesce``,
    ``initial_merge``), sorted by time.
    """

    def __init__(self):
        self._vt: list[np.ndarray] = []
        self._vid: list[np.ndarray] = []
        self._mt: list[np.ndarray] = []
        self._mp: list[np.ndarray] = []
        self._mc: list[np.ndarray] = []
        self._mxy: list[np.ndarray] = []
        self._mi: list[np.ndarray] = []
        self.n_vanish = 0
        self.n_merge = 0

    def add_vanish(self, t, ids):
        t = np.asarray(t, float).ravel()
        ids = np.asarray(ids, np.int64).ravel()
        if t.size == 1 and ids.size > 1:
            t = np.full(ids.size, t[0])
        if ids.size:
            self._vt.append(t.copy())
            self._vid.append(ids.copy())
            self.n_vanish += ids.size

    def add_merge(self, t, parents, child, xy, initial=False):
        k = np.asarray(child).size
        if k:
            self._mt.append(np.full(k, float(t)))
            self._mp.append(np.asarray(parents, np.int64).reshape(k, 2).copy())
            self._mc.append(np.asarray(child, np.int64).ravel().copy())
            self._mxy.append(np.asarray(xy, float).reshape(k, 2).copy())
            self._mi.append(np.full(k, bool(initial)))
            self.n_merge += k

    @staticmethod
    def _cat(parts, shape, dtype):
        return np.concatenate(parts) if parts else np.zeros(shape, dtype)

    @property
    def vanish_t(self):
        return self._cat(self._vt, (0,), float)

    @property
    def vanish_id(self):
        return self._cat(self._vid, (0,), np.int64)

    @property
    def merge_t(self):
        return self._cat(self._mt, (0,), float)

    @property
    def merge_parents(self):
        return self._cat(self._mp, (0, 2), np.int64)

    @property
    def merge_child(self):
        return self._cat(self._mc, (0,), np.int64)

    @property
    def merge_xy(self):
        return self._cat(self._mxy, (0, 2), float)

    @property
    def merge_initial(self):
        return self._cat(self._mi, (0,), bool)

    def __len__(self):
        return self.n_vanish + self.n_merge

    def compact(self):
        """Concatenate the stored chunks (keeps the object cheap to hold)."""
        for name, shape, dt in (
            ("_vt", (0,), float),
            ("_vid", (0,), np.int64),
            ("_mt", (0,), float),
            ("_mp", (0, 2), np.int64),
            ("_mc", (0,), np.int64),
            ("_mxy", (0, 2), float),
            ("_mi", (0,), bool),
        ):
            parts = getattr(self, name)
            if len(parts) > 1:
                setattr(self, name, [self._cat(parts, shape, dt)])

    def to_event_log(self) -> EventLog:
        """All events as an :class:`~sharpfront.events.EventLog`, in time order."""
        rows = []
        for t, i in zip(self.vanish_t.tolist(), self.vanish_id.tolist()):
            rows.append((t, 0, "vanish", (i,), (), math.nan, math.nan))
        for t, p, c, xy, ini in zip(
            self.merge_t.tolist(),
            self.merge_parents.tolist(),
            self.merge_child.tolist(),
            self.merge_xy.tolist(),
            self.merge_initial.tolist(),
        ):
            rows.append(
                (t, 1, "initial_merge" if ini else "coalesce", tuple(p), (c,), xy[0], xy[1])
            )
        rows.sort(key=lambda r: (r[0], r[1]))
        log = EventLog()
        for t, _, k, p, c, x, y in rows:
            log.append(t, k, p, c, x, y)
        return log


# ====================================================================== result
@dataclass
class EnsembleResult:
    """Outcome of :meth:`CircleEnsemble.run`.

    Attributes
    ----------
    t, n, mean_radius, ng, area : ndarray, shape (k,)
        Time series recorded after every step (and at the start): time, number of clusters,
        mean radius, gas density n_g, total precipitate area.
    snapshots : dict float -> ndarray
        Radii (shape (N_t,)) at each requested snapshot time.
    snapshot_ids : dict float -> ndarray
        The matching cluster ids.
    snapshot_centers : dict float -> ndarray
        Centres (N_t, 2) when the ensemble has centres.
    events : EnsembleEvents
        Every vanishing and merger (time, ids).
    initial : dict
        Record of the initial distribution (moments, histogram of R / <R>).
    settings : dict
        The integrator settings used.
    stats : dict
        Steps, rejected steps, wall time, worst conservation error, largest removed area.
    status : str
        ``"finished"`` (t_end reached), ``"n_stop"``, ``"empty"`` (no cluster left),
        ``"max_steps"`` or ``"failed"``.
    message : str
    """

    t: np.ndarray
    n: np.ndarray
    mean_radius: np.ndarray
    ng: np.ndarray
    area: np.ndarray
    snapshots: dict
    snapshot_ids: dict
    snapshot_centers: dict
    events: EnsembleEvents
    initial: dict
    settings: dict
    stats: dict
    status: str
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status in ("finished", "n_stop", "empty")

    def time_of_count(self, n_target: int) -> float:
        """Time at which the number of clusters first dropped to ``<= n_target`` (NaN if never).

        From the event log (each vanishing or pairwise merger during the run lowers N by one),
        so it is the located event time, not the end of the step that contained it.
        """
        n0 = int(self.n[0])
        if n_target >= n0:
            return float(self.t[0])
        ev = self.events
        mt = ev.merge_t[~ev.merge_initial]
        times = np.sort(np.concatenate([ev.vanish_t, mt]))
        times = times[times >= self.t[0]]
        k = n0 - n_target - 1
        return float(times[k]) if k < times.size else math.nan


def _initial_record(R):
    R = np.asarray(R, float)
    if R.size == 0:
        return {"n": 0}
    m = float(R.mean())
    hist, edges = np.histogram(R / m, bins=40, range=(0.0, 4.0))
    return {
        "n": int(R.size),
        "mean_radius": m,
        "std_radius": float(R.std()),
        "min_radius": float(R.min()),
        "max_radius": float(R.max()),
        "mean_R2": float(np.mean(R * R)),
        "skew_radius": float(np.mean(((R - m) / R.std()) ** 3)) if R.std() > 0 else 0.0,
        "hist_scaled_R": hist.tolist(),
        "hist_edges": edges.tolist(),
    }


# ====================================================================== the model
def _as_radii(radii):
    r = np.asarray(radii)
    if r.dtype == object or not (
        np.issubdtype(r.dtype, np.floating) or np.issubdtype(r.dtype, np.integer)
    ):
        raise TypeError(f"radii must be a real numeric array, got dtype {r.dtype}")
    if r.ndim != 1:
        raise ValueError(f"radii must have shape (N,), got {r.shape}")
    r = np.asarray(r, dtype=np.float64)
    if not np.all(np.isfinite(r)):
        raise ValueError("radii contain NaN or infinite values; allowed range: 0 < R < inf")
    if np.any(r <= 0):
        raise ValueError(f"radii must be > 0; got min(radii) = {float(r.min())!r}")
    return r


class CircleEnsemble:
    r"""An ensemble of circular clusters coupled through one gas density (reduced mode).

    Parameters
    ----------
    radii : array_like, shape (N,)
        Initial radii, all finite and > 0.
    params : Params
        Model parameters (``mu``, ``ng_eq``, ``eps``, ``L`` are used).
    closure : {"area", "reservoir"}
        ``"area"``: :math:`\sum \pi R_i^2` fixed, :math:`g = N/\sum R_j`;
        ``"reservoir"``: :math:`A/L^2 + n_g = \varepsilon`.
    centers : array_like, shape (N, 2), optional
        Centres in the box ``[0, L)^2``; needed for ``coalescence``.
    coalescence : bool
        Merge touching circles (needs ``centers``).
    contact_distance : float
        Extra gap counted as contact, ``>= 0``.
    initial_overlap : {"merge", "raise"}
        What to do with circles that already touch at the start (coalescence only): merge them
        before the run (logged as ``initial_merge``) or raise ValueError.
    settings : EnsembleSettings, optional
        Integrator settings; keyword overrides (e.g. ``eta=0.02``) may be passed instead.
    ids : array_like of int, shape (N,), optional
        Cluster ids (default ``0..N-1``).
    t0 : float
        Initial time.

    Notes
    -----
    The model protocol of :mod:`sharpfront.trackers` is implemented: ``t``, ``ng``,
    ``params``, :meth:`observables`, :meth:`snapshot_arrays`, :meth:`from_snapshot_arrays`,
    ``event_log``.
    """

    def __init__(
        self,
        radii,
        params: Params,
        closure: str = "area",
        centers=None,
        coalescence: bool = False,
        contact_distance: float = 0.0,
        initial_overlap: str = "merge",
        settings: EnsembleSettings | None = None,
        ids=None,
        t0: float = 0.0,
        **setting_overrides,
    ):
        if not isinstance(params, Params):
            raise TypeError(f"params must be a sharpfront.Params, got {type(params).__name__}")
        if closure not in _CLOSURES:
            raise ValueError(f"closure = {closure!r}; allowed values: 'area' or 'reservoir'")
        if settings is None:
            settings = EnsembleSettings(**setting_overrides)
        elif setting_overrides:
            from dataclasses import replace

            settings = replace(settings, **setting_overrides)
        if not isinstance(settings, EnsembleSettings):
            raise TypeError("settings must be an EnsembleSettings")
        if initial_overlap not in ("merge", "raise"):
            raise ValueError(
                f"initial_overlap = {initial_overlap!r}; allowed values: 'merge' or 'raise'"
            )
        cd = contact_distance
        if isinstance(cd, bool) or not isinstance(cd, (int, float, np.integer, np.floating)):
            raise TypeError("contact_distance must be a real number (>= 0)")
        if not (math.isfinite(cd) and cd >= 0):
            raise ValueError(f"contact_distance = {cd!r}; allowed range: contact_distance >= 0")
        t0 = float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 = {t0!r}; allowed range: finite")
        R = _as_radii(radii)
        n = R.size
        self.params = params
        self.closure = closure
        self.settings = settings
        self.coalescence = bool(coalescence)
        self.contact_distance = float(cd)
        self.L = float(params.L)
        self._code = 0 if closure == "area" else 1
        self._ga = params.mu * params.supersaturation
        self._gb = params.mu * math.pi / params.box_area
        # state buffers (compacted in place; views [: self._n] are the live clusters)
        self._S = R * R
        if ids is None:
            self._ids = np.arange(n, dtype=np.int64)
        else:
            ids = np.asarray(ids)
            if ids.shape != (n,) or not np.issubdtype(ids.dtype, np.integer):
                raise ValueError(f"ids must be an integer array of shape ({n},)")
            self._ids = np.ascontiguousarray(ids, dtype=np.int64)
            if np.unique(self._ids).size != n:
                raise ValueError("ids must be unique")
        self._next_id = int(self._ids.max()) + 1 if n else 0
        self._xy = None
        if centers is not None:
            c = np.asarray(centers)
            if c.dtype == object or not np.issubdtype(c.dtype, np.number):
                raise TypeError(f"centers must be a real numeric array, got dtype {c.dtype}")
            if c.shape != (n, 2):
                raise ValueError(f"centers must have shape ({n}, 2), got {c.shape}")
            c = np.ascontiguousarray(c, dtype=np.float64)
            if not np.all(np.isfinite(c)):
                raise ValueError("centers contain NaN or infinite values")
            if np.any(c < 0) or np.any(c >= self.L):
                raise ValueError(f"centers must lie in the box: 0 <= x, y < L = {self.L!r}")
            self._xy = c.copy()
        if self.coalescence and self._xy is None:
            raise ValueError("coalescence=True needs centers (shape (N, 2))")
        # Without coalescence radii never cross: keep S sorted ascending, so the clusters
        # about to vanish are always a prefix (branch-free RK4 loops, compaction by slicing).
        self._sorted = not self.coalescence
        if self._sorted and n > 1:
            order = np.argsort(self._S, kind="stable")
            self._S = np.ascontiguousarray(self._S[order])
            self._ids = np.ascontiguousarray(self._ids[order])
            if self._xy is not None:
                self._xy = np.ascontiguousarray(self._xy[order])
        self._n = n
        self.t = t0
        self._gdot = 0.0
        # batch predictor/corrector of g(tau) on the doomed paths: quadratic coefficient, and
        # g at the start of the previous batch step with its length (0: no usable history)
        self._gdd = 0.0
        self._gprev = 0.0
        self._hprev = 0.0
        self._merged = False
        self._steps = 0
        self._rejected = 0
        self._events = EnsembleEvents()
        self._log_cache: EventLog | None = None
        self._initial = _initial_record(R)
        self._initial_merges = 0
        if self.coalescence and n:
            self._check_box_fits()
            k = self._coalesce(initial=True, raise_on_overlap=initial_overlap == "raise")
            self._initial_merges = k
        A = float(math.fsum(self._S[: self._n].tolist())) if self._n else 0.0
        self._A0 = A
        if closure == "reservoir" and math.pi * A / params.box_area >= params.eps:
            raise ValueError(
                f"initial precipitate area fraction pi sum R^2 / L^2 = "
                f"{math.pi * A / params.box_area!r} must be < eps = {params.eps!r} "
                "(reservoir closure: n_g = eps - A/L^2 >= 0)"
            )
        if math.pi * A > params.box_area:
            raise ValueError(
                f"total cluster area pi sum R^2 = {math.pi * A!r} exceeds the box area "
                f"L^2 = {params.box_area!r}"
            )
        self._max_cons_err = 0.0
        self._max_removed = 0.0
        self._cache = None

    # ------------------------------------------------------------------ protocol
    @property
    def n(self) -> int:
        """Number of live clusters."""
        return self._n

    @property
    def radii(self) -> np.ndarray:
        """Radii of the live clusters, shape (N,) (a new array)."""
        return np.sqrt(self._S[: self._n])

    @property
    def ids(self) -> np.ndarray:
        return self._ids[: self._n].copy()

    @property
    def centers(self) -> np.ndarray | None:
        return None if self._xy is None else self._xy[: self._n].copy()

    @property
    def events(self) -> EnsembleEvents:
        return self._events

    @property
    def event_log(self) -> EventLog:
        """The events as an :class:`~sharpfront.events.EventLog` (built on demand)."""
        if self._log_cache is None or len(self._log_cache) != len(self._events):
            self._log_cache = self._events.to_event_log()
        return self._log_cache

    def _state_sums(self) -> tuple[float, float]:
        """Cached (compensated sum S, sum R) of the live clusters."""
        if self._cache is None:
            from ._ensemble_kernels import _sums

            S = self._S[: self._n]
            self._cache = tuple(float(x) for x in _sums(S)) if S.size else (0.0, 0.0)
        return self._cache

    def _g(self) -> float:
        ss, sr = self._state_sums()
        if self._code == 0:
            return self._n / sr if sr > 0 else 0.0
        return self._ga - self._gb * ss

    @property
    def ng(self) -> float:
        """Gas density :math:`n_g = n_g^{eq} + g/\\mu` (reservoir: ``eps - A/L^2``)."""
        if self._code == 1:
            return self.params.eps - math.pi * self.total_s() / self.params.box_area
        return self.params.ng_eq + self._g() / self.params.mu

    def total_s(self) -> float:
        """Compensated :math:`\\sum S_i` (area / pi)."""
        return self._state_sums()[0]

    def observables(self) -> dict:
        """``t, ng, clusters, holes, area, perimeter, mean_radius`` (tracker protocol)."""
        ss, sr = self._state_sums()
        return {
            "t": self.t,
            "ng": self.ng,
            "clusters": self._n,
            "holes": 0,
            "area": math.pi * ss,
            "perimeter": 2.0 * math.pi * sr,
            "mean_radius": sr / self._n if self._n else 0.0,
        }

    def snapshot_arrays(self) -> dict:
        """Restartable state (numpy arrays only): S, ids, centres, t, controller state."""
        out = {
            "S": self._S[: self._n].copy(),
            "ids": self._ids[: self._n].copy(),
            "t": np.array(self.t),
            "gdot": np.array(self._gdot),
            "gq": np.array([self._gdd, self._gprev, self._hprev]),
            "A0": np.array(self._A0),
            "next_id": np.array(self._next_id, np.int64),
            "steps": np.array([self._steps, self._rejected], np.int64),
        }
        if self._xy is not None:
            out["centers"] = self._xy[: self._n].copy()
        return out

    @classmethod
    def from_snapshot_arrays(cls, arrays, params, **options) -> CircleEnsemble:
        """Rebuild an ensemble from :meth:`snapshot_arrays` (same options as the constructor)."""
        S = np.asarray(arrays["S"], float)
        options = dict(options)
        options.pop("initial_overlap", None)
        obj = cls(
            np.sqrt(S),
            params,
            centers=arrays.get("centers"),
            ids=arrays["ids"],
            t0=float(arrays["t"]),
            initial_overlap="merge",
            **options,
        )
        if obj._sorted and S.size > 1:
            order = np.argsort(S, kind="stable")
            S = S[order]
        obj._S[: S.size] = S  # bit-exact (sqrt then square is not)
        obj._cache = None
        obj._A0 = float(arrays["A0"])
        obj._gdot = float(arrays["gdot"])
        if "gq" in arrays:
            obj._gdd, obj._gprev, obj._hprev = (float(x) for x in np.asarray(arrays["gq"]))
        obj._next_id = int(arrays["next_id"])
        obj._steps, obj._rejected = (int(x) for x in arrays["steps"])
        return obj

    # ------------------------------------------------------------------ coalescence
    def _check_box_fits(self):
        rmax = float(np.sqrt(self._S[: self._n].max())) if self._n else 0.0
        if 2 * rmax + self.contact_distance >= 0.5 * self.L:
            raise ValueError(
                f"largest circle (R = {rmax!r}) too big for the box L = {self.L!r}: coalescence "
                "needs 2 R_max + contact_distance < L/2"
            )

    def _coalesce(self, initial=False, raise_on_overlap=False) -> int:
        """Merge all touching circles (cascading). Returns the number of pairwise merges."""
        from ._ensemble_kernels import _compact_xy, _merge_pairs
        from .neighbours import contact_pairs

        total = 0
        while self._n > 1:
            n = self._n
            S = self._S[:n]
            xy = self._xy[:n]
            rmax = math.sqrt(float(S.max()))
            if 2 * rmax + self.contact_distance >= 0.5 * self.L:
                # one circle spans a quarter of the box: the cell list would be ambiguous
                break
            pairs = contact_pairs(xy, np.sqrt(S), self.L, self.contact_distance)
            if pairs.shape[0] == 0:
                break
            if raise_on_overlap:
                i, j = pairs[0]
                raise ValueError(
                    f"{pairs.shape[0]} pairs of initial circles touch or overlap (e.g. {i} and "
                    f"{j}); pass initial_overlap='merge' to merge them before the run"
                )
            k_max = pairs.shape[0]
            evp = np.empty((k_max, 2), np.int64)
            evc = np.empty(k_max, np.int64)
            evxy = np.empty((k_max, 2))
            k = _merge_pairs(S, xy, self._ids[:n], self.L, pairs, self._next_id, evp, evc, evxy)
            self._next_id += k
            self._events.add_merge(self.t, evp[:k], evc[:k], evxy[:k], initial=initial)
            keep = S > 0.0
            self._n = _compact_xy(S, self._ids[:n], xy, keep)
            total += k
        return total

    # ------------------------------------------------------------------ stepping
    def _h_max(self) -> float:
        return self.settings.eta * self._state_sums()[0] / self._n

    def _finish_step(self, t_new, g_start, g_end, h, removed_mask=None, sums=None):
        from ._ensemble_kernels import _compact, _compact_xy, _project_and_sums, _sums

        n = self._n
        S = self._S[:n]
        if removed_mask is not None:
            keep = ~removed_mask
            if self._xy is None:
                self._n = _compact(S, self._ids[:n], keep)
            else:
                self._n = _compact_xy(S, self._ids[:n], self._xy[:n], keep)
        self.t = t_new
        if h > 0:
            self._gdot = (g_end - g_start) / h
        self._gdd = 0.0
        self._hprev = 0.0
        self._steps += 1
        self._cache = None
        self._merged = False
        if self.coalescence and self._n > 1:
            self._merged = self._coalesce() > 0
            self._cache = None
        if self._code == 0 and self._n:
            S = self._S[: self._n]
            if sums is None or self._merged or removed_mask is not None:
                sums = _sums(S)
            ss, sr = _project_and_sums(S, self._A0, *sums)
            self._cache = (float(ss), float(sr))
            err = abs(ss - self._A0) / self._A0
            self._max_cons_err = max(self._max_cons_err, err)

    def _batch_step(self, t_target, n_stop):
        """One batch step (RK4 in t with in-step vanishing)."""
        from ._ensemble_kernels import (
            _correct_doomed,
            _correct_doomed_area,
            _t_step,
            _t_step_sorted,
        )

        st = self.settings
        n = self._n
        S = self._S[:n]
        acc = self._acc[:n]
        K = self._K[:n]
        tv = self._tv[:n]
        h = min(self._h_max(), t_target - self.t)
        ss0, sr0 = self._state_sums()
        nd = -1
        args = (
            self._code,
            self._ga,
            self._gb,
            self._gdot,
            st.theta,
            st.n_sub_vanish,
            tv,
            acc,
            K,
            self._gdd,
        )
        hp = self._hprev
        bulk_sums = None
        for _ in range(60):
            status = 3
            if self._sorted:
                status, nv, g0, g1, nd, g3, sv, rv, ca, cb = _t_step_sorted(S, ss0, sr0, h, *args)
                bulk_sums = (sv, rv)
            if status == 3:
                nd = -1
                bulk_sums = None
                status, nv, g0, g1, g3 = _t_step(S, ss0, sr0, h, *args)
            if status == 0:
                # corrector: g(tau) on the doomed paths from the quadratic through the previous
                # step start, this start and the stage-4 end value (linear without history)
                d2 = (g1 - g0) / h
                if hp > 0.0:
                    gdd = (d2 - (g0 - self._gprev) / hp) / (h + hp)
                else:
                    gdd = 0.0
                gdot = d2 - gdd * h
                m = nd if nd >= 0 else n
                if self._code == 0 and n <= _STAIRS_MAX_N and g0 > 0 and g1 > 0 and g3 > 0:
                    # area closure: g = N(tau)/D(tau), N drops at each vanishing (a jump of
                    # g/N), D = sum R continuous: quadratic through the stage values
                    tvs = np.sort(tv[:m][tv[:m] <= h])
                    n_half = n - np.searchsorted(tvs, 0.5 * h, side="right")
                    D0, D1, D2 = sr0, n_half / g3, (n - tvs.size) / g1
                    c1 = (4.0 * D1 - 3.0 * D0 - D2) / h
                    c2 = 2.0 * (D2 - 2.0 * D1 + D0) / (h * h)
                    if nd < 0:  # unsorted path: the staircase itself
                        nv = _correct_doomed_area(
                            tv, acc, m, h, float(n), tvs, D0, c1, c2, st.n_sub_vanish, S
                        )
                    else:
                        # the bulk's moment-matched linear count c(tau) = ca + cb tau: a
                        # staircase makes each RK4 substep that crosses a jump first order
                        nv = _correct_doomed_area(
                            tv, acc, m, h, ca, tvs[:0], D0, c1, c2, st.n_sub_vanish, S, cb
                        )
                else:
                    nv = _correct_doomed(tv, acc, m, h, g0, gdot, gdd, st.n_sub_vanish, S)
            if status == 0 and n_stop is not None and n - nv < n_stop:
                # stop exactly at the vanishing that brings N to n_stop
                m = nd if nd >= 0 else n
                tvs = np.sort(tv[:m][tv[:m] <= h])
                h_stop = float(tvs[n - n_stop - 1])
                if h_stop > 0.0:
                    h = h_stop
                    continue
            if status == 0:
                break
            self._rejected += 1
            h *= 0.5
        else:
            raise RuntimeError("batch step failed repeatedly")
        # the new values are in the work buffer: swap buffers instead of copying
        self._S, self._acc = self._acc, self._S
        t_new = self.t + h if h < t_target - self.t else t_target
        t_old = self.t
        if nd < 0:
            gone = tv <= h
            if nv:
                self._events.add_vanish(self.t + tv[gone], self._ids[:n][gone])
            self._finish_step(t_new, g0, g1, h, gone if nv else None)
            self._set_g_history(g0, gdot, gdd, h, t_old)
            return
        if nv:
            gone = tv[:nd] <= h
            ids = self._ids
            self._events.add_vanish(self.t + tv[:nd][gone], ids[:nd][gone])
            if not np.all(gone[:nv]):
                # not a clean prefix (round-off ties): move the prefix survivors right
                keep = ~gone
                self._S[nv:nd] = self._S[:nd][keep]
                ids[nv:nd] = ids[:nd][keep]
            self._S = self._S[nv:]
            self._ids = self._ids[nv:]
            self._acc = self._acc[nv:]
            self._K = self._K[nv:]
            self._tv = self._tv[nv:]
            self._n = n - nv
        sums = None
        if bulk_sums is not None and self._code == 0:
            pre = self._S[: max(nd - nv, 0)]
            sums = (bulk_sums[0] + float(pre.sum()), bulk_sums[1] + float(np.sqrt(pre).sum()))
        self._finish_step(t_new, g0, g1, h, sums=sums)
        self._set_g_history(g0, gdot, gdd, h, t_old)

    def _set_g_history(self, g0, gdot, gdd, h, t_old):
        """After a batch step: predictor for the next one (the quadratic, re-centred)."""
        if self._merged:
            return  # g jumped at the mergers: no smooth history
        h = self.t - t_old
        self._gdot = gdot + 2.0 * gdd * h
        self._gdd = gdd
        self._gprev = g0
        self._hprev = h

    def _event_step(self, t_target):
        """One event-mode step: a final approach to the next vanishing, or a plain t-step."""
        from ._ensemble_kernels import _rv_step, _t_step, _vanish_time

        st = self.settings
        n = self._n
        S = self._S[:n]
        v = int(np.argmin(S))
        Rv = math.sqrt(S[v])
        g = self._g()
        h_max = self._h_max()
        tau = _vanish_time(Rv, g, self._gdot, 8) if n > 1 or self._code == 1 else math.inf
        dt_left = t_target - self.t
        if (tau <= st.approach * h_max or g * Rv <= 0.25) and (n > 1 or self._code == 1):
            # substeps grow with the approach length (a lone cluster sets h_max itself), then
            # double until two successive resolutions agree to approach_tol (near-simultaneous
            # vanishings need more substeps: the next cluster's S is near its own singularity)
            n_sub = st.n_sub * min(64, max(1, math.ceil(tau / (st.approach * h_max))))
            scale = float(S.mean())

            def approach(m):
                X = S.copy()
                status, dt = _rv_step(
                    X,
                    v,
                    Rv,
                    0.0,
                    m,
                    self._code,
                    self._ga,
                    self._gb,
                    self._acc[:n],
                    self._K[:n],
                    self._Y[:n],
                )
                return X, status, dt

            Xc, status, dtc = approach(n_sub)
            while status == 0:
                X, status, dt = approach(2 * n_sub)
                if status != 0:
                    break
                err = max(abs(dt - dtc), 0.5 * float(np.max(np.abs(X - Xc)))) / scale
                n_sub *= 2
                if err <= st.approach_tol or n_sub >= 1024:
                    break
                Xc, dtc = X, dt
            else:
                X, dt = Xc, dtc
            if status == 0 and dt <= dt_left:
                self._remove_after_rv(X, v, dt, g)
                return
            if status == 0:
                # the target time falls inside the final approach: stop at it exactly
                self._rv_to_time(v, Rv, dt_left, g, n_sub)
                return
            tau = math.inf  # supercritical turn: fall back to time steps
        h = min(h_max, dt_left, tau / st.q_t)
        ss0, sr0 = self._state_sums()
        for _ in range(60):
            status, nv, g0, g1, _ = _t_step(
                S,
                ss0,
                sr0,
                h,
                self._code,
                self._ga,
                self._gb,
                self._gdot,
                2.0,
                st.n_sub_vanish,
                self._tv[:n],
                self._acc[:n],
                self._K[:n],
            )
            if status == 0 and nv == 0:
                break
            self._rejected += 1
            h *= 0.5
        else:
            raise RuntimeError("time step failed repeatedly")
        S[:] = self._acc[:n]
        t_new = self.t + h if h < dt_left else t_target
        self._finish_step(t_new, g0, g1, h)

    def _remove_after_rv(self, X, v, dt, g_start):
        n = self._n
        S = self._S[:n]
        S[:] = X
        mean_s = float(S.sum()) / max(n - 1, 1)
        gone = S <= self.settings.s_tol * mean_s
        gone[v] = True
        others = gone.copy()
        others[v] = False
        if np.any(others):
            self._max_removed = max(self._max_removed, float(S[others].max()) / mean_s)
        ids = self._ids[:n]
        self._events.add_vanish(
            np.full(int(gone.sum()), self.t + dt), np.concatenate([[ids[v]], ids[others]])
        )
        S[gone] = 0.0
        self._finish_step(self.t + dt, g_start, g_start, 0.0, gone)
        # g-rate estimate across an event is not meaningful; keep the previous one.

    def _rv_to_time(self, v, Rv, dt_target, g_start, n_sub):
        """Final-approach integration stopped at ``t + dt_target`` (secant on the end radius)."""
        from ._ensemble_kernels import _rv_step

        n = self._n
        S = self._S[:n]

        def run(s1):
            X = S.copy()
            status, dt = _rv_step(
                X,
                v,
                Rv,
                s1,
                n_sub,
                self._code,
                self._ga,
                self._gb,
                self._acc[:n],
                self._K[:n],
                self._Y[:n],
            )
            return X, dt, status

        lo, hi = 0.0, Rv  # dt(lo) > target, dt(hi) = 0 < target
        f_lo = None
        X = S
        s1 = math.sqrt(max(Rv * Rv - 2.0 * dt_target, 0.0))
        for _ in range(60):
            X, dt, status = run(s1)
            f = dt - dt_target
            if status != 0:
                lo = s1
            elif abs(f) <= 1e-15 * max(abs(self.t), dt_target, 1e-300):
                break
            elif f > 0:
                lo, f_lo = s1, f
            else:
                hi = s1
            # d(dt)/ds ~ s/(g s - 1) < 0: Newton with the local slope
            den = 1.0 - g_start * s1
            slope = -s1 / den if den > 0 else -s1
            s_new = s1 + f / (-slope) if slope != 0 else 0.5 * (lo + hi)
            if not (lo < s_new < hi):
                s_new = 0.5 * (lo + hi)
            if s_new == s1:
                break
            s1 = s_new
        _ = f_lo
        S[:] = X
        self._finish_step(self.t + dt_target, g_start, g_start, 0.0)

    # ------------------------------------------------------------------ run
    def run(self, t_end=None, n_stop=None, snapshot_times=None, trackers=(), max_steps=None):
        """Integrate until ``t_end`` or until ``N <= n_stop`` (whichever first).

        Parameters
        ----------
        t_end : float, optional
            End time (``> t``).
        n_stop : int, optional
            Stop at the vanishing/merger that brings the number of clusters to ``<= n_stop``.
        snapshot_times : sequence of float or Interrupts, optional
            Times at which the radii are stored (e.g. ``np.geomspace(...)`` or
            :class:`~sharpfront.trackers.Geometric`); the integrator lands on each exactly.
        trackers : sequence of Tracker
            Called at their interrupt times (the integrator lands on each exactly).
        max_steps : int, optional
            Safety limit on the number of steps.

        Returns
        -------
        EnsembleResult
        """
        from .trackers import Interrupts, TimeList, Tracker

        if t_end is None and n_stop is None:
            raise ValueError("give t_end and/or n_stop")
        if t_end is not None:
            t_end = float(t_end)
            if not (math.isfinite(t_end) and t_end > self.t):
                raise ValueError(f"t_end = {t_end!r}; allowed range: finite t_end > t = {self.t}")
        else:
            t_end = math.inf
        if n_stop is not None:
            if isinstance(n_stop, bool) or not isinstance(n_stop, (int, np.integer)):
                raise TypeError("n_stop must be an int >= 0")
            if n_stop < 0:
                raise ValueError(f"n_stop = {n_stop!r}; allowed range: n_stop >= 0")
            n_stop = int(n_stop)
        trackers = list(trackers)
        for tr in trackers:
            if not isinstance(tr, Tracker):
                raise TypeError(f"trackers must be Tracker instances, got {type(tr).__name__}")
        snaps = None
        if snapshot_times is not None:
            snaps = (
                snapshot_times
                if isinstance(snapshot_times, Interrupts)
                else TimeList(snapshot_times)
            )
        n0 = self._n
        cap = max(n0, 1)
        self._acc = np.empty(cap)
        self._K = np.empty(cap)
        self._tv = np.empty(cap)
        self._Y = np.empty(min(cap, max(self.settings.n_event, 1)))
        wall0 = _time.perf_counter()
        series = {k: [] for k in ("t", "n", "mean_radius", "ng", "area")}

        def record():
            o = self.observables()
            series["t"].append(self.t)
            series["n"].append(self._n)
            series["mean_radius"].append(o["mean_radius"])
            series["ng"].append(o["ng"])
            series["area"].append(o["area"])

        snapshots, snap_ids, snap_xy = {}, {}, {}

        def take_snapshot(t):
            snapshots[t] = np.sqrt(self._S[: self._n])
            snap_ids[t] = self._ids[: self._n].copy()
            if self._xy is not None:
                snap_xy[t] = self._xy[: self._n].copy()

        t_next = [tr.initialize(self) for tr in trackers]
        s_next = snaps.first(self.t) if snaps is not None else math.inf
        overridden = [type(tr).on_event is not Tracker.on_event for tr in trackers]
        record()
        status, message = "finished", ""
        steps0 = self._steps
        tol = 1e-12

        def due(tn):
            return tn <= self.t + tol * max(1.0, abs(self.t))

        import numba

        threads_before = numba.get_num_threads()  # thread-local in numba
        numba.set_num_threads(min(self.settings.threads, numba.config.NUMBA_NUM_THREADS))
        try:
            while True:
                while s_next < math.inf and due(s_next):
                    take_snapshot(s_next)
                    s_next = snaps.next(s_next)
                for k, tr in enumerate(trackers):
                    while t_next[k] < math.inf and due(t_next[k]):
                        tr.handle(self, self.t)
                        t_next[k] = tr.interrupts.next(t_next[k])
                if self._n == 0:
                    status, message = "empty", "no cluster left"
                    break
                if n_stop is not None and self._n <= n_stop:
                    status, message = "n_stop", f"N = {self._n} <= n_stop = {n_stop}"
                    break
                if due(t_end) or self.t >= t_end:
                    status, message = "finished", f"reached t_end = {t_end}"
                    break
                if max_steps is not None and self._steps - steps0 >= max_steps:
                    status, message = "max_steps", f"max_steps = {max_steps} reached"
                    break
                t_target = min([t_end, s_next, *t_next])
                if self._n == 1 and self._code == 0:
                    # a lone cluster in the area closure is stationary (g R = 1)
                    self.t = t_target if t_target < math.inf else self.t
                    if t_target == math.inf:
                        status, message = "finished", "one stationary cluster left"
                        break
                    record()
                    continue
                if t_target == math.inf and n_stop is None:
                    break
                n_before = len(self._events)
                if self._n > self.settings.n_event:
                    self._batch_step(t_target, n_stop)
                else:
                    self._event_step(t_target)
                record()
                if len(self._events) != n_before and any(overridden):
                    first = len(self.event_log) - (len(self._events) - n_before)
                    for tr, ov in zip(trackers, overridden):
                        if ov:
                            tr.on_event(self, first)
        except (RuntimeError, FloatingPointError) as exc:
            status, message = "failed", str(exc)
        finally:
            numba.set_num_threads(threads_before)
            for tr in trackers:
                tr.finalize(self)
        wall = _time.perf_counter() - wall0
        self._events.compact()
        # release the work buffers
        self._acc = self._K = self._tv = self._Y = None
        stats = {
            "steps": self._steps - steps0,
            "rejected": self._rejected,
            "wall_s": wall,
            "conservation_error": self._conservation_error(),
            "max_area_conservation_error": self._max_cons_err,
            "max_removed_S_over_mean": self._max_removed,
            "initial_merges": self._initial_merges,
        }
        return EnsembleResult(
            t=np.asarray(series["t"]),
            n=np.asarray(series["n"], np.int64),
            mean_radius=np.asarray(series["mean_radius"]),
            ng=np.asarray(series["ng"]),
            area=np.asarray(series["area"]),
            snapshots=snapshots,
            snapshot_ids=snap_ids,
            snapshot_centers=snap_xy,
            events=self._events,
            initial=dict(self._initial),
            settings=asdict(self.settings),
            stats=stats,
            status=status,
            message=message,
        )

    def _conservation_error(self) -> float:
        """Relative error of the conserved quantity now (area: sum S; reservoir: A/L^2 + n_g)."""
        if self._code == 0:
            return abs(self.total_s() - self._A0) / self._A0 if self._A0 else 0.0
        ng = self.params.ng_eq + self._g() / self.params.mu
        a = math.pi * self.total_s() / self.params.box_area
        return abs(a + ng - self.params.eps) / self.params.eps


_ = field  # dataclasses.field kept for subclasses
