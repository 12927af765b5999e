"""``forcespace tile`` on the LF_DEM sample: writes tilings and both summary tables."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from forcespace.commands import tile
from forcespace.errors import DataFormatError
from forcespace.tiling.build import ForceTiling
from sample_paths import LFDEM_INT as INT
from sample_paths import LFDEM_PAR as PAR


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    tile.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.skipif(not PAR.exists(), reason="LF_DEM sample not available")
def test_tile_lfdem(tmp_path, capsys):
    out = tmp_path / "tilings"
    assert tile.run(_args("--lfdem", str(PAR), str(INT), "-o", str(out), "--no-progress")) == 0
    assert "tiled 3 frames" in capsys.readouterr().out
    t = ForceTiling.load(out / "frame_0001.h5")
    assert t.n_particles == 500
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert len(rows) == 3 and float(rows[1]["n_v"]) == t.n_v
    (point,) = list(csv.DictReader((out / "statepoints.csv").open()))
    assert int(point["n_frames"]) == 3
    assert np.isclose(float(point["sigma"]), 15.0)


def test_tile_needs_one_input(tmp_path):
    with pytest.raises(DataFormatError, match="either"):
        tile.run(_args("-o", str(tmp_path)))
