"""Tests of the validation-suite framework (sharpfront.validation_suite, validate/bench commands)."""

import json
import math
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from sharpfront import validation_suite as vs
from sharpfront.cli import main as cli_main
from sharpfront.validation_suite import Claim

REPO = Path(__file__).resolve().parent.parent
SUITE = REPO / "validation"


# ----------------------------------------------------------------------------- Claim logic
def test_check_absolute_and_relative():
    assert Claim.check("a", 1.005, 1.0, 0.01).passed
    assert not Claim.check("a", 1.02, 1.0, 0.01).passed
    assert Claim.check("r", 101.0, 100.0, 0.011, rel=True).passed
    assert not Claim.check("r", 102.0, 100.0, 0.011, rel=True).passed
    # relative tolerance scales with |expected|, also for negative expected values
    assert Claim.check("neg", -0.99, -1.0, 0.02, rel=True).passed
    c = Claim.check("d", 2.0, 1.0, 0.5, details="how")
    assert c.details.startswith("how; absolute tolerance")


def test_nan_never_passes():
    assert not Claim.check("nan", math.nan, 1.0, 10.0).passed
    assert not Claim.check("nan-e", 1.0, math.nan, 10.0).passed
    assert not Claim.within("nan", math.nan, -1e300, 1e300).passed


def test_within_and_holds():
    assert Claim.within("w", 0.5, 0.0, 1.0).passed
    assert Claim.within("edge", 1.0, 0.0, 1.0).passed
    assert not Claim.within("w", 1.5, 0.0, 1.0).passed
    assert Claim.holds("h", 3 == 3, "3/3", "all agree").passed
    assert not Claim.holds("h", np.bool_(False), "2/3", "all agree").passed


def test_claim_bad_input():
    with pytest.raises(ValueError, match="tol"):
        Claim.check("x", 1.0, 1.0, -0.1)
    with pytest.raises(ValueError, match="lo"):
        Claim.within("x", 1.0, 2.0, 1.0)
    with pytest.raises(TypeError, match="measured"):
        Claim.check("x", "abc", 1.0, 0.1)
    with pytest.raises(ValueError, match="name"):
        Claim("", 1.0, 1.0, 0.1, True)
    with pytest.raises(TypeError, match="passed"):
        Claim("x", 1.0, 1.0, 0.1, "yes")


def test_claim_numpy_and_roundtrip():
    c = Claim.check("np", np.float64(2.0), np.float32(2.0), 1e-12, figures=[Path("/a/b.png")])
    assert isinstance(c.measured, float) and c.passed
    d = json.loads(json.dumps(c.to_dict()))
    assert Claim.from_dict(d) == c
    nan = Claim.check("nan", math.nan, 1.0, 1.0)
    back = Claim.from_dict(json.loads(json.dumps(nan.to_dict())))
    assert math.isnan(back.measured) and not back.passed
    with pytest.raises(ValueError, match="passed"):
        Claim.from_dict({"name": "x"})


def test_to_jsonable():
    d = vs.to_jsonable({"a": np.arange(3), "b": np.int64(4), "c": (np.bool_(True), math.inf)})
    assert d == {"a": [0, 1, 2], "b": 4, "c": [True, "inf"]}
    json.dumps(d)


# ----------------------------------------------------------------------------- fake suites
PASSING = """
from pathlib import Path
from _common import Claim, figure_path, write_json

def run(quick, out_dir):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    p = figure_path(out_dir, "line")
    fig.savefig(p); plt.close(fig)
    write_json(out_dir, "data", {"x": [1, 2], "quick": quick})
    return [Claim.check("one equals one", 1.0, 1.0, 1e-12, figures=["line.png"]),
            Claim.within("quick flag seen", float(quick), 0.0, 1.0)]
"""

FAILING = """
from _common import Claim

def run(quick, out_dir):
    return [Claim.check("two is not one", 2.0, 1.0, 0.1)]
"""

RAISING = """
def run(quick, out_dir):
    raise RuntimeError("boom in script")
"""

LEGACY_NO_CLAIMS = """
import argparse

def main(argv=None):
    a = argparse.ArgumentParser(); a.add_argument("--quick", action="store_true")
    a.parse_args(argv)
"""

MAIN_ONLY = """
import argparse, json, pathlib

def main(argv=None):
    a = argparse.ArgumentParser(); a.add_argument("--out"); a.add_argument("--quick", action="store_true")
    a = a.parse_args(argv)
    pathlib.Path(a.out, "res.json").write_text(json.dumps(
        {"claims": [{"name": "from json", "measured": 1, "expected": 1, "passed": True}]}))
"""

BENCH = """
import sys
from _common import bench_main

def bench(quick, out_dir):
    (out_dir / "runs").mkdir()
    (out_dir / "runs" / "inner.json").write_text("{}")
    return {"rows": [{"n": 10, "seconds": 0.5}, {"n": 100, "seconds": 4.0}], "quick": quick}

if __name__ == "__main__":
    raise SystemExit(bench_main(bench, __file__))
"""


def make_suite(tmp_path, scripts):
    d = tmp_path / "validation"
    d.mkdir()
    shutil.copyfile(SUITE / "_common.py", d / "_common.py")
    for name, src in scripts.items():
        (d / f"{name}.py").write_text(textwrap.dedent(src))
    return d


def test_discovery_order_and_filter(tmp_path):
    d = make_suite(
        tmp_path,
        {
            "claim8_sharp_vs_continuum": FAILING,
            "claim2_rmin": PASSING,
            "mobility": PASSING,
            "helper_not_a_claim": PASSING,
            "validate_extra": PASSING,
            "bench_x": BENCH,
        },
    )
    names = [p.stem for p in vs.discover_scripts(d)]
    assert names == ["mobility", "claim2_rmin", "claim8_sharp_vs_continuum", "validate_extra"]
    assert [p.stem for p in vs.discover_scripts(d, only=["claim2_rmin.py"])] == ["claim2_rmin"]
    with pytest.raises(ValueError, match="no_such"):
        vs.discover_scripts(d, only=["no_such"])
    assert [p.stem for p in vs.discover_benchmarks(d)] == ["bench_x"]


def test_find_suite_dir(tmp_path, monkeypatch):
    assert vs.find_suite_dir() == SUITE.resolve()
    assert vs.find_suite_dir(tmp_path) == tmp_path.resolve()
    with pytest.raises(FileNotFoundError, match="not a directory"):
        vs.find_suite_dir(tmp_path / "missing")
    monkeypatch.setenv(vs.SUITE_ENV, str(tmp_path))
    assert vs.find_suite_dir() == tmp_path.resolve()


def test_find_suite_dir_not_found(tmp_path, monkeypatch):
    monkeypatch.delenv(vs.SUITE_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(vs, "__file__", str(tmp_path / "pkg" / "sharpfront" / "x.py"))
    with pytest.raises(FileNotFoundError, match="--suite-dir"):
        vs.find_suite_dir()


def test_inprocess_runner(tmp_path):
    d = make_suite(
        tmp_path,
        {"claim_ok": PASSING, "claim_bad": FAILING, "claim_err": RAISING, "claim_main": MAIN_ONLY,
         "claim_legacy": LEGACY_NO_CLAIMS},
    )  # fmt: skip
    out = tmp_path / "out"
    res = {r.script: r for r in vs.run_suite(vs.discover_scripts(d), True, out, isolate=False)}
    ok = res["claim_ok"]
    assert ok.status == "ok" and ok.passed and len(ok.claims) == 2
    fig = Path(ok.claims[0].figures[0])
    assert fig.is_absolute() and fig.exists() and fig.parent == out / "claim_ok"
    assert json.loads((out / "claim_ok" / "data.json").read_text())["quick"] is True
    assert res["claim_bad"].status == "ok" and not res["claim_bad"].passed
    assert res["claim_err"].status == "error" and "boom in script" in res["claim_err"].message
    assert res["claim_main"].passed and res["claim_main"].claims[0].name == "from json"
    leg = res["claim_legacy"]  # rejects --out, is called again without it, reports nothing
    assert leg.status == "skipped" and not leg.passed and not leg.failed
    assert "no run(quick, out_dir)" in leg.message
    assert res["claim_bad"].failed and res["claim_err"].failed


def test_isolated_runner_timeout_and_report(tmp_path):
    d = make_suite(
        tmp_path,
        {
            "claim_ok": PASSING,
            "claim_err": RAISING,
            "claim_crash": "import os\ndef run(quick, out_dir):\n    os._exit(3)\n",
        },
    )
    out = tmp_path / "out"
    results = vs.run_suite(vs.discover_scripts(d), False, out, timeout=60)
    (d / "claim_hang.py").write_text("import time\ndef run(quick, out_dir):\n    time.sleep(60)\n")
    results.append(vs.run_script(d / "claim_hang.py", False, out / "claim_hang", timeout=2))
    res = {r.script: r for r in results}
    assert res["claim_ok"].passed
    assert res["claim_err"].status == "error" and "boom" in res["claim_err"].message
    assert res["claim_hang"].status == "timeout"
    assert res["claim_crash"].status == "error" and "status 3" in res["claim_crash"].message
    report = vs.write_report(results, tmp_path / "docs" / "validation.md", quick=False,
                             figures_dir=tmp_path / "docs" / "figs")  # fmt: skip
    text = report.read_text()
    assert "FAILURES" in text and "1/1 claims passed" not in text
    assert "![claim_ok: claim_ok__line](figs/claim_ok__line.png)" in text
    assert (tmp_path / "docs" / "figs" / "claim_ok__line.png").exists()
    assert "timeout" in text and "boom" in text


def test_report_contents(tmp_path):
    fig = tmp_path / "out" / "s" / "f.png"
    fig.parent.mkdir(parents=True)
    fig.write_bytes(b"\x89PNG")
    r = vs.ScriptResult(
        "claim2_rmin",
        "validation/claim2_rmin.py",
        "ok",
        [Claim.check("exp | a", 0.667, 2 / 3, 0.01, figures=[str(fig)], details="L=100..1600")],
        3.2,
    )
    path = vs.write_report([r], tmp_path / "out" / "report.md", quick=True)
    text = path.read_text()
    assert "ALL PASSED" in text and "1/1 claims passed" in text
    assert "Machine:" in text and "Date:" in text and "quick" in text
    assert "exp \\| a" in text  # table cells escaped
    assert "![claim2_rmin: f](s/f.png)" in text
    js = vs.write_json([r], tmp_path / "r.json", quick=True)
    back = vs.read_results_json(js)
    assert back[0].claims == r.claims and back[0].passed


def test_empty_claims_is_not_a_pass():
    assert not vs.ScriptResult("x", "x.py", "ok", []).passed


def test_cli_validate_inprocess(tmp_path, capsys):
    d = make_suite(tmp_path, {"claim_ok": PASSING})
    out = tmp_path / "out"
    js = tmp_path / "all.json"
    rc = cli_main(["validate", "--quick", "--suite-dir", str(d), "--out", str(out),
                   "--json", str(js), "--in-process"])  # fmt: skip
    assert rc == 0
    assert json.loads(js.read_text())["passed"] is True
    text = (out / "report.md").read_text()
    assert "load average (1/5/15 min)" in text and "logical CPUs" in text
    rc = cli_main(["validate", "--quick", "--suite-dir", str(d), "--out", str(out),
                   "--in-process", "--note", "a note"])  # fmt: skip
    assert rc == 0 and "- Note: a note; run " in (out / "report.md").read_text()
    (d / "claim_bad.py").write_text(textwrap.dedent(FAILING))
    rc = cli_main(["validate", "--suite-dir", str(d), "--out", str(out), "--in-process"])
    assert rc == 1
    assert "failing scripts: claim_bad" in capsys.readouterr().out
    assert cli_main(["validate", "--suite-dir", str(d), "--list"]) == 0
    assert cli_main(["validate", "--suite-dir", str(tmp_path / "nope")]) == 2
    assert "suite_dir" in capsys.readouterr().err
    assert cli_main(["validate", "--suite-dir", str(d), "--timeout", "-1"]) == 2


def test_cli_bench(tmp_path, capsys):
    d = make_suite(tmp_path, {"bench_x": BENCH, "bench_broken": "raise SystemExit(4)\n"})
    out = tmp_path / "out"
    rc = cli_main(["bench", "--quick", "--suite-dir", str(d), "--out", str(out)])
    assert rc == 1  # bench_broken failed
    doc = json.loads((out / "bench.json").read_text())
    by = {b["script"]: b for b in doc["benchmarks"]}
    assert by["bench_x"]["status"] == "ok"
    assert by["bench_x"]["data"]["bench_x.json"]["rows"][1]["seconds"] == 4.0
    assert list(by["bench_x"]["data"]) == ["bench_x.json"]  # nested run data not collected
    assert by["bench_broken"]["status"] == "error"
    md = (out / "performance.md").read_text()
    assert "| n | seconds |" in md and "| 100 | 4 |" in md
    assert "_machine" not in md


def test_real_suite_scripts_follow_protocol():
    """Every discovered script of the checkout imports and exposes run() or main()."""
    for p in vs.discover_scripts(SUITE):
        src = p.read_text()
        assert "def run(" in src or "def main(" in src, p.name


@pytest.mark.slow
def test_validate_quick_suite(tmp_path):
    """The quick suite over the scripts that exist: fails if any claim fails (<= ~4 min)."""
    scripts = vs.discover_scripts(SUITE)
    if not scripts:
        pytest.skip("no validation scripts in this checkout yet")
    results = vs.run_suite(scripts, True, tmp_path / "out", timeout=600)
    vs.write_report(results, tmp_path / "report.md", quick=True)
    bad = {
        r.script: (r.status, [c.name for c in r.claims if not c.passed], r.message[-500:])
        for r in results
        if r.failed
    }
    assert not bad, bad
