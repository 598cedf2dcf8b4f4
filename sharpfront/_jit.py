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

Cache freshness: numba keys a function's cache on its own source file only, so a cached caller is
not recompiled when a kernel it calls *in another file* changes (it keeps the old machine code:
measured, a source checkout's stale cache gave 2265 instead of 2285 steps on the 10^4 coarsening
run). :func:`njit` therefore also keys every kernel's cache index on the contents of all kernel
modules of the package (:func:`kernel_sources_digest`): editing any of them recompiles every kernel
once, and nothing else does.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}
FASTMATH_REASSOC = FASTMATH | {"reassoc"}


def sources_digest(paths) -> str:
    """SHA-1 hex digest of the contents of ``paths`` (in the order given; a missing file counts
    as empty, so a deleted module changes the digest too)."""
    h = hashlib.sha1()
    for p in paths:
        p = Path(p)
        h.update(p.name.encode() + b"\0")
        try:
            h.update(p.read_bytes())
        except FileNotFoundError:
            pass
        h.update(b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def kernel_sources_digest() -> str:
    """:func:`sources_digest` of the package's kernel modules (every ``sharpfront/*.py`` that
    imports :func:`njit` from this module) and of this module. Computed once per process."""
    here = Path(__file__).resolve().parent
    uses = ("from ._jit import", "from sharpfront._jit import")
    paths = sorted(
        p
        for p in here.glob("*.py")
        if p.name == "_jit.py" or any(u in p.read_text(encoding="utf-8") for u in uses)
    )
    return sources_digest(paths)


def with_source_stamp(dispatcher, digest: str):
    """Key ``dispatcher``'s cache index on ``digest`` as well as on its own source file: a cached
    entry written under another digest is treated as stale and recompiled (then overwritten).
    Returns ``dispatcher``. A dispatcher without a cache (``cache=False``) is returned as is."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = (cache_file._source_stamp, digest)
    return dispatcher


def njit(*args, **kwargs):
    """``numba.njit`` with the project policy: ``cache=True`` keyed on all kernel sources
    (module docstring), safe fastmath, no Python fallback. Used as ``@njit`` or
    ``@njit(option=...)``."""
    kwargs.setdefault("cache", True)
    kwargs.setdefault("fastmath", FASTMATH)
    kwargs.setdefault("error_model", "numpy")
    cache = kwargs["cache"]

    def stamped(dispatcher):
        return with_source_stamp(dispatcher, kernel_sources_digest()) if cache else dispatcher

    if len(args) == 1 and callable(args[0]):  # bare @njit
        return stamped(numba.njit(**kwargs)(args[0]))
    decorate = numba.njit(*args, **kwargs)
    return lambda func: stamped(decorate(func))
