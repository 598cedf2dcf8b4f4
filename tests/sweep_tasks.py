"""Importable task functions for tests/test_sweep.py.

Worker processes import this module by name (``sweep_tasks``): forked pool workers inherit
``sys.path`` (pytest puts ``tests/`` on it), and the Dask test puts ``tests/`` on ``PYTHONPATH``
before starting its workers.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sharpfront import Params


def noisy_mean(
    params, seed, out_dir, *, n=200, fail_file=None, crash_file=None, interrupt_file=None,
    bad_L=None,
):  # fmt: skip
    """Mean of ``n`` normal samples scaled by L; raises / kills the worker on demand.

    ``bad_L``: for this L, raise ValueError if ``fail_file`` exists, kill the worker process
    (``os._exit``) if ``crash_file`` exists, raise KeyboardInterrupt if ``interrupt_file`` exists.
    """
    L = params.L if isinstance(params, Params) else float(params["L"])
    if bad_L is not None and L == bad_L:
        if interrupt_file is not None and Path(interrupt_file).exists():
            raise KeyboardInterrupt
        if crash_file is not None and Path(crash_file).exists():
            os._exit(17)
        if fail_file is not None and Path(fail_file).exists():
            raise ValueError(f"planned failure at L = {L}")
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n) * L
    np.save(Path(out_dir) / "samples.npy", x)
    return {"mean": float(x.mean()), "first": x[0], "n": n, "sum_sq": np.float64(x @ x)}


def echo(arg, seed, out_dir, **kwargs):
    """Return what the task received (to check how arguments are built)."""
    (Path(out_dir) / "arg.json").write_text(json.dumps(arg if isinstance(arg, dict) else {}))
    if isinstance(arg, Params):
        arg = {"params": {k: getattr(arg, k) for k in ("n_star", "C", "eps", "L")}}
    return {"arg": arg, "seed": seed, "kwargs": kwargs, "out_name": Path(out_dir).name}


def not_a_dict(arg, seed, out_dir):
    """A task returning the wrong type (recorded as failed)."""
    return [1, 2, 3]


def non_finite(arg, seed, out_dir):
    """Figures that are honestly not finite (a failed fit, a diverging time)."""
    return {"fit": float("nan"), "t_blowup": np.inf, "ok_value": 1.0}
