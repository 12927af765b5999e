"""``forcespace simulate``: stage 1, the sheared dense suspension.

    forcespace simulate -o traj.h5 --n-particles 500 --phi 0.78 --sigma 10
    forcespace simulate -o traj.h5 --config study.toml [--checkpoint run.ckpt] [--gsd traj.gsd]

Parameters come from the ``[suspension]`` table of a TOML file (or its top level),
then from the command line, which wins. Everything is validated before anything
is written. A thin layer over :func:`forcespace.suspension.run.simulate`; prints one
summary line.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import typing
from pathlib import Path
from typing import TYPE_CHECKING, Any

from forcespace.commands._config import check_output, read_stage_table
from forcespace.errors import ParameterError

if TYPE_CHECKING:
    from forcespace.suspension.params import SuspensionParams

NAME = "simulate"
HELP = "shear a 2D dense suspension (LF_DEM model) and record snapshots"

_TEXTS = {  # the options' help where the bare default is not enough
    "sigma": "imposed shear stress sigma_xy [sigma0] (not the tiling box's sigma_box)",
}


def _fields() -> list[dataclasses.Field]:
    from forcespace.suspension.params import SuspensionParams

    return [f for f in dataclasses.fields(SuspensionParams) if f.init]


def _option_type(tp: Any) -> Any:
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) is typing.Literal:
        return str
    if args and typing.get_origin(tp) is not typing.Literal:
        return _option_type(args[0])
    return {"int": int, "float": float, "str": str, "bool": str}.get(
        getattr(tp, "__name__", ""), str
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One option per SuspensionParams field, plus output, config, checkpoint and GSD."""
    from forcespace.commands._flags import field_default, param_help, shown
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.suspension.params import SuspensionParams

    hints = typing.get_type_hints(SuspensionParams)
    parser.add_argument("-o", "--output", type=Path, required=True, help="trajectory file (.h5)")
    add_force_argument(parser)
    parser.add_argument("--config", type=Path, help="TOML file with a [suspension] table")
    parser.add_argument("--checkpoint", type=Path, help="checkpoint file (resumed if present)")
    parser.add_argument("--gsd", type=Path, help="also write the snapshots as a GSD trajectory")
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")
    group = parser.add_argument_group("model and run parameters (SuspensionParams)")
    for f in _fields():
        tp = hints[f.name]
        choices = typing.get_args(tp) if typing.get_origin(tp) is typing.Literal else None
        group.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f"p_{f.name}",
            metavar=None if choices else f.name.upper(),
            type=_option_type(tp),
            choices=choices,
            default=None,
            help=param_help(SuspensionParams, f.name, _TEXTS[f.name])
            if f.name in _TEXTS
            else f"default {shown(field_default(SuspensionParams, f.name))}",
        )


def build_params(args: argparse.Namespace) -> SuspensionParams:
    """SuspensionParams from the config file and the command-line options."""
    from forcespace.suspension.params import SuspensionParams

    values: dict[str, Any] = {}
    if args.config is not None:
        values.update(read_stage_table(args.config, "simulate", "suspension"))
    for f in _fields():
        v = getattr(args, f"p_{f.name}", None)
        if v is not None:
            values[f.name] = v
    try:
        return SuspensionParams.from_mapping(values)
    except ParameterError as exc:
        if args.config is not None:
            raise ParameterError(f"{args.config}: {exc}") from exc
        raise


def run(args: argparse.Namespace) -> int:
    """Parse, simulate, save; one summary line."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.suspension.run import simulate

    refuse_overwrite(args.output, args.force)
    params = build_params(args)
    for path in (args.output, args.checkpoint, args.gsd):
        if path is not None:
            check_output(path)
    close = None
    progress = None
    if not args.no_progress:
        from forcespace.progress import tqdm_progress

        progress, close = tqdm_progress("simulate (milli-strain)")
    try:
        traj = simulate(params, progress=progress, checkpoint=args.checkpoint)
    finally:
        if close is not None:
            close()
    traj.save(args.output)
    if args.gsd is not None and traj.snapshots:
        from forcespace.io.gsd import write_gsd

        write_gsd(traj.snapshots, args.gsd)
    rh = traj.rheology
    steady = rh.steady(params.equilibration_strain)
    eta = rh.mean_eta_r(params.equilibration_strain) if steady.any() else math.nan
    control = f"sigma={params.sigma}" if params.stress_controlled else f"rate={params.shear_rate}"
    print(
        f"{args.output}: N={params.n_particles} phi={params.phi} {control} "
        f"eta_r={eta:.4g} snapshots={len(traj.snapshots)} max_overlap={traj.max_overlap:.4f}"
    )
    return 0
