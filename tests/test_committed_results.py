"""The workstation study's committed results (issue 17 item 3): ``summary.csv`` loads and
holds every grid point of the shipped study file, and each figure the issue names is in
the committed report folder."""

from __future__ import annotations

import csv
import json
import math
import tomllib
from pathlib import Path

import pytest

from forcespace.studies import study_path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "workstation"

#: Figures issue 17 item 4 names, by the report's file stem (a prefix for per-point ones).
NAMED_FIGURES = {
    "g2 maps at three phi (Fig. 2a)": "correlate_g2_maps_sigma10",
    "g2 maps at every point": "correlate_g2_maps_every_point",
    "potentials (Fig. 2b)": "potential_potential_phi",
    "Monte Carlo g2 against the data (Fig. 2c)": "mc_g2_comparison_phi",
    "epsilon(mu, N_v) (Fig. 3)": "paper_route_epsilon_phi",
    "f(mu) and its minimum (Fig. 3 inset)": "freeenergy_free_energy_phi",
    "mu*(phi, sigma) with the DST inset (Fig. 4)": "rheology_mu_star",
    "DST condition (Fig. 4 inset)": "rheology_dst_condition",
    "viscosity against sigma": "rheology_viscosity",
    "viscosity against mu with mu_c": "rheology_eta_vs_mu",
    "clustering H against sigma": "summary_peak_height_vs_sigma",
    "clustering H against phi": "summary_peak_height_vs_phi",
    "clustering xi against sigma": "summary_xi_hwhm_vs_sigma",
    "clustering xi against phi": "summary_xi_hwhm_vs_phi",
    "clustering I against sigma": "summary_intensity_vs_sigma",
    "clustering I against phi": "summary_intensity_vs_phi",
    "simulated flow curves": "summary_eta_r_vs_sigma",
    "flow curves with the DST line": "rheology_flow_curves",
    "flow diagram": "rheology_flow_diagram",
    "mu* against the simulated mu": "rheology_mu_comparison",
}


def _rows() -> list[dict[str, str]]:
    with (RESULTS / "summary.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_summary_holds_every_point_of_the_shipped_study() -> None:
    grid = tomllib.loads(study_path("workstation").read_text())["grid"]["points"]
    rows = _rows()
    assert sorted((float(r["phi"]), float(r["sigma"])) for r in rows) == sorted(
        (float(phi), float(sigma)) for phi, sigma in grid
    )
    for row in rows:  # every point simulated, tiled and sampled
        for column in ("eta_r", "mu_sim", "n_v", "mc_g2_chi2", "mu_star_paper"):
            assert math.isfinite(float(row[column])), (row["phi"], row["sigma"], column)
    # the corrected route's mu* is finite where determined, NaN (not made up) elsewhere
    assert any(math.isfinite(float(r["mu_star"])) for r in rows)


def test_committed_study_file_is_the_shipped_one() -> None:
    committed = tomllib.loads((RESULTS / "study.toml").read_text())
    shipped = tomllib.loads(study_path("workstation").read_text())
    assert committed == shipped


@pytest.mark.parametrize("what", sorted(NAMED_FIGURES))
def test_named_figure_is_committed(what: str) -> None:
    stem = NAMED_FIGURES[what]
    found = sorted((RESULTS / "figures").glob(f"{stem}*.png"))
    assert found, f"{what}: no figures/{stem}*.png"
    assert all(p.stat().st_size > 10_000 for p in found)


def test_timings_and_provenance() -> None:
    with (RESULTS / "timings.csv").open(newline="") as f:
        timings = list(csv.DictReader(f))
    stages = {t["stage"] for t in timings}
    assert {"simulate", "tile", "correlate", "refine", "mc", "freeenergy"} <= stages
    assert all(float(t["cpu_s"]) >= 0 for t in timings)
    provenance = json.loads((RESULTS / "provenance.json").read_text())
    assert len(provenance["commit"]) >= 7
    total = sum(p.stat().st_size for p in RESULTS.rglob("*") if p.is_file())
    assert total < 8e6, f"{total / 1e6:.1f} MB: the committed results must stay a few MB"
