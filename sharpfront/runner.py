"""Run a scene into a run folder, and resume a run from its last snapshot.

This is what ``sharpfront run`` and ``sharpfront resume`` do, as one Python call each::

    from sharpfront.runner import run_scene, resume
    res = run_scene("default")                 # or a path to a TOML file, or a scene dict
    res.series["clusters"], res.events, res.run_dir
    res = resume(res.run_dir)                  # after a crash: continue from the last snapshot

The data flow is scene (validated dict) -> initial state -> model (:class:`~sharpfront.CircleEnsemble`
or :class:`~sharpfront.Simulation`) -> :class:`~sharpfront.storage.StorageTracker` (series, events,
snapshots written as the run goes) -> plots.

Restart exactness: the model is rebuilt with ``from_snapshot_arrays`` from the last output-time
snapshot, the files are cut back to that time, and the run continues with the same remaining
output (interrupt) times as the uninterrupted run. Progress and storage add no interrupts of
their own, so the resumed run takes the same steps and writes the same numbers.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .scenefile import (
    CONTINUUM_ARGS,
    load_scene,
    output_times,
    params_from_scene,
    radius_sampler_from_spec,
    simulation_model,
    validate_scene,
)
from .storage import RunFolder, StorageTracker, atomic_write_text

__all__ = ["RunResult", "build_initial", "build_model", "resume", "run_scene"]

#: Statuses after which a run counts as complete (resume has nothing to do).
DONE_STATUSES = ("finished", "n_stop", "empty")
#: Statuses of a run that did not end by itself (killed, Ctrl-C, an exception): resume continues.
RESUMABLE_STATUSES = ("running", "interrupted", "error")


@dataclass
class RunResult:
    """What a run produced (everything is also on disk in ``run_dir``).

    Attributes
    ----------
    run_dir : Path
    scene : dict
        The complete validated scene.
    params : Params
    model : str
        ``"circles"`` or ``"polygons"``.
    status, message : str
        From the model (``"finished"``, ``"topology"``, ``"unstable"``, ...), or ``"interrupted"``.
    wall_time : float
        Seconds of this call.
    series : dict of ndarray
        The whole time series on disk (also the part written before a resume).
    events : EventLog
        The whole event log on disk.
    plots : list of Path
    model_result : object or None
        The model's own result object of this call (None when there was nothing to run).
    """

    run_dir: Path
    scene: dict
    params: Any
    model: str
    status: str
    message: str
    wall_time: float
    series: dict = field(repr=False)
    events: Any = field(repr=False)
    plots: list = field(default_factory=list, repr=False)
    model_result: Any = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """Whether the run reached its end (t_end, n_stop clusters, or no cluster left)."""
        return self.status in DONE_STATUSES

    @property
    def folder(self) -> RunFolder:
        return RunFolder(self.run_dir)

    def load_snapshot(self, which=-1) -> dict:
        """A stored snapshot (see :meth:`sharpfront.storage.RunFolder.load_snapshot`)."""
        return self.folder.load_snapshot(which)


# ---------------------------------------------------------------------------------------- building
def _initial_kind(scene: dict) -> str:
    gen = scene["initial"]["generator"]
    kind = scene["model"]["kind"]
    if kind != "auto":
        return kind
    if gen == "continuum":
        return "polygons"
    if gen == "radii":
        return "circles"
    if gen == "random_circles":
        return "circles"
    if gen == "file":
        with np.load(scene["initial"]["path"], allow_pickle=False) as z:
            return "circles" if "radii" in z.files and "points" not in z.files else "polygons"
    return "polygons"


def build_initial(scene: dict, params, rng: np.random.Generator):
    """The initial state of a validated scene.

    Returns
    -------
    ("polygons", FrontState) or ("circles", (centers or None, radii))
        ``centers`` has shape (k, 2), ``radii`` shape (k,).
    """
    from . import scenes

    kind = _initial_kind(scene)
    ini = scene["initial"]
    gen = ini["generator"]
    args = dict(ini["args"] or {})
    if "radius_sampler" in args:
        args["radius_sampler"] = radius_sampler_from_spec(
            args["radius_sampler"], "initial.args.radius_sampler"
        )
    if gen == "file":
        return kind, _load_initial_file(ini["path"], params, kind)
    if gen == "continuum":
        return "polygons", _continuum_front(scene, params, rng, args)
    if gen == "radii":
        if "radii" in args:
            radii = np.asarray(args["radii"], float)
        else:
            radii = np.asarray(args["radius_sampler"](rng, args["n"]), float)
        return "circles", (None, radii)
    func = getattr(scenes, gen)
    import inspect

    sig = inspect.signature(func).parameters
    if "rng" in sig:
        args["rng"] = rng
    if kind == "circles":
        if gen != "random_circles":
            raise ValueError(f"model.kind = 'circles' cannot use initial.generator = {gen!r}")
        centers, radii = _call_generator(func, gen, params.L, as_polygons=False, **args)
        return "circles", (np.asarray(centers, float), np.asarray(radii, float))
    spacing = scene["model"]["spacing"]
    if spacing is not None and "spacing" in sig and "spacing" not in args:
        if "n_markers" not in args:
            args["spacing"] = spacing
    front = _call_generator(func, gen, params.L, **args)
    return "polygons", front


def _call_generator(func, name, L, **args):
    """Call a scene generator; its ValueError/TypeError is prefixed with the scene key."""
    try:
        return func(L, **args)
    except ValueError as exc:
        raise ValueError(f"initial.args (scenes.{name}): {exc}") from exc
    except TypeError as exc:
        raise TypeError(f"initial.args (scenes.{name}): {exc}") from exc


class ContinuumStart:
    """The polygon front extracted from a continuum run, with that run's record.

    Attributes
    ----------
    front : FrontState
        The ``level`` contour of the field at ``t_start``.
    t_start : float
    t, ng, mass : ndarray
        The continuum run's n_g(t) and mean density (every step).
    ng_continuum : float
        The continuum's n_g at ``t_start`` (the sharp closure's n_g may differ: see the guide).
    fields : dict
        ``{t: ndarray (N, N)}``, the field at the requested ``field_times``.
    """

    def __init__(self, front, t_start, t, ng, mass, fields=None):
        self.front, self.t_start = front, float(t_start)
        self.t, self.ng, self.mass = np.asarray(t), np.asarray(ng), np.asarray(mass)
        self.ng_continuum = float(self.ng[-1])
        self.fields = dict(fields or {})


def _continuum_front(scene, params, rng, args):
    from .continuum import ContinuumSolver, initial_upquench
    from .contour import front_from_field

    a = {**CONTINUUM_ARGS, **args}
    N = a["N"] if a["N"] is not None else max(8, 2 * int(round(params.L / 2)))
    spacing = a["spacing"] if a["spacing"] is not None else (scene["model"]["spacing"] or 1.0)
    try:
        n0 = initial_upquench(
            params, N, rng, mean=a["mean"], amplitude=a["amplitude"], smoothing=a["smoothing"]
        )
        solver = ContinuumSolver(params, N, width_scale=a["width_scale"])
    except ValueError as exc:
        raise ValueError(f"initial.args (continuum): {exc}") from exc
    res = solver.run(n0, t_end=float(a["t_start"]), snapshot_times=list(a["field_times"]))
    if not res.success:
        raise ValueError(f"the continuum up-quench failed: {res.status}: {res.message}")
    front = front_from_field(res.final, params.L, level=a["level"], spacing=spacing)
    return ContinuumStart(front, a["t_start"], res.t, res.ng, res.mass, res.snapshots)


def _load_initial_file(path, params, kind):
    from .front import FrontState

    with np.load(path, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    if kind == "circles":
        if "radii" not in d:
            raise ValueError(f"initial.path {path!r} has no 'radii' array (circles model)")
        return (d.get("centers"), np.asarray(d["radii"], float))
    if "points" not in d or "offsets" not in d:
        raise ValueError(f"initial.path {path!r} needs 'points' and 'offsets' arrays (polygons)")
    return FrontState(
        d["points"],
        d["offsets"],
        params.L,
        d.get("winding"),
        d.get("ids"),
        int(d.get("background", 0)),
    )


def _model_options(scene: dict, kind: str) -> dict:
    m = scene["model"]
    if kind == "circles":
        opts = {"closure": m["closure"], "coalescence": m["coalescence"]}
        if m["contact_distance"] is not None:
            opts["contact_distance"] = m["contact_distance"]
        return opts
    opts = {"closure": m["closure"], "spacing": m["spacing"], "dt": m["dt"]}
    opts["topology"] = _make_topology(scene)
    opts["model"] = simulation_model(scene)  # per-cluster switching where safe (hybrid.md)
    if opts["model"] == "auto":
        from .hybrid import ModelSwitcher

        # a contour's clusters are irregular from the start and their shapes are not the
        # point: keep_shaped off (docs/hybrid.md, "Where auto is the default")
        opts["switcher"] = ModelSwitcher(keep_shaped=None)
    return opts


def _make_topology(scene: dict):
    m = scene["model"]
    if not m["topology"]:
        return None
    try:
        from .topology import Topology
    except ImportError:
        return None
    kw = {}
    if m["contact_distance"] is not None:
        kw["contact_distance"] = m["contact_distance"]
    if m["vanish_radius"] is not None:
        kw["vanish_radius"] = m["vanish_radius"]
    return Topology(**kw)


def build_model(scene: dict, params, initial):
    """The model for a validated scene and its initial state (from :func:`build_initial`)."""
    kind, state = initial
    opts = _model_options(scene, kind)
    if kind == "circles":
        from .ensemble import CircleEnsemble

        centers, radii = state
        if scene["model"]["coalescence"] and centers is None:
            raise ValueError("model.coalescence needs centres (initial.generator 'random_circles')")
        return CircleEnsemble(radii, params, centers=centers, **opts)
    from .simulation import Simulation

    if isinstance(state, ContinuumStart):
        sim = Simulation(state.front, params, **opts)
        sim.t = state.t_start  # the sharp-interface run continues the continuum's clock
        return sim
    return Simulation(state, params, **opts)


def _model_from_snapshot(scene: dict, params, kind: str, arrays: dict):
    opts = _model_options(scene, kind)
    if kind == "circles":
        from .ensemble import CircleEnsemble

        return CircleEnsemble.from_snapshot_arrays(arrays, params, **opts)
    from .simulation import Simulation

    return Simulation.from_snapshot_arrays(arrays, params, **opts)


def _display(kind: str):
    """A function model -> display arrays (the storage module's front/circle keys)."""

    def display(model):
        out = {"L": np.float64(model.params.L)}
        front = getattr(model, "front", None)
        if front is not None and hasattr(front, "to_arrays"):
            out["front_points"] = front.points
            out["front_offsets"] = front.offsets
            out["front_winding"] = front.winding
            out["front_ids"] = front.ids
            out["front_background"] = np.int64(front.background)
        circ = _circles_of(model)
        if circ is not None:
            centers, out["circle_radii"], out["circle_sign"] = circ
            if centers is not None:  # an ensemble without positions has radii only
                out["circle_centers"] = centers
        return out

    return display


def _circles_of(model):
    """(centers (k,2) or None, radii (k,), sign (k,)) of a model's circles, or None."""
    circles = getattr(model, "circles", None)
    if isinstance(circles, dict) and "radii" in circles:
        r = np.asarray(circles["radii"], float)
        c = np.asarray(circles.get("centers", np.zeros((r.size, 2))), float).reshape(-1, 2)
        s = np.asarray(circles.get("sign", np.ones(r.size)), np.int64)
        return c, r, s
    radii = getattr(model, "radii", None)
    if radii is None:
        return None
    r = np.asarray(radii, float)
    centers = getattr(model, "centers", None)
    if centers is not None:
        centers = np.asarray(centers, float).reshape(-1, 2)
    return centers, r, np.ones(r.size, np.int64)


# ---------------------------------------------------------------------------------------- metadata
def _machine() -> dict:
    import numpy

    info = {
        "node": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "numpy": numpy.__version__,
    }
    try:
        import numba

        info["numba"] = numba.__version__
    except ImportError:  # pragma: no cover
        pass
    return info


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _default_run_dir(scene: dict) -> Path:
    base = Path(scene["output"]["dir"])
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    name = "".join(c if c.isalnum() or c in "-_" else "_" for c in scene["scene"]["name"])
    path = base / f"{name}-{stamp}"
    k = 1
    while path.exists():
        k += 1
        path = base / f"{name}-{stamp}-{k}"
    return path


def _progress_bar(scene: dict, enabled, t0: float):
    if enabled is False:
        return None
    from .progress import Progress

    bar = Progress(
        float(scene["run"]["t_end"]),
        desc=scene["scene"]["name"],
        unit="t",
        enabled=None if enabled is True else enabled,
    )
    if t0 > 0:
        bar.set(t0)
    return bar


# ---------------------------------------------------------------------------------------- running
def run_scene(
    scene=None, out_dir=None, progress=True, plots=None, command=None, trackers=()
) -> RunResult:
    """Run a scene and write its run folder.

    Parameters
    ----------
    scene : dict, str or Path, optional
        A scene dict, a TOML file, or a built-in scene's name (``None``: the default scene).
    out_dir : str or Path, optional
        The run folder (must not exist or be empty); default ``<output.dir>/<name>-<timestamp>``.
    progress : bool
        Show a progress bar (simulated time, ETA, clusters) on stderr when it is a terminal.
    plots : bool, optional
        Make the figures at the end (default: the scene's ``output.plots``).
    command : str, optional
        Recorded in the metadata (default: this process's command line).
    trackers : sequence of Tracker, optional
        Extra trackers (Python only). Their interrupt times are extra stops of the integrator,
        so give the same ones again to :func:`resume` for an identical continuation.

    Returns
    -------
    RunResult
    """
    scene = validate_scene(scene) if isinstance(scene, dict) else load_scene(scene)
    ini = scene["initial"]
    if ini["generator"] == "file" and not Path(ini["path"]).is_absolute():
        ini["path"] = str(Path(ini["path"]).resolve())  # scene.toml must work from the run folder
    params = params_from_scene(scene)
    rng = np.random.default_rng(scene["run"]["seed"])
    t_build = time.perf_counter()
    if progress and scene["initial"]["generator"] == "continuum" and _isatty(sys.stderr):
        t_start = (scene["initial"]["args"] or {}).get("t_start", CONTINUUM_ARGS["t_start"])
        print(f"initial state: continuum up-quench to t = {t_start:g} ...", file=sys.stderr)
    initial = build_initial(scene, params, rng)
    t_build = time.perf_counter() - t_build
    kind = initial[0]
    model = build_model(scene, params, initial)
    run_dir = Path(out_dir) if out_dir is not None else _default_run_dir(scene)
    meta = {
        "sharpfront_version": _version(),
        "scene": scene["scene"]["name"],
        "description": scene["scene"]["description"],
        "created": _now(),
        "command": command if command is not None else " ".join(sys.argv),
        "cwd": os.getcwd(),
        "machine": _machine(),
        "seed": scene["run"]["seed"],
        "model": kind,
        # per-cluster switching (docs/hybrid.md): "auto" or "polygons" for a Simulation
        "switching": getattr(model, "model", None),
        "closure": scene["model"]["closure"],
        "topology": kind == "polygons" and _model_options(scene, kind)["topology"] is not None,
        "params": dataclasses.asdict(params),
        "derived": params.summary(),
        "t_end": scene["run"]["t_end"],
        "initial": _initial_summary(initial, params),
        "initial_wall_time": t_build,
        "status": "running",
        "message": "",
        "resumed": [],
    }
    folder = RunFolder.create(run_dir, meta, scene)
    if isinstance(initial[1], ContinuumStart):
        c = initial[1]
        rows = "\n".join(
            f"{float(t)!r},{float(g)!r},{float(m)!r}" for t, g, m in zip(c.t, c.ng, c.mass)
        )
        atomic_write_text(folder.path / "continuum.csv", "t,ng,mass\n" + rows + "\n")
        for i, (tf, field_) in enumerate(sorted(c.fields.items())):
            j = int(np.argmin(np.abs(c.t - tf)))
            folder.write_snapshot(
                folder.path / RunFolder.SNAPSHOTS / f"continuum_{i:05d}.npz",
                {"t": np.float64(tf), "ng": np.float64(c.ng[j]), "L": np.float64(params.L),
                 "field": np.asarray(field_, float)},
            )  # fmt: skip
    return _execute(folder, scene, params, kind, model, None, progress, plots, trackers)


def resume(run_dir, progress=True, plots=None, command=None, trackers=()) -> RunResult:
    """Continue a run from its last complete snapshot (after a crash or interruption).

    The files are cut back to the snapshot's time and the run goes on with the same remaining
    output times, so the result equals that of the uninterrupted run. A run that ended by
    itself (finished, or stopped by the model with a status such as ``"topology"``) is returned
    as it is: resuming it would only repeat the same stop.

    Parameters
    ----------
    run_dir : str or Path
        A run folder written by :func:`run_scene`.
    progress, plots, command, trackers
        As in :func:`run_scene`.
    """
    folder = RunFolder(run_dir)
    meta = folder.read_metadata()
    scene = folder.read_scene()
    params = params_from_scene(scene)
    kind = meta["model"]
    if meta.get("status") not in RESUMABLE_STATUSES:
        # finished, or stopped by the model (topology, unstable, ...): the same stop again
        return _result_from_folder(folder, scene, params, kind, meta, 0.0, [], None)
    snaps = folder.list_snapshots()
    if not snaps:
        raise FileNotFoundError(
            f"run folder {str(run_dir)!r} has no snapshot to resume from; start it again"
        )
    snap = None
    for _, path in reversed(snaps):  # the last readable one
        try:
            with np.load(path, allow_pickle=False) as z:
                snap = {k: z[k] for k in z.files}
            break
        except (OSError, ValueError):
            path.unlink()
    if snap is None:
        raise FileNotFoundError(f"no readable snapshot in {str(run_dir)!r}")
    t_snap = float(snap["t"])
    folder.truncate_after(t_snap)
    model = _model_from_snapshot(scene, params, kind, RunFolder.state_arrays(snap))
    meta.setdefault("resumed", []).append(
        {
            "from_t": t_snap,
            "at": _now(),
            "command": command if command is not None else " ".join(sys.argv),
            "machine": _machine(),
        }
    )
    meta["status"] = "running"
    folder.write_metadata(meta)
    return _execute(folder, scene, params, kind, model, t_snap, progress, plots, trackers)


def _execute(
    folder, scene, params, kind, model, resume_from, progress, plots, trackers=()
) -> RunResult:
    times = output_times(scene)
    t0 = float(model.t) if resume_from is None else _start_time(folder, times)
    times = np.concatenate([[t0], times[times > t0 * (1 + 1e-12)]]) if t0 > 0 else times
    bar = _progress_bar(scene, progress, 0.0 if resume_from is None else resume_from)
    tracker = StorageTracker(
        folder,
        times,
        snapshot_every=scene["run"]["snapshot_every"],
        display=_display(kind),
        progress=bar,
        resume_from=resume_from,
    )
    kwargs = {"t_end": float(scene["run"]["t_end"]), "trackers": [tracker, *trackers]}
    if kind == "circles" and scene["run"]["n_stop"] is not None:
        kwargs["n_stop"] = scene["run"]["n_stop"]
    start = time.perf_counter()
    try:
        result = model.run(**kwargs)
    except BaseException as exc:
        tracker.close()
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
        folder.update_metadata(
            status=status,
            message=f"{type(exc).__name__}: {exc}",
            last_t=float(getattr(model, "t", float("nan"))),
            wall_time=_wall(folder) + time.perf_counter() - start,
        )
        raise
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    tracker.write_final_row(model)  # a stop between output times (n_stop, topology, ...)
    status = str(getattr(result, "status", "finished"))
    message = str(getattr(result, "message", ""))
    try:
        from .storage import snapshot_payload

        folder.write_snapshot(
            folder.path / RunFolder.SNAPSHOTS / "final.npz",
            snapshot_payload(model, _display(kind)(model)),
        )
    except (AttributeError, NotImplementedError):  # pragma: no cover - model without state
        pass
    meta = folder.update_metadata(
        status=status,
        message=message,
        last_t=float(model.t),
        finished=_now(),
        wall_time=_wall(folder) + wall,
        n_events=len(folder.read_events()),
    )
    do_plots = scene["output"]["plots"] if plots is None else bool(plots)
    written = []
    if do_plots:
        from .plotting import plot_run

        written = plot_run(
            folder.path,
            animation=scene["output"]["animation"],
            max_frames=scene["output"]["max_frames"],
        )
    return _result_from_folder(folder, scene, params, kind, meta, wall, written, result)


def _start_time(folder, times) -> float:
    """Start time of a run (> 0 when it continues a continuum run), from its metadata."""
    try:
        return float(folder.read_metadata().get("initial", {}).get("t_start", 0.0))
    except (OSError, ValueError):  # pragma: no cover
        return 0.0


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _wall(folder) -> float:
    try:
        return float(folder.read_metadata().get("wall_time", 0.0) or 0.0)
    except (OSError, ValueError):  # pragma: no cover
        return 0.0


def _result_from_folder(folder, scene, params, kind, meta, wall, plots, result) -> RunResult:
    return RunResult(
        run_dir=folder.path,
        scene=scene,
        params=params,
        model=kind,
        status=meta.get("status", "unknown"),
        message=meta.get("message", ""),
        wall_time=wall,
        series=folder.read_series(),
        events=folder.read_events(),
        plots=list(plots),
        model_result=result,
    )


def _initial_summary(initial, params) -> dict:
    kind, state = initial
    if kind == "circles":
        centers, radii = state
        return {
            "kind": "circles",
            "n": int(radii.size),
            "radius_mean": float(radii.mean()),
            "radius_std": float(radii.std()),
            "radius_min": float(radii.min()),
            "radius_max": float(radii.max()),
            "area": float(np.sum(np.pi * radii**2)),
            "has_centers": centers is not None,
        }
    if isinstance(state, ContinuumStart):
        out = _initial_summary(("polygons", state.front), params)
        out.update(
            generator="continuum",
            t_start=state.t_start,
            ng_continuum=state.ng_continuum,
            ng_sharp_reservoir=params.eps - out["area"] / params.box_area,
            continuum_steps=int(state.t.size - 1),
        )
        return out
    return {
        "kind": "polygons",
        "curves": int(state.n_curves),
        "markers": int(state.n_markers),
        "area": float(state.precipitate_area()),
        "background": int(state.background),
    }


def _version() -> str:
    from . import __version__

    return __version__
