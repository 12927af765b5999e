"""The pipeline's handling of replicas: snapshot shares, pooled averages, pooled tilings."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.study.config import StatePoint
from forcespace.study.pipeline import compute_simulate, compute_summarize, replica_snapshots
from forcespace.study.runner import TaskContext
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.summary import SummaryParams, time_weighted_mean

POINT = StatePoint(0.76, 10.0)


@pytest.mark.parametrize("n, r", [(200, 1), (200, 3), (7, 2), (3, 5)])
def test_replica_shares_add_up_to_the_point_s_snapshots(n: int, r: int) -> None:
    shares = [replica_snapshots(n, k, r) for k in range(r)]
    assert sum(shares) == n and max(shares) - min(shares) <= 1
    assert replica_snapshots(n, None, r) == n


def _simulate(replica: int, n_replicas: int):
    params = SuspensionParams(
        n_particles=40, phi=0.76, sigma=10.0, disp_max=0.02, equilibration_strain=0.05,
        n_snapshots=3, snapshot_strain_interval=0.02, record_interval=5, solver="qdldl",
    )  # fmt: skip
    ctx = TaskContext("simulate", params, POINT, {}, seed=5 + replica, key="k",
                      replica=replica, n_replicas=n_replicas)  # fmt: skip
    return compute_simulate(ctx)


def test_replicas_record_their_share_and_summaries_pool_them() -> None:
    first, second = _simulate(0, 2), _simulate(1, 2)
    assert (len(first.snapshots), len(second.snapshots)) == (2, 1)
    params = SummaryParams(n_blocks=2)

    def summary(trajs):
        return compute_summarize(TaskContext("summarize", params, POINT, {"simulate": trajs},
                                             seed=0, key="s"))  # fmt: skip

    one = summary((first,))
    twice = summary((first, first))
    assert twice.eta_r == pytest.approx(one.eta_r, rel=1e-12)  # the same window, twice
    assert twice.strain_span == pytest.approx(2 * one.strain_span, rel=1e-12)
    both = summary((first, second))
    # the pooled shear rate is the time-weighted mean over both steady windows
    rows = []
    for t in (first, second):
        rh = t.rheology
        mask = rh.strain >= t.params.equilibration_strain
        if mask.sum() < 4:
            mask = rh.strain >= 0.5 * rh.strain[-1]
        rows.append((rh.shear_rate[mask], rh.dt[mask]))
    rate = np.concatenate([r for r, _ in rows])
    dt = np.concatenate([d for _, d in rows])
    assert both.shear_rate == pytest.approx(time_weighted_mean(rate, dt, 2)[0], rel=1e-12)
    assert both.max_overlap == max(first.max_overlap, second.max_overlap)
    # its error is at least the replicas' own scatter (two independent trajectories)
    means = [np.sum(r * d) / np.sum(d) for r, d in rows]
    scatter = np.std(means, ddof=1) / np.sqrt(2)
    batch = time_weighted_mean(rate, dt, 2)[1]
    assert both.shear_rate_err == pytest.approx(max(batch, scatter), rel=1e-12)
    # identical replicas do not scatter: only the batch-means error is left
    assert twice.shear_rate_err == pytest.approx(
        time_weighted_mean(np.tile(rows[0][0], 2), np.tile(rows[0][1], 2), 2)[1], rel=1e-12
    )
    # the batch-means-only choice is kept as a parameter
    plain = compute_summarize(TaskContext(
        "summarize", SummaryParams(n_blocks=2, replica_scatter=False), POINT,
        {"simulate": (first, second)}, seed=0, key="s",
    ))  # fmt: skip
    assert plain.shear_rate_err == pytest.approx(batch, rel=1e-12)
