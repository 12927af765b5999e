"""The estimate under load (issue 16, item 2): rates against same-run reference kernels,
their spread, and cached rates re-measured when the machine's load has changed.

Timings come from scripted kernels on a scripted clock, so the tests are exact and fast;
``benchmarks/bench_estimate_load.py`` runs the real kernels quiet and loaded.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import forcespace.estimate as est
import forcespace.estimate.cache as est_cache
from forcespace.cli import main
from forcespace.estimate import (
    References,
    StageRates,
    Timing,
    cached_rates,
    estimate_study,
    factor_kernel,
    lfdem_step_model,
    load_references,
    quiet_rates,
    rates_from_timings,
    time_against,
)
from forcespace.studies import study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import REGISTRY

# seconds per unit on a quiet machine, and each rate's reference kernel
FACTOR_200, FACTOR_2000 = factor_kernel("pardiso", 200), factor_kernel("pardiso", 2000)
COST = {
    "simulate_step_s": (2e-3, FACTOR_200),
    "simulate_step_large_s": (2e-2, FACTOR_2000),
    "tile_frame_s": (0.02, est.MC_REFERENCE),
    "correlate_frame_s": (0.01, est.MC_REFERENCE),
    "correlate_frame_large_s": (0.1, est.MC_REFERENCE),
    "potential_s": (0.1, est.MC_REFERENCE),
    "mc_sweep_s": (2e-3, est.MC_REFERENCE),
    "mc_sweep_large_s": (0.2, est.MC_REFERENCE),
    "energy_eval_s": (5e-4, est.MC_REFERENCE),
}
QUIET_REF = {FACTOR_200: 1e-3, FACTOR_2000: 1e-2, est.MC_REFERENCE: 0.03}
REFERENCES = References(kernels=dict(QUIET_REF), lfdem_step_s={2000: 0.05}, machine="test")


class ScriptedClock:
    """A clock that only moves when a scripted kernel runs."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _scripted_rates(
    monkeypatch: pytest.MonkeyPatch, slowdowns: list[float], hits_reference: bool = True
) -> StageRates:
    """Rates measured by scripted kernels: in repeat k each runs ``slowdowns[k]`` times
    slower than its quiet cost (the reference too if ``hits_reference``)."""
    clock = ScriptedClock()
    monkeypatch.setattr(est, "_clock", clock)

    def scripted(seconds: float, slowed: bool, calls: list[int]):
        def kernel() -> float:
            factor = slowdowns[calls[0] // 2] if slowed else 1.0  # a repeat: two calls
            calls[0] += 1
            start = est._clock()
            clock.now += seconds * factor
            return est._clock() - start

        return kernel

    timings = {}
    for name, (cost, kernel) in COST.items():
        calls = [0]
        rate = scripted(cost, True, calls)
        ref = scripted(QUIET_REF[kernel], hits_reference, calls)
        timings[name] = time_against(rate, ref, kernel, repeats=len(slowdowns))
    return rates_from_timings(
        timings, n_ref=200, n_v_ref=300, n_v_large=2900, load_avg=(0.2, 0.2, 0.2), cores=2
    )


def _paper():
    return load_study(study_path("paper"), registry=REGISTRY)


def test_timings_are_back_to_back_in_alternating_order(monkeypatch: pytest.MonkeyPatch) -> None:
    order = []
    t = time_against(lambda: order.append("r") or 2.0, lambda: order.append("f") or 1.0, "k", 4)
    assert "".join(order) == "rffrrffr" and t.ratio == 2.0 and t.median == 2.0
    with pytest.raises(Exception, match="at least one"):
        Timing("k", (), ())


def test_the_normalisation_cancels_a_uniform_slowdown(monkeypatch: pytest.MonkeyPatch) -> None:
    paper, model = _paper(), lfdem_step_model()
    quiet = _scripted_rates(monkeypatch, [1.0] * 5)
    loaded = _scripted_rates(monkeypatch, [3.0, 2.5, 9.0, 3.0, 4.0])  # bursts of load
    a = estimate_study(paper, quiet, model, REFERENCES)
    b = estimate_study(paper, loaded, model, REFERENCES)
    assert b.total_core_hours == pytest.approx(a.total_core_hours, rel=1e-12)
    assert b.stage("simulate").core_hours == pytest.approx(a.stage("simulate").core_hours)
    # as timed, the loaded machine looks 3 times slower (the median of the slowdowns;
    # the few fixed seconds of summarize, calibrate and rheology do not scale)
    assert b.as_timed_core_hours == pytest.approx(3.0 * a.as_timed_core_hours, rel=1e-5)
    # quiet, with references that match the quiet machine, normalising changes nothing
    assert a.total_core_hours == pytest.approx(a.as_timed_core_hours, rel=1e-12)
    # the spread of the repeats is kept and printed
    t = loaded.timings["mc_sweep_large_s"]
    assert t.spread == pytest.approx((0.2 * 2.5, 0.2 * 9.0)) and t.ratio == pytest.approx(
        0.2 / 0.03
    )
    assert any("[0.5-1.8]" in line for line in loaded.timing_lines())
    lines = b.lines()
    assert any(line.startswith("normalised:") for line in lines)
    assert any("as timed at a 1-min load of 0.10 per core" in line for line in lines)
    # the step against LF_DEM's, from the same-run reference: 2 x ref against 5 x ref
    assert any("forcespace's step is 0.4 x LF_DEM's" in line for line in lines)


def test_a_slowdown_of_the_rate_alone_is_not_cancelled(monkeypatch: pytest.MonkeyPatch) -> None:
    paper, model = _paper(), lfdem_step_model()
    quiet = estimate_study(paper, _scripted_rates(monkeypatch, [1.0] * 3), model, REFERENCES)
    slower = _scripted_rates(monkeypatch, [2.0] * 3, hits_reference=False)
    assert estimate_study(paper, slower, model, REFERENCES).total_core_hours == pytest.approx(
        2.0 * quiet.total_core_hours, rel=1e-5
    )


def test_rates_without_references_stay_as_timed(monkeypatch: pytest.MonkeyPatch) -> None:
    rates = _scripted_rates(monkeypatch, [2.0] * 3)
    same, lines = quiet_rates(rates, None)
    assert same is rates and "no quiet reference" in lines[0]
    untimed = dataclasses.replace(rates, timings={})
    assert quiet_rates(untimed, REFERENCES)[0] is untimed
    partial = References(kernels={est.MC_REFERENCE: 0.03}, lfdem_step_s={})
    normalised, lines = quiet_rates(rates, partial)
    assert normalised.simulate_step_large_s == rates.simulate_step_large_s  # no quiet factor
    assert normalised.mc_sweep_s == pytest.approx(rates.mc_sweep_s / 2.0)
    assert any("simulate_step_large_s" in line for line in lines)


def test_the_package_references_cover_the_measured_kernels() -> None:
    refs = load_references()
    assert refs is not None and refs.load_avg is not None and refs.how
    assert est.MC_REFERENCE in refs.kernels
    backends = {k.split(":")[1] for k in refs.kernels if k.startswith("factor:")}
    assert backends and all(
        factor_kernel(b, n) in refs.kernels for b in backends for n in (200, 500, 2000)
    )
    ratio = refs.lfdem_ratio(sorted(backends)[0], 2000)
    assert ratio is not None and ratio > 1.0  # LF_DEM's step is a factorization and more
    assert References.from_json(refs.to_json()) == refs


def _cache(tmp_path: Path, rates: StageRates) -> Path:
    path = tmp_path / "rates.json"
    path.write_text(rates.to_json(), encoding="utf-8")
    return path


def test_a_cache_measured_under_another_load_is_measured_again(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cached = _scripted_rates(monkeypatch, [1.0] * 3)  # measured at 0.1 per core
    path = _cache(tmp_path, cached)
    assert StageRates.from_json(path.read_text()) == cached
    fresh = dataclasses.replace(cached, machine="fresh", load_avg=(3.0, 3.0, 3.0))
    calls = []
    monkeypatch.setattr(est_cache, "measure_rates", lambda progress=None: calls.append(1) or fresh)

    monkeypatch.setattr(est_cache, "machine_load", lambda: ((0.6, 0.5, 0.5), 2))  # 0.3 per core
    got = cached_rates(path)
    assert not got.measured_now and got.rates == cached and not calls
    assert "load of 0.10 per core, 0.30 now" in got.status

    monkeypatch.setattr(est_cache, "machine_load", lambda: ((3.0, 3.0, 3.0), 2))  # 1.5 per core
    kept = cached_rates(path, max_load_change=None)
    assert not kept.measured_now and "stale" in kept.status and "used anyway" in kept.status
    got = cached_rates(path)
    assert got.measured_now and got.rates == fresh and len(calls) == 1
    assert "stale" in got.status and "0.10 per core and it is 1.50 now" in got.status
    assert StageRates.from_json(path.read_text()).machine == "fresh"  # the cache is renewed

    # rates of an older forcespace (no load, no reference timings) are stale too
    old = _cache(tmp_path, dataclasses.replace(cached, timings={}, load_avg=None, cores=None))
    assert (
        cached_rates(old).measured_now
        and "no same-run reference"
        in cached_rates(_cache(tmp_path, dataclasses.replace(cached, timings={}))).status
    )

    # the command says so
    _cache(tmp_path, cached)
    assert main(["estimate", str(study_path("paper")), "--rates", str(path)]) == 0
    out = capsys.readouterr().out
    assert "measured again" in out and "stale" in out and "normalised" in out
    assert "against mc_sweeps" in out
    assert main(["estimate", str(study_path("paper")), "--rates", str(path), "--reuse"]) == 0
    assert "cached rates" in capsys.readouterr().out
