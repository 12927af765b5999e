"""``forcespace freeenergy POTENTIAL.h5 -o curve.h5``: stage 6 for one state point.

A thin layer over :func:`forcespace.freeenergy.curve.free_energy`. The potential is a
saved :class:`~forcespace.potential.model.EffectivePotential`. Parameters come from
``--params`` (a TOML file whose keys are fields of
:class:`~forcespace.freeenergy.curve.FreeEnergyParams`, at top level or under a
``[freeenergy]`` table) and the flags below, which override it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from forcespace.commands._config import check_output, read_stage_table

NAME = "freeenergy"
HELP = "free energy f(mu) and mu* of one state point (paper's, mechanical and NPT estimators)"

_FLAGS = ("n_v", "f_p_star", "calibrate_mu", "calibrate_with", "sigma", "n_sweeps",
          "npt_sweeps", "seed")  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace freeenergy``."""
    from forcespace.commands._flags import add_param_flag
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.freeenergy.curve import FreeEnergyParams as P

    parser.add_argument("potential", type=Path, help="EffectivePotential result file (.h5)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="result file (.h5)")
    add_force_argument(parser)
    parser.add_argument("--params", type=Path, default=None, help="TOML file of FreeEnergyParams")
    add_param_flag(parser, P, "n_v", "physical N_v", type=int)
    add_param_flag(parser, P, "f_p_star", "f_p*", type=float)
    add_param_flag(
        parser, P, "calibrate_mu", "fit f_p* to this mu*", type=float, none="f_p* as given"
    )
    add_param_flag(parser, P, "calibrate_with", "estimator of the fit: mechanical | npt | paper")
    add_param_flag(parser, P, "estimators", "comma list of mechanical, npt, paper")
    add_param_flag(parser, P, "sigma", "Gamma_yy = -Gamma_xx of the tiling box", type=float)
    add_param_flag(parser, P, "n_sweeps", "NVT sweeps per node", type=int)
    add_param_flag(parser, P, "npt_sweeps", "NPT sweeps", type=int)
    add_param_flag(parser, P, "seed", "random seed", type=int)
    parser.add_argument("--workers", type=int, default=1, help="processes for independent runs")
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")


def run(args: argparse.Namespace) -> int:
    """Compute, save and summarize the free-energy curve."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.freeenergy.curve import FreeEnergyParams, free_energy
    from forcespace.io.hdf5 import load_result
    from forcespace.potential.model import EffectivePotential
    from forcespace.progress import tqdm_progress

    refuse_overwrite(args.output, args.force)
    table = FreeEnergyParams.resolve_aliases(read_stage_table(args.params, "freeenergy"))
    for flag in _FLAGS:
        value = getattr(args, flag)
        if value is not None:
            table[flag] = value
    if args.estimators is not None:
        table["estimators"] = [e.strip() for e in args.estimators.split(",") if e.strip()]
    params = FreeEnergyParams.from_mapping(table)
    check_output(args.output)
    potential = load_result(args.potential, EffectivePotential)
    progress, close = (None, lambda: None) if args.no_progress else tqdm_progress("freeenergy")
    try:
        curve = free_energy(potential, params, progress, n_workers=args.workers)
    finally:
        close()
    curve.save(args.output)
    others = ", ".join(f"{k} {m:.4f}+-{e:.1g}" for k, (m, e) in curve.estimates().items())
    print(
        f"mu* = {curve.mu_star:.4f} +- {curve.mu_star_err:.2g} ({curve.method}; {others}), "
        f"f_p* = {curve.f_p_star:.4g}, saved {args.output}"
    )
    return 0
