"""``forcespace mc POTENTIAL.h5 -o mc.h5``: stage 5, Monte Carlo of the vertex gas.

A thin layer over :func:`forcespace.montecarlo.sample.monte_carlo`. ``POTENTIAL``
is an EffectivePotential result file, or one of the analytic test potentials
``zero``, ``hard_core``. Parameters come from ``--params`` (a TOML file of
:class:`~forcespace.montecarlo.sample.MonteCarloParams` fields, at top level or under
``[montecarlo]``) and the flags, which override it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from forcespace.commands._config import check_output, read_stage_table

NAME = "mc"
HELP = "Metropolis Monte Carlo of the vertex gas in the tiling box (stage 5)"

_FLAGS = (
    "n_vertices", "ensemble", "mu_init", "f_p_star", "sigma", "n_sweeps", "n_tune_sweeps",
    "pair_counting", "record_every", "n_saved_frames", "seed",
)  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace mc``."""
    from forcespace.commands._flags import add_param_flag
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.montecarlo.sample import MonteCarloParams as P

    parser.add_argument("potential", help="EffectivePotential file (.h5), or 'zero', 'hard_core'")
    parser.add_argument("-o", "--output", type=Path, required=True, help="result file (.h5)")
    add_force_argument(parser)
    parser.add_argument("--params", type=Path, default=None, help="TOML file of MonteCarloParams")
    add_param_flag(parser, P, "n_vertices", "N_v", type=int)
    add_param_flag(parser, P, "ensemble", "npt or nvt", choices=("npt", "nvt"))
    add_param_flag(parser, P, "mu_init", "initial / fixed mu", type=float)
    add_param_flag(parser, P, "f_p_star", "f_p*", type=float)
    add_param_flag(parser, P, "sigma", "Gamma_yy = -Gamma_xx of the tiling box", type=float)
    add_param_flag(parser, P, "n_sweeps", "production sweeps", type=int)
    add_param_flag(parser, P, "n_tune_sweeps", "tuning sweeps", type=int)
    add_param_flag(
        parser, P, "pair_counting", "i < j or the paper's i != j", choices=("once", "seed_double")
    )
    add_param_flag(parser, P, "record_every", "sweeps between records", type=int)
    add_param_flag(parser, P, "n_saved_frames", "saved configurations", type=int)
    add_param_flag(parser, P, "seed", "random seed", type=int)
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")


def _potential(spec: str) -> Any:
    from forcespace.potential import analytic
    from forcespace.potential.model import EffectivePotential

    if spec == "zero":
        return analytic.zero_potential()
    if spec == "hard_core":
        return analytic.hard_core_potential()
    return EffectivePotential.load(spec)


def run(args: argparse.Namespace) -> int:
    """Run the chain, save the result, print one line."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.montecarlo.sample import MonteCarloParams, monte_carlo
    from forcespace.progress import tqdm_progress

    refuse_overwrite(args.output, args.force)
    mapping = MonteCarloParams.resolve_aliases(read_stage_table(args.params, "mc", "montecarlo"))
    mapping.update({k: getattr(args, k) for k in _FLAGS if getattr(args, k) is not None})
    params = MonteCarloParams.from_mapping(mapping)
    check_output(args.output)
    potential = _potential(args.potential)
    callback, close = (None, lambda: None) if args.no_progress else tqdm_progress("mc")
    try:
        result = monte_carlo(potential, params, progress=callback)
    finally:
        close()
    path = result.save(args.output)
    print(
        f"{path}: {params.ensemble} N_v={params.n_vertices}, <mu> = {result.mu.mean():.4f},"
        f" <U>/N = {result.energy.mean() / params.n_vertices:.4g},"
        f" acceptance {result.vertex_acceptance:.2f} / {result.box_acceptance:.2f}"
    )
    return 0
