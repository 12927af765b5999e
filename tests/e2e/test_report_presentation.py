"""The tiny study's report reads like a paper's figures (issue 17 item 6).

Print-resolution PNGs of modest size; no raw LaTeX in the page; every panel of every
figure with axis labels and a title; a legend wherever an axes draws more than one
kind of mark; captions that cite only files of this repository.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from forcespace.report import figures, study_figures
from forcespace.report.load import collect_summary, open_study

REPO = Path(__file__).resolve().parents[2]
MIN_WIDTH_PX = 1000  # a 5.2 in wide figure at >= 190 dpi
MAX_PNG_BYTES = 400_000


def _page_text(root: Path) -> str:
    """The report's HTML without its verbatim blocks (study file, parameters) and images."""
    page = (root / "report" / "index.html").read_text(encoding="utf-8")
    page = re.sub(r"<pre>.*?</pre>", "", page, flags=re.S)
    return re.sub(r'src="data:[^"]*"', "", page)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", data[16:24])


def test_every_png_is_print_resolution_and_a_few_hundred_kb_at_most(tiny_root: Path) -> None:
    pngs = sorted((tiny_root / "report" / "figures").glob("*.png"))
    assert len(pngs) > 20
    for png in pngs:
        width, height = _png_size(png)
        assert width >= MIN_WIDTH_PX and height >= 500, (png.name, width, height)
        assert png.stat().st_size <= MAX_PNG_BYTES, (png.name, png.stat().st_size)


def test_the_page_has_no_raw_latex_outside_verbatim_blocks(tiny_root: Path) -> None:
    text = _page_text(tiny_root)
    raw = [text[max(0, m.start() - 40) : m.end() + 20] for m in re.finditer(r"\\[A-Za-z]", text)]
    assert raw == []
    assert "$" not in text  # every $...$ span was rendered
    assert "η<sub>r</sub>" in text and "σ<sub>xy</sub>/σ<sub>0</sub>" in text
    assert "𝒩<sub>1</sub>" in text  # \mathcal{N}_1 of the tiling's N1


def test_captions_cite_no_file_or_decision_that_is_not_in_the_repository(
    tiny_root: Path,
) -> None:
    text = _page_text(tiny_root).replace(str(tiny_root), "")  # the overview names the study
    assert not re.search(r"[Dd]ecision \d", text)
    assert "METHODS" not in text
    cited = set(re.findall(r"(?<![\w/.-])((?:[\w-]+/)*[\w-]+\.(?:md|py|toml))\b", text))
    cited -= {"study.toml"}  # the study file itself, shown in the page
    for name in cited:
        assert (REPO / name).exists() or (tiny_root / name).exists(), name
    for name in re.findall(r"\bforcespace(?:\.\w+)+", text):  # modules the captions name
        module = REPO / "src" / Path(*name.split("."))
        assert module.with_suffix(".py").exists() or module.is_dir(), name


def _marks(ax: Any) -> int:
    """Kinds of marks an axes draws: lines outside error-bar sets, error-bar sets,
    histogram bars (one), scatter collections (not colour maps, disks or tiles)."""
    from matplotlib.collections import PathCollection

    in_containers = {id(a) for c in ax.containers for a in c.get_children()}
    lines = [ln for ln in ax.lines if id(ln) not in in_containers and len(ln.get_xdata())]
    bars = [c for c in ax.containers if type(c).__name__ == "BarContainer"]
    errorbars = [c for c in ax.containers if type(c).__name__ == "ErrorbarContainer"]
    scatters = [c for c in ax.collections if type(c) is PathCollection]
    return len(lines) + len(errorbars) + min(len(bars), 1) + len(scatters)


def _problems(fig: Any) -> list[str]:
    """What a reader would miss on a figure: an axis label, a panel title, a legend."""
    out = []
    suptitle = fig._suptitle.get_text() if fig._suptitle is not None else ""
    panels = figures.data_axes(fig)
    # small multiples (the same marks on every panel) share the first panel's legend
    shared = len(panels) > 3 and panels[0].get_legend() is not None
    for k, ax in enumerate(panels):
        where = f"panel {k} ({ax.get_title() or ax.get_ylabel()!r})"
        if not ax.get_xlabel():
            out.append(f"{where}: no x label")
        if not ax.get_ylabel():
            out.append(f"{where}: no y label")
        if not (ax.get_title() or suptitle):
            out.append(f"{where}: no title")
        if _marks(ax) >= 2 and ax.get_legend() is None and not shared:
            out.append(f"{where}: {_marks(ax)} kinds of marks and no legend")
    return out


@pytest.fixture(scope="module")
def drawn(tiny_root: Path) -> list[tuple[list[str], list[str]]]:
    """(problems, panel titles) of every figure the report draws for the tiny study."""
    import matplotlib

    matplotlib.use("Agg")
    recorded: list[tuple[list[str], list[str]]] = []
    monkeypatch = pytest.MonkeyPatch()

    def record(fig: Any, *args: Any) -> bytes:
        titles = [ax.get_title() for ax in figures.data_axes(fig)]
        recorded.append((_problems(fig), titles))
        return b"\x89PNG\r\n\x1a\n"

    monkeypatch.setattr(figures, "_png", record)
    try:
        results = open_study(tiny_root)
        summary = collect_summary(results)
        figures.stage_figures(results, summary)
        study_figures.summary_figures(results, summary)
    finally:
        monkeypatch.undo()
    return recorded


def test_every_panel_has_axis_labels_a_title_and_a_legend_for_its_marks(
    drawn: list[tuple[list[str], list[str]]],
) -> None:
    assert len(drawn) > 20
    problems = [p for figure_problems, _ in drawn for p in figure_problems]
    assert problems == []


def test_the_g2_maps_across_sigma_each_carry_their_phi_and_sigma(
    drawn: list[tuple[list[str], list[str]]],
) -> None:
    # the tiny grid's largest phi is 0.8, at sigma 10 and 100: one panel each
    wanted = [r"$\phi$ = 0.8, $\sigma/\sigma_0$ = 10", r"$\phi$ = 0.8, $\sigma/\sigma_0$ = 100"]
    assert any(titles == wanted for _, titles in drawn)


def test_the_viscosity_figure_names_simulation_and_theory_in_its_legend(tiny_root: Path) -> None:
    from matplotlib.figure import Figure

    from forcespace.plots.rheology import plot_flow_curves, plot_viscosity

    flow = open_study(tiny_root).load("rheology")
    for plot in (plot_viscosity, plot_flow_curves):
        ax = plot(flow, ax=Figure().add_subplot())
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert any(label.startswith("simulation") for label in labels), labels
        assert any(label.startswith("theory") for label in labels), labels
        assert any("0.760" in label for label in labels), labels  # a colour per phi
    ax = plot_viscosity(flow, ax=Figure().add_subplot())
    lo, hi = ax.get_xlim()  # the stress axis spans the grid's stresses, no more
    assert lo == pytest.approx(float(flow.sigma[0])) and hi == pytest.approx(float(flow.sigma[-1]))
    eta = flow.eta_sim[np.isfinite(flow.eta_sim) & (flow.eta_sim > 0)]
    lo, hi = ax.get_ylim()  # and the viscosity axis the simulated viscosities within 2x
    assert eta.min() / 2.0 <= lo * 1.0001 and hi <= eta.max() * 2.0 * 1.0001, (lo, hi, eta)


def test_the_rheology_captions_give_the_law_and_say_there_is_no_wyart_cates_fit(
    tiny_root: Path,
) -> None:
    text = _page_text(tiny_root)
    assert "No Wyart-Cates fit ([rheology] fit_wyart_cates = false" in text  # tiny: off
    assert "Points: the simulated η<sub>r</sub> with 1 standard error" in text
