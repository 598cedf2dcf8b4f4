r"""Parameter sweeps: many independent runs on any ``concurrent.futures`` executor or on Dask.

A *sweep* is a list of parameter (or scene) variations times a number of seeds. Each
``(variation, seed)`` pair is one *task*: a call

.. code-block:: python

    figures = func(params, seed, out_dir, **kwargs)

of an importable, top-level function (pickled by reference), which writes whatever it likes into
its own run folder ``out_dir`` and returns a dict of figures (JSON scalars or small lists).
Tasks run on an executor: by default a local process pool with one worker per core; any
:class:`concurrent.futures.Executor`; or a Dask ``distributed.Client`` (or its
``get_executor()``), so the same sweep runs unchanged on a cluster's scheduler. Dask is an
optional dependency (``pip install sharpfront[distributed]``), imported only when used.

The sweep folder::

    out_dir/
        manifest.json      # the sweep definition and its task list (resume checks it)
        results.json       # one row per finished task (rewritten atomically)
        results.csv        # the same table as CSV
        tasks/<key>/       # each task's run folder (what func wrote) + record.json

A task that raises is recorded with status ``"failed"`` and its error; a task that kills its
worker process is isolated and recorded as ``"crashed"``; neither loses the other tasks.
Running the same sweep again into the same folder skips tasks already done (status ``"ok"``).

Seeds are derived per task from ``base_seed`` with :class:`numpy.random.SeedSequence`, so a
sweep gives the same numbers whatever the executor, the number of workers or the order in
which tasks finish (see :func:`task_seed`).

Examples
--------
>>> from sharpfront import Params
>>> from sharpfront.sweep import sweep, relax_single_cluster
>>> res = sweep(relax_single_cluster, grid={"L": [100.0, 200.0]},   # doctest: +SKIP
...             params=Params(0.2, 0.3125, 0.3, 100.0), seeds=3, out_dir="runs/relax")
>>> res.column("R_final")                                           # doctest: +SKIP
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import csv
import dataclasses
import datetime as _dt
import hashlib
import importlib
import inspect
import io
import json
import math
import os
import re
import socket
import sys
import time
import traceback
import types
import warnings
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .params import Params

__all__ = [
    "SWEEP_FORMAT",
    "SerialExecutor",
    "SweepResult",
    "expand_grid",
    "load_sweep",
    "read_sweep_file",
    "relax_single_cluster",
    "run_scene_task",
    "sweep",
    "task_key",
    "task_seed",
]

#: Version of the sweep-folder layout (stored in the manifest).
SWEEP_FORMAT = 1

_PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(Params))
_STATUSES = ("ok", "failed", "crashed")
_META_COLUMNS = ("index", "key", "seed_index", "seed")
_RUN_COLUMNS = (
    "status", "wall_time", "cpu_time", "error", "attempts", "host", "pid", "started", "finished",
)  # fmt: skip


# ============================================================================ JSON helpers
def _jsonable(obj, name: str = "value", nonfinite: bool = False):
    """Return ``obj`` as plain JSON data (numpy scalars/arrays, tuples, Params, Paths converted).

    Parameters
    ----------
    nonfinite : bool
        Keep NaN and infinities (task figures: a failed fit is an honest NaN; they are written
        as the ``NaN``/``Infinity`` tokens that Python's json reads). Otherwise they raise.

    Raises
    ------
    TypeError
        Naming ``name`` (a dotted path) when something cannot be represented.
    ValueError
        For NaN or infinite floats when ``nonfinite`` is false (definitions must hash stably).
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if not math.isfinite(x) and not nonfinite:
            raise ValueError(f"{name} = {x!r} is not finite; sweep values must be finite numbers")
        return x
    if isinstance(obj, Params):
        return {k: getattr(obj, k) for k in _PARAM_FIELDS}
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.ndarray):
        return [_jsonable(v, f"{name}[{i}]", nonfinite) for i, v in enumerate(obj.tolist())]
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise TypeError(f"{name} has a non-string key {k!r}; keys must be str")
            out[k] = _jsonable(v, f"{name}.{k}", nonfinite)
        return out
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, f"{name}[{i}]", nonfinite) for i, v in enumerate(obj)]
    raise TypeError(
        f"{name} has type {type(obj).__name__}, which a sweep cannot store; allowed: "
        "None, bool, int, float, str, lists/dicts of these, numpy scalars/arrays, Params"
    )


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and :func:`os.replace` (atomic)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


# ============================================================================ grid, keys, seeds
def expand_grid(grid=None) -> list[dict[str, Any]]:
    """Expand a grid (or list) of variations into a list of points.

    Parameters
    ----------
    grid : dict, sequence of dict, or None
        ``{"name": [v1, v2, ...], ...}``: the Cartesian product, in the dict's key order with the
        last key varying fastest; a sequence of dicts: those points, in order; ``None``: one
        empty point (the base parameters only).

    Returns
    -------
    points : list of dict
        JSON-normalised variations (numpy scalars become Python numbers).

    Raises
    ------
    TypeError
        If ``grid`` or a value list has the wrong type.
    ValueError
        If a value list is empty, points repeat, or a value is not finite.
    """
    import itertools

    if grid is None:
        return [{}]
    if isinstance(grid, Mapping):
        names = list(grid)
        values = []
        for k in names:
            if not isinstance(k, str) or not k:
                raise TypeError(f"grid keys must be non-empty str, got {k!r}")
            v = grid[k]
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(
                v, (Sequence, np.ndarray, range)
            ):
                raise TypeError(
                    f"grid[{k!r}] must be a list of values (got {type(v).__name__}); "
                    f"write [{v!r}] for a single value"
                )
            v = _jsonable(list(v), f"grid[{k!r}]")
            if len(v) == 0:
                raise ValueError(f"grid[{k!r}] is empty; give at least one value")
            values.append(v)
        points = [dict(zip(names, combo)) for combo in itertools.product(*values)]
    elif isinstance(grid, Sequence) and not isinstance(grid, (str, bytes)):
        points = []
        for i, p in enumerate(grid):
            if not isinstance(p, Mapping):
                raise TypeError(
                    f"grid[{i}] must be a dict of name -> value, got {type(p).__name__}"
                )
            points.append(_jsonable(dict(p), f"grid[{i}]"))
        if not points:
            raise ValueError("grid is an empty list; give at least one point (or None)")
    else:
        raise TypeError(
            f"grid must be a dict of name -> list, a list of dicts, or None; got {type(grid).__name__}"
        )
    seen = set()
    for p in points:
        c = _canonical(p)
        if c in seen:
            raise ValueError(f"grid point {p} appears twice; each variation must be unique")
        seen.add(c)
    return points


def _slug(point: Mapping, seed_index: int, max_len: int = 48) -> str:
    parts = []
    for k, v in point.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        elif not isinstance(v, (int, str, bool)) or v is None:
            v = _canonical(v)
        parts.append(f"{k}={v}")
    s = re.sub(r"[^A-Za-z0-9.=+-]+", "_", ",".join(parts)).strip("_")
    s = s[:max_len].rstrip("_")
    return f"{s}_s{seed_index}" if s else f"s{seed_index}"


def task_key(point: Mapping, seed_index: int) -> str:
    """Stable, file-system-safe key of a task: ``"L=100_eps=0.3_s0-1a2b3c4d5e"``.

    A readable slug of the variation (truncated) and a 10-hex-digit SHA-256 of the canonical
    JSON of ``(point, seed_index)``, so keys never collide and do not depend on task order.
    """
    point = _jsonable(dict(point), "point")
    digest = hashlib.sha256(
        _canonical({"point": point, "seed_index": int(seed_index)}).encode()
    ).hexdigest()
    return f"{_slug(point, seed_index)}-{digest[:10]}"


def _check_base_seed(base_seed) -> int:
    if isinstance(base_seed, bool) or not isinstance(base_seed, (int, np.integer)):
        raise TypeError(f"base_seed must be an int >= 0, got {type(base_seed).__name__}")
    if base_seed < 0:
        raise ValueError(f"base_seed = {base_seed!r}; allowed range: integer base_seed >= 0")
    return int(base_seed)


def task_seed(base_seed: int, point: Mapping, seed_index: int, common: bool = False) -> int:
    r"""Integer seed of one task, derived with :class:`numpy.random.SeedSequence`.

    Parameters
    ----------
    base_seed : int
        Entropy of the whole sweep, ``>= 0``.
    point : dict
        The task's variation.
    seed_index : int
        Which of the variation's seeds, ``>= 0``.
    common : bool
        If true, the seed depends on ``seed_index`` only (common random numbers: every variation
        sees the same seeds); it is then the first 63 bits of
        ``SeedSequence(base_seed).spawn(n)[seed_index]``. Otherwise the variation's SHA-256 enters
        the spawn key, so different variations get independent streams.

    Returns
    -------
    seed : int
        In ``[0, 2**63)``; use it as ``np.random.default_rng(seed)``.

    Notes
    -----
    ``SeedSequence(base_seed, spawn_key=(w_0, ..., w_3, seed_index))`` with
    :math:`w_i` the first four 32-bit words of the SHA-256 of the point's canonical JSON
    (``spawn_key=(seed_index,)`` when ``common``). It depends only on these values, never on
    the executor, the number of workers or the order of execution.
    """
    base_seed = _check_base_seed(base_seed)
    if isinstance(seed_index, bool) or not isinstance(seed_index, (int, np.integer)):
        raise TypeError(f"seed_index must be an int >= 0, got {type(seed_index).__name__}")
    if seed_index < 0:
        raise ValueError(f"seed_index = {seed_index!r}; allowed range: seed_index >= 0")
    if common:
        spawn_key = (int(seed_index),)
    else:
        digest = hashlib.sha256(_canonical(_jsonable(dict(point), "point")).encode()).digest()
        words = np.frombuffer(digest[:16], dtype="<u4").tolist()
        spawn_key = (*words, int(seed_index))
    ss = np.random.SeedSequence(base_seed, spawn_key=spawn_key)
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


# ============================================================================ task construction
def _func_ref(func) -> str:
    """``"module:qualname"`` of a callable (checked importable unless it lives in __main__)."""
    if isinstance(func, str):
        mod, _, name = func.partition(":")
        if not mod or not name:
            raise ValueError(
                f"func = {func!r}; a string func must look like 'package.module:function'"
            )
        return func
    if not callable(func):
        raise TypeError(f"func must be a callable or a 'module:function' string, got {func!r}")
    mod = getattr(func, "__module__", None)
    qual = getattr(func, "__qualname__", None)
    if not mod or not qual or "<" in qual:
        raise TypeError(
            f"func {func!r} is not a top-level function (lambda, closure or local function); "
            "worker processes import it by reference, so define it at module level"
        )
    return f"{mod}:{qual}"


def _resolve(ref: str):
    mod, _, qual = ref.partition(":")
    obj = importlib.import_module(mod)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj


def _set_dotted(d: dict, key: str, value) -> None:
    parts = key.split(".")
    cur = d
    for i, p in enumerate(parts[:-1]):
        nxt = cur.get(p)
        if nxt is None:
            nxt = cur[p] = {}
        elif not isinstance(nxt, dict):
            raise ValueError(
                f"grid key {key!r}: {'.'.join(parts[: i + 1])!r} is not a table in the base dict"
            )
        cur = nxt
    cur[parts[-1]] = value


def _task_argument(base, point: Mapping, kwargs: Mapping) -> tuple[Any, dict]:
    """First argument and keyword arguments of ``func`` for one point.

    With a :class:`Params` base, point entries named like Params fields replace those fields and
    every other entry becomes a keyword argument (overriding ``kwargs``); with a dict (or no)
    base, the point's entries are set into a deep copy of it (dotted keys set nested tables).
    """
    if isinstance(base, Params):
        changes = {k: v for k, v in point.items() if k in _PARAM_FIELDS}
        extra = {k: v for k, v in point.items() if k not in _PARAM_FIELDS}
        try:
            params = base.replace(**changes) if changes else base
        except (ValueError, TypeError) as exc:
            raise ValueError(f"grid point {dict(point)} gives invalid parameters: {exc}") from exc
        return params, {**kwargs, **extra}
    arg = copy.deepcopy(base) if base is not None else {}
    for k, v in point.items():
        _set_dotted(arg, k, copy.deepcopy(v))
    return arg, dict(kwargs)


@dataclass(frozen=True)
class _Task:
    index: int
    key: str
    point: dict
    seed_index: int
    seed: int


def _plan(points, seeds, base_seed, common_seeds) -> list[_Task]:
    if isinstance(seeds, bool):
        raise TypeError("seeds must be an int >= 1 or a list of int seeds, got a bool")
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise ValueError(f"seeds = {seeds!r}; allowed range: seeds >= 1 (or a list of seeds)")
        explicit = None
        n_seeds = int(seeds)
    elif isinstance(seeds, (Sequence, np.ndarray)) and not isinstance(seeds, (str, bytes)):
        explicit = []
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
                raise ValueError(f"seeds must be non-negative ints, got {s!r}")
            explicit.append(int(s))
        if not explicit:
            raise ValueError("seeds is an empty list; give at least one seed")
        if len(set(explicit)) != len(explicit):
            raise ValueError(f"seeds {explicit} repeat; each seed must be unique")
        n_seeds = len(explicit)
    else:
        raise TypeError(f"seeds must be an int >= 1 or a list of ints, got {type(seeds).__name__}")
    tasks = []
    for point in points:
        for j in range(n_seeds):
            seed = (
                explicit[j]
                if explicit is not None
                else task_seed(base_seed, point, j, common_seeds)
            )
            tasks.append(_Task(len(tasks), task_key(point, j), point, j, seed))
    return tasks


# ============================================================================ worker side
def _execute(func, arg, seed: int, out_dir: str, kwargs: dict) -> dict:
    """Run one task in a worker; never raises for errors inside ``func``."""
    if isinstance(func, str):
        func = _resolve(func)
    rec: dict[str, Any] = {
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": _now(),
        "figures": {},
        "error": None,
        "traceback": None,
    }
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        path = Path(out_dir)
        path.mkdir(parents=True, exist_ok=True)
        figures = func(arg, seed, path, **kwargs)
        if figures is None:
            figures = {}
        if not isinstance(figures, Mapping):
            raise TypeError(
                f"task function returned {type(figures).__name__}; it must return a dict of "
                "figures (or None)"
            )
        rec["figures"] = _jsonable(dict(figures), "figures", nonfinite=True)
        rec["status"] = "ok"
    except Exception as exc:  # recorded, never propagated: one task must not lose the others
        rec["status"] = "failed"
        rec["error"] = f"{type(exc).__name__}: {exc}"
        rec["traceback"] = traceback.format_exc()
        rec["figures"] = {}
    rec["wall_time"] = time.perf_counter() - t0
    rec["cpu_time"] = time.process_time() - c0  # this process's CPU (all its threads)
    rec["finished"] = _now()
    return rec


class SerialExecutor(cf.Executor):
    """An executor that runs each task immediately in the calling process (for debugging).

    ``sweep(..., executor="serial")`` uses it; tracebacks and breakpoints work as in plain code.
    """

    def __init__(self):
        self._shutdown = False

    def submit(self, fn, /, *args, **kwargs):
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        fut: cf.Future = cf.Future()
        fut.set_running_or_notify_cancel()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            fut.set_exception(exc)
        return fut

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._shutdown = True


# ============================================================================ executors
def _check_workers(workers) -> int | None:
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers = {workers!r}; allowed range: integer workers >= 1 (or None)")
    return int(workers)


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _process_pool(workers: int) -> cf.ProcessPoolExecutor:
    # The interpreter's default start method (fork on Linux before Python 3.14, forkserver
    # after, spawn on macOS/Windows), so task functions behave as with any process pool.
    return cf.ProcessPoolExecutor(max_workers=workers)


def _is_dask_client(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "get_executor")


def _check_executor(executor) -> None:
    if executor is None or isinstance(executor, (str, cf.Executor)) or _is_dask_client(executor):
        if isinstance(executor, str) and not executor:
            raise ValueError("executor = ''; give 'processes', 'serial' or a scheduler address")
        return
    raise TypeError(
        "executor must be None, 'processes', 'serial', a Dask scheduler address, a "
        f"concurrent.futures.Executor or a distributed.Client; got {type(executor).__name__}"
    )


class _Engine:
    """Holds the executor of a sweep: creates, replaces after a crash, and closes what it owns."""

    def __init__(self, executor, workers):
        self.client = None  # a Dask client we created (closed at the end)
        self.owned = False
        self.kind = "custom"
        self.window: int | None = None  # max tasks in flight (None: no limit)
        if executor is None or executor == "processes":
            self.workers = workers or _default_workers()
            self.ex = _process_pool(self.workers)
            self.owned, self.kind, self.window = True, "processes", self.workers
        elif executor == "serial":
            self.ex, self.owned, self.kind, self.workers = SerialExecutor(), True, "serial", 1
            self.window = 1  # one at a time, so the progress bar and Ctrl-C act per task
        elif isinstance(executor, str):
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - dask is in the test extra
                raise ImportError(
                    "a scheduler address needs Dask: pip install 'sharpfront[distributed]'"
                ) from exc
            self.client = Client(executor)
            self.ex, self.owned, self.kind = self.client.get_executor(pure=False), True, "dask"
            self.workers = None
        elif _is_dask_client(executor):
            self.ex, self.kind, self.workers = executor.get_executor(pure=False), "dask", None
        elif isinstance(executor, cf.Executor):
            self.ex = executor
            if type(executor).__module__.startswith("distributed"):
                self.kind = "dask"
            if isinstance(executor, cf.ProcessPoolExecutor):
                self.kind = "processes"
                self.window = getattr(executor, "_max_workers", None)
            self.workers = getattr(executor, "_max_workers", None)
        else:
            raise TypeError(
                "executor must be None, 'processes', 'serial', a Dask scheduler address, a "
                f"concurrent.futures.Executor or a distributed.Client; got {type(executor).__name__}"
            )

    def replace_broken(self) -> None:
        """Swap a broken process pool for a fresh one owned by the sweep."""
        old = self.ex
        try:
            old.shutdown(wait=False, cancel_futures=True)
        except Exception:  # noqa: BLE001 - a broken pool may fail to shut down; it is discarded
            pass
        if not self.owned:
            warnings.warn(
                "the executor given to sweep() broke (a worker process died); continuing on a "
                "new process pool owned by the sweep",
                RuntimeWarning,
                stacklevel=3,
            )
        self.workers = self.workers or _default_workers()
        self.window = self.workers
        self.ex = _process_pool(self.workers)
        self.owned = True

    def close(self, cancel: bool = False) -> None:
        """Shut down what the sweep owns (``cancel``: do not wait for running tasks)."""
        if self.owned:
            if cancel:
                try:
                    self.ex.shutdown(wait=False, cancel_futures=True)
                except TypeError:  # executors without cancel_futures (Dask's)
                    self.ex.shutdown(wait=False)
            else:
                self.ex.shutdown(wait=True)
        if self.client is not None:
            self.client.close()


# ============================================================================ the sweep folder
def _row(task: _Task, rec: Mapping) -> dict:
    row = {
        "index": task.index,
        "key": task.key,
        "seed_index": task.seed_index,
        "seed": task.seed,
    }
    reserved = set(_META_COLUMNS) | set(_RUN_COLUMNS)
    for k, v in task.point.items():
        row[k if k not in reserved else f"param.{k}"] = v
    for k in _RUN_COLUMNS:
        row[k] = rec.get(k)
    for k, v in rec.get("figures", {}).items():
        row[k if k not in row else f"result.{k}"] = v
    return row


def _csv_text(rows: Sequence[Mapping]) -> str:
    cols: list[str] = []
    seen = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        out = []
        for c in cols:
            v = r.get(c)
            if v is None:
                out.append("")
            elif isinstance(v, (list, dict)):
                out.append(json.dumps(v))
            elif isinstance(v, float):
                out.append(repr(v))
            else:
                out.append(str(v))
        w.writerow(out)
    return buf.getvalue()


def _definition(func_ref, base, points, seeds, base_seed, common_seeds, kwargs) -> dict:
    if isinstance(base, Params):
        base_j = {"type": "Params", "value": _jsonable(base)}
    elif base is None:
        base_j = None
    else:
        base_j = {"type": "dict", "value": _jsonable(base, "params")}
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seeds_j = {"count": int(seeds)}
    else:
        seeds_j = {"values": [int(s) for s in seeds]}
    return {
        "func": func_ref,
        "params": base_j,
        "points": points,
        "seeds": seeds_j,
        "base_seed": base_seed,
        "common_seeds": bool(common_seeds),
        "kwargs": _jsonable(dict(kwargs), "kwargs"),
    }


def _read_json(path: Path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


@dataclass
class SweepResult:
    """Outcome of :func:`sweep` (or :func:`load_sweep`).

    Attributes
    ----------
    out_dir : Path
        The sweep folder.
    table : list of dict
        One row per finished task, in task order: ``index, key, seed_index, seed``, the
        variation's entries, ``status`` (``"ok"``, ``"failed"`` or ``"crashed"``), ``wall_time``
        (s, inside the worker), ``cpu_time`` (CPU seconds of the worker process during the
        task), ``error``, ``attempts``, ``host``, ``pid``, ``started``,
        ``finished`` and the task's figures. A figure or variation named like one of these
        columns is stored as ``result.<name>`` / ``param.<name>``.
    manifest : dict
        The sweep definition and task list (``manifest.json``).
    n_run : int
        Tasks executed by this call (0 for :func:`load_sweep`).
    n_skipped : int
        Tasks found already done and skipped (resume).
    wall_time : float
        Seconds this call took.
    """

    out_dir: Path
    table: list[dict]
    manifest: dict
    n_run: int = 0
    n_skipped: int = 0
    wall_time: float = 0.0
    _extra: dict = field(default_factory=dict, repr=False)

    @property
    def n_tasks(self) -> int:
        """Number of tasks in the sweep."""
        return len(self.manifest["tasks"])

    @property
    def n_ok(self) -> int:
        """Finished tasks with status ``"ok"``."""
        return sum(r["status"] == "ok" for r in self.table)

    @property
    def n_failed(self) -> int:
        """Finished tasks with status ``"failed"`` or ``"crashed"``."""
        return sum(r["status"] != "ok" for r in self.table)

    @property
    def complete(self) -> bool:
        """Whether every task finished with status ``"ok"``."""
        return self.n_ok == self.n_tasks

    @property
    def failed(self) -> list[dict]:
        """Rows of the tasks that failed or crashed."""
        return [r for r in self.table if r["status"] != "ok"]

    def where(self, status: str | None = "ok", **match) -> list[dict]:
        """Rows whose entries equal ``match`` (and status, unless ``status=None``)."""
        return [
            r
            for r in self.table
            if (status is None or r["status"] == status)
            and all(r.get(k) == v for k, v in match.items())
        ]

    def column(self, name: str, status: str | None = "ok", **match) -> np.ndarray:
        """Values of one column over the rows selected as in :meth:`where`, as an array."""
        rows = self.where(status, **match)
        if rows and not any(name in r for r in rows):
            raise KeyError(f"no column {name!r}; columns: {sorted({k for r in rows for k in r})}")
        return np.array([r.get(name) for r in rows])

    def to_csv(self, path=None) -> Path:
        """Write the table as CSV (default ``out_dir/results.csv``); return the path."""
        path = Path(path) if path is not None else self.out_dir / "results.csv"
        _atomic_write(path, _csv_text(self.table))
        return path

    def to_json(self, path=None) -> Path:
        """Write the table as JSON (default ``out_dir/results.json``); return the path."""
        path = Path(path) if path is not None else self.out_dir / "results.json"
        _atomic_write(path, json.dumps(self.table, indent=1))
        return path


def _load_records(out: Path, tasks: Sequence[_Task]) -> dict[str, dict]:
    recs = {}
    for t in tasks:
        p = out / "tasks" / t.key / "record.json"
        if p.exists():
            try:
                rec = _read_json(p)
            except (OSError, json.JSONDecodeError):
                continue  # unreadable: run the task again
            if rec.get("key") == t.key and rec.get("status") in _STATUSES:
                recs[t.key] = rec
    return recs


def _tasks_from_manifest(manifest: dict) -> list[_Task]:
    return [
        _Task(t["index"], t["key"], t["point"], t["seed_index"], t["seed"])
        for t in manifest["tasks"]
    ]


def load_sweep(out_dir) -> SweepResult:
    """Read a sweep folder written by :func:`sweep` (finished or not) into a :class:`SweepResult`.

    The table is rebuilt from the per-task ``record.json`` files, which are written as each task
    finishes, so it is complete even if the sweep was interrupted.
    """
    out = Path(out_dir)
    mpath = out / "manifest.json"
    if not mpath.exists():
        raise FileNotFoundError(f"{mpath} not found: out_dir = {str(out)!r} is not a sweep folder")
    manifest = _read_json(mpath)
    tasks = _tasks_from_manifest(manifest)
    recs = _load_records(out, tasks)
    table = [_row(t, recs[t.key]) for t in tasks if t.key in recs]
    return SweepResult(out, table, manifest)


# ============================================================================ the sweep
def sweep(
    func: Callable | str,
    grid=None,
    *,
    params=None,
    seeds=1,
    base_seed: int = 0,
    common_seeds: bool = False,
    kwargs: Mapping | None = None,
    out_dir,
    executor=None,
    workers: int | None = None,
    resume: bool = True,
    retry_failed: bool = True,
    progress: bool | None = None,
    progress_stream=None,
) -> SweepResult:
    r"""Run ``func`` for every variation in ``grid`` times every seed, on an executor.

    Parameters
    ----------
    func : callable or str
        Top-level, importable task function (or ``"package.module:function"``) called as
        ``func(arg, seed, out_dir, **kw) -> dict`` of figures. ``arg`` is a :class:`Params`
        when ``params`` is one, otherwise a dict; ``out_dir`` is the task's run folder
        (:class:`pathlib.Path`, created before the call).
    grid : dict of name -> list, list of dict, or None
        The variations (see :func:`expand_grid`). With a :class:`Params` base, names of Params
        fields (``n_star, C, eps, L``) change the parameters and any other name is passed to
        ``func`` as a keyword argument; with a dict base, each name sets that entry of a copy of
        the dict (dotted names set nested tables, e.g. ``"params.L"`` of a scene).
    params : Params, dict or None
        The base that each variation modifies.
    seeds : int or sequence of int
        Number of seeds per variation (derived with :func:`task_seed`), or the explicit seeds.
    base_seed : int
        Entropy of the derived seeds, ``>= 0``.
    common_seeds : bool
        Give every variation the same seeds (common random numbers), see :func:`task_seed`.
    kwargs : dict, optional
        Fixed keyword arguments of ``func`` (JSON-representable: they go into the manifest).
    out_dir : str or Path
        The sweep folder (created). Must be on a file system the workers share when they run on
        other machines.
    executor : None, "processes", "serial", str, Executor or distributed.Client
        ``None``/``"processes"``: a local process pool of ``workers`` processes (default: one per
        core available); ``"serial"``: in this process; another string: the address of a Dask
        scheduler (``"tcp://host:8786"``); or any :class:`concurrent.futures.Executor`, or a Dask
        ``Client`` (its ``get_executor(pure=False)`` is used). A given executor is not shut down.
    workers : int, optional
        Size of the local process pool, ``>= 1`` (only with ``executor=None``/``"processes"``).
    resume : bool
        If ``out_dir`` already holds this sweep, skip the tasks already done; if false, an
        existing sweep folder raises instead.
    retry_failed : bool
        On resume, run failed/crashed tasks again (default) rather than keeping their records.
    progress : bool or None
        Progress bar over tasks on ``progress_stream``; ``None`` shows it only when the stream
        is a terminal.
    progress_stream : file-like, optional
        Where the progress bar is drawn (default ``sys.stderr``).

    Returns
    -------
    SweepResult
        ``.table`` (list of dict, one row per finished task), ``.to_csv()``, ``.column(name)``.

    Raises
    ------
    ValueError
        Bad arguments, a grid point giving invalid :class:`Params`, or an ``out_dir`` that holds
        a different sweep (the message names the fields that differ).
    TypeError
        Arguments of the wrong type, or a ``func`` that is not importable by reference.

    Notes
    -----
    Each task's seed is :math:`s = \mathrm{SeedSequence}(b, (h(p), j))` (see :func:`task_seed`),
    independent of the executor. Errors inside ``func`` are caught in the worker and recorded
    (status ``"failed"``, the error and traceback in ``tasks/<key>/record.json``). When a worker
    process dies (status ``"crashed"``), the process pool is replaced and each task that was in
    flight is re-run alone, so only the task that killed its worker is marked; with Dask, the
    scheduler's own retry policy decides (``KilledWorker``). A record is written for each task as
    it finishes and the tables are rewritten atomically (temporary file + :func:`os.replace`)
    at most once a second and at the end.
    """
    from .progress import Progress

    t_start = time.perf_counter()
    func_ref = _func_ref(func)
    func_obj = _resolve(func_ref) if isinstance(func, str) else func
    if not callable(func_obj):
        raise TypeError(f"func {func_ref!r} is not callable")
    if params is not None and not isinstance(params, (Params, Mapping)):
        raise TypeError(f"params must be a Params, a dict or None, got {type(params).__name__}")
    if isinstance(params, Mapping):
        params = copy.deepcopy(dict(params))
    kwargs = dict(kwargs or {})
    for k in kwargs:
        if not isinstance(k, str) or not k.isidentifier():
            raise ValueError(f"kwargs key {k!r} is not a valid keyword argument name")
    workers = _check_workers(workers)
    _check_executor(executor)
    if workers is not None and executor not in (None, "processes"):
        raise ValueError(
            "workers= sizes the local process pool; it cannot be combined with executor="
        )
    base_seed = _check_base_seed(base_seed)
    points = expand_grid(grid)
    tasks = _plan(points, seeds, base_seed, common_seeds)
    args = [_task_argument(params, t.point, kwargs) for t in tasks]  # validates every point

    definition = _definition(func_ref, params, points, seeds, base_seed, common_seeds, kwargs)
    out = Path(out_dir).resolve()  # absolute: workers may run in another directory
    out.mkdir(parents=True, exist_ok=True)
    mpath = out / "manifest.json"
    if mpath.exists():
        old = _read_json(mpath)
        if not resume:
            raise ValueError(
                f"out_dir = {str(out)!r} already holds a sweep; pass resume=True to continue it "
                "or choose another out_dir"
            )
        old_def = old.get("definition", {})
        diff = sorted(
            k
            for k in set(old_def) | set(definition)
            if _canonical(old_def.get(k)) != _canonical(definition.get(k))
        )
        if diff:
            raise ValueError(
                f"out_dir = {str(out)!r} holds a different sweep (differs in: {', '.join(diff)}); "
                "use another out_dir to run this one"
            )
        old_tasks = [(t.get("key"), t.get("seed")) for t in old.get("tasks", [])]
        if old_tasks != [(t.key, t.seed) for t in tasks]:
            raise ValueError(
                f"out_dir = {str(out)!r} holds the same sweep definition but different task keys "
                f"or seeds (written by sharpfront {old.get('sharpfront_version')}, format "
                f"{old.get('format')}); use another out_dir"
            )
        manifest = old
    else:
        from . import __version__

        manifest = {
            "format": SWEEP_FORMAT,
            "sharpfront_version": __version__,
            "created": _now(),
            "definition": definition,
            "tasks": [
                {
                    "index": t.index,
                    "key": t.key,
                    "point": t.point,
                    "seed_index": t.seed_index,
                    "seed": t.seed,
                }
                for t in tasks
            ],
        }
        _atomic_write(mpath, json.dumps(manifest, indent=1, allow_nan=False))
    (out / "tasks").mkdir(exist_ok=True)

    records = _load_records(out, tasks)
    keep = {k: r for k, r in records.items() if r["status"] == "ok" or not retry_failed}
    todo = [t for t in tasks if t.key not in keep]
    n_skipped = len(tasks) - len(todo)

    def table_rows():
        return [_row(t, keep[t.key]) for t in tasks if t.key in keep]

    last_flush = -math.inf

    def flush(force=False):
        nonlocal last_flush
        now = time.monotonic()
        if force or now - last_flush >= 1.0:
            rows = table_rows()
            _atomic_write(out / "results.json", json.dumps(rows, indent=1))
            _atomic_write(out / "results.csv", _csv_text(rows))
            last_flush = now

    # attempts count across resumes: a retried task starts from its earlier record's count
    attempts: dict[str, int] = {k: int(r.get("attempts") or 0) for k, r in records.items()}
    n_ok = sum(r["status"] == "ok" for r in keep.values())
    n_bad = len(keep) - n_ok
    bar = Progress(len(tasks), desc="sweep", unit="task", stream=progress_stream, enabled=progress,
                   initial=n_skipped)  # fmt: skip
    bar.update(0, ok=n_ok, failed=n_bad)

    def record(task: _Task, rec: dict):
        nonlocal n_ok, n_bad
        rec = dict(rec)
        rec["key"] = task.key
        rec["attempts"] = attempts.get(task.key, 0)
        (out / "tasks" / task.key).mkdir(parents=True, exist_ok=True)
        _atomic_write(out / "tasks" / task.key / "record.json", json.dumps(rec, indent=1))
        keep[task.key] = rec
        if rec["status"] == "ok":
            n_ok += 1
        else:
            n_bad += 1
        bar.update(1, ok=n_ok, failed=n_bad)
        flush()

    def infrastructure_failure(exc: BaseException, status: str) -> dict:
        return {
            "status": status,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": "".join(traceback.format_exception(exc)),
            "figures": {},
            "wall_time": None,
            "cpu_time": None,
            "host": None,
            "pid": None,
            "started": None,
            "finished": _now(),
        }

    engine = _Engine(executor, workers) if todo else None
    arg_of = {t.key: a for t, a in zip(tasks, args)}
    pending = deque(todo)
    suspects: deque[_Task] = deque()
    inflight: dict[cf.Future, _Task] = {}
    isolated = False
    n_executed = 0  # tasks whose worker returned (ok or failed) in this call
    n_isolated_crashes = 0
    n_submit_broken = 0
    try:
        while pending or suspects or inflight:
            if not inflight:
                isolated = bool(suspects)
            queue = suspects if isolated else pending
            limit = 1 if isolated else engine.window
            broken = False
            while queue and (limit is None or len(inflight) < limit):
                t = queue[0]
                arg, kw = arg_of[t.key]
                try:
                    fut = engine.ex.submit(
                        _execute, func_obj, arg, t.seed, str(out / "tasks" / t.key), kw
                    )
                except cf.BrokenExecutor as exc:
                    # a worker died since the last wait; t never ran and stays queued
                    broken = True
                    n_submit_broken += 1
                    if n_submit_broken >= 3:
                        raise RuntimeError(f"the process pool keeps breaking: {exc}") from exc
                    break
                queue.popleft()
                attempts[t.key] = attempts.get(t.key, 0) + 1
                inflight[fut] = t
            else:
                n_submit_broken = 0
            done = ()
            if inflight and not broken:
                done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                t = inflight.pop(fut)
                try:
                    rec = fut.result()
                except cf.BrokenExecutor as exc:
                    broken = True
                    if isolated:
                        record(t, infrastructure_failure(exc, "crashed"))
                        n_isolated_crashes += 1
                        if n_isolated_crashes >= 3 and n_executed == 0:
                            raise RuntimeError(
                                "the process pool could not run any task (3 tasks crashed their "
                                f"worker in isolation, none succeeded); last error: {exc}"
                            ) from exc
                    else:
                        suspects.append(t)
                except Exception as exc:  # noqa: BLE001 - e.g. Dask KilledWorker, pickling
                    status = "crashed" if type(exc).__name__ == "KilledWorker" else "failed"
                    record(t, infrastructure_failure(exc, status))
                else:
                    n_executed += 1
                    record(t, rec)
            if broken:
                # every future of a broken pool fails: collect them, then start a new pool
                for fut in cf.wait(list(inflight)).done:
                    t = inflight.pop(fut)
                    try:
                        rec = fut.result()
                    except Exception:  # noqa: BLE001
                        suspects.append(t)
                    else:
                        n_executed += 1
                        record(t, rec)
                engine.replace_broken()
    except BaseException:
        # interrupted (Ctrl-C) or an unrecoverable executor: cancel what has not started
        for fut in inflight:
            fut.cancel()
        if engine is not None:
            engine.close(cancel=True)
            engine = None
        raise
    finally:
        if engine is not None:
            engine.close()
        flush(force=True)
        bar.close()

    result = SweepResult(
        out,
        table_rows(),
        manifest,
        n_run=len(todo),
        n_skipped=n_skipped,
        wall_time=time.perf_counter() - t_start,
    )
    return result


# ============================================================================ sweep files
_SWEEP_KEYS = {
    "task": "'package.module:function' or 'scene' (required)",
    "scene": "path of the scene TOML file (task = 'scene'), relative to this file",
    "out_dir": "sweep folder, relative to this file (default '<file stem>_sweep')",
    "seeds": "number of seeds per variation (int >= 1) or a list of seeds",
    "base_seed": "entropy of the derived seeds, int >= 0",
    "common_seeds": "true: every variation gets the same seeds",
    "retry_failed": "re-run failed tasks on resume (default true)",
}
_SWEEP_TABLES = {
    "sweep": "the sweep itself (see keys above)",
    "params": "base Params: n_star, C, eps, L (or force_ratio, b, C, eps, L)",
    "base": "base dict for a task taking a dict",
    "grid": "name = [values...]: the Cartesian product",
    "points": "[[points]]: an explicit list of variations (instead of [grid])",
    "kwargs": "fixed keyword arguments of the task",
}


def read_sweep_file(path) -> dict:
    """Read a sweep TOML file into keyword arguments of :func:`sweep`.

    Parameters
    ----------
    path : str or Path
        The file. Tables: ``[sweep]`` (``task``, ``out_dir``, ``seeds``, ``base_seed``,
        ``common_seeds``, ``retry_failed``, ``scene``), ``[params]`` (a :class:`Params`) or
        ``[base]`` (a dict), ``[grid]`` or ``[[points]]``, ``[kwargs]``. With ``task = "scene"``
        the base is the scene file named by ``scene`` and the task :func:`run_scene_task`.
        Nested tables of ``[grid]`` (``params.L = [...]`` in TOML) become dotted names
        (``"params.L"``).

    Returns
    -------
    dict
        ``func, grid, params, seeds, base_seed, common_seeds, retry_failed, kwargs, out_dir``;
        call ``sweep(**read_sweep_file(path))``.

    Raises
    ------
    FileNotFoundError
        If the file (or its scene file) does not exist.
    ValueError
        For TOML errors, unknown tables/keys, or missing/invalid entries (all named).
    """
    import tomllib

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file {str(path)!r} not found")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: TOML syntax error: {exc}") from exc
    where = str(path)
    unknown = sorted(set(data) - set(_SWEEP_TABLES))
    if unknown:
        allowed = "; ".join(f"[{k}] {v}" for k, v in _SWEEP_TABLES.items())
        raise ValueError(f"{where}: unknown table(s) {unknown}; allowed: {allowed}")
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        raise ValueError(f"{where}: a [sweep] table with task = '...' is required")
    unknown = sorted(set(sw) - set(_SWEEP_KEYS))
    if unknown:
        allowed = "; ".join(f"{k}: {v}" for k, v in _SWEEP_KEYS.items())
        raise ValueError(f"{where}: unknown key(s) {unknown} in [sweep]; allowed: {allowed}")
    task = sw.get("task")
    if not isinstance(task, str) or not task:
        raise ValueError(f"{where}: [sweep] task must be 'package.module:function' or 'scene'")
    here = path.parent
    if "params" in data and "base" in data:
        raise ValueError(f"{where}: give [params] or [base], not both")
    if "grid" in data and "points" in data:
        raise ValueError(f"{where}: give [grid] or [[points]], not both")
    base = None
    if task == "scene":
        if "scene" not in sw or not isinstance(sw["scene"], str):
            raise ValueError(f"{where}: task = 'scene' needs [sweep] scene = 'file.toml'")
        if "params" in data or "base" in data:
            raise ValueError(f"{where}: with task = 'scene' the base is the scene file")
        scene_path = Path(sw["scene"])
        if not scene_path.is_absolute():
            scene_path = here / scene_path
        try:
            from .scenefile import load_scene
        except ImportError:  # pragma: no cover - scene files not available
            if not scene_path.is_file():
                raise FileNotFoundError(f"scene file {str(scene_path)!r} not found") from None
            base = tomllib.loads(scene_path.read_text(encoding="utf-8"))
        else:
            base = load_scene(scene_path)
        func = "sharpfront.sweep:run_scene_task"
    else:
        if "scene" in sw:
            raise ValueError(f"{where}: [sweep] scene is only used with task = 'scene'")
        func = task
        if "params" in data:
            base = _params_from_table(data["params"], where)
        elif "base" in data:
            base = data["base"]
    grid = data.get("grid", data.get("points"))
    if isinstance(grid, dict):
        grid = _flatten(grid)  # [grid] params.L = [...] (TOML nests it) -> "params.L"
    out_dir = Path(sw.get("out_dir", f"{path.stem}_sweep"))
    if not out_dir.is_absolute():
        out_dir = here / out_dir
    kwargs = data.get("kwargs", {})
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where}: [kwargs] must be a table")
    return {
        "func": func,
        "grid": grid,
        "params": base,
        "seeds": sw.get("seeds", 1),
        "base_seed": sw.get("base_seed", 0),
        "common_seeds": bool(sw.get("common_seeds", False)),
        "retry_failed": bool(sw.get("retry_failed", True)),
        "kwargs": kwargs,
        "out_dir": out_dir,
    }


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _params_from_table(tab, where: str) -> Params:
    if not isinstance(tab, dict):
        raise ValueError(f"{where}: [params] must be a table")
    scaled = set(_PARAM_FIELDS)
    physical = {"force_ratio", "b", "C", "eps", "L"}
    keys = set(tab)
    try:
        if keys == scaled:
            return Params(**tab)
        if keys == physical:
            return Params.from_physical(**tab)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: [params]: {exc}") from exc
    raise ValueError(
        f"{where}: [params] needs exactly {sorted(scaled)} or {sorted(physical)}, got {sorted(keys)}"
    )


# ============================================================================ built-in tasks
def relax_single_cluster(
    params: Params,
    seed: int,
    out_dir,
    *,
    r0: float | None = None,
    spread: float = 0.2,
    t_end: float | None = None,
    rtol: float = 1e-10,
    save: bool = True,
) -> dict:
    r"""Task: one circular cluster alone in the box relaxing under the reservoir closure.

    Solves :math:`dR/dt = \mu(\varepsilon - \pi R^2/L^2 - n_g^{eq}) - 1/R`
    (:meth:`Params.growth_rate`) as :math:`S = R^2`,
    :math:`dS/dt = 2\mu(\Delta - \pi S/L^2)\sqrt{S} - 2`, which stays smooth when the cluster
    vanishes (event :math:`S = 0`).

    Parameters
    ----------
    params : Params
    seed : int
        Seeds the initial radius ``R0 = R_stable (1 + spread u)``, ``u ~ U(-1, 1)``.
    out_dir : Path
        Run folder: ``series.npz`` with ``t``, ``R``, ``ng`` (shape ``(K,)`` each) when ``save``.
    r0 : float, optional
        Initial radius ``> 0`` (overrides the random one; needed when no cluster can coexist).
    spread : float
        Relative spread of the random initial radius, ``0 <= spread < 1``.
    t_end : float, optional
        End time ``> 0``; default 30 linear relaxation times
        :math:`\tau = 1 / (2\pi\mu R_s/L^2 - 1/R_s^2)` of the stable radius :math:`R_s`.
    rtol : float
        Relative tolerance of the ODE solver, ``0 < rtol < 1``.
    save : bool
        Write ``series.npz``.

    Returns
    -------
    figures : dict
        ``R0, R_final, t_end, ng_final, fate`` ("stable" or "vanished"), ``t_vanish`` (or None),
        ``R_stable, R_unstable, r_min`` (None where no equilibrium exists), ``tau``,
        ``rel_err = |R_final - R_stable| / R_stable`` and ``n_rhs``.
    """
    from scipy.integrate import solve_ivp

    if not isinstance(params, Params):
        raise TypeError(f"params must be a Params, got {type(params).__name__}")
    if not (isinstance(spread, (int, float)) and 0.0 <= spread < 1.0):
        raise ValueError(f"spread = {spread!r}; allowed range: 0 <= spread < 1")
    if not (isinstance(rtol, (int, float)) and 0.0 < rtol < 1.0):
        raise ValueError(f"rtol = {rtol!r}; allowed range: 0 < rtol < 1")
    eq = params.equilibrium_radii()
    r_unstable, r_stable = (eq[0], eq[-1]) if eq else (None, None)
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0)
    if r0 is None:
        if r_stable is None:
            raise ValueError(
                f"no single-cluster equilibrium for {params}; give r0 > 0 to watch it vanish"
            )
        R0 = r_stable * (1.0 + spread * u)
    else:
        if not (isinstance(r0, (int, float)) and math.isfinite(r0) and r0 > 0):
            raise ValueError(f"r0 = {r0!r}; allowed range: r0 > 0")
        R0 = float(r0)
    mu, delta, L2 = params.mu, params.supersaturation, params.box_area
    tau = None
    if r_stable is not None:
        lam = 2.0 * math.pi * mu * r_stable / L2 - 1.0 / r_stable**2
        tau = 1.0 / lam if lam > 0 else None
    if t_end is None:
        t_end = 30.0 * (tau if tau is not None else R0 * R0)
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r}; allowed range: t_end > 0")

    def rhs(_t, y):
        s = max(y[0], 0.0)
        return [2.0 * mu * (delta - math.pi * s / L2) * math.sqrt(s) - 2.0]

    def vanish(_t, y):
        return y[0]

    vanish.terminal = True
    vanish.direction = -1
    sol = solve_ivp(
        rhs, (0.0, float(t_end)), [R0 * R0], method="LSODA", rtol=rtol, atol=1e-12 * R0 * R0,
        events=vanish, dense_output=False,
    )  # fmt: skip
    if sol.status < 0:
        raise RuntimeError(f"ODE solver failed: {sol.message}")
    S = np.maximum(sol.y[0], 0.0)
    R = np.sqrt(S)
    ng = params.eps - math.pi * S / L2
    vanished = sol.status == 1
    R_final = 0.0 if vanished else float(R[-1])
    if save:
        np.savez(Path(out_dir) / "series.npz", t=sol.t, R=R, ng=ng)
    return {
        "R0": R0,
        "R_final": R_final,
        "t_end": float(sol.t[-1]),
        "ng_final": float(ng[-1]),
        "fate": "vanished" if vanished else "stable",
        "t_vanish": float(sol.t_events[0][0]) if vanished else None,
        "R_stable": r_stable,
        "R_unstable": r_unstable,
        "r_min": params.r_min,
        "tau": tau,
        "rel_err": abs(R_final - r_stable) / r_stable if r_stable is not None else None,
        "n_rhs": int(sol.nfev),
    }


def _figures_from_run(result) -> dict:
    """Pull scalar figures out of whatever ``run_scene`` returned (defensive).

    A dict or an object with ``summary()`` gives its entries; otherwise the scalar attributes
    ``status, success, message, model, run_dir, wall_time``, the last value of every 1-D time
    series (``result.series`` or attributes ``t, ng, clusters, ...``) as ``<name>_final``, and the
    event counts ``n_events`` and ``events_<kind>``. ``status`` is renamed ``run_status`` and
    ``wall_time`` ``run_wall_time`` (the sweep's own columns).
    """
    if result is None:
        return {}
    if isinstance(result, Mapping):
        src = dict(result)
    elif callable(getattr(result, "summary", None)):
        src = dict(result.summary())
    else:
        src = {}
        for name in ("status", "success", "message", "model", "run_dir", "wall_time"):
            v = getattr(result, name, None)
            if v is not None and not callable(v):
                src[name] = v
        series = getattr(result, "series", None)
        if not isinstance(series, Mapping):
            names = ("t", "ng", "clusters", "holes", "area", "perimeter", "mean_radius")
            series = {n: getattr(result, n) for n in names if getattr(result, n, None) is not None}
        for name, v in series.items():
            arr = np.asarray(v)
            if arr.ndim == 1 and arr.size and arr.dtype.kind in "biuf":
                src[f"{name}_final"] = arr[-1].item()
        events = getattr(result, "events", None)
        if events is not None and hasattr(events, "__len__"):
            src["n_events"] = len(events)
            kinds = getattr(events, "kind", None)
            if isinstance(kinds, (list, tuple)):
                for k in sorted(set(kinds)):
                    src[f"events_{k}"] = sum(x == k for x in kinds)
    figures = {}
    for k, v in src.items():
        try:
            figures[str(k)] = _jsonable(v, str(k), nonfinite=True)
        except (TypeError, ValueError):
            figures[str(k)] = None if isinstance(v, float) else repr(v)
    for own in ("status", "wall_time"):  # do not shadow the sweep's own columns
        if own in figures:
            figures[f"run_{own}"] = figures.pop(own)
    return figures


def _drop_none(d):
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


def run_scene_task(scene: dict, seed: int, out_dir, **overrides) -> dict:
    """Task adapter: run a scene dict with :func:`sharpfront.runner.run_scene`.

    Use with ``params=<scene dict>`` and dotted grid names, e.g.
    ``sweep(run_scene_task, grid={"params.L": [200, 400]}, params=load_scene("x.toml"))``.

    Parameters
    ----------
    scene : dict
        The scene (as read from a scene TOML file), already varied by the sweep.
    seed : int
        Put into ``scene["run"]["seed"]`` (or passed as ``seed=`` if ``run_scene`` takes it).
    out_dir : Path
        The task folder; the run folder is ``out_dir / "run"`` (a failed attempt's run folder
        is renamed ``run.failed-<n>`` first, since ``run_scene`` needs a new folder).
    **overrides
        Extra dotted entries set into the scene (``**{"run.t_end": 10.0}``).

    Returns
    -------
    figures : dict
        Scalar figures of the run: the entries of a returned dict or ``summary()``, else the
        final values of its time series (``t_final``, ``ng_final``, ``clusters_final``, ...)
        and its ``status`` (as ``run_status``).
    """
    try:
        from .runner import run_scene
    except ImportError as exc:
        raise RuntimeError(
            "run_scene_task needs sharpfront.runner.run_scene, which this installation lacks"
        ) from exc
    if not isinstance(scene, Mapping):
        raise TypeError(f"scene must be a dict, got {type(scene).__name__}")
    # TOML has no null: a None comes from validation defaults, which run_scene re-fills (a
    # validated scene does not always validate again, so the Nones are dropped first)
    scene = _drop_none(copy.deepcopy(dict(scene)))
    for k, v in overrides.items():
        _set_dotted(scene, k.replace("__", "."), v)
    extra = {}
    try:
        accepts_seed = "seed" in inspect.signature(run_scene).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without signature
        accepts_seed = False
    if accepts_seed:
        extra["seed"] = int(seed)
    else:
        run = scene.setdefault("run", {})
        if not isinstance(run, dict):
            raise ValueError("scene['run'] must be a table to receive the seed")
        run["seed"] = int(seed)
    # run_scene wants a new or empty folder: keep a failed attempt's files aside
    run_dir = Path(out_dir) / "run"
    if run_dir.exists():
        n = 1
        while (Path(out_dir) / f"run.failed-{n}").exists():
            n += 1
        run_dir.rename(Path(out_dir) / f"run.failed-{n}")
    try:
        params = inspect.signature(run_scene).parameters
    except (TypeError, ValueError):  # pragma: no cover
        params = {}
    if "progress" in params:
        extra["progress"] = False
    if "command" in params:
        extra["command"] = "sharpfront sweep (run_scene_task)"
    result = run_scene(scene, out_dir=run_dir, **extra)
    return _figures_from_run(result)


# ============================================================================ callable module
class _CallableModule(types.ModuleType):
    """Lets ``sharpfront.sweep(...)`` work once this module is imported.

    ``sharpfront`` resolves its public name ``sweep`` lazily to the function, but importing the
    submodule ``sharpfront.sweep`` binds the package attribute ``sweep`` to the module itself;
    calling the module forwards to :func:`sweep`, so both spellings keep working.
    """

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
