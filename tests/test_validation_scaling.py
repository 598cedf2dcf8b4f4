"""Tests of the scaling helpers of validation/claim34_polygons.py against exact series."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

SUITE = Path(__file__).resolve().parent.parent / "validation"


@pytest.fixture(scope="module")
def c34():
    sys.path.insert(0, str(SUITE))  # the script imports _common from its folder
    try:
        spec = importlib.util.spec_from_file_location(
            "claim34_polygons", SUITE / "claim34_polygons.py"
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(SUITE))
    return mod


def test_scaling_exponents_exact_scaling_series(c34):
    # exact scaling state with an offset: <R>^2 = R0^2 + k t, N = N0 R0^2 / <R>^2
    t = np.linspace(0.0, 2000.0, 161)
    R0, k, N0 = 8.0, 0.5, 1000.0
    R = np.sqrt(R0**2 + k * t)
    N = N0 * R0**2 / R**2
    a, b, a_plain, b_plain = c34.scaling_exponents(t, N, R, 2000.0)
    assert a == pytest.approx(-1.0, abs=1e-12)
    assert b == pytest.approx(0.5, abs=1e-12)
    # the plain log-log slopes are biased by the offset t0 = R0^2 / k = 128
    assert -1.0 < a_plain < -0.85
    assert 0.42 < b_plain < 0.5


def test_scaling_exponents_other_power(c34):
    # <R>^2 - <R>^2(t1) = (t - t1)^(2 beta) exactly: the fit returns beta (here 1/3)
    t = np.linspace(0.0, 800.0, 81)
    t1 = 100.0
    R = np.sqrt(50.0 + np.maximum(t - t1, 0.0) ** (2.0 / 3.0))
    N = 1.0 / (0.01 + np.maximum(t - t1, 0.0) ** 0.8 * 1e-3)
    a, b, *_ = c34.scaling_exponents(t, N, R, 800.0)
    assert b == pytest.approx(1.0 / 3.0, abs=1e-12)
    assert a == pytest.approx(-0.8, abs=1e-12)


def test_scaling_exponents_degenerate(c34):
    t = np.linspace(0.0, 100.0, 3)
    out = c34.scaling_exponents(t, np.ones(3), np.ones(3), 100.0)
    assert all(math.isnan(x) for x in out)


def test_wagner_radii_moments(c34, rng):
    from sharpfront.plotting import wagner_2d

    r = c34._wagner_radii(rng, 40000, 8.0, 0.0)
    u = np.linspace(0.0, 2.0, 200001)
    m2 = float(np.trapezoid(u**2 * wagner_2d(u), u))
    # the mean of the self-similar distribution is 1 (docstring of wagner_2d); 5 standard errors
    se = 8.0 * math.sqrt(m2 - 1.0) / math.sqrt(r.size)
    assert abs(r.mean() - 8.0) < 5 * se
    assert r.max() < 16.0 and r.min() >= 0.0
    r2 = c34._wagner_radii(rng, 1000, 8.0, 1.5)
    assert r2.size == 1000 and r2.min() >= 1.5
