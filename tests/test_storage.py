"""Run-folder storage: incremental, crash-safe writing and exact resume, on a toy model.

The toy model follows the model protocol of sharpfront.trackers exactly like the real models do
(steps cut at interrupt times, vanishing events logged), so the storage/resume mechanics are
tested independently of the physics models (tests/test_runner.py runs the real ones).
"""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sharpfront import Params
from sharpfront.events import EventLog
from sharpfront.storage import (
    SERIES_COLUMNS,
    RunFolder,
    StorageTracker,
    atomic_write_text,
    snapshot_payload,
)
from sharpfront.trackers import Tracker


class ToyModel:
    """N circles, area closure, forward Euler in S = R^2 with steps cut at interrupts."""

    def __init__(self, radii, params, h=0.37, t=0.0, ids=None, next_id=None):
        self.S = np.asarray(radii, float) ** 2
        self.ids = np.arange(self.S.size) if ids is None else np.asarray(ids)
        self.params = params
        self.h = h
        self.t = t
        self.steps = 0
        self.event_log = EventLog()

    @property
    def ng(self):
        R = np.sqrt(self.S)
        return self.params.ng_eq + self.S.size / R.sum() / self.params.mu

    def observables(self):
        R = np.sqrt(self.S)
        return {
            "t": self.t,
            "ng": self.ng,
            "clusters": int(R.size),
            "holes": 0,
            "area": float(np.pi * self.S.sum()),
            "perimeter": float(2 * np.pi * R.sum()),
            "mean_radius": float(R.mean()),
        }

    def snapshot_arrays(self):
        return {"S": self.S.copy(), "ids": self.ids.copy(), "t": np.float64(self.t),
                "steps": np.int64(self.steps)}  # fmt: skip

    @classmethod
    def from_snapshot_arrays(cls, a, params, h=0.37):
        m = cls(np.zeros(0), params, h=h, t=float(a["t"]), ids=a["ids"])
        m.S = np.array(a["S"], dtype=float)
        m.steps = int(a["steps"])
        return m

    def _step(self, dt):
        R = np.sqrt(self.S)
        mud = self.S.size / R.sum()
        self.S = self.S + dt * 2.0 * (R * mud - 1.0)
        self.t += dt
        self.steps += 1
        dead = self.S <= 0
        if np.any(dead):
            for i in np.flatnonzero(dead):
                self.event_log.append(self.t, "vanish", [int(self.ids[i])], [], 1.0, 2.0)
            self.S, self.ids = self.S[~dead], self.ids[~dead]
            return True
        return False

    def run(self, t_end, trackers=()):
        nxt = [tr.initialize(self) for tr in trackers]
        try:
            while True:
                for i, tr in enumerate(trackers):
                    if nxt[i] <= self.t + 1e-12:
                        tr.handle(self, self.t)
                        nxt[i] = tr.interrupts.next(self.t)
                if self.t >= t_end or self.S.size < 2:
                    break
                target = min([t_end, *nxt])
                while self.t < target - 1e-12:
                    n0 = len(self.event_log)
                    if self._step(min(self.h, target - self.t)):
                        for tr in trackers:
                            tr.on_event(self, n0)
                    if self.S.size < 2:
                        break
                if abs(self.t - target) < 1e-12:
                    self.t = target
        finally:
            for tr in trackers:
                tr.finalize(self)
        return self


class Crash(Tracker):
    def __init__(self, t_crash):
        super().__init__([t_crash])

    def handle(self, model, t):
        raise KeyboardInterrupt("simulated crash")


PARAMS = Params(0.2, 0.3125, 0.3, 200.0)
TIMES = np.concatenate([[0.0], np.geomspace(1.0, 60.0, 25)])


def radii(rng):
    return rng.uniform(2.0, 8.0, 40)


def fresh(tmp_path, name):
    return RunFolder.create(tmp_path / name, {"status": "running", "model": "toy"})


def run_toy(folder, r, times=TIMES, extra=(), every=3):
    m = ToyModel(r, PARAMS)
    tr = StorageTracker(folder, times, snapshot_every=every)
    m.run(times[-1], trackers=[tr, *extra])
    return m


def resume_toy(folder, times=TIMES, every=3):
    snap = folder.load_snapshot(-1)
    t = float(snap["t"])
    folder.truncate_after(t)
    m = ToyModel.from_snapshot_arrays(RunFolder.state_arrays(snap), PARAMS)
    tr = StorageTracker(folder, times, snapshot_every=every, resume_from=t)
    m.run(times[-1], trackers=[tr])
    return m, t


def test_folder_layout_and_contents(tmp_path, rng):
    folder = fresh(tmp_path, "a")
    m = run_toy(folder, radii(rng))
    s = folder.read_series()
    assert tuple(s)[: len(SERIES_COLUMNS)] == SERIES_COLUMNS
    np.testing.assert_array_equal(s["t"], TIMES)
    assert s["clusters"].dtype == np.int64 and s["clusters"][-1] == m.S.size
    ev = folder.read_events()
    assert len(ev) == 40 - m.S.size > 5 and ev.kind[0] == "vanish"
    assert ev.time == m.event_log.time  # full precision kept
    idx = [i for i, _ in folder.list_snapshots()]
    assert idx == [*range(0, TIMES.size, 3), TIMES.size - 1]
    last = folder.load_snapshot(-1)
    assert float(last["t"]) == TIMES[-1]
    np.testing.assert_array_equal(RunFolder.state_arrays(last)["S"], m.S)
    np.testing.assert_allclose(folder.snapshot_times(), TIMES[idx])
    # plain numpy reads it too
    with np.load(folder.snapshot_path(0)) as z:
        assert "state__S" in z.files and z["t"] == 0.0
    assert not list(folder.path.rglob("*.tmp"))


def test_resume_after_crash_is_bitwise_identical(tmp_path, rng):
    r = radii(rng)
    a = fresh(tmp_path, "a")
    run_toy(a, r)
    b = fresh(tmp_path, "b")
    t_crash = float(TIMES[17]) + 0.5 * (TIMES[18] - TIMES[17])  # between outputs
    with pytest.raises(KeyboardInterrupt):
        run_toy(b, r, extra=[Crash(t_crash)])
    # the crashed folder is readable up to the crash
    sb = b.read_series()
    assert sb["t"][-1] == TIMES[18 - 1] and b.list_snapshots()[-1][0] == 15
    m, t_from = resume_toy(b)
    assert t_from == TIMES[15]
    for name in ("series.csv", "events.csv"):
        assert (a.path / name).read_bytes() == (b.path / name).read_bytes()
    sa, sb = a.load_snapshot(-1), b.load_snapshot(-1)
    assert sa.keys() == sb.keys()
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k])


def test_partial_last_lines_are_dropped(tmp_path, rng):
    folder = fresh(tmp_path, "a")
    run_toy(folder, radii(rng))
    n = folder.read_series()["t"].size
    ev_times = folder.read_events().time
    with open(folder.path / "series.csv", "a") as fh:
        fh.write("61.0,0.05,3")  # a row cut by a crash
    with open(folder.path / "events.csv", "a") as fh:
        fh.write("61.0,vanish,")
    assert folder.read_series()["t"].size == n
    assert folder.read_events().time == ev_times
    folder.truncate_after(TIMES[-1])
    assert (folder.path / "series.csv").read_text().endswith("\n")


def test_truncate_after(tmp_path, rng):
    folder = fresh(tmp_path, "a")
    run_toy(folder, radii(rng))
    (folder.path / "snapshots" / ".snap_00099.npz.tmp").write_bytes(b"partial")
    t = float(TIMES[9])
    folder.truncate_after(t)
    assert folder.read_series()["t"][-1] == t
    assert all(x <= t for x in folder.read_events().time)
    assert [i for i, _ in folder.list_snapshots()] == [0, 3, 6, 9]
    assert not list(folder.path.rglob("*.tmp"))


def test_metadata_atomic_and_update(tmp_path):
    folder = RunFolder.create(tmp_path / "r", {"a": 1, "x": np.float64(2.5), "v": np.arange(2)})
    assert folder.read_metadata() == {"a": 1, "x": 2.5, "v": [0, 1]}
    folder.update_metadata(status="finished")
    assert folder.read_metadata()["status"] == "finished"
    with pytest.raises(FileExistsError):
        RunFolder.create(tmp_path / "r", {})
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        RunFolder(tmp_path / "nothing").read_metadata()
    atomic_write_text(tmp_path / "t.txt", "hello")
    assert (tmp_path / "t.txt").read_text() == "hello"


def test_snapshot_payload_keys(rng):
    m = ToyModel(radii(rng), PARAMS)
    p = snapshot_payload(m, {"circle_radii": np.sqrt(m.S)})
    assert {"t", "ng", "circle_radii", "state__S", "state__ids"} <= set(p)


def test_bad_tracker_arguments(tmp_path):
    folder = fresh(tmp_path, "a")
    with pytest.raises(ValueError, match="snapshot_every"):
        StorageTracker(folder, TIMES, snapshot_every=0)
    with pytest.raises(TypeError, match="snapshot_every"):
        StorageTracker(folder, TIMES, snapshot_every=1.5)


_CHILD = """
import sys, time
sys.path.insert(0, {tests!r})
import numpy as np
from test_storage import ToyModel, PARAMS, TIMES, radii
from sharpfront.storage import RunFolder, StorageTracker
from sharpfront.trackers import CallbackTracker
folder = RunFolder.create({path!r}, {{"status": "running"}})
slow = CallbackTracker(lambda m, t: time.sleep(0.02), interrupts=TIMES)
m = ToyModel(radii(np.random.default_rng(5)), PARAMS)
print("started", flush=True)
m.run(TIMES[-1], trackers=[StorageTracker(folder, TIMES, snapshot_every=1), slow])
"""


def test_killed_process_leaves_readable_folder_and_resumes(tmp_path):
    """SIGKILL at an arbitrary moment: every file is readable, and resume completes the run."""
    ref = fresh(tmp_path, "ref")
    run_toy(ref, radii(np.random.default_rng(5)), every=1)
    path = tmp_path / "killed"
    code = _CHILD.format(tests=str(Path(__file__).parent), path=str(path))
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env)
    assert proc.stdout.readline().strip() == b"started"
    time.sleep(0.25)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    folder = RunFolder(path)
    s = folder.read_series()
    assert 0 < s["t"].size <= TIMES.size
    for _, p in folder.list_snapshots():
        with np.load(p) as z:
            assert math.isfinite(float(z["t"]))
    m, _ = resume_toy(folder, every=1)
    assert (ref.path / "series.csv").read_bytes() == (path / "series.csv").read_bytes()
    assert (ref.path / "events.csv").read_bytes() == (path / "events.csv").read_bytes()


def test_progress_is_updated_at_outputs_without_adding_interrupts(tmp_path, rng):
    import io

    from sharpfront.progress import Progress

    r = radii(rng)
    a = fresh(tmp_path, "a")
    run_toy(a, r)
    buf = io.StringIO()
    bar = Progress(TIMES[-1], desc="toy", unit="t", stream=buf, enabled=True, min_interval=0)
    b = fresh(tmp_path, "b")
    m = ToyModel(r, PARAMS)
    m.run(TIMES[-1], trackers=[StorageTracker(b, TIMES, snapshot_every=3, progress=bar)])
    bar.close()
    out = buf.getvalue()
    assert "toy" in out and "100%" in out and f"clusters={m.S.size}" in out and "<0:00" in out
    assert (a.path / "series.csv").read_bytes() == (b.path / "series.csv").read_bytes()
