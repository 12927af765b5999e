"""Steady-state summaries of a finished study's trajectories, as JSON on stdout.

    python scripts/compare_summaries.py ROOT ['{"window": "fixed"}'] > summaries.json

Recomputes stage ``summarize`` at every point of the study in ROOT from its stored
simulations, with the study's ``[summarize]`` parameters updated by the optional JSON
object, using whichever forcespace is on the path: run it with two installs (e.g.
``PYTHONPATH=<a worktree>/src``) or two parameter sets to see what an estimator change
does to eta_r, mu and their errors on real data (issue 15 item 1).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from forcespace.io.hdf5 import load_result
from forcespace.report.load import open_study
from forcespace.suspension.summary import summarize


def main() -> None:
    root = Path(sys.argv[1])
    changes = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
    study = open_study(root)
    out = {}
    for point in study.grid:
        tasks = [t for t in study.tasks if t.stage == "simulate" and t.point == point]
        trajectories = [load_result(t.path) for t in tasks]
        params = dataclasses.replace(study.study.params_for("summarize", point), **changes)
        result = summarize(trajectories, params, phi=point.phi, sigma=point.sigma)
        out[point.label] = {
            k: v for k, v in dataclasses.asdict(result).items() if isinstance(v, float | int)
        }
    json.dump(out, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
