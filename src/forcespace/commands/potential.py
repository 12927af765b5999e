"""``forcespace potential G2.h5 -o potential.h5``: stage 4, the effective potential from g2.

A thin layer over :func:`forcespace.potential.invert.effective_potential`; the
flags override the defaults of :class:`~forcespace.potential.invert.PotentialParams`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from forcespace.commands._config import check_output

NAME = "potential"
HELP = "effective pair potential V = F_c (V2 + V_HC) from a pair correlation (stage 4)"

_FLAGS = ("h_hc", "h_co", "smoothing_bins", "min_counts", "v2_clip")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace potential``."""
    from forcespace.commands._flags import add_param_flag
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.potential.invert import PotentialParams as P

    parser.add_argument("input", type=Path, help="PairCorrelation result file (.h5)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="result file (.h5)")
    add_force_argument(parser)
    add_param_flag(parser, P, "h_hc", "hard-core scale", type=float)
    add_param_flag(parser, P, "h_co", "Fermi cut-off centre", type=float)
    add_param_flag(parser, P, "smoothing_bins", "g2 smoothing [bins]", type=float)
    add_param_flag(parser, P, "min_counts", "low-count threshold", type=int)
    add_param_flag(parser, P, "v2_clip", "|V2| clip where counts are low", type=float)


def run(args: argparse.Namespace) -> int:
    """Load the g2, invert it, save the potential, print one line."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.correlation.g2 import PairCorrelation
    from forcespace.io.hdf5 import load_result
    from forcespace.potential.invert import PotentialParams, effective_potential

    refuse_overwrite(args.output, args.force)
    overrides = {k: getattr(args, k) for k in _FLAGS if getattr(args, k) is not None}
    params = PotentialParams.from_mapping(overrides)
    check_output(args.output)
    pc = load_result(args.input, PairCorrelation)
    potential = effective_potential(pc, params)
    path = potential.save(args.output)
    v2 = potential.v2
    print(
        f"{path}: V2 on {v2.shape[0]}x{v2.shape[1]} bins, range [{v2.min():.3g}, {v2.max():.3g}],"
        f" cut-off {potential.cutoff:.3g}"
    )
    return 0
