"""Tests of the dependency-free progress bar (sharpfront.progress)."""

from __future__ import annotations

import io
import sys

import pytest

from sharpfront.progress import Progress, format_duration


class FakeClock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


class TTY(io.StringIO):
    def isatty(self):
        return True


def lines(buf):
    """The successive drawn states (split at carriage returns), without padding."""
    return [s.rstrip() for s in buf.getvalue().replace("\n", "").split("\r") if s]


def test_format_duration():
    assert format_duration(0) == "0:00"
    assert format_duration(59.4) == "0:59"
    assert format_duration(61) == "1:01"
    assert format_duration(3600 + 125) == "1:02:05"
    for bad in (float("nan"), float("inf"), -1.0, None):
        assert format_duration(bad) == "?"


def test_rate_eta_and_line():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(50, desc="tasks", unit="task", stream=buf, enabled=True, clock=clock,
                   min_interval=0)  # fmt: skip
    clock.t += 10.0
    bar.update(20, ok=19, failed=1)
    assert bar.rate == pytest.approx(2.0)
    assert bar.eta == pytest.approx(15.0)
    assert lines(buf)[-1] == (
        "tasks:  40%|#########               | 20/50 [0:10<0:15, 2 task/s, ok=19, failed=1]"
    )
    clock.t += 20.0
    bar.set(50, ok=49)
    assert bar.eta == 0.0
    last = lines(buf)[-1]
    assert last.startswith("tasks: 100%|" + "#" * 24 + "| 50/50 [0:30<0:00, 1.67 task/s")
    assert last.endswith("ok=49, failed=1]")
    bar.close()
    assert buf.getvalue().endswith("\n")


def test_initial_value_does_not_count_towards_the_rate():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(100, stream=buf, enabled=True, clock=clock, min_interval=0, initial=60)
    assert bar.n == 60
    clock.t += 10.0
    bar.update(10)
    assert bar.rate == pytest.approx(1.0)  # 10 units in 10 s, not 70
    assert bar.eta == pytest.approx(30.0)
    assert "70/100 [0:10<0:30, 1 it/s]" in lines(buf)[-1]
    with pytest.raises(TypeError, match="initial"):
        Progress(10, initial=float("nan"))


def test_slow_rate_is_shown_as_seconds_per_unit():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(10, unit="run", stream=buf, enabled=True, clock=clock, min_interval=0)
    clock.t += 40.0
    bar.update(1)
    assert "40 s/run" in lines(buf)[-1]
    assert bar.eta == pytest.approx(360.0)
    assert "0:40<6:00" in lines(buf)[-1]


def test_unknown_total_and_float_values():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(None, desc="sim", unit="t", stream=buf, enabled=True, clock=clock,
                   min_interval=0)  # fmt: skip
    clock.t += 2.0
    bar.set(12.5, clusters=7)
    assert lines(buf)[-1] == "sim: 12.5 t [0:02, 6.25 t/s, clusters=7]"
    assert bar.eta != bar.eta  # nan: no ETA without a total


def test_disabled_when_stream_is_not_a_tty_but_still_counts():
    buf = io.StringIO()
    bar = Progress(3, stream=buf)
    assert bar.enabled is False
    bar.update()
    bar.update(2)
    bar.close()
    assert bar.n == 3 and buf.getvalue() == ""
    tty = TTY()
    bar = Progress(3, stream=tty, min_interval=0)
    assert bar.enabled is True
    bar.update()
    assert "1/3" in tty.getvalue()
    off = TTY()
    Progress(3, stream=off, enabled=False).update()
    assert off.getvalue() == ""


def test_redraws_are_throttled_but_the_end_is_always_drawn():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(100, stream=buf, enabled=True, clock=clock, min_interval=1.0)
    for _ in range(99):
        clock.t += 0.01
        bar.update()
    n_draws = len(lines(buf))
    assert n_draws == 1  # the first update only (0.99 s of updates)
    clock.t += 0.01
    bar.update()  # reaches the total: drawn regardless of the interval
    assert "100/100" in lines(buf)[-1]
    bar.close()
    bar.close()  # idempotent
    assert buf.getvalue().count("\n") == 1


def test_shorter_line_overwrites_the_longer_one():
    clock = FakeClock()
    buf = io.StringIO()
    bar = Progress(None, stream=buf, enabled=True, clock=clock, min_interval=0)
    clock.t += 1.0
    bar.update(1, note="a long piece of text")
    bar.postfix.clear()
    bar.update(1)
    first, second = buf.getvalue().split("\r")[1:]
    assert len(second) == len(first)  # padded with spaces


def test_context_manager_and_closed_bar():
    buf = io.StringIO()
    with Progress(2, stream=buf, enabled=True, min_interval=0) as bar:
        bar.update(2)
    assert bar.closed and buf.getvalue().endswith("\n")
    with pytest.raises(ValueError, match="closed"):
        bar.update()


@pytest.mark.parametrize(
    "kwargs, exc, word",
    [
        ({"total": -1}, ValueError, "total"),
        ({"total": float("inf")}, ValueError, "total"),
        ({"total": "10"}, TypeError, "total"),
        ({"total": True}, TypeError, "total"),
        ({"total": 1, "unit": ""}, ValueError, "unit"),
        ({"total": 1, "desc": 3}, TypeError, "desc"),
        ({"total": 1, "enabled": 1}, TypeError, "enabled"),
        ({"total": 1, "min_interval": -0.1}, ValueError, "min_interval"),
        ({"total": 1, "width": 0}, ValueError, "width"),
    ],
)
def test_bad_arguments(kwargs, exc, word):
    with pytest.raises(exc, match=word):
        Progress(**kwargs)


def test_bad_updates():
    bar = Progress(3, stream=io.StringIO())
    with pytest.raises(TypeError, match="n must"):
        bar.update(float("nan"))
    with pytest.raises(TypeError, match="value must"):
        bar.set("x")


def test_module_uses_the_standard_library_only():
    import ast

    import sharpfront.progress as mod

    tree = ast.parse(open(mod.__file__).read())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "no relative imports: the bar is standalone"
            roots.add(node.module.split(".")[0])
    assert roots - {"__future__"} <= set(sys.stdlib_module_names), roots
