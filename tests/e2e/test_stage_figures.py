"""Every figure of the stage table (:data:`forcespace.report.figures.FIGURES`) draws on
the tiny study, and a broken figure fails the report instead of being listed."""

from __future__ import annotations

import collections
import dataclasses
from pathlib import Path
from typing import Any

import pytest

from forcespace.report.build import SECTIONS
from forcespace.report.figures import FIGURES, Figure, representative_points, stage_figures
from forcespace.report.load import StudyResults, collect_summary, open_study
from forcespace.study.pipeline import PIPELINE


def _counted(stage: str, figure: Figure, calls: collections.Counter[tuple[str, str]]) -> Figure:
    """``figure`` whose plot function counts its calls and checks that it drew something."""

    def plot(*args: Any, **kw: Any) -> Any:
        out = figure.plot(*args, **kw)
        axes = [kw["ax"]] if "ax" in kw else list(kw["axes"])
        assert any(ax.has_data() for ax in axes), f"{stage}.{figure.name} drew nothing"
        calls[(stage, figure.name)] += 1
        return out

    plot.__name__ = figure.plot.__name__
    return dataclasses.replace(figure, plot=plot)


def _expected_calls(results: StudyResults, stage: str, figure: Figure) -> int:
    if figure.across_sigma or figure.across_phi or figure.every_point:
        return 1
    if not results.is_point_stage(stage):
        return 1
    return len(representative_points(results.grid))


def test_the_table_names_stages_of_the_pipeline_each_with_a_report_section() -> None:
    stages = {s.name for s in PIPELINE}
    assert set(FIGURES) <= stages
    assert set(FIGURES) <= {key for key, _, _ in SECTIONS}  # else its figures are not shown
    assert all(source in stages for figs in FIGURES.values() for f in figs for source in f.sources)


def test_every_figure_of_the_table_draws_on_the_tiny_study(tiny_root: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(tiny_root)
    calls: collections.Counter[tuple[str, str]] = collections.Counter()
    table = {
        stage: tuple(_counted(stage, f, calls) for f in figs) for stage, figs in FIGURES.items()
    }
    figures, skipped = stage_figures(results, collect_summary(results), table)
    assert skipped == []
    expected: collections.Counter[tuple[str, str]] = collections.Counter()
    for stage, figs in FIGURES.items():
        for f in figs:  # a plot may serve several figures (g2 maps across sigma, phi, all)
            expected[(stage, f.name)] += _expected_calls(results, stage, f)
    assert dict(calls) == expected
    assert len(figures) == sum(expected.values())
    assert len({f.id for f in figures}) == len(figures)
    for fig in figures:
        assert fig.png.startswith(b"\x89PNG") and len(fig.png) > 1000, fig.id
        assert fig.keys and all(fig.keys), fig.id
        # the report that `forcespace report` built for tiny_root holds the same figure
        assert (tiny_root / "report" / "figures" / f"{fig.id}.png").stat().st_size > 0, fig.id


def test_a_broken_figure_fails_the_report(tiny_root: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(tiny_root)

    def plot_broken(result: Any, ax: Any = None) -> Any:
        raise RuntimeError(f"cannot draw a {type(result).__name__}")

    with pytest.raises(RuntimeError, match="cannot draw a EffectivePotential"):
        stage_figures(results, collect_summary(results), {"potential": (Figure(plot_broken),)})
