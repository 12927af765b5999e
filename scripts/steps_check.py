"""The estimate's steps per strain against the steps a finished study took, per point.

    python scripts/steps_check.py ROOT

For every finished simulation of the study in ROOT: its steps (recorded rows x
``record_interval``) per unit of strain over the whole run and over the steady part
(after ``equilibration_strain``), beside :func:`forcespace.estimate.steps.measured_step_model`'s
prediction (what ``forcespace estimate`` used), their ratio, and the CPU seconds per
step the runner timed (``ROOT/timings``; a task resumed from a checkpoint times only
its last segment, so its CPU per step reads low). It says where the estimate's simulation cost
is off, and whether by steps or by cost per step.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from forcespace.estimate.steps import measured_step_model
from forcespace.io.hdf5 import load_result
from forcespace.report.load import open_study
from forcespace.study.runner import task_timings


def main() -> None:
    root = Path(sys.argv[1])
    study = open_study(root)
    cpu = {t["key"]: float(t["cpu_s"]) for t in task_timings(root) if t["stage"] == "simulate"}
    model = None
    print("point              strain  steps/strain  steady  predicted  ratio  cpu ms/step")
    ratios = []
    for task in (t for t in study.tasks if t.stage == "simulate"):
        if not Path(task.path).is_file():
            continue
        traj = load_result(task.path)
        p = traj.params
        if model is None:
            model = measured_step_model(springs=p.springs)
        strain = np.asarray(traj.rheology.strain)
        steps = np.arange(strain.size) * p.record_interval
        steady = strain >= p.equilibration_strain
        whole = steps[-1] / strain[-1]
        late = np.ptp(steps[steady]) / np.ptp(strain[steady]) if steady.sum() > 1 else np.nan
        predicted = model.steps_per_strain(
            task.point.phi, task.point.sigma, p.disp_max, p.n_particles
        )
        ratios.append(whole / predicted)
        ms = 1e3 * cpu[task.key] / steps[-1] if task.key in cpu else np.nan
        print(
            f"{task.point.label:18s} {strain[-1]:6.2f} {whole:12.0f} {late:7.0f} {predicted:10.0f}"
            f" {whole / predicted:6.2f} {ms:12.2f}"
        )
    if ratios:
        print(
            f"steps / predicted: median {np.median(ratios):.2f}, "
            f"range {min(ratios):.2f}-{max(ratios):.2f}"
        )


if __name__ == "__main__":
    main()
