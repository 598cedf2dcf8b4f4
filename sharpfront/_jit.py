"""The one place that sets the numba jit policy.

Kernels are private, top-level and cached. ``fastmath`` uses the safe subset (no ``nnan``/``ninf``)
so NaN checks in kernels keep working, and no ``reassoc``: with it, the code a process compiles and
the code it later loads from numba's cache rounded differently (measured: the same coarsening scene
gave other event times, and other step and event counts, in the first run after the cache was
emptied than in every later run; tests/test_reproducible.py). Without it the two agree bit for bit
and the tracker measured no slower. The circle ensemble's kernels opt back in
(:data:`FASTMATH_REASSOC`: 1.5x faster at 10^6 circles; compiled and cached runs agree there, tested
too; its canonical sums are compiled without fastmath). numba itself is imported only when a kernel
module is.
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}
FASTMATH_REASSOC = FASTMATH | {"reassoc"}


def njit(*args, **kwargs):
    """``numba.njit`` with the project policy: ``cache=True``, safe fastmath, no Python fallback."""
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", FASTMATH)
    kwargs.setdefault("error_model", "numpy")
    return numba.njit(*args, **kwargs)
