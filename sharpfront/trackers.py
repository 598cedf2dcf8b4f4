"""Trackers: callbacks that a running model calls at interrupt times (py-pde style).

A *model* is anything that runs in time and exposes this small protocol (both
:class:`sharpfront.Simulation` and :class:`sharpfront.CircleEnsemble` do):

* ``model.t`` (float), ``model.ng`` (float), ``model.params`` (:class:`~sharpfront.Params`)
* ``model.observables() -> dict`` with at least ``t, ng, clusters, holes, area, perimeter,
  mean_radius``
* ``model.snapshot_arrays() -> dict[str, ndarray]`` (restartable state, numpy arrays only)
* ``model.event_log`` (:class:`~sharpfront.events.EventLog`)

The model's run loop asks every tracker for its next interrupt time, advances the compiled
stepper exactly to the earliest one, and calls ``handle`` on the trackers due then.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "FixedInterval",
    "Geometric",
    "Interrupts",
    "TimeList",
    "Tracker",
    "SeriesTracker",
    "CallbackTracker",
    "as_interrupts",
]


class Interrupts:
    """Base class: a monotone sequence of times."""

    def first(self, t0: float) -> float:
        """First interrupt time ``>= t0``."""
        raise NotImplementedError

    def next(self, t: float) -> float:
        """The interrupt after the one at ``t`` (``inf`` when exhausted)."""
        raise NotImplementedError


class FixedInterval(Interrupts):
    """Every ``dt`` from ``t0``: ``t0, t0 + dt, ...``."""

    def __init__(self, dt: float):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}; allowed range: finite dt > 0")
        self.dt = float(dt)
        self._t0 = 0.0

    def first(self, t0):
        self._t0 = float(t0)
        return self._t0

    def next(self, t):
        k = math.floor((t - self._t0) / self.dt + 1e-9) + 1
        return self._t0 + k * self.dt


class TimeList(Interrupts):
    """An explicit sorted list of times."""

    def __init__(self, times: Sequence[float]):
        arr = np.asarray(times, dtype=float).ravel()
        if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
            raise ValueError("times must be a non-empty, finite, strictly increasing sequence")
        self.times = arr

    def first(self, t0):
        i = np.searchsorted(self.times, t0 - 1e-12 * max(1.0, abs(t0)))
        return float(self.times[i]) if i < self.times.size else math.inf

    def next(self, t):
        i = np.searchsorted(self.times, t + 1e-12 * max(1.0, abs(t)), side="right")
        return float(self.times[i]) if i < self.times.size else math.inf


class Geometric(Interrupts):
    """Log-spaced times ``t_first * factor**k`` (plus ``t0`` itself first), for coarsening studies."""

    def __init__(self, t_first: float, factor: float):
        if not (math.isfinite(t_first) and t_first > 0):
            raise ValueError(f"t_first = {t_first!r}; allowed range: t_first > 0")
        if not (math.isfinite(factor) and factor > 1):
            raise ValueError(f"factor = {factor!r}; allowed range: factor > 1")
        self.t_first = float(t_first)
        self.factor = float(factor)

    def first(self, t0):
        return float(t0)

    def next(self, t):
        if t < self.t_first * (1 - 1e-12):
            return self.t_first
        k = math.floor(math.log(t / self.t_first) / math.log(self.factor) + 1e-9) + 1
        return self.t_first * self.factor**k


def as_interrupts(spec) -> Interrupts:
    """Accept an :class:`Interrupts`, a positive float (fixed interval) or a sequence of times."""
    if isinstance(spec, Interrupts):
        return spec
    if isinstance(spec, (int, float)):
        return FixedInterval(float(spec))
    return TimeList(spec)


class Tracker:
    """Base tracker: ``initialize`` once, ``handle`` at each interrupt, ``finalize`` at the end.

    Parameters
    ----------
    interrupts : Interrupts, float or sequence of float
        When :meth:`handle` is called (see :func:`as_interrupts`).
    """

    def __init__(self, interrupts=1.0):
        self.interrupts = as_interrupts(interrupts)

    def initialize(self, model) -> float:
        """Called before the run; returns the first interrupt time."""
        return self.interrupts.first(model.t)

    def handle(self, model, t: float) -> None:
        """Called at each interrupt time ``t`` (``model.t == t``)."""

    def on_event(self, model, first_new_event: int) -> None:
        """Called right after topology events were logged (``model.event_log`` rows from
        ``first_new_event`` on are new). Default: nothing."""

    def finalize(self, model) -> None:
        """Called once after the run, also when it stopped early."""


class SeriesTracker(Tracker):
    """Records ``model.observables()`` at every interrupt into columns (``self.data``)."""

    def __init__(self, interrupts=1.0):
        super().__init__(interrupts)
        self.data: dict[str, list] = {}

    def handle(self, model, t):
        for k, v in model.observables().items():
            self.data.setdefault(k, []).append(v)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Columns as arrays."""
        return {k: np.asarray(v) for k, v in self.data.items()}


class CallbackTracker(Tracker):
    """Calls ``func(model, t)`` at each interrupt."""

    def __init__(self, func, interrupts=1.0):
        super().__init__(interrupts)
        self.func = func

    def handle(self, model, t):
        self.func(model, t)
