"""Study files: grids, stage tables, and errors that name the key and the range."""

from __future__ import annotations

import pytest
from toy_study_stages import TOY_REGISTRY, SummaryParams, ToyParams

from forcespace.errors import DataFormatError, ParameterError
from forcespace.params import Params
from forcespace.study.config import StatePoint, load_study, study_from_mapping
from forcespace.study.runner import Stage, study_tables


def _study(text: str, tmp_path, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_study(path, registry=TOY_REGISTRY)


def test_product_grid_and_defaults(tmp_path) -> None:
    study = _study("seed = 5\n[grid]\nphi = [0.76, 0.78]\nsigma = [1, 10, 100]\n", tmp_path)
    assert study.name == "s"
    assert study.seed == 5
    assert len(study.grid) == 6
    assert study.grid[0] == StatePoint(0.76, 1.0)
    assert study.grid[-1] == StatePoint(0.78, 100.0)
    assert study.params["sample"] == ToyParams(phi=0.76, sigma=1.0)
    assert study.params["summary"] == SummaryParams()


def test_explicit_points_and_point_injection(tmp_path) -> None:
    text = 'name = "x"\n[grid]\npoints = [[0.8, 100], [0.78, 2.5]]\n[sample]\nn = 4\n'
    study = _study(text, tmp_path)
    assert study.name == "x"
    assert [p.to_dict() for p in study.grid] == [
        {"phi": 0.8, "sigma": 100.0},
        {"phi": 0.78, "sigma": 2.5},
    ]
    p = study.params_for("sample", study.grid[1])
    assert (p.n, p.phi, p.sigma) == (4, 0.78, 2.5)
    # a table without phi/sigma fields is returned unchanged
    assert study.params_for("summary", study.grid[1]) == SummaryParams()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[grid]\nphi=[0.5]\nsigma=[1]\n[sample]\nnn = 3\n", "unknown key sample.nn"),
        ("[grid]\nphi=[0.5]\nsigma=[1]\n[sample]\nn = 'many'\n", "sample.n must be an integer"),
        ("[grid]\nphi=[0.5]\nsigma=[1]\n[sample]\nn = 0\n", "n=0 must lie in [1, 1000000]"),
        ("[grid]\nphi=[0.5]\nsigma=[1]\n[sample]\nphi = 0.4\n", "sample.phi is set by the grid"),
        ("[grid]\nphi=[0.95]\nsigma=[1]\n", "grid.phi=0.95 must lie in (0.0, 0.9)"),
        ("[grid]\nphi=[0.5]\nsigma=[-1]\n", "grid.sigma=-1.0 must lie in (0.0, inf)"),
        ("[grid]\nphi=[0.5]\nsigma=['a']\n", "grid.sigma must be a number"),
        ("[grid]\nphi=[0.5]\n", "grid needs both phi and sigma"),
        ("[grid]\nphi=[0.5]\nsigma=[1]\nrho=[2]\n", "unknown key grid.rho"),
        ("[grid]\npoints=[[0.5, 1], [0.5, 1]]\n", "appears twice"),
        ("[grid]\npoints=[[0.5]]\n", "grid.points[0] must be [phi, sigma]"),
        ("[grid]\nphi=[]\nsigma=[1]\n", "grid.phi must be a non-empty list"),
        ("seed = -1\n[grid]\nphi=[0.5]\nsigma=[1]\n", "seed=-1 must lie in [0,"),
        ("seed = 1.5\n[grid]\nphi=[0.5]\nsigma=[1]\n", "seed must be an integer"),
        ("[grid]\nphi=[0.5]\nsigma=[1]\n[tilee]\n", "unknown key tilee; allowed keys:"),
        ("name = 'x'\n", "missing table [grid]"),
    ],
)
def test_bad_study_names_key_and_range(tmp_path, text: str, needle: str) -> None:
    with pytest.raises(ParameterError) as info:
        _study(text, tmp_path)
    message = str(info.value)
    assert needle in message
    assert "s.toml" in message  # the file is named


def test_unknown_key_suggests_the_closest_and_hides_point_fields(tmp_path) -> None:
    with pytest.raises(ParameterError) as info:
        _study("[grid]\nphi=[0.5]\nsigma=[1]\n[sample]\nscal = 2.0\n", tmp_path)
    message = str(info.value)
    assert "unknown key sample.scal (did you mean scale?); allowed keys: n, scale" in message


def test_summary_range_error(tmp_path) -> None:
    with pytest.raises(ParameterError, match=r"power=9.0 must lie in \[0.0, 4.0\]"):
        _study("[grid]\nphi=[0.5]\nsigma=[1]\n[summary]\npower = 9.0\n", tmp_path)


def test_malformed_and_missing_files(tmp_path) -> None:
    with pytest.raises(DataFormatError, match=r"bad.toml: not valid TOML .*line 2"):
        _study("[grid]\nphi = [0.5]]\n", tmp_path, name="bad.toml")
    with pytest.raises(DataFormatError, match=r"nope\.toml: cannot read"):
        load_study(tmp_path / "nope.toml", registry=TOY_REGISTRY)


def test_pipeline_tables_come_from_its_stages() -> None:
    from forcespace.study.pipeline import PIPELINE, REGISTRY

    assert set(REGISTRY) == {s.params_key for s in PIPELINE}
    for stage in PIPELINE:
        assert REGISTRY[stage.params_key] is stage.params
        assert issubclass(stage.params, Params)


def test_load_study_defaults_to_the_pipelines_tables() -> None:
    study = study_from_mapping({"grid": {"phi": [0.5], "sigma": [1]}, "calibrate": {}})
    assert {"calibrate", "refine", "paper_route", "summarize"} <= set(study.params)


def test_one_table_one_class() -> None:
    stages = (
        Stage("a", "shared", (), "point", lambda ctx: None, params=ToyParams),
        Stage("b", "shared", (), "point", lambda ctx: None, params=SummaryParams),
    )
    with pytest.raises(ParameterError, match=r"table \[shared\] is declared as ToyParams"):
        study_tables(stages)
    with pytest.raises(ParameterError, match="must be a Params subclass"):
        Stage("c", "c", (), "point", lambda ctx: None, params=dict)  # type: ignore[arg-type]
