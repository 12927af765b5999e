"""The tiny study's summaries with the detected window and the jackknife (issue 15 item 1).

Only ``summarize`` changed when the estimator did (the window is detected, ratio errors
are block-jackknifed over blocks of at least 2 g): the values below pin it on the tiny
study, as its simulations make them. They are a toy's (N = 40-60 over a tenth of a
strain), so what they pin is the estimator, not physics. Before (fixed window from the
equilibration strain, 2-10 batch means, quadrature of relative errors), at
(0.76, 10): eta_r 60.27 +- 22.1, mu 1.248 +- 0.172; at (0.8, 10): eta_r -4578 +- 1.8e5
(a window over which the mean rate nearly vanished).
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
    "phi0.76_sigma10": (50.096850486179676, 11.07333099667585, 1.6048314452517427,
                        0.4418312214490425, 0.03880542886560032, 2),
    "phi0.76_sigma100": (28.246949090799617, 3.0403518906641462, 3.52379884967691,
                         0.8899540311321796, 0.0662294853261781, 2),
    "phi0.8_sigma10": (259.61016034787383, 220.27713354372293, 0.6300081721446164,
                       0.10512029216566177, 0.04151808882394419, 2),
    "phi0.8_sigma100": (87.02856058538451, 103.9800392289576, 1.0690538889799988,
                        0.5530168388696928, 0.06137965442304573, 2),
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
