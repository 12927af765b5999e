"""``forcespace rheology GRID -o diagram.h5``: stage 7, the flow diagram from mu*(phi, sigma).

A thin layer over :func:`forcespace.rheology.diagram.flow_diagram`. ``GRID`` is a
``.csv`` (long format: columns ``phi, sigma, mu_star`` and optionally
``mu_star_err, eta_sim, eta_sim_err, mu_sim, mu_sim_err, frictional_fraction,
frictional_fraction_err``) or ``.npz`` file (:mod:`forcespace.rheology.grid`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from forcespace.commands._config import check_output

NAME = "rheology"
HELP = "viscosity, flow curves and the DST flow diagram from a grid of mu*(phi, sigma)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace rheology``."""
    from forcespace.commands._flags import add_param_flag, field_default, shown
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.rheology.diagram import RheologyParams as P

    parser.add_argument("grid", type=Path, help="state-point grid (.csv or .npz)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="result file (.h5)")
    add_force_argument(parser)
    add_param_flag(parser, P, "law", "power (seed Eq. 7) | boyer")
    add_param_flag(parser, P, "mu_c", "mu_c", type=float, none="mu*(mu_c_phi, mu_c_sigma)")
    add_param_flag(parser, P, "interpolant", "pchip | spline")
    parser.add_argument(
        "--no-wyart-cates",
        action="store_true",
        help="skip the Wyart-Cates fit: fit_wyart_cates = False "
        f"(default {shown(field_default(P, 'fit_wyart_cates'))})",
    )


def run(args: argparse.Namespace) -> int:
    """Build, save and summarize the flow diagram."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.rheology.diagram import RheologyParams, flow_diagram
    from forcespace.rheology.grid import load_grid

    refuse_overwrite(args.output, args.force)
    flags = {"law": args.law, "mu_c": args.mu_c, "interpolant": args.interpolant}
    flags = {k: v for k, v in flags.items() if v is not None}
    if args.no_wyart_cates:
        flags["fit_wyart_cates"] = False
    params = RheologyParams.from_mapping(flags)
    check_output(args.output)
    grid = load_grid(args.grid)
    phi, sigma, mu = grid.pop("phi"), grid.pop("sigma"), grid.pop("mu_star")
    err = grid.pop("mu_star_err", None)
    diagram = flow_diagram(phi, sigma, mu, err, params, **grid)
    diagram.save(args.output)
    sim = "" if diagram.phi_dst_sim is None else f", simulation {diagram.phi_dst_sim:.4f}"
    wc = "" if diagram.phi_dst_wc is None else f", Wyart-Cates {diagram.phi_dst_wc:.4f}"
    print(
        f"mu_c = {diagram.mu_c:.4f}, phi_DST: theory {diagram.phi_dst:.4f}{sim}{wc}; "
        f"saved {args.output}"
    )
    return 0
