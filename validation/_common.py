"""Shared protocol and helpers of the validation scripts (see docs/validation-protocol.md).

Every validation script ``validation/<name>.py`` defines

.. code-block:: python

    from pathlib import Path
    from _common import Claim, figure_path, script_main, write_json

    def run(quick: bool, out_dir: Path) -> list[Claim]:
        ...                      # measure; quick=True must finish in well under a minute or two
        fig.savefig(figure_path(out_dir, "decay_rates"))
        write_json(out_dir, "decay_rates", {"params": ..., "rows": [...]})
        return [Claim.check("decay rate of mode 3", measured, expected, 0.01, rel=True,
                            figures=[figure_path(out_dir, "decay_rates")],
                            details="circle R=40, spacing 0.5, dt 0.05, area closure")]

    if __name__ == "__main__":
        raise SystemExit(script_main(run, __file__))

* ``run`` returns a list of :class:`Claim` (``name, measured, expected, tolerance, passed,
  figures, details``). Build them with ``Claim.check`` (``|m - e| <= tol``, or ``<= tol |e|`` with
  ``rel=True``), ``Claim.within`` (``lo <= m <= hi``) or ``Claim.holds`` (a boolean condition plus
  the numbers that decide it), so that ``passed`` is computed, never typed in.
* Everything the script writes goes into ``out_dir`` (``validation/out/<name>/`` by default,
  git-ignored): PNG figures and JSON with the raw numbers (:func:`write_json` handles numpy).
* ``quick=True`` is the mode of ``sharpfront validate --quick`` and of the slow test: fewer cases
  and coarser resolution, same claims where possible (state what was trimmed in ``details``).
* Benchmarks (``bench_*.py``) are run by ``sharpfront bench`` as
  ``python validation/bench_X.py [--quick] --out DIR``: they print their figures and write JSON
  (preferably ``{"rows": [{...flat record...}, ...], ...}``) and PNGs into ``DIR``;
  :func:`bench_main` gives them the same CLI.

``script_main`` gives each script the CLI ``python validation/<name>.py [--quick] [--out DIR]``:
it runs ``run``, prints a table of the claims, writes ``claims.json`` into the output folder and
exits with status 1 if any claim failed.

This module re-exports the package's :mod:`sharpfront.validation_suite` pieces so scripts need
only ``from _common import ...`` (the runner puts this folder on ``sys.path``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

from sharpfront.validation_suite import Claim, machine_info, to_jsonable  # noqa: E402

__all__ = [
    "Claim",
    "SUITE_DIR",
    "default_out_dir",
    "figure_path",
    "write_json",
    "script_main",
    "bench_main",
    "timer",
    "machine_info",
    "to_jsonable",
    "print_claims",
    "front_display",
]

#: This folder (``validation/``).
SUITE_DIR = Path(__file__).resolve().parent


def front_display(front, circles=None) -> dict:
    """Snapshot dict of a FrontState plus its signed circles, as
    :func:`sharpfront.plotting.plot_front` reads it (``front_*`` and ``circle_*`` arrays)."""
    import numpy as np

    d = {
        "front_points": front.points,
        "front_offsets": front.offsets,
        "front_winding": front.winding,
        "front_background": np.int64(front.background),
        "L": np.float64(front.L),
    }
    if circles is not None and len(circles["radii"]):
        d.update(
            circle_centers=circles["centers"],
            circle_radii=circles["radii"],
            circle_sign=circles["sign"],
        )
    return d


def default_out_dir(script_file: str | Path) -> Path:
    """``validation/out/<script-name>/`` for a script file (created)."""
    d = SUITE_DIR / "out" / Path(script_file).stem
    d.mkdir(parents=True, exist_ok=True)
    return d


def figure_path(out_dir: str | Path, name: str) -> Path:
    """Path of a PNG figure ``out_dir/<name>.png`` (``name`` without extension)."""
    name = name[:-4] if name.endswith(".png") else name
    return Path(out_dir) / f"{name}.png"


def write_json(out_dir: str | Path, name: str, data) -> Path:
    """Write ``data`` (numpy arrays/scalars allowed) to ``out_dir/<name>.json``; returns the path.

    Machine info and the UTC date are added under ``"_machine"`` when ``data`` is a dict.
    """
    name = name[:-5] if name.endswith(".json") else name
    out = Path(out_dir) / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = to_jsonable(data)
    if isinstance(doc, dict) and "_machine" not in doc:
        doc["_machine"] = machine_info()
    out.write_text(json.dumps(doc, indent=2))
    return out


def coarsening_simulation(n0: int, vanish: str = "ode", local_checks: bool = True):
    """The polygon tracker's coarsening benchmark scene (validation/bench_topology.py): ``n0``
    random non-overlapping circles, radii uniform in [2.5, 4.5], rims >= 2 apart, area fraction
    0.2, n* = 0.2, C = 0.3125, eps = 0.3, area closure, spacing 1, ``Topology()`` defaults but
    ``local_checks``, ``model="polygons"``, circle vanishing ``vanish`` (seed 44). Returns the
    :class:`~sharpfront.Simulation` at t = 0."""
    import math

    import numpy as np

    from sharpfront import Params, Simulation, scenes
    from sharpfront.topology import Topology

    rng = np.random.default_rng(44)
    radii = rng.uniform(2.5, 4.5, n0)
    L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
    front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
    return Simulation(
        front, Params(0.2, 0.3125, 0.3, L), closure="area", spacing=1.0,
        topology=Topology(local_checks=local_checks), vanish=vanish, model="polygons",
    )  # fmt: skip


@contextmanager
def counting_marker_steps():
    """``with counting_marker_steps() as count: ...`` then ``count[0]`` is the number of
    marker-steps the compiled stepper computed inside the block (steps of every
    ``StepperState.advance`` call times its markers, trial steps included)."""
    from sharpfront.stepper import StepperState

    count = [0]
    advance = StepperState.advance

    def counted(self, dt, n_steps, **kw):
        r = advance(self, dt, n_steps, **kw)
        count[0] += r[0] * self.X.shape[0]
        return r

    StepperState.advance = counted
    try:
        yield count
    finally:
        StepperState.advance = advance


@contextmanager
def timer():
    """``with timer() as t: ...`` then ``t()`` is the elapsed wall time in seconds."""
    t0 = time.perf_counter()
    t1 = None

    def elapsed():
        return (time.perf_counter() if t1 is None else t1) - t0

    try:
        yield elapsed
    finally:
        t1 = time.perf_counter()


def print_claims(claims, file=sys.stdout) -> None:
    """Print a short table of claims."""
    for c in claims:
        print(
            f"[{'pass' if c.passed else 'FAIL'}] {c.name}: measured {c.measured!s}, "
            f"expected {c.expected!s}, tolerance {c.tolerance!s}",
            file=file,
        )
        if c.details:
            print(f"       {c.details}", file=file)


def _parser(script_file, description) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=f"python validation/{Path(script_file).name}", description=description
    )
    ap.add_argument("--quick", action="store_true", help="reduced cases/resolution (quick suite)")
    ap.add_argument(
        "--out",
        default=None,
        help=f"output folder (default validation/out/{Path(script_file).stem}/)",
    )
    return ap


def script_main(
    run: Callable, script_file: str | Path, argv=None, description: str | None = None
) -> int:
    """CLI of a validation script: run, print the claims, write ``claims.json``; status 1 on a
    failed claim."""
    a = _parser(script_file, description).parse_args(argv)
    out = Path(a.out) if a.out else default_out_dir(script_file)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    claims = list(run(quick=a.quick, out_dir=out))
    elapsed = time.perf_counter() - t0
    print_claims(claims)
    write_json(
        out,
        "claims",
        {
            "script": Path(script_file).stem,
            "quick": a.quick,
            "runtime_s": elapsed,
            "claims": [c.to_dict() for c in claims],
        },
    )
    print(f"{sum(c.passed for c in claims)}/{len(claims)} claims passed in {elapsed:.1f} s; "
          f"output in {out}")  # fmt: skip
    return 0 if claims and all(c.passed for c in claims) else 1


def bench_main(
    bench: Callable, script_file: str | Path, argv=None, description: str | None = None
) -> int:
    """CLI of a benchmark script: ``bench(quick, out_dir) -> dict`` is run, its dict written to
    ``out_dir/<script-name>.json`` (with machine info) and printed."""
    a = _parser(script_file, description).parse_args(argv)
    out = Path(a.out) if a.out else default_out_dir(script_file)
    out.mkdir(parents=True, exist_ok=True)
    data = bench(quick=a.quick, out_dir=out)
    p = write_json(out, Path(script_file).stem, data)
    print(json.dumps(to_jsonable(data), indent=2)[:5000])
    print(f"wrote {p}")
    return 0
