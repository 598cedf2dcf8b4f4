import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

np.seterr(all="raise", under="ignore")


@pytest.fixture
def rng():
    """A fresh, seeded generator per test."""
    return np.random.default_rng(20021212)
