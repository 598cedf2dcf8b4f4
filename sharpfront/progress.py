"""A small, dependency-free progress bar with rate and ETA.

Used by :func:`sharpfront.sweep.sweep` (over tasks) and by long runs (over simulated time).
It writes one line, redrawn in place with ``\\r``, at most every ``min_interval`` seconds, and
is disabled automatically when the stream is not a terminal (log files, CI), unless forced
with ``enabled=True``.

Examples
--------
>>> import io
>>> buf = io.StringIO()
>>> with Progress(4, desc="tasks", unit="task", stream=buf, enabled=True, min_interval=0) as bar:
...     for _ in range(4):
...         bar.update(ok=1)
>>> "4/4" in buf.getvalue()
True
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """Format a duration as ``"M:SS"`` or ``"H:MM:SS"`` (``"?"`` if unknown or infinite).

    Parameters
    ----------
    seconds : float
        Non-negative duration; ``nan``/``inf``/negative give ``"?"``.
    """
    if seconds is None or not math.isfinite(seconds) or seconds < 0:
        return "?"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:d}:{s:02d}"


def _format_number(x: float) -> str:
    if float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.4g}"


def _format_rate(rate: float, unit: str) -> str:
    if not math.isfinite(rate) or rate <= 0:
        return f"? {unit}/s"
    if rate >= 1.0:
        return f"{rate:.3g} {unit}/s"
    return f"{1.0 / rate:.3g} s/{unit}"


class Progress:
    r"""A text progress bar: ``desc  42%|#####     | 21/50 [0:13<0:18, 1.6 task/s, ok=20]``.

    Parameters
    ----------
    total : float or None
        Value at completion (a task count, or an end time). ``None`` for an unknown total:
        then only the count and the rate are shown.
    desc : str
        Label printed before the bar.
    unit : str
        Unit of the counted quantity, used in the rate (``"task/s"``).
    stream : file-like, optional
        Where to write; default ``sys.stderr`` (looked up when the bar is created).
    enabled : bool or None
        ``None`` (default): enabled only when ``stream.isatty()`` is true. ``True`` forces it
        on (e.g. for a log file), ``False`` off; a disabled bar still counts.
    min_interval : float
        Minimum seconds between redraws (the final state is always drawn on close), ``>= 0``.
    width : int
        Number of characters of the bar itself, ``>= 1``.
    clock : callable, optional
        Returns the current time in seconds (default :func:`time.monotonic`); injectable for
        tests.
    initial : float
        Starting value (a resumed run's time, tasks already done); it does not count towards
        the rate.

    Notes
    -----
    The rate is the mean since the start, :math:`r = (n - n_0) / (t - t_0)`, and the estimated
    time left is :math:`(N - n) / r`. Keyword arguments of :meth:`update` and :meth:`set` are shown
    after the rate as ``key=value`` (the last value given for each key is kept).
    """

    def __init__(
        self,
        total: float | None,
        desc: str = "",
        unit: str = "it",
        stream: TextIO | None = None,
        enabled: bool | None = None,
        *,
        min_interval: float = 0.1,
        width: int = 24,
        clock: Callable[[], float] | None = None,
        initial: float = 0.0,
    ):
        if total is not None:
            if isinstance(total, bool) or not isinstance(total, (int, float)):
                raise TypeError(f"total must be a number >= 0 or None, got {type(total).__name__}")
            if not (math.isfinite(total) and total >= 0):
                raise ValueError(f"total = {total!r}; allowed range: finite total >= 0, or None")
        if not isinstance(desc, str):
            raise TypeError(f"desc must be a str, got {type(desc).__name__}")
        if not isinstance(unit, str) or not unit:
            raise ValueError(f"unit must be a non-empty str, got {unit!r}")
        if enabled is not None and not isinstance(enabled, bool):
            raise TypeError(f"enabled must be True, False or None, got {enabled!r}")
        if not (isinstance(min_interval, (int, float)) and min_interval >= 0):
            raise ValueError(f"min_interval = {min_interval!r}; allowed range: min_interval >= 0")
        if isinstance(width, bool) or not isinstance(width, int) or width < 1:
            raise ValueError(f"width = {width!r}; allowed range: integer width >= 1")
        self.total = None if total is None else float(total)
        self.desc = desc
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            try:
                enabled = bool(isatty()) if callable(isatty) else False
            except (ValueError, OSError):  # closed stream
                enabled = False
        self.enabled = enabled
        self.min_interval = float(min_interval)
        self.width = width
        self._clock = time.monotonic if clock is None else clock
        if (
            isinstance(initial, bool)
            or not isinstance(initial, (int, float))
            or not math.isfinite(initial)
        ):
            raise TypeError(f"initial must be a finite number, got {initial!r}")
        self.initial = float(initial)
        self.n = self.initial
        self.postfix: dict[str, object] = {}
        self.start_time = self._clock()
        self._last_draw = -math.inf
        self._last_len = 0
        self.closed = False

    # ------------------------------------------------------------------ counting
    def update(self, n: float = 1, **postfix) -> None:
        """Advance the count by ``n`` (may be 0 to refresh the postfix only)."""
        if isinstance(n, bool) or not isinstance(n, (int, float)) or not math.isfinite(n):
            raise TypeError(f"n must be a finite number, got {n!r}")
        self.set(self.n + n, **postfix)

    def set(self, value: float, **postfix) -> None:
        """Set the count to ``value`` (e.g. the current simulated time)."""
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise TypeError(f"value must be a finite number, got {value!r}")
        if self.closed:
            raise ValueError("the progress bar is closed")
        self.n = float(value)
        self.postfix.update(postfix)
        now = self._clock()
        done = self.total is not None and self.n >= self.total
        if self.enabled and (done or now - self._last_draw >= self.min_interval):
            self._draw(now)

    def close(self) -> None:
        """Draw the final state and end the line (idempotent)."""
        if self.closed:
            return
        if self.enabled:
            self._draw(self._clock())
            self.stream.write("\n")
            self.stream.flush()
        self.closed = True

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ figures
    @property
    def elapsed(self) -> float:
        """Seconds since the bar was created."""
        return self._clock() - self.start_time

    @property
    def rate(self) -> float:
        """Mean rate ``(n - initial) / elapsed`` in units per second (``nan`` before any time
        passed)."""
        dt = self.elapsed
        return (self.n - self.initial) / dt if dt > 0 else math.nan

    @property
    def eta(self) -> float:
        """Estimated seconds left, ``(total - n) / rate`` (``nan`` when unknown)."""
        return self._eta(self.rate)

    def _eta(self, rate: float) -> float:
        if self.total is None:
            return math.nan
        left = max(self.total - self.n, 0.0)
        if left == 0.0:
            return 0.0
        return left / rate if math.isfinite(rate) and rate > 0 else math.nan

    def format(self) -> str:
        """The current line (without ``\\r``), as it would be drawn."""
        elapsed = self.elapsed
        rate = (self.n - self.initial) / elapsed if elapsed > 0 else math.nan
        head = f"{self.desc}: " if self.desc else ""
        if self.total is not None:
            frac = min(self.n / self.total, 1.0) if self.total > 0 else 1.0
            filled = int(frac * self.width)
            bar = "#" * filled + " " * (self.width - filled)
            counts = f"{_format_number(self.n)}/{_format_number(self.total)}"
            times = f"{format_duration(elapsed)}<{format_duration(self._eta(rate))}"
            line = f"{head}{100 * frac:3.0f}%|{bar}| {counts} [{times}, {_format_rate(rate, self.unit)}"
        else:
            line = (
                f"{head}{_format_number(self.n)} {self.unit} "
                f"[{format_duration(elapsed)}, {_format_rate(rate, self.unit)}"
            )
        for k, v in self.postfix.items():
            v = _format_number(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
            line += f", {k}={v}"
        return line + "]"

    def _draw(self, now: float) -> None:
        line = self.format()
        pad = " " * max(self._last_len - len(line), 0)
        self.stream.write("\r" + line + pad)
        self.stream.flush()
        self._last_len = len(line)
        self._last_draw = now
