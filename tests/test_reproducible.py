"""Same input, same results: a run compiled from scratch and a run from numba's cache agree."""

import os
import subprocess
import sys

import pytest

# A 100-cluster coarsening run with the topology hook (merges, circle hand-offs): its event
# times and final markers hashed. Short enough that numba's compilation dominates.
SCRIPT = """
import hashlib, math
import numpy as np
from sharpfront import Params, Simulation, scenes
from sharpfront.topology import Topology
rng = np.random.default_rng(44)
radii = rng.uniform(2.5, 4.5, 100)
L = math.sqrt(np.pi * np.sum(radii**2) / 0.2)
front = scenes.random_circles(L, radii=radii, rng=rng, min_gap=2.0, spacing=1.0)
sim = Simulation(front, Params(0.2, 0.3125, 0.3, L), closure="area", spacing=1.0,
                 topology=Topology(), model="{model}")
sim.run(20.0)
digest = hashlib.sha1(np.asarray(sim.event_log.time).tobytes() + sim.front.points.tobytes())
print(len(sim.event_log.time), digest.hexdigest())
"""


@pytest.mark.slow
@pytest.mark.parametrize("model", ["polygons", "auto"])
def test_compiled_and_cached_runs_agree_bit_for_bit(tmp_path, model):
    """The first run with an empty numba cache (everything compiled in the process) and a second
    run loading that cache give the same event times and the same final front, bit for bit.
    With ``reassoc`` in the fastmath flags they did not (83 events either way, other times)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    code = SCRIPT.format(model=model)
    runs = [
        subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
        )
        for _ in range(2)
    ]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    first, cached = (r.stdout.split() for r in runs)
    assert int(first[0]) > 20  # the scene has events to get wrong
    assert first == cached


ENSEMBLE_SCRIPT = """
import hashlib
import numpy as np
from sharpfront import Params
from sharpfront.ensemble import CircleEnsemble
rng = np.random.default_rng(1)
R = rng.uniform(1.0, 3.0, 20000)
centers = rng.uniform(0.0, 1800.0, (R.size, 2))
e = CircleEnsemble(R, Params(0.2, 0.3125, 0.3, 1800.0), centers=centers, coalescence=True,
                   contact_distance=1.0)
res = e.run(n_stop=2000)
fields = (res.t, res.n, res.mean_radius, res.ng)
print(res.n.size, hashlib.sha1(b"".join(np.asarray(f).tobytes() for f in fields)).hexdigest())
"""


@pytest.mark.slow
def test_ensemble_compiled_and_cached_runs_agree_bit_for_bit(tmp_path):
    """The circle ensemble keeps ``reassoc`` for speed; its compiled and cached runs (with
    coalescence, both threads of the machine) must still give the same series bit for bit."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    runs = [
        subprocess.run(
            [sys.executable, "-c", ENSEMBLE_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        for _ in range(2)
    ]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    first, cached = (r.stdout.split() for r in runs)
    assert int(first[0]) > 100
    assert first == cached
