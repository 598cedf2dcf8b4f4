"""The event log: every topology change (and model switch) recorded when it happens.

One row per event, kept as growing columns (no per-event Python objects beyond the row tuple):
``time``, ``kind``, ``parents`` (curve/cluster ids that existed before), ``children`` (ids created),
``x, y`` (where, box coordinates; NaN when not meaningful) and ``info`` (a short free-text detail,
e.g. the shape error at a model switch).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

__all__ = ["EVENT_KINDS", "EventLog"]

#: Allowed event kinds.
EVENT_KINDS = (
    "vanish",  # a cluster (CCW loop) vanished
    "hole_vanish",  # a hole (CW loop) vanished
    "merge",  # two clusters (or rims) joined
    "merge_hole",  # a merger that enclosed empty plate, creating a hole
    "split",  # a neck pinched off: one curve became two
    "hole_escape",  # a hole opened through its cluster's outer rim
    "wrap",  # a curve became wrapping (cluster grew into a band)
    "unwrap",  # a band broke back into closed loops
    "coalesce",  # circle-ensemble coalescence of touching circles
    "demote",  # polygon -> circle model switch
    "promote",  # circle -> polygon model switch
    "initial_merge",  # overlapping initial clusters merged before the run
    "other",
)
_KIND_SET = frozenset(EVENT_KINDS)


@dataclass
class EventLog:
    """Append-only log of events (columns as Python lists; cheap to append, easy to export)."""

    time: list[float] = field(default_factory=list)
    kind: list[str] = field(default_factory=list)
    parents: list[tuple[int, ...]] = field(default_factory=list)
    children: list[tuple[int, ...]] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    info: list[str] = field(default_factory=list)

    def append(
        self,
        time: float,
        kind: str,
        parents: Iterable[int] = (),
        children: Iterable[int] = (),
        x: float = math.nan,
        y: float = math.nan,
        info: str = "",
    ) -> None:
        """Record one event."""
        if not isinstance(kind, str) or kind not in _KIND_SET:
            raise ValueError(f"kind = {kind!r}; allowed values: {', '.join(EVENT_KINDS)}")
        self.time.append(float(time))
        self.kind.append(kind)
        self.parents.append(tuple(map(int, parents)))
        self.children.append(tuple(map(int, children)))
        self.x.append(float(x))
        self.y.append(float(y))
        self.info.append(str(info))

    def extend_columns(self, time, kind, parents, children=None, x=None, y=None, info=None):
        """Record many events at once, given as columns (one :meth:`append` per row, in order,
        with the same conversions and checks, in one call).

        Parameters
        ----------
        time : sequence of float, length k
        kind : str or sequence of str, length k
            One kind for all rows, or one per row (each one of :data:`EVENT_KINDS`).
        parents : sequence of sequences of int, length k
        children : sequence of sequences of int, length k, optional
            Default: no children.
        x, y : sequence of float, length k, optional
            Default: NaN.
        info : str or sequence of str, length k, optional
            Default: ``""``.

        Raises
        ------
        ValueError
            If a kind is not allowed or the columns differ in length (nothing is recorded).
        """
        t = [float(v) for v in time]
        k = len(t)
        kinds = [kind] * k if isinstance(kind, str) else list(kind)
        par = [tuple(map(int, p)) for p in parents]
        ch = [()] * k if children is None else [tuple(map(int, c)) for c in children]
        xs = [math.nan] * k if x is None else [float(v) for v in x]
        ys = [math.nan] * k if y is None else [float(v) for v in y]
        if info is None or isinstance(info, str):
            inf = [info or ""] * k
        else:
            inf = [str(v) for v in info]
        lens = {len(kinds), len(par), len(ch), len(xs), len(ys), len(inf)}
        if lens != {k}:
            raise ValueError(
                f"extend_columns: columns of different lengths (time has {k} rows; kind, "
                f"parents, children, x, y, info have {len(kinds)}, {len(par)}, {len(ch)}, "
                f"{len(xs)}, {len(ys)}, {len(inf)})"
            )
        for kd in kinds:
            if not isinstance(kd, str) or kd not in _KIND_SET:
                raise ValueError(f"kind = {kd!r}; allowed values: {', '.join(EVENT_KINDS)}")
        self.time.extend(t)
        self.kind.extend(kinds)
        self.parents.extend(par)
        self.children.extend(ch)
        self.x.extend(xs)
        self.y.extend(ys)
        self.info.extend(inf)

    def __len__(self) -> int:
        return len(self.time)

    def count(self, kind: str | None = None) -> int:
        """Number of events (of one kind, if given)."""
        return len(self.kind) if kind is None else sum(k == kind for k in self.kind)

    def times(self, kind: str | None = None) -> list[float]:
        """Event times (of one kind, if given)."""
        return [t for t, k in zip(self.time, self.kind) if kind is None or k == kind]

    def rows(self, start: int = 0):
        """Yield rows ``(time, kind, parents, children, x, y, info)`` from index ``start``."""
        for i in range(start, len(self.time)):
            yield (
                self.time[i],
                self.kind[i],
                self.parents[i],
                self.children[i],
                self.x[i],
                self.y[i],
                self.info[i],
            )

    def extend(self, other: EventLog) -> None:
        """Append all rows of another log."""
        for r in other.rows():
            self.append(*r)

    CSV_HEADER = ("time", "kind", "parents", "children", "x", "y", "info")

    @staticmethod
    def format_row(row) -> list[str]:
        """One row as CSV fields (ids joined by spaces; floats with full precision)."""
        t, k, p, c, x, y, info = row
        return [repr(t), k, " ".join(map(str, p)), " ".join(map(str, c)), repr(x), repr(y), info]

    def write_csv(self, path) -> None:
        """Write the whole log as CSV."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.CSV_HEADER)
            for r in self.rows():
                w.writerow(self.format_row(r))

    @classmethod
    def read_csv(cls, path) -> EventLog:
        """Read a log written by :meth:`write_csv` (or incrementally by storage)."""
        log = cls()
        with open(path, newline="") as fh:
            rd = csv.reader(fh)
            next(rd, None)
            for t, k, p, c, x, y, info in rd:
                log.append(
                    float(t),
                    k,
                    [int(i) for i in p.split()],
                    [int(i) for i in c.split()],
                    float(x),
                    float(y),
                    info,
                )
        return log
