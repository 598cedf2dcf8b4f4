import json
import subprocess
import sys

import pytest

from sharpfront.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert "sharpfront" in capsys.readouterr().out


def test_info_json(capsys):
    assert main(["info", "--json", "--n-star", "0.2", "--C", "0.3125", "--eps", "0.3"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ng_eq"] == pytest.approx(0.05)


def test_info_physical(capsys):
    assert main(["info", "--json", "--force-ratio", "1.2", "--C", "1", "--eps", "0.25"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["coexistence_window_force_ratio"][1] == pytest.approx(1.523, abs=1e-3)


def test_info_bad_input(capsys):
    assert main(["info", "--n-star", "1.5"]) == 2
    assert "n_star" in capsys.readouterr().err


def test_import_is_light():
    code = (
        "import sys, sharpfront; "
        "bad = [m for m in ('numba', 'matplotlib', 'scipy', 'shapely') if m in sys.modules]; "
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
