"""Where the per-point figures are drawn (``forcespace report --points``), the page's
grouping of them by state point, and the three phi of the across-phi g2 maps (Fig. 2a)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from forcespace.cli import build_parser
from forcespace.report.build import build_report
from forcespace.report.figures import (
    FIGURES,
    POINT_CHOICES,
    Figure,
    ReportFigure,
    Table,
    figure_points,
    representative_points,
    sequence_points,
    stage_figures,
)
from forcespace.report.html import render_html
from forcespace.report.load import collect_summary, open_study
from forcespace.study.config import StatePoint

GRID = [StatePoint(f, s) for f in (0.79, 0.76, 0.80) for s in (100, 5, 10)]


def test_all_points_are_every_grid_point_in_phi_then_sigma_order() -> None:
    points = figure_points(GRID, "all")
    assert len(points) == len(GRID) and set(points) == set(GRID)
    assert [(p.phi, p.sigma) for p in points] == sorted((p.phi, p.sigma) for p in GRID)
    assert figure_points(GRID) == points  # the default
    assert figure_points(GRID, "representative") == representative_points(GRID)
    with pytest.raises(ValueError, match="representative"):
        figure_points(GRID, "some")


def test_the_report_command_draws_every_point_by_default_and_offers_representative() -> None:
    parser = build_parser()
    assert parser.parse_args(["report", "root"]).points == "all"
    assert parser.parse_args(["report", "root", "--points", "representative"]).points == (
        "representative"
    )
    with pytest.raises(SystemExit):
        parser.parse_args(["report", "root", "--points", "some"])
    assert set(POINT_CHOICES) == {"all", "representative"}


def test_build_report_refuses_an_unknown_choice_before_reading_anything(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="points = 'some'"):
        build_report(tmp_path, points="some")


@pytest.mark.parametrize(
    ("phis", "wanted"),
    [
        ((0.76, 0.79), (0.76, 0.79)),
        ((0.76, 0.77, 0.79), (0.76, 0.77, 0.79)),
        ((0.76, 0.77, 0.78, 0.79), (0.76, 0.77, 0.79)),
        ((0.72, 0.74, 0.76, 0.78, 0.80), (0.72, 0.76, 0.80)),
    ],
)
def test_the_across_phi_maps_show_at_most_three_phi_and_say_which(
    phis: tuple[float, ...], wanted: tuple[float, ...]
) -> None:
    grid = [StatePoint(f, s) for f in phis for s in (1, 10, 100)]
    points, fixed = sequence_points(grid, "phi")
    assert tuple(p.phi for p in points) == wanted
    assert all(p.sigma == 100 for p in points)
    assert fixed.startswith(r"$\sigma/\sigma_0$ = 100")
    if len(phis) > 3:
        assert f"3 of the {len(phis)} $\\phi$ rows: the lowest, the middle and the highest" in (
            fixed
        )
    else:
        assert "rows" not in fixed
    # across sigma: every sigma at the largest phi, as before
    along_sigma, _ = sequence_points(grid, "sigma")
    assert [p.sigma for p in along_sigma] == [1, 10, 100]
    assert {p.phi for p in along_sigma} == {max(phis)}


def _figure(fid: str, point: StatePoint | None) -> ReportFigure:
    return ReportFigure(
        id=fid, title=fid, section="tile", png=b"\x89PNG", stage="tile", keys=("k",),
        params="{}", table=Table(("a",), ()), point=point,
    )  # fmt: skip


def test_the_page_groups_per_point_figures_under_a_heading_per_point_with_links() -> None:
    a, b = StatePoint(0.8, 10), StatePoint(0.76, 100)
    figures = [
        _figure("tile_tiling_phi0.8_sigma10", a),
        _figure("tile_tiling_phi0.76_sigma100", b),
        _figure("summary_rho_v_vs_sigma", None),
        _figure("tile_force_network_phi0.8_sigma10", a),
        _figure("tile_force_network_phi0.76_sigma100", b),
    ]
    page = render_html(
        title="t", overview=Table(("a",), ()), sections=[("Stage 2", "", figures)],
        skipped=(), results_table=Table(("a",), ()), study_text="", versions={},
    )  # fmt: skip
    order = [page.index(f'<figure id="{f.id}"') for f in figures]
    heading_b = page.index('<h3 id="s0-phi0.76_sigma100">')
    heading_a = page.index('<h3 id="s0-phi0.8_sigma10">')
    # study-wide figures first, then the points in order of phi: b's two, then a's two
    assert order[2] < heading_b < order[1] < order[4] < heading_a < order[0] < order[3]
    _assert_links_resolve(page)
    assert page.index("<nav>") < page.index('<h2 id="s0">')


def _assert_links_resolve(page: str) -> None:
    ids = set(re.findall(r'id="([^"]+)"', page))
    links = re.findall(r'href="#([^"]+)"', page)
    assert links and set(links) <= ids, set(links) - ids


def test_the_tiny_report_has_every_per_point_figure_at_every_point(tiny_root: Path) -> None:
    results = open_study(tiny_root)
    names = {p.name for p in (tiny_root / "report" / "figures").glob("*.png")}
    per_point = [
        f"{stage}_{figure.name}"
        for stage, entries in FIGURES.items()
        if results.is_point_stage(stage)
        for figure in entries
        if not (figure.across_sigma or figure.across_phi or figure.every_point)
    ]
    assert len(results.grid) == 4 and per_point
    for stem in per_point:
        for point in results.grid:
            assert f"{stem}_{point.label}.png" in names, (stem, point.label)
    page = (tiny_root / "report" / "index.html").read_text(encoding="utf-8")
    for point in results.grid:
        assert f'<h3 id="s3-{point.label}">' in page  # the correlate section's group
    _assert_links_resolve(page)
    assert "at every state point (4; forcespace report --points all)" in page


def test_representative_points_draw_the_per_point_figures_at_those_only(tiny_root: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    results = open_study(tiny_root)
    table = {"potential": FIGURES["potential"]}
    figures, skipped = stage_figures(
        results, collect_summary(results), table, points="representative"
    )
    reps = representative_points(results.grid)
    assert skipped == [] and len(reps) == 3 < len(results.grid)
    assert [f.point for f in figures] == [p for _ in FIGURES["potential"] for p in reps]
    assert all(f.id.endswith(f.point.label) for f in figures if f.point is not None)


def test_seven_stresses_across_sigma_wrap_onto_two_rows_at_most_2000_px_wide(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import struct
    from types import SimpleNamespace

    import matplotlib

    from forcespace.report import figures

    matplotlib.use("Agg")
    grid = [StatePoint(0.78, s) for s in (1, 2, 5, 10, 20, 50, 100)]
    params = SimpleNamespace(canonical_json=lambda: "{}")
    results = SimpleNamespace(
        grid=grid,
        task=lambda stage, p: SimpleNamespace(path=None, label=p.label, key=p.label, params=params),
        load=lambda stage, p: p.sigma,
    )
    monkeypatch.setattr(figures, "is_complete", lambda path: True)
    drawn: list[list[Any]] = []

    def plot_lines(values: list[float], axes: list[Any]) -> None:
        for value, ax in zip(values, axes):
            ax.plot([0, 1], [value, value])
            ax.set_xlabel("x")
            ax.set_ylabel("y")
        drawn.append(list(axes))

    fig = figures._sequence_figure(results, "correlate", Figure(plot_lines, across_sigma=True))
    assert figures.sequence_layout(7) == (2, 4)
    (axes,) = drawn
    assert len(axes) == 7 and len({ax.get_position().y0 for ax in axes}) == 2
    width, height = struct.unpack(">II", fig.png[16:24])
    assert 1900 <= width <= 2000 and height > 800  # two rows of 3.4 in at 133 dpi
    assert fig.title.endswith(r"$\sigma/\sigma_0$ = 1, 2, 5, 10, 20, 50, 100")
