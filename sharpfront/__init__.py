"""sharpfront: sharp-interface coarsening of electrostatically driven granular media.

The public API is small; heavy pieces (numba kernels, matplotlib) load on first use, so
``import sharpfront`` stays fast.
"""

from __future__ import annotations

import importlib

from .params import NU, Params, coexistence_window, naive_coexistence_window

__version__ = "0.1.0"

# name -> module that defines it; resolved lazily on first attribute access.
_LAZY = {
    "CircleEnsemble": "sharpfront.ensemble",
    "EnsembleResult": "sharpfront.ensemble",
    "FrontState": "sharpfront.front",
    "Simulation": "sharpfront.simulation",
    "SimulationResult": "sharpfront.simulation",
    "check_front": "sharpfront.validity",
    "Topology": "sharpfront.topology",
    "ContinuumSolver": "sharpfront.continuum",
    "front_from_field": "sharpfront.contour",
    "run_scene": "sharpfront.runner",
    "resume": "sharpfront.runner",
    "load_scene": "sharpfront.scenefile",
    # sharpfront.sweep is both the function and (after its import) the module, which is callable.
    "sweep": "sharpfront.sweep",
}
_LAZY_MODULES = {
    "scenes",
    "reference",
    "continuum",
    "contour",
    "geometry",
    "hybrid",
    "plotting",
    "trackers",
    "storage",
    "topology",
    "runner",
    "scenefile",
    "events",
}

__all__ = [
    "NU",
    "Params",
    "coexistence_window",
    "naive_coexistence_window",
    "__version__",
    *sorted(_LAZY),
    *sorted(_LAZY_MODULES),
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _LAZY_MODULES:
        return importlib.import_module(f"sharpfront.{name}")
    raise AttributeError(f"module 'sharpfront' has no attribute {name!r}")


def __dir__():
    return __all__
