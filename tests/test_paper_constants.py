"""The paper's numbers live in :mod:`forcespace.paper`, and the defaults read them there.

Issue 15 item 4: sigma_box 15, f_p* 6.5e-4, the ideal-gas 0.3572, N_v 3000... were
literals in about ten places. The values are pinned here bit for bit (the content keys
of results hash the parameters, so a changed float renames every result), every default
that is the paper's value is checked to be it, and a scan of ``src/`` finds the
distinctive literals nowhere else than in the files listed as not yet moved.
"""

from __future__ import annotations

import ast
import dataclasses
import math
import re
from pathlib import Path

import pytest

from forcespace import paper
from forcespace.freeenergy.calibrate import CalibrationParams
from forcespace.freeenergy.curve import FreeEnergyParams
from forcespace.freeenergy.ideal import ideal_mu_star
from forcespace.montecarlo.box import box_area, mu_of_area, tiling_box
from forcespace.montecarlo.sample import MonteCarloParams
from forcespace.potential.invert import PotentialParams
from forcespace.potential.model import cutoff_radius, fermi_cutoff
from forcespace.rheology.diagram import RheologyParams
from forcespace.tiling.build import TilingParams

SRC = Path(__file__).resolve().parents[1] / "src" / "forcespace"

PINNED = {  # the exact values the defaults held before forcespace.paper (bit-identity)
    "SIGMA_BOX": 15.0,
    "F_P_STAR": 6.5e-4,
    "N_V": 3000,
    "IDEAL_GAS_MU_STAR": 0.3572,
    "H_HC": 0.02,
    "H_CO": 10.0,
    "FERMI_STEEPNESS": 3.0,
    "EPSILON_N_V": (128, 256, 512, 768, 1024),
    "EPSILON_N_MC": (50000, 50000, 50000, 37500, 25000),
    "EPSILON_FIT_N_V": (512, 1024),
    "EPSILON_POWER": 3.0,
    "CALIBRATION_PHI": 0.80,
    "CALIBRATION_SIGMA": 100.0,
}

# (Params class, field) -> the paper's constant its default is
DEFAULTS = {
    (TilingParams, "sigma_box"): "SIGMA_BOX",
    (MonteCarloParams, "sigma"): "SIGMA_BOX",
    (MonteCarloParams, "n_vertices"): "N_V",
    (MonteCarloParams, "f_p_star"): "F_P_STAR",
    (MonteCarloParams, "mu_init"): "IDEAL_GAS_MU_STAR",
    (FreeEnergyParams, "sigma"): "SIGMA_BOX",
    (FreeEnergyParams, "n_v"): "N_V",
    (FreeEnergyParams, "f_p_star"): "F_P_STAR",
    (FreeEnergyParams, "paper_n_v"): "EPSILON_N_V",
    (FreeEnergyParams, "paper_n_mc"): "EPSILON_N_MC",
    (FreeEnergyParams, "paper_fit_n_v"): "EPSILON_FIT_N_V",
    (FreeEnergyParams, "paper_power"): "EPSILON_POWER",
    (CalibrationParams, "f_p_star"): "F_P_STAR",
    (PotentialParams, "h_hc"): "H_HC",
    (PotentialParams, "h_co"): "H_CO",
    (PotentialParams, "fermi_steepness"): "FERMI_STEEPNESS",
    (RheologyParams, "mu_c_phi"): "CALIBRATION_PHI",
    (RheologyParams, "mu_c_sigma"): "CALIBRATION_SIGMA",
}

# Where the distinctive literals (float 15.0, 6.5e-4, 0.3572; int 3000) may still be
# written. Each entry: (file under src/forcespace, value) -> why it is not forcespace.paper.
NOT_MOVED = {
    ("suspension/laws.py", 15.0): "the 4/15 of Jeffrey-Onishi's Y^A_11, not sigma_box",
}
DISTINCTIVE = {(float, 15.0), (float, 6.5e-4), (float, 0.3572), (int, 3000)}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_values_are_the_old_defaults_bit_for_bit(name: str) -> None:
    value = getattr(paper, name)
    want = PINNED[name]
    assert type(value) is type(want)
    if isinstance(want, float):
        assert value.hex() == want.hex()
    else:
        assert value == want


def test_every_constant_is_pinned_and_exported() -> None:
    public = {n for n in vars(paper) if n.isupper()}
    assert public == set(PINNED) == set(paper.__all__)


@pytest.mark.parametrize(("cls", "field"), sorted(DEFAULTS, key=lambda k: (k[0].__name__, k[1])))
def test_defaults_are_the_papers(cls: type, field: str) -> None:
    default = next(f.default for f in dataclasses.fields(cls) if f.name == field)
    assert default is getattr(paper, DEFAULTS[(cls, field)])


def test_function_defaults_are_the_papers() -> None:
    assert tiling_box(0.5).tolist() == tiling_box(0.5, paper.SIGMA_BOX).tolist()
    assert box_area(0.4) == box_area(0.4, paper.SIGMA_BOX)
    assert mu_of_area(1000.0) == mu_of_area(1000.0, paper.SIGMA_BOX)
    r = 9.5
    assert fermi_cutoff(r, paper.H_CO) == fermi_cutoff(r, paper.H_CO, paper.FERMI_STEEPNESS)
    assert cutoff_radius(paper.H_CO) == cutoff_radius(paper.H_CO, paper.FERMI_STEEPNESS)


def test_ideal_gas_mu_star_is_the_exact_one_rounded() -> None:
    """mu* = (1 + 1/(f_p* sigma^2))^(-1/2) (METHODS.md 5.2) at the paper's numbers."""
    exact = ideal_mu_star(paper.F_P_STAR, paper.SIGMA_BOX)
    assert math.isclose(exact, mu_of_area(1.0 / paper.F_P_STAR, paper.SIGMA_BOX))
    assert round(exact, 4) == paper.IDEAL_GAS_MU_STAR


def test_epsilon_sizes_match() -> None:
    assert len(paper.EPSILON_N_MC) == len(paper.EPSILON_N_V)
    assert set(paper.EPSILON_FIT_N_V) <= set(paper.EPSILON_N_V)
    n_mc = dict(zip(paper.EPSILON_N_V, paper.EPSILON_N_MC, strict=True))
    assert (n_mc[512], n_mc[1024]) == (50000, 25000)  # SI: "from 25000 ... to 50000"


def _literals(path: Path) -> set[tuple[type, float]]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Constant) and (type(node.value), node.value) in DISTINCTIVE:
            found.add((type(node.value), node.value))
    return found


def test_the_papers_literals_are_written_only_in_forcespace_paper() -> None:
    stray = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel == "paper.py":
            continue
        for _, value in _literals(path):
            if (rel, value) not in NOT_MOVED:
                stray.append(f"{rel}: {value!r}")
    assert not stray, f"the paper's numbers written outside forcespace.paper: {stray}"


# --- sigma_box: one name for the tiling-box stress ------------------------------------
# The field stays ``sigma`` in MonteCarloParams and FreeEnergyParams: its name is in the
# canonical JSON that every content key hashes, so a rename would rename every mc,
# freeenergy, paper_route, calibrate and rheology result. ``sigma_box`` is the key that
# study files and flags document (Params.ALIASES); ``sigma`` is still read.


@pytest.mark.parametrize("cls", [MonteCarloParams, FreeEnergyParams])
def test_sigma_box_is_the_documented_key_and_the_content_key_is_unchanged(cls: type) -> None:
    assert cls.documented_key("sigma") == "sigma_box"
    by_alias = cls.from_mapping({"sigma_box": 12.0})
    assert by_alias.sigma == 12.0
    assert by_alias.canonical_json() == cls.from_mapping({"sigma": 12.0}).canonical_json()
    assert '"sigma":12.0' in by_alias.canonical_json()  # the field's name, as before
    assert "sigma_box" not in by_alias.canonical_json()


def test_a_study_table_takes_sigma_box() -> None:
    from forcespace.study.config import study_from_mapping

    grid = {"phi": [0.78], "sigma": [10]}
    new = study_from_mapping({"grid": grid, "mc": {"sigma_box": 12}, "freeenergy": {}})
    old = study_from_mapping({"grid": grid, "mc": {"sigma": 12}})
    assert new.params["mc"].sigma == 12.0
    assert new.params["mc"].canonical_json() == old.params["mc"].canonical_json()
    assert new.params["freeenergy"].sigma == paper.SIGMA_BOX
    assert new.params["tile"].sigma_box == paper.SIGMA_BOX


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"sigma_box": 12, "sigma": 15}, "mc.sigma_box and mc.sigma name one parameter"),
        ({"sigma_bx": 12}, "unknown key mc.sigma_bx (did you mean sigma_box?)"),
        ({"sigma_box": "x"}, "mc.sigma_box must be a number"),
    ],
)
def test_a_study_table_says_sigma_box(table: dict, message: str) -> None:
    from forcespace.errors import ParameterError
    from forcespace.study.config import study_from_mapping

    with pytest.raises(ParameterError, match=re.escape(message)):
        study_from_mapping({"grid": {"phi": [0.78], "sigma": [10]}, "mc": table})
