"""End to end: the tiny study through all stages, its report, and a resumed run.

Checks that every planned result exists and loads, that every figure file is a
valid PNG referenced by the report (and inlined byte for byte), that the report
carries the paper's values, the study file, the versions and the provenance, and
that it renders in headless Chromium.
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from forcespace.io.hdf5 import is_complete, load_result
from forcespace.report.load import open_study
from forcespace.study.pipeline import PIPELINE
from forcespace.study.runner import run_study

from .helpers import PNG_SIGNATURE


def test_every_result_exists_and_loads(tiny_root: Path) -> None:
    results = open_study(tiny_root)
    stages = {t.stage for t in results.tasks}
    assert stages == {s.name for s in PIPELINE}
    per_replica = sum(s.scope == "replica" for s in PIPELINE)
    per_point = sum(s.scope == "point" for s in PIPELINE)
    per_study = sum(s.scope == "study" for s in PIPELINE)
    assert (per_replica, per_point, per_study) == (1, 8, 2)  # paper_route beside freeenergy
    replicas = results.study.replicas
    assert replicas == 2  # the tiny study runs two replicas per point
    n_tasks = (per_point + per_replica * replicas) * len(results.grid) + per_study
    assert len(results.tasks) == n_tasks
    for task in results.tasks:
        assert is_complete(task.path), task.label
        load_result(task.path)
    flow = results.load("rheology")
    assert flow.mu_star.shape == (2, 2)
    # the replicas are independent trajectories that share the point's snapshots
    point = results.grid[0]
    sims = [
        load_result(t.path) for t in results.tasks if t.stage == "simulate" and t.point == point
    ]
    assert [len(s.snapshots) for s in sims] == [2, 1]
    assert not np.array_equal(sims[0].snapshots[0].positions, sims[1].snapshots[0].positions)
    assert len(results.load("tile", point).tilings) == 3


def test_rerun_skips_every_task(tiny_root: Path) -> None:
    results = open_study(tiny_root)
    outcome = run_study(results.study, PIPELINE, tiny_root, scheduler="serial")
    assert not outcome.computed
    assert len(outcome.skipped) == len(results.tasks)


def _figures(root: Path) -> list[Path]:
    return sorted((root / "report" / "figures").glob("*.png"))


def test_every_figure_is_a_valid_png(tiny_root: Path) -> None:
    import matplotlib.image as mpimg

    figures = _figures(tiny_root)
    assert len(figures) >= 30
    for path in figures:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE), path.name
        image = mpimg.imread(path)
        assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100, path.name
        assert float(np.ptp(image[..., :3])) > 0.1, f"{path.name} is blank"


def test_report_references_and_inlines_every_figure(tiny_root: Path) -> None:
    page = (tiny_root / "report" / "index.html").read_text(encoding="utf-8")
    inlined = re.findall(
        r'src="data:image/png;base64,([^"]+)" alt="[^"]*" data-file="([^"]+)"', page
    )
    by_file = {name: base64.b64decode(data) for data, name in inlined}
    figures = _figures(tiny_root)
    assert len(by_file) == len(figures)
    for path in figures:
        name = f"figures/{path.name}"
        assert name in by_file, f"{name} not in the report"
        assert by_file[name] == path.read_bytes(), f"{name} inlined bytes differ"
    assert "<img" in page and 'src="figures/' not in page  # self-contained


def test_report_has_summary_figures_paper_values_and_provenance(tiny_root: Path) -> None:
    names = {p.stem for p in _figures(tiny_root)}
    for wanted in (
        "summary_sigma_box_vs_sigma",
        "summary_p_script_vs_sigma",
        "summary_n1_script_vs_sigma",
        "summary_rho_v_vs_sigma",
        "summary_mu_sim_vs_sigma",
        "summary_eta_r_vs_sigma",
        "summary_mc_traces",
        "summary_mu_star_vs_sigma",
        "summary_peak_height_vs_phi",
        "summary_theta_1_vs_sigma",
        "rheology_viscosity",
        "rheology_flow_diagram",
        "rheology_mu_comparison",
        "rheology_eta_vs_mu",
        "correlate_g2_map_phi0.76_sigma10",
        "correlate_radial_fit_phi0.76_sigma10",
        "tile_tiling_phi0.76_sigma10",
        "tile_force_network_phi0.76_sigma10",
        "mc_g2_comparison_phi0.76_sigma10",
        "potential_potential_phi0.76_sigma10",
    ):
        assert wanted in names, wanted
    page = (tiny_root / "report" / "index.html").read_text(encoding="utf-8")
    assert "This study against the paper" in page
    for value in ("45.352", "0.0595", "2.19693", "5.17576", "6.5e-4", "0.785", "0.285", "15"):
        assert value in page, value
    for package in (
        "numpy",
        "scipy",
        "numba",
        "h5py",
        "dask",
        "forcespace",
        "Python",
        "sparse solver",
    ):
        assert f"<td>{package}</td>" in page, package
    study_text = (tiny_root / "study.toml").read_text(encoding="utf-8")
    assert "n_particles = 40" in study_text and "n_particles = 40" in page
    results = open_study(tiny_root)
    for task in results.tasks:  # every result is listed with its key
        assert task.key in page, task.label
    assert page.count("provenance: stage") == len(_figures(tiny_root))
    assert (tiny_root / "report" / "summary.csv").read_text().startswith("phi,sigma,eta_r")


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed (CI installs it)")
def test_report_renders_in_headless_chromium(tiny_root: Path, tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    shot = tmp_path / "shot.png"
    index = (tiny_root / "report" / "index.html").resolve()
    cmd = [
        str(_chromium()),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1200,2400",
        f"--screenshot={shot}",
        index.as_uri(),
    ]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True)
    assert shot.read_bytes().startswith(PNG_SIGNATURE)
    image = mpimg.imread(shot)
    assert image.shape[0] >= 1000 and image.shape[1] >= 1000
    assert float(np.ptp(image[..., :3])) > 0.5  # text and figures, not a blank page


def test_a_dropped_point_reruns_only_the_study_wide_stages(study_copy: Path) -> None:
    """docs/studies.md, "Points that shear-jam": drop the corner, move mu_c, rerun."""
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import REGISTRY

    text = (study_copy / "study.toml").read_text(encoding="utf-8")
    text = text.replace("phi = [0.76, 0.8]\nsigma = [10, 100]",
                        "points = [[0.76, 10], [0.76, 100], [0.8, 10]]")  # fmt: skip
    text = text.replace("[rheology]\n", "[rheology]\nmu_c_phi = 0.8\nmu_c_sigma = 10\n")
    assert "points = " in text and "mu_c_sigma = 10" in text
    (study_copy / "dropped.toml").write_text(text, encoding="utf-8")
    study = load_study(study_copy / "dropped.toml", registry=REGISTRY)
    outcome = run_study(study, PIPELINE, study_copy, scheduler="serial")
    assert sorted(r.stage for r in outcome.computed) == ["calibrate", "rheology"]
    flow = load_result(outcome.record("rheology").path)
    assert flow.mu_star.shape == (2, 2)
    assert np.isnan(flow.mu_star[1, 1]) and np.isfinite(flow.mu_star[0]).all()
