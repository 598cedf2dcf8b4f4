"""The jit policy's cache keying (sharpfront._jit): a cached caller is recompiled when a kernel it
calls in *another* file changes. numba alone keeps the stale machine code (the first test shows
that it does, so the second one tests something that can fail)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

CALLEE = """
import numba
@numba.njit(cache=True)
def g(x):
    return x + {inc}
"""

CALLER = """
import sys, numba
sys.path.insert(0, {root!r})
from sharpfront._jit import sources_digest, with_source_stamp
from callee import g

def f_py(x):
    return g(x) * 2.0

f = numba.njit(cache=True)(f_py)
if {stamped}:
    here = {here!r}
    f = with_source_stamp(f, sources_digest([here + "/caller.py", here + "/callee.py"]))
print(f(1.0), f.stats.cache_hits.get(f.signatures[0], 0) if f.signatures else 0)
"""


def _run(dirpath: Path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(dirpath / "cache"))
    out = subprocess.run(
        [sys.executable, "caller.py"], cwd=dirpath, env=env, capture_output=True, text=True,
        timeout=120, check=True,
    )  # fmt: skip
    value, hits = out.stdout.split()
    return float(value), int(hits)


def _scene(tmp_path: Path, stamped: bool) -> Path:
    d = tmp_path / ("stamped" if stamped else "plain")
    d.mkdir()
    root = str(Path(__file__).resolve().parents[1])
    (d / "callee.py").write_text(CALLEE.format(inc="1.0"))
    (d / "caller.py").write_text(
        textwrap.dedent(CALLER).format(root=root, stamped=stamped, here=str(d))
    )
    return d


@pytest.mark.parametrize("stamped", [False, True])
def test_callee_change_in_another_file(tmp_path, stamped):
    d = _scene(tmp_path, stamped)
    assert _run(d) == (4.0, 0)  # compiled
    assert _run(d) == (4.0, 1)  # loaded from the cache
    (d / "callee.py").write_text(CALLEE.format(inc="10.0"))
    value, hits = _run(d)
    if stamped:
        assert (value, hits) == (22.0, 0)  # the caller was recompiled against the new callee
        assert _run(d) == (22.0, 1)  # and cached again
    else:
        assert value == 4.0  # numba alone: the stale caller (why sharpfront stamps its caches)


def test_package_kernels_carry_the_digest():
    from sharpfront import _jit
    from sharpfront._geometry_kernels import _signed_areas

    digest = _jit.kernel_sources_digest()
    assert _signed_areas._cache._cache_file._source_stamp[1] == digest
    pkg = Path(_jit.__file__).resolve().parent
    names = {"_jit.py", "_stepper_kernels.py", "_spatial.py", "_geometry_kernels.py"}
    paths = sorted(
        p
        for p in pkg.glob("*.py")
        if p.name == "_jit.py" or "._jit import njit" in p.read_text(encoding="utf-8")
    )
    assert names <= {p.name for p in paths}
    assert _jit.sources_digest(paths) == digest


def test_sources_digest_sees_content_and_deletion(tmp_path):
    from sharpfront._jit import sources_digest

    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    d0 = sources_digest([a, b])
    assert sources_digest([a, b]) == d0
    b.write_text("y = 3\n")
    d1 = sources_digest([a, b])
    assert d1 != d0
    b.unlink()
    assert sources_digest([a, b]) not in (d0, d1)
