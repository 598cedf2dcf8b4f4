"""The one place that sets the numba jit policy.

Kernels are private, top-level and cached. ``fastmath`` uses the safe subset (no ``nnan``/``ninf``)
so NaN checks in kernels keep working. numba itself is imported only when a kernel module is.
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


def njit(*args, **kwargs):
    """``numba.njit`` with the project policy: ``cache=True``, safe fastmath, no Python fallback."""
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", FASTMATH)
    kwargs.setdefault("error_model", "numpy")
    return numba.njit(*args, **kwargs)
