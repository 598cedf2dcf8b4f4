"""Scene files: a whole run described in one TOML file, validated against a schema.

A scene file has six tables (only ``[params]``, ``[initial]`` and ``[run]`` are required)::

    [scene]                       # name and description (free text)
    name = "ostwald"
    description = "Ostwald ripening of 1200 circular clusters"

    [params]                      # scaled (n_star, C, eps, L) or physical (force_ratio, b, C, eps, L)
    n_star = 0.2
    C = 0.3125
    eps = 0.3
    L = 2000.0

    [initial]                     # how the initial state is made
    generator = "random_circles"  # a function of sharpfront.scenes, "radii", or "file"
    [initial.args]                # its keyword arguments (L and rng are supplied by the runner)
    area_fraction = 0.1
    radius_sampler = { distribution = "uniform", low = 5.0, high = 15.0 }

    [model]
    kind = "circles"              # "polygons" | "circles" | "auto"
    closure = "area"              # "area" | "reservoir"

    [run]
    t_end = 2000.0
    seed = 1
    output = "log"                # "log" (t_first, factor) | "fixed" (interval) | "list" (times)
    t_first = 1.0
    factor = 1.1

    [output]
    plots = true

:func:`load_scene` reads a file (or a built-in scene by name), :func:`validate_scene` checks a dict
and fills in every default, so that the returned dict is the complete, explicit description of the run
(written back into the run folder by :func:`dumps`, a small TOML serializer). Every problem found is
reported in one :class:`SceneError` (a ``ValueError``), each line naming the key and what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "SCHEMA",
    "SceneError",
    "builtin_scene_path",
    "builtin_scenes",
    "dumps",
    "load_scene",
    "output_times",
    "params_from_scene",
    "radius_sampler_from_spec",
    "simulation_model",
    "validate_scene",
    "write_scene",
]

DEFAULT_SCENE = "default"


class SceneError(ValueError):
    """A scene file (or dict) failed validation; ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str | None = None):
        self.problems = list(problems)
        head = f"invalid scene{f' {source}' if source else ''}"
        super().__init__(head + ":\n  - " + "\n  - ".join(self.problems))


# ---------------------------------------------------------------------------------------- schema
_NO_DEFAULT = object()


@dataclass(frozen=True)
class Key:
    """One key of the schema: its type, default and allowed values (for messages and checks).

    ``kind`` is one of ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"floats"`` (list of numbers),
    ``"table"`` (free table, checked elsewhere), ``"any"``.
    """

    kind: str
    default: Any = _NO_DEFAULT
    lo: float | None = None  # open lower bound unless lo_closed
    hi: float | None = None
    lo_closed: bool = False
    hi_closed: bool = False
    choices: tuple | None = None
    doc: str = ""

    def allowed(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        kind = {
            "float": "a number",
            "int": "an integer",
            "bool": "true or false",
            "str": "a string",
            "floats": "a list of numbers",
            "table": "a table",
            "any": "any value",
        }[self.kind]
        parts = []
        if self.lo is not None:
            parts.append(f"{'>=' if self.lo_closed else '>'} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<=' if self.hi_closed else '<'} {self.hi:g}")
        return kind + (" " + " and ".join(parts) if parts else "")


#: The scene-file schema: table -> key -> :class:`Key`. ``None`` defaults mean "not set".
SCHEMA: dict[str, dict[str, Key]] = {
    "scene": {
        "name": Key("str", "unnamed", doc="short name, used for the run folder"),
        "description": Key("str", "", doc="free text"),
    },
    "params": {
        "n_star": Key("float", None, lo=0.0, hi=1.0, doc="n*, scaled (give it or force_ratio)"),
        "force_ratio": Key("float", None, lo=1.0, doc="F0/mg, physical input (needs b)"),
        "b": Key("float", None, lo=0.0, doc="screening factor b (with force_ratio; default 8/9)"),
        "C": Key("float", _NO_DEFAULT, lo=0.0, doc="C > 0"),
        "eps": Key("float", _NO_DEFAULT, lo=0.0, hi=1.0, doc="area fraction of grains"),
        "L": Key("float", _NO_DEFAULT, lo=0.0, doc="box side"),
    },
    "initial": {
        "generator": Key(
            "str", _NO_DEFAULT, doc="a sharpfront.scenes function, 'radii', 'continuum' or 'file'"
        ),
        "path": Key("str", None, doc="with generator = 'file': a .npz (front arrays or radii)"),
        "args": Key("table", None, doc="keyword arguments of the generator"),
    },
    "model": {
        "kind": Key("str", "auto", choices=("auto", "polygons", "circles")),
        "closure": Key("str", "area", choices=("area", "reservoir")),
        "coalescence": Key("bool", False, doc="circles: merge touching circles"),
        "contact_distance": Key("float", None, lo=0.0, lo_closed=True, doc="touching distance"),
        "spacing": Key("float", None, lo=0.0, doc="polygons: target marker spacing"),
        "dt": Key("float", None, lo=0.0, doc="polygons: time step (default: the stepper's rule)"),
        "topology": Key("bool", True, doc="polygons: perform topology events"),
        "vanish_radius": Key("float", None, lo=0.0, doc="polygons: hand loops below to circles"),
    },
    "run": {
        "t_end": Key("float", _NO_DEFAULT, lo=0.0),
        "seed": Key("int", 0, lo=0, lo_closed=True),
        "output": Key("str", "log", choices=("log", "fixed", "list")),
        "t_first": Key("float", None, lo=0.0, doc="output = 'log': first output time after t=0"),
        "factor": Key("float", None, lo=1.0, doc="output = 'log': ratio of successive times"),
        "interval": Key("float", None, lo=0.0, doc="output = 'fixed': spacing of output times"),
        "times": Key("floats", None, doc="output = 'list': the output times"),
        "snapshot_every": Key("int", 1, lo=1, lo_closed=True, doc="snapshot every k-th output"),
        "n_stop": Key("int", None, lo=0, lo_closed=True, doc="circles: stop at this many clusters"),
    },
    "output": {
        "dir": Key("str", "runs", doc="parent folder of run folders"),
        "plots": Key("bool", True),
        "animation": Key("bool", True),
        "max_frames": Key("int", 60, lo=1, lo_closed=True, doc="animation frames at most"),
        "panel_times": Key("floats", None, doc="times of the snapshot panels (nearest stored)"),
    },
}

_REQUIRED_TABLES = ("params", "initial", "run")

#: Radius distributions understood in ``radius_sampler`` tables: name -> required keys.
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("mean", "sigma"),
    "constant": ("value",),
}

#: Arguments of the built-in ``radii`` generator (a circle ensemble without positions).
RADII_ARGS = ("n", "radius_sampler", "radii")

#: Arguments of the built-in ``continuum`` generator (the paper's continuum up-quench run to
#: ``t_start``, then its ``level`` contour handed to the polygon model) and their defaults.
CONTINUUM_ARGS = {
    "t_start": 300.0,
    "N": None,  # grid points per side; default: L rounded to an even integer (dx ~ 1)
    "mean": 0.23,
    "amplitude": 0.05,
    "smoothing": 2.0,
    "level": 0.5,
    "spacing": None,  # marker spacing of the extracted front; default model.spacing or 1
    "width_scale": 1.0,
    "field_times": [],  # times (0 < t <= t_start) at which the continuum field is stored
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(path: str, key: Key, v, problems: list[str]) -> Any:
    """Type- and range-check one value; append a message and return None when wrong."""
    bad = f"{path} = {v!r} is invalid; allowed: {key.allowed()}"
    if key.kind == "float":
        if not _is_number(v):
            problems.append(bad)
            return None
        v = float(v)
        if not math.isfinite(v):
            problems.append(bad)
            return None
    elif key.kind == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            problems.append(bad)
            return None
    elif key.kind == "bool":
        if not isinstance(v, bool):
            problems.append(bad)
            return None
    elif key.kind == "str":
        if not isinstance(v, str):
            problems.append(bad)
            return None
    elif key.kind == "floats":
        if not isinstance(v, list) or not v or not all(_is_number(x) for x in v):
            problems.append(bad)
            return None
        v = [float(x) for x in v]
        if not all(math.isfinite(x) for x in v):
            problems.append(bad)
            return None
        return v
    elif key.kind == "table":
        if not isinstance(v, dict):
            problems.append(bad)
            return None
        return v
    if key.choices is not None and v not in key.choices:
        problems.append(bad)
        return None
    if key.lo is not None and (v < key.lo or (v == key.lo and not key.lo_closed)):
        problems.append(bad)
        return None
    if key.hi is not None and (v > key.hi or (v == key.hi and not key.hi_closed)):
        problems.append(bad)
        return None
    return v


def _unknown(path: str, name: str, allowed) -> str:
    allowed = list(allowed)
    hint = difflib.get_close_matches(name, allowed, n=1)
    msg = f"unknown key {path}{name!r}; allowed keys: {', '.join(allowed)}"
    return msg + (f" (did you mean {hint[0]!r}?)" if hint else "")


# ---------------------------------------------------------------------------------------- validation
def validate_scene(scene: dict, source: str | None = None) -> dict:
    """Check a scene dict against :data:`SCHEMA` and return a complete copy with defaults filled in.

    Parameters
    ----------
    scene : dict
        Parsed scene (e.g. ``tomllib.load``), tables as nested dicts.
    source : str, optional
        Where it came from (used in the error message).

    Returns
    -------
    dict
        Every table and key of the schema present (``None`` for unset optional keys), plus the
        generator arguments in ``initial.args``.

    Raises
    ------
    SceneError
        Listing every unknown key, wrong type, out-of-range value, missing required key and
        inconsistent combination, each naming the key and the allowed values.
    """
    if not isinstance(scene, dict):
        raise TypeError(f"scene must be a dict (parsed TOML), got {type(scene).__name__}")
    problems: list[str] = []
    out: dict[str, dict] = {}
    for table in scene:
        if table not in SCHEMA:
            problems.append(_unknown("", table, SCHEMA).replace("key", "table", 1))
    for table, keys in SCHEMA.items():
        given = scene.get(table, {})
        if not isinstance(given, dict):
            problems.append(f"[{table}] must be a table, got {type(given).__name__}")
            given = {}
        if table in _REQUIRED_TABLES and table not in scene:
            problems.append(f"missing table [{table}]")
        sec: dict[str, Any] = {}
        for name in given:
            if name not in keys:
                problems.append(_unknown(f"{table}.", name, keys))
        for name, key in keys.items():
            path = f"{table}.{name}"
            if name in given and given[name] is None and key.default is None:
                sec[name] = None  # "not set" (a validated dict passed again)
            elif name in given:
                sec[name] = _check_value(path, key, given[name], problems)
            elif key.default is _NO_DEFAULT:
                if table in scene:
                    problems.append(f"missing key {path} ({key.allowed()})")
                sec[name] = None
            else:
                sec[name] = copy.deepcopy(key.default)
        out[table] = sec
    if not problems:
        _check_params(out, problems)
        _check_initial(out, problems)
        _check_run(out, problems)
    if problems:
        raise SceneError(problems, source)
    return out


def _check_params(s: dict, problems: list[str]) -> None:
    p = s["params"]
    if p["n_star"] is None and p["force_ratio"] is None:
        problems.append("params: give n_star (scaled) or force_ratio (physical, with b)")
        return
    if p["n_star"] is not None and p["force_ratio"] is not None:
        problems.append("params: give either n_star or force_ratio, not both")
        return
    if p["b"] is not None and p["force_ratio"] is None:
        problems.append("params.b is only used with params.force_ratio")
        return
    try:
        params_from_scene(s)
    except (ValueError, TypeError) as exc:
        problems.append(f"params: {exc}")


def _check_initial(s: dict, problems: list[str]) -> None:
    ini, model = s["initial"], s["model"]
    gen, args = ini["generator"], ini["args"]
    args = {} if args is None else args
    ini["args"] = args
    if gen == "file":
        if not ini["path"]:
            problems.append("initial.path is required with initial.generator = 'file'")
        if args:
            problems.append("initial.args is not used with initial.generator = 'file'")
        return
    if ini["path"] is not None:
        problems.append("initial.path is only used with initial.generator = 'file'")
    for k in ("L", "rng"):
        if k in args:
            problems.append(f"initial.args.{k} is supplied by the runner (from params / run.seed)")
    if "radius_sampler" in args:
        try:
            radius_sampler_from_spec(args["radius_sampler"], "initial.args.radius_sampler")
        except (ValueError, TypeError) as exc:
            problems.append(str(exc))
    if gen == "continuum":
        for k in args:
            if k not in CONTINUUM_ARGS:
                problems.append(_unknown("initial.args.", k, CONTINUUM_ARGS))
        for k, v in args.items():
            if k == "field_times":
                ok = isinstance(v, list) and all(_is_number(x) for x in v)
                t0 = args.get("t_start", CONTINUUM_ARGS["t_start"])
                if ok and v:
                    ok = all(b > a for a, b in zip(v, v[1:])) and 0 < v[0] and v[-1] <= t0
                if not ok:
                    problems.append(
                        f"initial.args.field_times = {v!r} is invalid; allowed: increasing "
                        "times with 0 < t <= t_start"
                    )
            elif k == "N":
                if isinstance(v, bool) or not isinstance(v, int) or v < 8 or v % 2:
                    problems.append(
                        f"initial.args.N = {v!r} is invalid; allowed: an even integer >= 8"
                    )
            elif k in CONTINUUM_ARGS and (not _is_number(v) or not math.isfinite(v)):
                problems.append(f"initial.args.{k} = {v!r} is invalid; allowed: a finite number")
        t0 = args.get("t_start", CONTINUUM_ARGS["t_start"])
        if _is_number(t0) and not 0 < t0 < (s["run"]["t_end"] or math.inf):
            problems.append(
                f"initial.args.t_start = {t0!r} is invalid; allowed: 0 < t_start < run.t_end"
            )
        lev = args.get("level", 0.5)
        if _is_number(lev) and not 0 < lev < 1:
            problems.append(f"initial.args.level = {lev!r} is invalid; allowed: 0 < level < 1")
        if model["kind"] == "circles":
            problems.append("model.kind = 'circles' cannot use generator 'continuum' (polygons)")
        return
    if gen == "radii":
        for k in args:
            if k not in RADII_ARGS:
                problems.append(_unknown("initial.args.", k, RADII_ARGS))
        if ("radii" in args) == ("n" in args or "radius_sampler" in args):
            problems.append("initial.args: give radii = [...], or n and radius_sampler")
        elif "radii" not in args and not ("n" in args and "radius_sampler" in args):
            problems.append("initial.args: give both n and radius_sampler")
        if "n" in args and (not isinstance(args["n"], int) or args["n"] < 1):
            problems.append(f"initial.args.n = {args['n']!r} is invalid; allowed: an integer >= 1")
        if model["kind"] == "polygons":
            problems.append(
                "model.kind = 'polygons' needs a front; generator 'radii' makes circles"
            )
        if model["coalescence"]:
            problems.append("model.coalescence needs centres; generator 'radii' has none")
        return
    func = _scene_function(gen, problems)
    if func is None:
        return
    sig = inspect.signature(func)
    accepts_kw = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    names = [n for n in sig.parameters if n not in ("L", "rng")]
    if not accepts_kw:
        for k in args:
            if k not in sig.parameters:
                problems.append(_unknown("initial.args.", k, names))
    for n, p in sig.parameters.items():
        if n in ("L", "rng") or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        if p.default is p.empty and n not in args:
            problems.append(f"missing key initial.args.{n} (required by scenes.{gen})")
    if model["kind"] == "circles" and gen != "random_circles":
        problems.append(
            f"model.kind = 'circles' needs circles: generator 'random_circles' or 'radii', not {gen!r}"
        )


def _scene_function(gen: str, problems: list[str]):
    try:
        from . import scenes
    except ImportError as exc:  # pragma: no cover - scenes ships with the package
        problems.append(f"initial.generator: sharpfront.scenes is unavailable ({exc})")
        return None
    public = [n for n in getattr(scenes, "__all__", dir(scenes)) if not n.startswith("_")]
    public = [n for n in public if callable(getattr(scenes, n, None))]
    choices = sorted({*public, "radii", "continuum", "file"})
    if gen not in public:
        hint = difflib.get_close_matches(gen, choices, n=1)
        problems.append(
            f"initial.generator = {gen!r} is unknown; allowed: {', '.join(choices)}"
            + (f" (did you mean {hint[0]!r}?)" if hint else "")
        )
        return None
    return getattr(scenes, gen)


def _check_run(s: dict, problems: list[str]) -> None:
    r, model = s["run"], s["model"]
    needed = {"log": ("t_first", "factor"), "fixed": ("interval",), "list": ("times",)}
    for kind, keys in needed.items():
        for k in keys:
            if r["output"] == kind and r[k] is None:
                problems.append(f"missing key run.{k} (required with run.output = {kind!r})")
            if r["output"] != kind and r[k] is not None:
                problems.append(f"run.{k} is only used with run.output = {kind!r}")
    if r["output"] == "list" and r["times"] is not None:
        t = r["times"]
        if any(b <= a for a, b in zip(t, t[1:])) or t[0] < 0 or t[-1] > r["t_end"]:
            problems.append(
                f"run.times = {t!r} is invalid; allowed: strictly increasing, within [0, run.t_end]"
            )
    if r["output"] == "log" and r["t_first"] is not None and r["t_first"] > r["t_end"]:
        problems.append(f"run.t_first = {r['t_first']!r} is invalid; allowed: <= run.t_end")
    if r["output"] == "fixed" and r["interval"] is not None and r["interval"] > r["t_end"]:
        problems.append(f"run.interval = {r['interval']!r} is invalid; allowed: <= run.t_end")
    if r["n_stop"] is not None and model["kind"] == "polygons":
        problems.append(
            "run.n_stop is only used with model.kind = 'circles' (or 'auto' on circles)"
        )
    if model["kind"] == "circles":
        for k in ("spacing", "dt", "vanish_radius"):
            if model[k] is not None:
                problems.append(f"model.{k} is only used with polygons (model.kind = 'circles')")


# ---------------------------------------------------------------------------------------- helpers
def params_from_scene(scene: dict):
    """Build :class:`~sharpfront.Params` from a validated scene's ``[params]`` table."""
    from .params import Params

    p = scene["params"]
    if p.get("force_ratio") is not None:
        b = 8.0 / 9.0 if p.get("b") is None else p["b"]
        return Params.from_physical(p["force_ratio"], b, p["C"], p["eps"], p["L"])
    return Params(n_star=p["n_star"], C=p["C"], eps=p["eps"], L=p["L"])


def radius_sampler_from_spec(spec, name: str = "radius_sampler"):
    """Turn a table such as ``{distribution = "uniform", low = 5, high = 15}`` into a sampler.

    Returns
    -------
    callable
        ``sampler(rng, n) -> ndarray, shape (n,)`` of positive radii. ``normal`` and ``lognormal``
        are truncated below at 1 % of their mean by resampling.
    """
    import numpy as np

    if not isinstance(spec, dict):
        raise TypeError(f"{name} must be a table such as {{distribution = 'uniform', low, high}}")
    dist = spec.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise ValueError(
            f"{name}.distribution = {dist!r} is invalid; allowed: {', '.join(DISTRIBUTIONS)}"
        )
    need = DISTRIBUTIONS[dist]
    for k in spec:
        if k != "distribution" and k not in need:
            raise ValueError(_unknown(f"{name}.", k, ("distribution", *need)))
    vals = {}
    for k in need:
        if k not in spec:
            raise ValueError(f"missing key {name}.{k} (required by distribution {dist!r})")
        v = spec[k]
        if not _is_number(v) or not math.isfinite(v):
            raise ValueError(f"{name}.{k} = {v!r} is invalid; allowed: a finite number")
        vals[k] = float(v)
    if dist == "uniform" and not 0 < vals["low"] < vals["high"]:
        raise ValueError(f"{name}: need 0 < low < high, got low={vals['low']}, high={vals['high']}")
    if dist == "normal" and not (vals["mean"] > 0 and vals["std"] >= 0):
        raise ValueError(f"{name}: need mean > 0 and std >= 0, got {vals}")
    if dist == "lognormal" and not (vals["mean"] > 0 and vals["sigma"] >= 0):
        raise ValueError(f"{name}: need mean > 0 and sigma >= 0, got {vals}")
    if dist == "constant" and not vals["value"] > 0:
        raise ValueError(f"{name}.value = {vals['value']} is invalid; allowed: > 0")

    def sampler(rng, n):
        n = int(n)
        if dist == "uniform":
            return rng.uniform(vals["low"], vals["high"], n)
        if dist == "constant":
            return np.full(n, vals["value"])
        out = np.empty(n)
        filled = 0
        floor = 0.01 * vals["mean"]
        while filled < n:
            m = n - filled
            if dist == "normal":
                x = rng.normal(vals["mean"], vals["std"], m)
            else:  # lognormal with the given mean of R
                s = vals["sigma"]
                x = rng.lognormal(math.log(vals["mean"]) - 0.5 * s * s, s, m)
            x = x[x > floor]
            out[filled : filled + x.size] = x
            filled += x.size
        return out

    sampler.spec = dict(spec)
    return sampler


#: Polygon-scene generators whose shapes are not the point of the run (many clusters of
#: whatever shape the process gives them): with ``model.kind = "auto"`` their Simulation
#: switches each cluster between circle and polygon (``Simulation(model="auto")``,
#: docs/hybrid.md). Every other polygon generator imposes a shape (a circle whose curvature
#: error is measured, Fourier modes, an ellipse, a flower, a hole, a stripe, ...) and runs as
#: pure polygons.
HYBRID_GENERATORS = ("continuum",)


def simulation_model(scene: dict) -> str:
    """The ``model`` of the :class:`~sharpfront.Simulation` of a validated polygon scene:
    ``"auto"`` (per-cluster circle/polygon switching) when ``model.kind = "auto"`` and the
    generator is one of :data:`HYBRID_GENERATORS` (shape is not the point); else
    ``"polygons"`` (``kind = "polygons"``, or a scene that asks for shape)."""
    kind = scene["model"]["kind"]
    if kind == "auto" and scene["initial"]["generator"] in HYBRID_GENERATORS:
        return "auto"
    return "polygons"


def output_times(scene: dict):
    """The output (interrupt) times of a validated scene, as a float array ending at ``t_end``.

    ``log``: ``0, t_first, t_first*factor, ...``; ``fixed``: ``0, interval, 2*interval, ...``;
    ``list``: the given times. ``t = 0`` and ``t_end`` are always included.
    """
    import numpy as np

    r = scene["run"]
    t_end = float(r["t_end"])
    if r["output"] == "log":
        k = math.floor(math.log(t_end / r["t_first"]) / math.log(r["factor"]) + 1e-9)
        t = r["t_first"] * r["factor"] ** np.arange(k + 1)
    elif r["output"] == "fixed":
        k = math.floor(t_end / r["interval"] + 1e-9)
        t = r["interval"] * np.arange(1, k + 1)
    else:
        t = np.asarray(r["times"], dtype=float)
    t = np.concatenate([[0.0], t, [t_end]])
    t = np.unique(t)
    # Merge times closer than a relative 1e-9 (round-off of the geometric sequence near t_end).
    keep = np.concatenate([[True], np.diff(t) > 1e-9 * max(1.0, t_end)])
    t = t[keep]
    t[-1] = t_end
    return t


# ---------------------------------------------------------------------------------------- files
def builtin_scenes() -> dict[str, Path]:
    """Built-in scenes shipped with the package: name -> path of the TOML file."""
    folder = Path(__file__).with_name("scenes_builtin")
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def builtin_scene_path(name: str) -> Path:
    """Path of a built-in scene, or ValueError listing the available names."""
    scenes = builtin_scenes()
    if name not in scenes:
        raise ValueError(f"no built-in scene {name!r}; available: {', '.join(scenes)}")
    return scenes[name]


def load_scene(scene: str | Path | dict | None = None) -> dict:
    """Load and validate a scene: a dict, a path to a TOML file, or a built-in scene's name.

    ``None`` loads the built-in default scene. Returns the validated, complete dict.
    """
    if scene is None:
        scene = DEFAULT_SCENE
    if isinstance(scene, dict):
        return validate_scene(scene)
    if not isinstance(scene, (str, Path)):
        raise TypeError(f"scene must be a dict, a path or a built-in name, got {type(scene)}")
    path = Path(scene)
    if not path.exists():
        if path.suffix == "" and str(scene) in builtin_scenes():
            path = builtin_scenes()[str(scene)]
        else:
            raise FileNotFoundError(
                f"scene file {str(scene)!r} not found (built-in scenes: "
                f"{', '.join(builtin_scenes())})"
            )
    with open(path, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError([f"TOML syntax error: {exc}"], str(path)) from exc
    out = validate_scene(data, str(path))
    ini = out["initial"]
    if ini["generator"] == "file" and not Path(ini["path"]).is_absolute():
        ini["path"] = str((path.parent / ini["path"]).resolve())
    return out


# ---------------------------------------------------------------------------------------- writing
def _fmt_scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        out = ['"']
        for ch in v:
            if ch == '"':
                out.append('\\"')
            elif ch == "\\":
                out.append("\\\\")
            elif ch == "\n":
                out.append("\\n")
            elif ch == "\t":
                out.append("\\t")
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04x}")
            else:
                out.append(ch)
        out.append('"')
        return "".join(out)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_fmt_key(k)} = {_fmt_scalar(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "item"):  # numpy scalar
        return _fmt_scalar(v.item())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _fmt_key(k: str) -> str:
    if k and all(c.isalnum() or c in "_-" for c in k):
        return k
    return _fmt_scalar(str(k))


def dumps(scene: dict) -> str:
    """Serialize a (nested) dict to TOML; ``None`` values are omitted (TOML has no null).

    Nested dicts become ``[table.sub]`` sections; lists of scalars become arrays; dicts inside
    lists become inline tables. ``tomllib.loads(dumps(d))`` gives ``d`` back (without the Nones).
    """
    lines: list[str] = []

    def emit(table: dict, prefix: tuple[str, ...]):
        scalars = [(k, v) for k, v in table.items() if v is not None and not isinstance(v, dict)]
        subs = [(k, v) for k, v in table.items() if isinstance(v, dict)]
        if prefix and (scalars or not subs):
            if lines:
                lines.append("")
            lines.append("[" + ".".join(_fmt_key(p) for p in prefix) + "]")
        for k, v in scalars:
            lines.append(f"{_fmt_key(k)} = {_fmt_scalar(v)}")
        for k, v in subs:
            emit(v, (*prefix, str(k)))

    if not isinstance(scene, dict):
        raise TypeError(f"scene must be a dict, got {type(scene).__name__}")
    emit(scene, ())
    return "\n".join(lines) + "\n"


def write_scene(scene: dict, path) -> Path:
    """Write a scene dict as TOML (atomically: temp file + rename). Returns the path."""
    import os

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dumps(scene))
    os.replace(tmp, path)
    return path
