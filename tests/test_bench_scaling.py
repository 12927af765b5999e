"""The exponent fit of benchmarks/bench_scaling.py (issue 16, item 3) on synthetic data."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_scaling.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_scaling", _PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_exact_power_law_is_recovered(bench):
    n = [500, 1000, 2000, 4000]
    fit = bench.fit_power_law(n, [3e-6 * v**1.3 for v in n])
    assert fit.exponent == pytest.approx(1.3, abs=1e-12)
    assert fit.prefactor == pytest.approx(3e-6, rel=1e-9)
    assert fit.stderr == pytest.approx(0.0, abs=1e-9)
    assert fit.points == 4


def test_lfdem_two_points_give_their_exponent_and_no_error(bench):
    fit = bench.fit_power_law([500, 2000], [6.5, 45.7])
    assert fit.exponent == pytest.approx(math.log(45.7 / 6.5) / math.log(4))
    assert math.isnan(fit.stderr)


def test_standard_error_matches_the_scatter(bench):
    """Noise of log-sd s on each point: the exponent's error is s / sqrt(S_xx) on average,
    and the exponent lies within 3 standard errors in nearly every draw."""
    rng = np.random.default_rng(0)
    n = np.array([500, 1000, 2000, 4000, 8000])
    x = np.log(n)
    s = 0.05
    expected = s / math.sqrt(float(np.sum((x - x.mean()) ** 2)))
    fits = [bench.fit_power_law(n, 2.0 * n**1.2 * np.exp(rng.normal(0, s, n.size)))
            for _ in range(400)]  # fmt: skip
    b = np.array([f.exponent for f in fits])
    se = np.array([f.stderr for f in fits])
    assert np.std(b) == pytest.approx(expected, rel=0.15)
    assert np.sqrt(np.mean(se**2)) == pytest.approx(expected, rel=0.15)
    assert np.mean(np.abs(b - 1.2) < 3 * se) > 0.9


def test_one_size_is_refused(bench):
    with pytest.raises(ValueError, match="two or more"):
        bench.fit_power_law([500, 500], [1.0, 2.0])
