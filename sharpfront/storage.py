"""Run folders: everything a run produces, written incrementally so that a crash leaves it readable.

Layout of a run folder::

    metadata.json        parameters, derived quantities, seed, version, command, machine, status
    scene.toml           the complete (validated, defaults filled in) scene of the run
    series.csv           t, ng, clusters, holes, area, perimeter, mean_radius (one row per output)
    events.csv           the event log (time, kind, parents, children, x, y, info)
    snapshots/snap_NNNNN.npz   model state at output times (numpy arrays only)
    snapshots/final.npz  the state at the end of the run (also after an early stop)
    snapshots/continuum_NNNNN.npz   continuum fields before the hand-over (``continuum``
                         generator only), with continuum.csv (t, ng, mass of that stage)
    plots/               figures (written by :func:`sharpfront.plotting.plot_run`)

Crash safety: CSV rows are appended and flushed as they are produced (a reader drops a partial
last line); snapshots and JSON are written to a temporary file and moved into place with
:func:`os.replace`, so every ``snap_*.npz`` is complete. A snapshot holds

* ``t``, ``ng``: time and gas density;
* ``front_points`` (M, 2), ``front_offsets`` (n+1,), ``front_winding`` (n, 2), ``front_ids`` (n,),
  ``front_background`` (), ``L`` (): the polygon front (flat coordinates + offsets; empty when the
  model has none);
* ``circle_centers`` (k, 2), ``circle_radii`` (k,), ``circle_sign`` (k,) (+1 cluster, -1 hole);
* ``state__<name>``: the model's own :meth:`snapshot_arrays`, enough to restart it exactly.

Everything is readable with ``numpy.load`` alone.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from .events import EventLog
from .trackers import TimeList, Tracker

__all__ = [
    "SERIES_COLUMNS",
    "RunFolder",
    "StorageTracker",
    "atomic_write_bytes",
    "atomic_write_text",
]

#: The columns every series.csv starts with (models may add more after these).
SERIES_COLUMNS = ("t", "ng", "clusters", "holes", "area", "perimeter", "mean_radius")

_STATE_PREFIX = "state__"


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and :func:`os.replace`."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def atomic_write_text(path, text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"cannot store {type(o).__name__} in JSON")


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def _read_csv_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and complete rows of a CSV that may end in a partial line (crash)."""
    if not path.exists():
        return [], []
    data = path.read_bytes()
    if not data.endswith(b"\n"):
        cut = data.rfind(b"\n")
        data = data[: cut + 1] if cut >= 0 else b""
    rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
    if not rows:
        return [], []
    header, body = rows[0], rows[1:]
    return header, [r for r in body if len(r) == len(header)]


class RunFolder:
    """A run folder on disk (see the module docstring for the layout).

    Parameters
    ----------
    path : str or Path
        The folder. :meth:`create` makes a new one; the constructor opens an existing one.
    """

    METADATA = "metadata.json"
    SCENE = "scene.toml"
    SERIES = "series.csv"
    EVENTS = "events.csv"
    SNAPSHOTS = "snapshots"
    PLOTS = "plots"

    def __init__(self, path):
        self.path = Path(path)

    @classmethod
    def create(cls, path, metadata: dict, scene: dict | None = None) -> RunFolder:
        """Make a new run folder (it must not exist, or be empty) and write metadata and scene."""
        path = Path(path)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise FileExistsError(f"run folder {str(path)!r} exists and is not empty")
        path.mkdir(parents=True, exist_ok=True)
        (path / cls.SNAPSHOTS).mkdir(exist_ok=True)
        folder = cls(path)
        folder.write_metadata(metadata)
        if scene is not None:
            from .scenefile import dumps

            atomic_write_text(path / cls.SCENE, dumps(scene))
        return folder

    # ------------------------------------------------------------------ metadata
    def write_metadata(self, metadata: dict) -> None:
        """Replace metadata.json (atomically)."""
        text = json.dumps(metadata, indent=2, default=_json_default, allow_nan=True)
        atomic_write_text(self.path / self.METADATA, text + "\n")

    def read_metadata(self) -> dict:
        """The contents of metadata.json."""
        p = self.path / self.METADATA
        if not p.exists():
            raise FileNotFoundError(f"{str(self.path)!r} is not a run folder (no {self.METADATA})")
        return json.loads(p.read_text())

    def update_metadata(self, **changes) -> dict:
        """Merge ``changes`` into metadata.json; returns the new metadata."""
        meta = self.read_metadata()
        meta.update(changes)
        self.write_metadata(meta)
        return meta

    def read_scene(self) -> dict:
        """The validated scene stored with the run."""
        from .scenefile import load_scene

        return load_scene(self.path / self.SCENE)

    # ------------------------------------------------------------------ series / events
    def read_series(self) -> dict[str, np.ndarray]:
        """Columns of series.csv as arrays (a partial last line is dropped)."""
        header, rows = _read_csv_rows(self.path / self.SERIES)
        if not header:
            return {k: np.zeros(0) for k in SERIES_COLUMNS}
        arr = np.array(rows, dtype=float).reshape(len(rows), len(header))
        out = {}
        for j, k in enumerate(header):
            col = arr[:, j]
            out[k] = col.astype(np.int64) if k in ("clusters", "holes") else col
        return out

    def read_events(self) -> EventLog:
        """The event log from events.csv (a partial last line is dropped)."""
        header, rows = _read_csv_rows(self.path / self.EVENTS)
        log = EventLog()
        for t, k, p, c, x, y, info in rows:
            log.append(
                float(t), k, [int(i) for i in p.split()], [int(i) for i in c.split()],
                float(x), float(y), info,
            )  # fmt: skip
        return log

    # ------------------------------------------------------------------ snapshots
    def snapshot_path(self, index: int) -> Path:
        return self.path / self.SNAPSHOTS / f"snap_{index:05d}.npz"

    def list_snapshots(self) -> list[tuple[int, Path]]:
        """``(index, path)`` of every complete output-time snapshot, by index."""
        folder = self.path / self.SNAPSHOTS
        if not folder.exists():
            return []
        out = []
        for p in folder.glob("snap_*.npz"):
            try:
                out.append((int(p.stem[5:]), p))
            except ValueError:
                continue
        return sorted(out)

    def continuum_snapshots(self) -> list[dict]:
        """Continuum fields stored by the ``continuum`` generator (``t``, ``ng``, ``L``,
        ``field`` (N, N)), by time; empty for other runs."""
        out = []
        for p in sorted((self.path / self.SNAPSHOTS).glob("continuum_*.npz")):
            with np.load(p, allow_pickle=False) as z:
                out.append({k: z[k] for k in z.files})
        return out

    def write_snapshot(self, path: Path, arrays: dict) -> None:
        """Write arrays as an uncompressed .npz, atomically."""
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    def load_snapshot(self, which: int | str = -1) -> dict[str, np.ndarray]:
        """Load a snapshot: position in :meth:`list_snapshots` (``-1``: the last) or ``"final"``.

        Returns a dict of arrays (scalars as 0-d arrays); no pickle is involved.
        """
        if which == "final":
            path = self.path / self.SNAPSHOTS / "final.npz"
            if not path.exists():
                raise FileNotFoundError(f"no final snapshot in {str(self.path)!r}")
        else:
            snaps = self.list_snapshots()
            if not snaps:
                raise FileNotFoundError(f"no snapshots in {str(self.path)!r}")
            path = snaps[which][1]
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def snapshot_times(self) -> np.ndarray:
        """Times of the output-time snapshots, in order."""
        out = []
        for _, p in self.list_snapshots():
            with np.load(p, allow_pickle=False) as z:
                out.append(float(z["t"]))
        return np.asarray(out)

    @staticmethod
    def state_arrays(snapshot: dict) -> dict[str, np.ndarray]:
        """The model's own restart arrays stored in a snapshot (``state__`` keys, prefix removed)."""
        n = len(_STATE_PREFIX)
        return {k[n:]: v for k, v in snapshot.items() if k.startswith(_STATE_PREFIX)}

    # ------------------------------------------------------------------ resume
    def truncate_after(self, t: float) -> None:
        """Drop series rows and events with time > ``t``, snapshots after the one at ``t``,
        temporary files and the final snapshot (before resuming from the snapshot at ``t``)."""
        for name, col in ((self.SERIES, "t"), (self.EVENTS, "time")):
            path = self.path / name
            header, rows = _read_csv_rows(path)
            if not header:
                continue
            j = header.index(col)
            keep = [r for r in rows if float(r[j]) <= t]
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(header)
            w.writerows(keep)
            atomic_write_text(path, buf.getvalue())
        for _, p in self.list_snapshots():
            with np.load(p, allow_pickle=False) as z:
                tp = float(z["t"])
            if tp > t:
                p.unlink()
        for p in (self.path / self.SNAPSHOTS).glob(".*.tmp"):
            p.unlink()
        final = self.path / self.SNAPSHOTS / "final.npz"
        if final.exists():
            final.unlink()


def snapshot_payload(model, display: dict | None = None) -> dict[str, np.ndarray]:
    """Arrays written for one snapshot: ``t``, ``ng``, display arrays and ``state__*``.

    Parameters
    ----------
    model
        Anything following the model protocol of :mod:`sharpfront.trackers`.
    display : dict, optional
        Display arrays (front / circle keys of the module docstring), from the runner's
        adapter; default: none.
    """
    out = {"t": np.float64(model.t), "ng": np.float64(model.ng)}
    if display:
        out.update(display)
    for k, v in model.snapshot_arrays().items():
        out[_STATE_PREFIX + k] = np.asarray(v)
    return out


class StorageTracker(Tracker):
    """Writes a run folder while the model runs: series rows, events and snapshots.

    Parameters
    ----------
    folder : RunFolder
        Where to write (created by :meth:`RunFolder.create`).
    times : array_like, shape (k,)
        Output times (strictly increasing); a series row at each, a snapshot at every
        ``snapshot_every``-th (counted from the first) and at the last.
    snapshot_every : int
        ``>= 1``.
    display : callable, optional
        ``display(model) -> dict`` of display arrays stored in each snapshot.
    progress : object, optional
        A :class:`sharpfront.progress.Progress`-like bar; ``set(t, clusters=...)`` is called at
        outputs (never adding interrupts: progress cannot change the run).
    resume_from : float, optional
        On resume: the time of the snapshot restarted from; outputs at ``t <= resume_from`` are
        already on disk and are not written again.

    Notes
    -----
    New events are written with each snapshot (and at the end), not in ``on_event`` or at every
    output: models may build their event log on demand (the circle ensemble rebuilds it, O(events)
    per access), and a resume cuts the log back to the snapshot's time anyway. After a crash,
    ``events.csv`` therefore reaches the last snapshot, ``series.csv`` the last output.
    Progress and storage add no interrupt times beyond ``times``, so a run gives the same numbers
    whether or not it is stored or shows progress, and a resumed run sees the same interrupts as
    the uninterrupted one.
    """

    def __init__(
        self, folder, times, snapshot_every=1, display=None, progress=None, resume_from=None
    ):
        times = np.asarray(times, dtype=float)
        super().__init__(TimeList(times))
        if isinstance(snapshot_every, bool) or not isinstance(snapshot_every, int):
            raise TypeError(f"snapshot_every must be an int >= 1, got {snapshot_every!r}")
        if snapshot_every < 1:
            raise ValueError(f"snapshot_every = {snapshot_every}; allowed range: >= 1")
        self.folder = folder if isinstance(folder, RunFolder) else RunFolder(folder)
        self.times = times
        self.snapshot_every = snapshot_every
        self.display = display
        self.progress = progress
        self.resume_from = -math.inf if resume_from is None else float(resume_from)
        self._series = None
        self._events = None
        self._columns: list[str] | None = None
        self._ev_start = 0
        self.n_written = 0

    # ------------------------------------------------------------------ protocol
    def initialize(self, model) -> float:
        p = self.folder.path
        series = p / RunFolder.SERIES
        header, _ = _read_csv_rows(series)
        self._columns = header or None
        self._series = open(series, "a", newline="")
        events = p / RunFolder.EVENTS
        new_events = not events.exists() or events.stat().st_size == 0
        self._events = open(events, "a", newline="")
        if new_events:
            csv.writer(self._events, lineterminator="\n").writerow(EventLog.CSV_HEADER)
            self._events.flush()
        self._ev_start = len(model.event_log)
        return super().initialize(model)

    def handle(self, model, t: float) -> None:
        if t <= self.resume_from:
            return
        obs = model.observables()
        if self._columns is None:
            extra = [k for k in obs if k not in SERIES_COLUMNS]
            self._columns = [*SERIES_COLUMNS, *extra]
            self._series.write(",".join(self._columns) + "\n")
        row = [_fmt(obs.get(k, math.nan)) for k in self._columns]
        self._series.write(",".join(row) + "\n")
        self._series.flush()
        i = int(np.searchsorted(self.times, t - 1e-12 * max(1.0, abs(t))))
        if i % self.snapshot_every == 0 or i == self.times.size - 1:
            self._write_events(model)
            disp = self.display(model) if self.display is not None else None
            self.folder.write_snapshot(self.folder.snapshot_path(i), snapshot_payload(model, disp))
        self.n_written += 1
        self._progress(model, obs)

    def write_final_row(self, model) -> bool:
        """Append a series row for the model's current time if it is after the last row (a run
        that stopped between output times, e.g. at ``n_stop``). Returns whether it wrote one."""
        s = self.folder.read_series()
        if s["t"].size and not float(model.t) > float(s["t"][-1]):
            return False
        obs = model.observables()
        cols = self._columns or list(SERIES_COLUMNS)
        with open(self.folder.path / RunFolder.SERIES, "a", newline="") as fh:
            if not self._columns:
                fh.write(",".join(cols) + "\n")
            fh.write(",".join(_fmt(obs.get(k, math.nan)) for k in cols) + "\n")
        return True

    def finalize(self, model) -> None:
        if self._events is not None:
            self._write_events(model)
        self.close()

    def close(self) -> None:
        """Close the files (idempotent)."""
        for fh in (self._series, self._events):
            if fh is not None and not fh.closed:
                fh.close()

    # ------------------------------------------------------------------ helpers
    def _write_events(self, model) -> None:
        log = model.event_log
        if len(log) <= self._ev_start:
            return
        w = csv.writer(self._events, lineterminator="\n")
        for row in log.rows(self._ev_start):
            w.writerow(EventLog.format_row(row))
        self._ev_start = len(log)
        self._events.flush()

    def _progress(self, model, obs) -> None:
        if self.progress is None:
            return
        try:
            self.progress.set(float(model.t), clusters=int(obs.get("clusters", 0)))
        except (TypeError, ValueError):  # a closed or odd bar must never stop a run
            pass
