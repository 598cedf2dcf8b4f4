"""The validation-suite framework: the script protocol, discovery, the runner and the reports.

The validation suite lives in the ``validation/`` folder of the source checkout (it is not part of
the installed package). Every script there that reproduces a claim follows one protocol
(``docs/validation-protocol.md``):

* it defines ``run(quick: bool, out_dir: pathlib.Path) -> list[Claim]``;
* it writes its figures (PNG) and raw numbers (JSON) into ``out_dir``, which the runner sets to
  ``validation/out/<script-name>/`` (git-ignored);
* it has a ``main()`` CLI with ``--quick`` and ``--out`` (``validation/_common.py`` provides
  :func:`script_main` so that this is one line).

A :class:`Claim` is one quantitative check: a measured value against an expected one with a stated
tolerance. ``passed`` is computed from the numbers by the constructors :meth:`Claim.check`,
:meth:`Claim.within` and :meth:`Claim.holds`, never typed in.

Scripts are discovered by name (``claim*.py`` / ``validate*.py``) or listed in :data:`REGISTRY`
(the scripts of the other topics, with an adapter where their entry point differs). Benchmarks are
the ``bench_*.py`` scripts: each writes JSON into its output folder, which :func:`run_benchmarks`
collects into a summary.

Each script runs in its own Python process (``python -m sharpfront.validation_suite worker``), so a
crash, a hang (``timeout``) or a numba failure in one script is reported as an error of that script
and the others still run.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.util
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Claim",
    "ScriptResult",
    "REGISTRY",
    "SUITE_ENV",
    "find_suite_dir",
    "discover_scripts",
    "discover_benchmarks",
    "load_script",
    "run_script_inprocess",
    "run_script",
    "run_suite",
    "run_benchmarks",
    "machine_info",
    "write_json",
    "read_results_json",
    "write_report",
    "write_bench_report",
    "to_jsonable",
]

#: Environment variable naming the suite folder (overrides the search from the package location).
SUITE_ENV = "SHARPFRONT_SUITE_DIR"

_NUMBER = (int, float)


def to_jsonable(obj):
    """Convert numpy scalars/arrays, paths, tuples and dataclasses into JSON-ready objects.

    Non-finite floats become the strings ``"nan"``, ``"inf"``, ``"-inf"`` (strict JSON has no
    literal for them).
    """
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a hard dependency
        np = None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if np is not None:
        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            obj = float(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def _as_float_or_none(x):
    if x is None:
        return None
    if isinstance(x, str):
        if x in ("nan", "inf", "-inf"):
            return float(x)
        return x
    try:
        return float(x)
    except (TypeError, ValueError):
        return x


# --------------------------------------------------------------------------------------- claims
@dataclass(frozen=True)
class Claim:
    r"""One quantitative check of the validation suite.

    Parameters
    ----------
    name : str
        Short, unique (within a script) statement of what is checked, e.g.
        ``"R_min exponent (L = 100..1600)"``.
    measured : float or str or None
        The measured value (a number wherever possible).
    expected : float or str or None
        The reference value (exact solution, theory, independent method) or a description of the
        allowed range, e.g. ``"[0.99, 1.01]"``.
    tolerance : float or str or None
        The allowed deviation as used by ``passed`` (absolute unless ``details`` says relative).
    passed : bool
        Whether the check holds. Use the constructors, which compute it from the numbers.
    figures : tuple of str
        Paths of PNG files supporting the claim (absolute, or relative to the script's output
        folder).
    details : str
        How it was measured (resolution, parameters, runtime), in one or a few sentences.

    Notes
    -----
    The constructors:

    * :meth:`check`: :math:`|m - e| \le \mathrm{tol}` (``rel=False``) or
      :math:`|m - e| \le \mathrm{tol}\,|e|` (``rel=True``);
    * :meth:`within`: :math:`lo \le m \le hi`;
    * :meth:`holds`: a boolean condition with the numbers that decide it in ``measured``.

    A NaN measurement never passes.
    """

    name: str
    measured: float | str | None
    expected: float | str | None
    tolerance: float | str | None
    passed: bool
    figures: tuple[str, ...] = ()
    details: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name = {self.name!r}; a claim needs a non-empty string name")
        if not isinstance(self.passed, bool):
            try:
                import numpy as np

                if isinstance(self.passed, np.bool_):
                    object.__setattr__(self, "passed", bool(self.passed))
                    return self._fix_rest()
            except ImportError:  # pragma: no cover
                pass
            raise TypeError(f"passed must be a bool, got {type(self.passed).__name__}")
        self._fix_rest()

    def _fix_rest(self) -> None:
        figs = self.figures
        if isinstance(figs, (str, Path)):
            figs = (figs,)
        object.__setattr__(self, "figures", tuple(str(f) for f in figs))
        for attr in ("measured", "expected", "tolerance"):
            v = getattr(self, attr)
            if v is not None and not isinstance(v, str):
                object.__setattr__(self, attr, _number(attr, v))
        object.__setattr__(self, "details", str(self.details))

    # --------------------------------------------------------------- constructors
    @classmethod
    def check(
        cls,
        name: str,
        measured: float,
        expected: float,
        tol: float,
        *,
        rel: bool = False,
        figures: Sequence[str | Path] = (),
        details: str = "",
    ) -> Claim:
        """Claim that ``measured`` equals ``expected`` within ``tol`` (relative if ``rel``)."""
        m = _number("measured", measured)
        e = _number("expected", expected)
        t = _number("tol", tol)
        if not (t >= 0.0 and math.isfinite(t)):
            raise ValueError(f"tol = {t!r}; allowed range: finite tol >= 0")
        bound = t * abs(e) if rel else t
        ok = bool(math.isfinite(m) and math.isfinite(e) and abs(m - e) <= bound)
        kind = "relative" if rel else "absolute"
        extra = f"{kind} tolerance; |measured - expected| = {abs(m - e):.4g}" + (
            f" ({abs(m - e) / abs(e):.3g} relative)" if e != 0 and math.isfinite(m) else ""
        )
        return cls(name, m, e, t, ok, tuple(figures), _join(details, extra))

    @classmethod
    def within(
        cls,
        name: str,
        measured: float,
        lo: float,
        hi: float,
        *,
        figures: Sequence[str | Path] = (),
        details: str = "",
    ) -> Claim:
        """Claim that ``lo <= measured <= hi``."""
        m = _number("measured", measured)
        lo = _number("lo", lo)
        hi = _number("hi", hi)
        if not lo <= hi:
            raise ValueError(f"lo = {lo!r} > hi = {hi!r}; need lo <= hi")
        ok = bool(math.isfinite(m) and lo <= m <= hi)
        return cls(
            name, m, f"[{lo:.6g}, {hi:.6g}]", f"{(hi - lo) / 2:.3g}", ok, tuple(figures), details
        )

    @classmethod
    def holds(
        cls,
        name: str,
        condition: bool,
        measured: float | str,
        expected: str,
        *,
        figures: Sequence[str | Path] = (),
        details: str = "",
    ) -> Claim:
        """Claim a boolean condition (e.g. "all 24 fates agree"), with the deciding numbers."""
        return cls(name, measured, expected, None, bool(condition), tuple(figures), details)

    # --------------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return to_jsonable(
            {
                "name": self.name,
                "measured": self.measured,
                "expected": self.expected,
                "tolerance": self.tolerance,
                "passed": self.passed,
                "figures": list(self.figures),
                "details": self.details,
            }
        )

    @classmethod
    def from_dict(cls, d: dict) -> Claim:
        """Inverse of :meth:`to_dict` (also accepts dicts written by other scripts)."""
        if not isinstance(d, dict):
            raise TypeError(f"a claim must be a dict, got {type(d).__name__}")
        missing = [k for k in ("name", "passed") if k not in d]
        if missing:
            raise ValueError(f"claim dict lacks {missing}; needs at least 'name' and 'passed'")
        return cls(
            name=str(d["name"]),
            measured=_as_float_or_none(d.get("measured")),
            expected=_as_float_or_none(d.get("expected")),
            tolerance=_as_float_or_none(d.get("tolerance", d.get("tol"))),
            passed=bool(d["passed"]),
            figures=tuple(d.get("figures", ())),
            details=str(d.get("details", "")),
        )


def _number(name: str, x) -> float:
    if isinstance(x, bool):
        return float(x)
    try:
        return float(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number, got {x!r}") from exc


def _join(a: str, b: str) -> str:
    return f"{a}; {b}" if a else b


def _coerce_claims(obj, source: str) -> list[Claim]:
    """Turn what a script returned (list of Claim/dict, dict with 'claims', ...) into Claims."""
    if isinstance(obj, Claim):
        return [obj]
    if isinstance(obj, dict):
        if "claims" not in obj:
            raise TypeError(f"{source}: run() returned a dict without a 'claims' entry")
        obj = obj["claims"]
    if obj is None:
        raise TypeError(f"{source}: run() returned None; it must return a list of Claim")
    out = []
    for c in obj:
        if isinstance(c, Claim):
            out.append(c)
        elif isinstance(c, dict):
            out.append(Claim.from_dict(c))
        elif hasattr(c, "to_dict") and hasattr(c, "passed"):  # a Claim of another module copy
            out.append(Claim.from_dict(c.to_dict()))
        elif isinstance(c, tuple) and len(c) in (5, 6, 7):
            out.append(Claim(*c))
        else:
            raise TypeError(f"{source}: cannot interpret {c!r} as a Claim")
    return out


# -------------------------------------------------------------------------------- results
@dataclass
class ScriptResult:
    """What one validation script produced.

    Attributes
    ----------
    script : str
        Script name (file stem).
    path : str
        Script file.
    status : str
        ``"ok"`` (ran; see the claims), ``"error"`` (raised, crashed or returned garbage),
        ``"timeout"``, ``"skipped"`` (ran through the legacy ``main()`` adapter but reports no
        claims; listed in the report, not counted as a failure).
    claims : list of Claim
    runtime_s : float
        Wall time of the script, including its imports (and numba compilation when not cached).
    out_dir : str
    message : str
        Error text (traceback tail) when ``status != "ok"``.
    """

    script: str
    path: str
    status: str
    claims: list[Claim] = field(default_factory=list)
    runtime_s: float = 0.0
    out_dir: str = ""
    message: str = ""

    @property
    def passed(self) -> bool:
        """True when the script ran, produced at least one claim, and every claim passed."""
        return self.status == "ok" and bool(self.claims) and all(c.passed for c in self.claims)

    @property
    def failed(self) -> bool:
        """True unless the script passed or was skipped (it reports no claims)."""
        return not self.passed and self.status != "skipped"

    def to_dict(self) -> dict:
        return {
            "script": self.script,
            "path": self.path,
            "status": self.status,
            "passed": self.passed,
            "runtime_s": self.runtime_s,
            "out_dir": self.out_dir,
            "message": self.message,
            "claims": [c.to_dict() for c in self.claims],
        }

    @classmethod
    def from_dict(cls, d: dict) -> ScriptResult:
        return cls(
            script=d["script"],
            path=d.get("path", ""),
            status=d.get("status", "ok"),
            claims=[Claim.from_dict(c) for c in d.get("claims", [])],
            runtime_s=float(d.get("runtime_s", 0.0)),
            out_dir=d.get("out_dir", ""),
            message=d.get("message", ""),
        )


# ------------------------------------------------------------------------------- discovery
def _looks_like_suite(p: Path) -> bool:
    return p.is_dir() and any(p.glob("*.py"))


def find_suite_dir(suite_dir: str | Path | None = None) -> Path:
    """Locate the ``validation/`` folder of the source checkout.

    Order: the explicit ``suite_dir``; the environment variable ``SHARPFRONT_SUITE_DIR``; the
    ``validation/`` folder next to the package (an editable install / source checkout); the
    ``validation/`` folder of the current directory.

    Raises
    ------
    FileNotFoundError
        When none is found, saying where it looked and how to point to it.
    """
    if suite_dir is not None:
        p = Path(suite_dir).expanduser()
        if not p.is_dir():
            raise FileNotFoundError(f"suite_dir = {str(p)!r} is not a directory")
        return p.resolve()
    tried = []
    env = os.environ.get(SUITE_ENV)
    if env:
        p = Path(env).expanduser()
        if p.is_dir():
            return p.resolve()
        tried.append(f"${SUITE_ENV}={env}")
    candidates = [
        Path(__file__).resolve().parent.parent / "validation",
        Path.cwd() / "validation",
    ]
    for p in candidates:
        tried.append(str(p))
        if _looks_like_suite(p) and (p / "_common.py").exists():
            return p.resolve()
    raise FileNotFoundError(
        "validation suite folder not found (it ships with the source checkout, not with the "
        "installed package); looked in: " + ", ".join(tried) + ". Run from a checkout of the "
        f"repository, pass --suite-dir PATH, or set {SUITE_ENV}."
    )


@dataclass(frozen=True)
class RegistryEntry:
    """A validation script that is not named ``claim*``/``validate*`` or needs an adapter.

    Parameters
    ----------
    name : str
        File stem in ``validation/``.
    adapter : str or None
        Name of an adapter in :data:`ADAPTERS` used instead of calling ``run`` directly.
    topic : str
        Item of issue #6 it covers (for the report).
    """

    name: str
    adapter: str | None = None
    topic: str = ""


#: Validation scripts written by other topics (issue #6 items), in report order. Entries whose
#: file does not exist yet are skipped by discovery.
REGISTRY: tuple[RegistryEntry, ...] = (
    RegistryEntry("mobility", topic="#6.1 mobility of a 1-D continuum front"),
    RegistryEntry("fourier_modes", topic="#6.2 claim 1: Fourier-mode decay"),
    RegistryEntry("front_circle", topic="#6.2 single circle against its ODE"),
    RegistryEntry("relaxation", topic="#6.2 relaxation of perturbed shapes"),
    RegistryEntry("ensemble_scaling", topic="#6.4 claims 3-4: circle-ensemble scaling"),
    RegistryEntry("topology_scenes", topic="topology events on hard scenes"),
    RegistryEntry("hybrid_vs_polygons", topic="circle/polygon hybrid against pure polygons"),
    RegistryEntry("hybrid_vs_ensemble", topic="circle/polygon hybrid against the circle ensemble"),
    RegistryEntry("stress_topology", topic="topology stress test"),
    RegistryEntry("coexistence_window", topic="#6.7 coexistence window"),
    RegistryEntry("fig12_upquench", topic="#6.6 Fig. 1 and Fig. 2 (up-quench)"),
)

_TOPICS = {
    "claim2_rmin": "#6.3 claim 2: minimum stable single-cluster radius",
    "claim34_polygons": "#6.4 claims 3-4: polygons against the circle ensemble",
    "claim5_hole_fate": "#6.5 claim 5: hole fate phase diagram",
    "claim8_sharp_vs_continuum": "#6.8 sharp interface against continuum",
}


def _order_key(stem: str) -> tuple:
    order = [e.name for e in REGISTRY]
    # issue order: mobility, fourier..., claim2, claim34, ensemble, claim5, fig12, coexistence, claim8
    issue_order = [
        "mobility",
        "fourier_modes",
        "front_circle",
        "relaxation",
        "claim2_rmin",
        "claim34_polygons",
        "ensemble_scaling",
        "claim5_hole_fate",
        "topology_scenes",
        "stress_topology",
        "hybrid_vs_polygons",
        "hybrid_vs_ensemble",
        "fig12_upquench",
        "coexistence_window",
        "claim8_sharp_vs_continuum",
    ]
    if stem in issue_order:
        return (0, issue_order.index(stem), stem)
    if stem in order:
        return (1, order.index(stem), stem)
    return (2, 0, stem)


def topic_of(stem: str) -> str:
    """Issue item a script covers (empty when unknown)."""
    for e in REGISTRY:
        if e.name == stem:
            return e.topic
    return _TOPICS.get(stem, "")


def discover_scripts(suite_dir: str | Path, only: Iterable[str] | None = None) -> list[Path]:
    """Validation scripts of the suite, in the order of issue #6.

    Parameters
    ----------
    suite_dir : path
        The ``validation/`` folder.
    only : iterable of str, optional
        Keep only these script names (file stems, with or without ``.py``); unknown names raise.

    Returns
    -------
    list of Path
        ``claim*.py`` and ``validate*.py`` files plus the :data:`REGISTRY` files that exist.
    """
    d = Path(suite_dir)
    reg = {e.name for e in REGISTRY}
    found = [
        p
        for p in d.glob("*.py")
        if not p.name.startswith("_")
        and (p.stem.startswith(("claim", "validate")) or p.stem in reg)
    ]
    found.sort(key=lambda p: _order_key(p.stem))
    return _keep_only(found, only, f"validation script in {d}")


def _keep_only(found: list[Path], only: Iterable[str] | None, what: str) -> list[Path]:
    """Filter ``found`` to the stems named in ``only`` (``.py`` optional); unknown names raise."""
    if only is None:
        return found
    wanted = [w[:-3] if w.endswith(".py") else w for w in only]
    stems = {p.stem for p in found}
    unknown = [w for w in wanted if w not in stems]
    if unknown:
        raise ValueError(
            f"only = {unknown!r}: no such {what}; available: " + ", ".join(sorted(stems))
        )
    return [p for p in found if p.stem in wanted]


#: File patterns of the benchmark scripts that ``sharpfront bench`` runs.
BENCH_PATTERNS = ("bench_*.py", "workprecision_*.py")


def discover_benchmarks(suite_dir: str | Path, only: Iterable[str] | None = None) -> list[Path]:
    """The ``bench_*.py`` and ``workprecision_*.py`` scripts of the suite (sorted by name),
    optionally filtered by stem."""
    found = sorted(p for pattern in BENCH_PATTERNS for p in Path(suite_dir).glob(pattern))
    return _keep_only(found, only, f"benchmark in {suite_dir}")


def load_script(path: str | Path):
    """Import a suite script as a module (its folder is put on ``sys.path`` for ``_common``)."""
    path = Path(path).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"validation script {str(path)!r} does not exist")
    folder = str(path.parent)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    name = f"sharpfront_validation_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


# -------------------------------------------------------------------------------- adapters
class NoClaims(Exception):
    """A script ran but reported no claims (it does not follow the protocol yet): "skipped"."""


def _adapter_main_json(module, quick: bool, out_dir: Path) -> list[Claim]:
    """For scripts with only ``main(argv)``: run it, then read claims from JSON it wrote.

    ``main`` is called with ``--out DIR [--quick]``; a main that rejects ``--out`` (argparse
    exit status 2) is called again with ``[--quick]`` alone. Claims are read from any JSON file
    holding a ``"claims"`` list in ``out_dir`` or in the script's default folder
    ``validation/out/<name>/``. A script that reports no claims raises :class:`NoClaims`.
    """

    def call(argv):
        try:
            module.main(argv)
        except SystemExit as exc:
            if exc.code not in (0, None, 1):
                return exc.code
        return 0

    q = ["--quick"] if quick else []
    if call(["--out", str(out_dir)] + q) == 2:
        code = call(q)
        if code not in (0, None):
            raise RuntimeError(f"{module.__name__}: main({q}) exited with status {code}")
    claims = []
    folders = [out_dir, Path(module.__file__).resolve().parent / "out" / Path(module.__file__).stem]
    for folder in dict.fromkeys(folders):
        for p in sorted(Path(folder).glob("*.json")):
            try:
                data = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(data, dict) and "claims" in data:
                claims.extend(_coerce_claims(data["claims"], str(p)))
    if not claims:
        raise NoClaims(
            f"{Path(module.__file__).name} has no run(quick, out_dir) and its main() wrote no "
            "JSON with a 'claims' list: it ran, but reports nothing to check "
            "(docs/validation-protocol.md)"
        )
    return claims


#: Adapters for scripts whose entry point differs from ``run(quick, out_dir) -> list[Claim]``.
ADAPTERS: dict[str, Callable] = {"main_json": _adapter_main_json}


def _call_run(module, quick: bool, out_dir: Path, stem: str) -> list[Claim]:
    entry = next((e for e in REGISTRY if e.name == stem), None)
    if entry is not None and entry.adapter:
        return ADAPTERS[entry.adapter](module, quick, out_dir)
    run = getattr(module, "run", None)
    if run is None:
        if hasattr(module, "main"):
            return _adapter_main_json(module, quick, out_dir)
        raise TypeError(f"{stem}: defines neither run(quick, out_dir) nor main()")
    try:
        res = run(quick=quick, out_dir=out_dir)
    except TypeError as exc:
        if "unexpected keyword" not in str(exc):
            raise
        res = run(quick, out_dir)
    return _coerce_claims(res, stem)


def _resolve_figures(claims: list[Claim], out_dir: Path) -> list[Claim]:
    out = []
    for c in claims:
        figs = tuple(str(f if Path(f).is_absolute() else (out_dir / f)) for f in c.figures)
        out.append(dataclasses.replace(c, figures=figs))
    return out


def run_script_inprocess(path: str | Path, quick: bool, out_dir: str | Path) -> ScriptResult:
    """Run one script in this process; exceptions become ``status="error"``."""
    path = Path(path)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        module = load_script(path)
        claims = _resolve_figures(_call_run(module, quick, out_dir, path.stem), out_dir)
        status, message = "ok", ""
        if not claims:
            status, message = "error", "the script returned no claims"
    except NoClaims as exc:
        claims, status, message = [], "skipped", str(exc)
    except Exception:  # noqa: BLE001 - every failure of a script is reported, not raised
        claims, status = [], "error"
        message = traceback.format_exc(limit=8)[-4000:]
    return ScriptResult(
        script=path.stem,
        path=str(path),
        status=status,
        claims=claims,
        runtime_s=time.perf_counter() - t0,
        out_dir=str(out_dir),
        message=message,
    )


def run_script(
    path: str | Path,
    quick: bool,
    out_dir: str | Path,
    timeout: float | None = None,
    python: str | None = None,
) -> ScriptResult:
    """Run one script in a fresh Python process (isolated from crashes; ``timeout`` in seconds).

    The child writes its :class:`ScriptResult` as JSON (``out_dir/_result.json``); its stdout and
    stderr go to ``out_dir/log.txt``.
    """
    path = Path(path).resolve()
    out_dir = Path(out_dir).resolve()
    if timeout is not None and not (timeout > 0):
        raise ValueError(f"timeout = {timeout!r}; allowed range: timeout > 0 seconds or None")
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    result_file = out_dir / "_result.json"
    cmd = [
        python or sys.executable,
        "-m",
        "sharpfront.validation_suite",
        "worker",
        str(path),
        "--out",
        str(out_dir),
        "--result",
        str(result_file),
    ] + (["--quick"] if quick else [])
    t0 = time.perf_counter()
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    with open(out_dir / "log.txt", "w") as log:
        try:
            proc = subprocess.run(
                cmd, stdout=log, stderr=subprocess.STDOUT, timeout=timeout, env=env
            )
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            rc = None
    elapsed = time.perf_counter() - t0
    if rc is None:
        return ScriptResult(
            path.stem, str(path), "timeout", [], elapsed, str(out_dir),
            f"killed after {timeout} s (log: {out_dir / 'log.txt'})",
        )  # fmt: skip
    if result_file.exists():
        res = ScriptResult.from_dict(json.loads(result_file.read_text()))
        res.runtime_s = elapsed
        return res
    tail = (out_dir / "log.txt").read_text()[-3000:]
    return ScriptResult(
        path.stem, str(path), "error", [], elapsed, str(out_dir),
        f"worker exited with status {rc} without a result; log tail:\n{tail}",
    )  # fmt: skip


def run_suite(
    scripts: Sequence[str | Path],
    quick: bool,
    out_root: str | Path,
    timeout: float | None = None,
    isolate: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[ScriptResult]:
    """Run every script (one after the other) and return their results.

    Parameters
    ----------
    scripts : sequence of path
    quick : bool
        Quick mode (each script decides what it trims; the quick suite should take a few minutes).
    out_root : path
        Each script writes into ``out_root/<script-name>/``.
    timeout : float, optional
        Per-script limit in seconds (only with ``isolate``).
    isolate : bool
        Run each script in its own process (default) or in this one.
    progress : callable, optional
        Called with a one-line message before and after each script.
    """
    out_root = Path(out_root)
    results = []
    for p in scripts:
        p = Path(p)
        if progress:
            progress(f"running {p.stem}{' (quick)' if quick else ''} ...")
        od = out_root / p.stem
        if isolate:
            r = run_script(p, quick, od, timeout=timeout)
        else:
            r = run_script_inprocess(p, quick, od)
        results.append(r)
        if progress:
            n_ok = sum(c.passed for c in r.claims)
            progress(
                f"  {p.stem}: {r.status}, {n_ok}/{len(r.claims)} claims passed, "
                f"{r.runtime_s:.1f} s" + (f"\n{_indent(r.message)}" if r.message else "")
            )
    return results


def _indent(s: str, pad: str = "    ") -> str:
    return "\n".join(pad + line for line in s.rstrip().splitlines())


# -------------------------------------------------------------------------------- benchmarks
@dataclass
class BenchResult:
    """One benchmark script's run: its status and every JSON document it wrote."""

    script: str
    path: str
    status: str
    runtime_s: float
    out_dir: str
    data: dict = field(default_factory=dict)  # json file name -> parsed content
    figures: list[str] = field(default_factory=list)
    message: str = ""

    def to_dict(self) -> dict:
        return to_jsonable(dataclasses.asdict(self))


def run_benchmarks(
    scripts: Sequence[str | Path],
    quick: bool,
    out_root: str | Path,
    timeout: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[BenchResult]:
    """Run each ``bench_*.py`` as ``python SCRIPT [--quick] --out out_root/<name>`` and collect
    the JSON files and PNGs it wrote there."""
    out_root = Path(out_root).resolve()
    results = []
    for p in scripts:
        p = Path(p).resolve()
        od = out_root / p.stem
        if od.exists():
            shutil.rmtree(od)
        od.mkdir(parents=True)
        cmd = [sys.executable, str(p), "--out", str(od)] + (["--quick"] if quick else [])
        if progress:
            progress(f"running {p.stem}{' (quick)' if quick else ''} ...")
        env = dict(os.environ)
        env.setdefault("MPLBACKEND", "Agg")
        t0 = time.perf_counter()
        with open(od / "log.txt", "w") as log:
            try:
                rc = subprocess.run(
                    cmd, stdout=log, stderr=subprocess.STDOUT, timeout=timeout, env=env,
                    cwd=str(p.parent.parent),
                ).returncode  # fmt: skip
            except subprocess.TimeoutExpired:
                rc = None
        elapsed = time.perf_counter() - t0
        data, bad = {}, []
        # the benchmark's own JSON lies at the top of its folder (nested folders hold run data)
        jfiles = sorted(od.glob("*.json")) or sorted(od.rglob("*.json"))
        for jf in jfiles:
            try:
                data[str(jf.relative_to(od))] = json.loads(jf.read_text())
            except ValueError:
                bad.append(jf.name)
        figs = [str(f) for f in sorted(od.glob("*.png"))]
        if rc is None:
            status, msg = "timeout", f"killed after {timeout} s"
        elif rc != 0:
            status = "error"
            msg = f"exit status {rc}; log tail:\n" + (od / "log.txt").read_text()[-2000:]
        elif not data:
            status, msg = "error", "the benchmark wrote no JSON into its --out folder"
        else:
            status, msg = "ok", ""
        if bad:
            msg = _join(msg, f"unreadable JSON: {', '.join(bad)}")
        r = BenchResult(p.stem, str(p), status, elapsed, str(od), data, figs, msg)
        results.append(r)
        if progress:
            progress(
                f"  {p.stem}: {status}, {elapsed:.1f} s" + (f"\n{_indent(msg)}" if msg else "")
            )
    return results


# -------------------------------------------------------------------------------- reporting
def machine_info() -> dict:
    """Date, host and software versions for reports (no personal data beyond the node name)."""
    info = {
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or _cpu_model(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
    }
    for mod in ("numpy", "scipy", "numba", "shapely", "matplotlib"):
        try:
            from importlib.metadata import version

            info[mod] = version(mod)
        except Exception:  # noqa: BLE001
            info[mod] = "not installed"
    try:
        from . import __version__

        info["sharpfront"] = __version__
    except ImportError:  # pragma: no cover
        pass
    info["git_commit"] = _git_commit()
    return info


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _git_commit() -> str:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def write_json(
    results: Sequence[ScriptResult], path: str | Path, quick: bool | None = None
) -> Path:
    """Write the suite's results (with machine info) as one JSON document."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "machine": machine_info(),
        "quick": quick,
        "passed": bool(results) and not any(r.failed for r in results),
        "skipped": [r.script for r in results if r.status == "skipped"],
        "results": [r.to_dict() for r in results],
    }
    path.write_text(json.dumps(to_jsonable(doc), indent=2))
    return path


def read_results_json(path: str | Path) -> list[ScriptResult]:
    """Read the results written by :func:`write_json`."""
    doc = json.loads(Path(path).read_text())
    return [ScriptResult.from_dict(d) for d in doc["results"]]


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
            return f"{v:.4g}"
        return f"{v:.6g}"
    return str(v).replace("|", "\\|").replace("\n", " ")


def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def write_report(
    results: Sequence[ScriptResult],
    path: str | Path,
    quick: bool,
    figures_dir: str | Path | None = None,
    title: str = "sharpfront validation report",
    command: str = "",
    notes: str = "",
) -> Path:
    """Write the Markdown report: date, machine, summary and per-claim tables, embedded figures.

    Parameters
    ----------
    results : sequence of ScriptResult
    path : path
        The Markdown file.
    quick : bool
        Whether it was a quick run (stated in the header).
    figures_dir : path, optional
        Copy every figure there (e.g. next to a committed report, since ``validation/out`` is
        git-ignored) and link the copies; by default the figures are linked where they are.
    title, command : str
        Header and the command that produced the report.
    notes : str
        Free text added under the header (e.g. which scripts ran in which mode).
    """
    path = Path(path).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    if figures_dir is not None:
        figures_dir = Path(figures_dir).resolve()
        figures_dir.mkdir(parents=True, exist_ok=True)
    m = machine_info()
    n_claims = sum(len(r.claims) for r in results)
    n_pass = sum(c.passed for r in results for c in r.claims)
    ok = bool(results) and not any(r.failed for r in results)
    lines = [
        f"# {title}",
        "",
        f"- Date: {m['date_utc']}"
        + (f", sharpfront commit `{m['git_commit']}`" if m["git_commit"] else ""),
        f"- Machine: {m['processor']} ({m['cpu_count']} logical CPUs), {m['platform']}",
        f"- Software: Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, "
        f"numba {m['numba']}, shapely {m['shapely']}, matplotlib {m['matplotlib']}",
        f"- Mode: {'quick (reduced resolution / fewer cases)' if quick else 'full'}",
    ]
    if command:
        lines.append(f"- Command: `{command}`")
    if notes:
        lines.append(f"- Note: {notes}")
    lines += [
        f"- Result: **{'ALL PASSED' if ok else 'FAILURES'}** — {n_pass}/{n_claims} claims passed "
        f"in {len(results)} scripts, {sum(r.runtime_s for r in results):.0f} s in total",
        "",
        "## Summary",
        "",
        "| script | issue item | status | claims passed | runtime [s] |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        npass = sum(c.passed for c in r.claims)
        status = r.status if r.status != "ok" else ("pass" if r.passed else "FAIL")
        lines.append(
            f"| [{r.script}](#{_anchor(r.script)}) | {_md_cell(topic_of(r.script))} | {status} | "
            f"{npass}/{len(r.claims)} | {r.runtime_s:.1f} |"
        )
    lines += ["", "## Claims", ""]
    lines += [
        "| script | claim | measured | expected | tolerance | result |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        for c in r.claims:
            lines.append(
                f"| {r.script} | {_md_cell(c.name)} | {_fmt(c.measured)} | {_fmt(c.expected)} | "
                f"{_fmt(c.tolerance)} | {'pass' if c.passed else '**FAIL**'} |"
            )
        if r.status == "skipped":
            lines.append(f"| {r.script} | (reports no claims) | | | | skipped |")
        elif r.status != "ok":
            lines.append(f"| {r.script} | (script {r.status}) | | | | **{r.status.upper()}** |")
    for r in results:
        lines += ["", f"## {r.script}", ""]
        if topic_of(r.script):
            lines += [f"*{topic_of(r.script)}* — `{Path(r.path).name}`, {r.runtime_s:.1f} s", ""]
        if r.status != "ok":
            lines += [f"**{r.status}**:", "", "```", r.message.rstrip(), "```", ""]
        seen = set()
        for c in r.claims:
            mark = "pass" if c.passed else "**FAIL**"
            tol = "" if c.tolerance is None else f", tolerance {_fmt(c.tolerance)}"
            lines.append(f"- {mark} — **{_md_cell(c.name)}**: measured {_fmt(c.measured)}, "
                         f"expected {_fmt(c.expected)}{tol}.  ")  # fmt: skip
            if c.details:
                lines.append(f"  {c.details}")
        for c in r.claims:
            for f in c.figures:
                if f in seen:
                    continue
                seen.add(f)
                fp = Path(f)
                if not fp.exists():
                    lines.append(f"\n(missing figure: `{f}`)")
                    continue
                if figures_dir is not None:
                    dest = figures_dir / f"{r.script}__{fp.name}"
                    shutil.copyfile(fp, dest)
                    fp = dest
                rel = os.path.relpath(fp, path.parent)
                lines += ["", f"![{r.script}: {fp.stem}]({Path(rel).as_posix()})"]
    lines.append("")
    path.write_text("\n".join(lines))
    return path


def _anchor(s: str) -> str:
    return "".join(ch for ch in s.lower() if ch.isalnum() or ch in "-_ ").replace(" ", "-")


def _flatten(d, prefix="") -> list[tuple[str, object]]:
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(d, list) and d and all(isinstance(x, _NUMBER) for x in d) and len(d) <= 8:
        out.append((prefix, ", ".join(_fmt(float(x)) for x in d)))
    elif isinstance(d, list):
        out.append((prefix, f"[{len(d)} entries]"))
    else:
        out.append((prefix, d))
    return out


def _table_rows(doc) -> list[dict] | None:
    """A list of flat dicts inside a bench JSON ("rows", "results", "cases" or "table")."""
    if isinstance(doc, list) and doc and all(isinstance(x, dict) for x in doc):
        return doc
    if isinstance(doc, dict):
        for key in ("rows", "results", "cases", "table", "timings"):
            v = doc.get(key)
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                return v
    return None


def write_bench_report(
    results: Sequence[BenchResult],
    path: str | Path,
    quick: bool,
    figures_dir: str | Path | None = None,
    title: str = "sharpfront performance",
    command: str = "",
) -> Path:
    """Write a ``docs/performance.md``-style Markdown summary of the benchmark runs.

    Each benchmark's JSON is shown as a table when it holds a list of flat records under
    ``rows`` / ``results`` / ``cases`` / ``table`` / ``timings`` (one column per key), and the
    remaining scalar entries as a key/value list; PNGs are embedded.
    """
    path = Path(path).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    if figures_dir is not None:
        figures_dir = Path(figures_dir).resolve()
        figures_dir.mkdir(parents=True, exist_ok=True)
    m = machine_info()
    lines = [
        f"# {title}",
        "",
        f"- Date: {m['date_utc']}"
        + (f", sharpfront commit `{m['git_commit']}`" if m["git_commit"] else ""),
        f"- Machine: {m['processor']} ({m['cpu_count']} logical CPUs), {m['platform']}",
        f"- Software: Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}",
        f"- Mode: {'quick' if quick else 'full'}",
    ]
    if command:
        lines.append(f"- Command: `{command}`")
    lines += ["", "| benchmark | status | runtime [s] |", "|---|---|---|"]
    for r in results:
        lines.append(f"| {r.script} | {r.status} | {r.runtime_s:.1f} |")
    for r in results:
        lines += ["", f"## {r.script}", ""]
        if r.message:
            lines += ["```", r.message.rstrip(), "```", ""]
        for name, doc in r.data.items():
            lines += [f"`{name}`:", ""]
            rows = _table_rows(doc)
            if rows:
                flat = [dict(_flatten(x)) for x in rows]
                cols = list(dict.fromkeys(k for f in flat for k in f))
                lines.append("| " + " | ".join(_md_cell(c) for c in cols) + " |")
                lines.append("|" + "---|" * len(cols))
                for f in flat:
                    lines.append("| " + " | ".join(_fmt(f.get(c)) for c in cols) + " |")
                lines.append("")
            rest = doc
            if isinstance(doc, dict):
                rest = {
                    k: v
                    for k, v in doc.items()
                    if k != "_machine" and not (rows and _table_rows({k: v}) is not None)
                }
            if isinstance(rest, dict):
                for k, v in _flatten(rest):
                    lines.append(f"- {_md_cell(k)}: {_fmt(v)}")
                lines.append("")
        for f in r.figures:
            fp = Path(f)
            if figures_dir is not None:
                dest = figures_dir / f"{r.script}__{fp.name}"
                shutil.copyfile(fp, dest)
                fp = dest
            rel = os.path.relpath(fp, path.parent)
            lines += [f"![{r.script}: {fp.stem}]({Path(rel).as_posix()})", ""]
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------------- worker entry
def _worker(argv: Sequence[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m sharpfront.validation_suite worker")
    ap.add_argument("script")
    ap.add_argument("--out", required=True)
    ap.add_argument("--result", required=True)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    res = run_script_inprocess(a.script, a.quick, a.out)
    Path(a.result).write_text(json.dumps(to_jsonable(res.to_dict()), indent=2))
    for c in res.claims:
        print(f"[{'pass' if c.passed else 'FAIL'}] {c.name}: measured {_fmt(c.measured)}, "
              f"expected {_fmt(c.expected)}")  # fmt: skip
    if res.message:
        print(res.message)
    return 0


if __name__ == "__main__":  # pragma: no cover
    if len(sys.argv) > 1 and sys.argv[1] == "worker":
        # Use the importable module (not this __main__ copy) so that Claim is one class.
        from sharpfront.validation_suite import _worker as _w

        sys.exit(_w(sys.argv[2:]))
    print("usage: python -m sharpfront.validation_suite worker SCRIPT --out DIR --result FILE")
    sys.exit(2)
