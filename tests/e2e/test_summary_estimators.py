"""The tiny study's summaries with the detected window and the jackknife (issue 15 item 1).

Only ``summarize`` changed when the estimator did (the window is detected, ratio errors
are block-jackknifed over blocks of at least 2 g): the values below pin it on the tiny
study, as its simulations make them. They are a toy's (N = 40-60 over a tenth of a
strain), so what they pin is the estimator, not physics. Before (fixed window from the
equilibration strain, 2-10 batch means, quadrature of relative errors), at
(0.76, 10): eta_r 60.27 +- 22.1, mu 1.248 +- 0.172; at (0.8, 10): eta_r -4578 +- 1.8e5
(a window over which the mean rate nearly vanished). The simulations changed once since
(LF_DEM's lubrication choices became the defaults, docs/lfdem.md): with forcespace's
former choices the pins were eta_r 50.10 +- 11.07, mu 1.605 +- 0.442 at (0.76, 10) and
eta_r 259.6 +- 220.3, mu 0.630 +- 0.105 at (0.8, 10).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forcespace.io.hdf5 import load_result
from forcespace.report.load import open_study
from forcespace.stats import block_jackknife_ratio
from forcespace.suspension.summary import steady_mask

PINNED = {  # eta_r, eta_r_err, mu, mu_err, steady_start_strain, n_blocks_used
    "phi0.76_sigma10": (39.17945603886096, 2.188813462886298, 1.6700501429992294,
                        0.4785158354717648, 0.03925298957153525, 2),
    "phi0.76_sigma100": (26.83702298255209, 3.1355126095405352, 3.260487927369259,
                         0.7969182777719106, 0.0666687481078926, 2),
    "phi0.8_sigma10": (143.50858265517348, 158.69172625061495, 0.7414371894076078,
                       0.2359556804356553, 0.041706736406716266, 2),
    "phi0.8_sigma100": (83.78934036447417, 106.04654109122241, 1.0815072568258006,
                        0.6741918057570744, 0.0613725040801348, 2),
}  # fmt: skip


def test_tiny_summaries_are_the_detected_window_and_the_jackknife(tiny_root: Path) -> None:
    res = open_study(tiny_root)
    assert {p.label for p in res.grid} == set(PINNED)
    for point in res.grid:
        summary = res.load("summarize", point)
        got = (summary.eta_r, summary.eta_r_err, summary.mu, summary.mu_err,
               summary.steady_start_strain, summary.n_blocks_used)  # fmt: skip
        assert got == pytest.approx(PINNED[point.label], rel=1e-9), point.label
        # the same numbers by hand from the stored rows of the point's replicas
        trajs = [
            load_result(t.path) for t in res.tasks if t.stage == "simulate" and t.point == point
        ]
        assert len(trajs) == res.study.replicas == 2
        params = res.study.params_for("summarize", point)
        masks = [steady_mask(t, params) for t in trajs]
        starts = [float(t.rheology.strain[m][0]) for t, m in zip(trajs, masks)]
        assert max(starts) == pytest.approx(summary.steady_start_strain, rel=1e-12)
        pooled = {
            name: np.concatenate([getattr(t.rheology, name)[m] for t, m in zip(trajs, masks)])
            for name in ("sigma_xy", "shear_rate", "dt")
        }
        eta, eta_err = block_jackknife_ratio(
            pooled["sigma_xy"], pooled["shear_rate"], pooled["dt"], summary.n_blocks_used
        )
        assert eta == pytest.approx(summary.eta_r, rel=1e-12)
        assert eta_err <= summary.eta_r_err * (1 + 1e-12)  # or the replicas' scatter
