"""``forcespace tile``: stage 2 on a stored trajectory or on LF_DEM output.

    forcespace tile TRAJECTORY.h5 -o tilings/
    forcespace tile --lfdem par_X.dat int_X.dat -o tilings/

A thin layer over :func:`forcespace.tiling.build.build_tilings` (one force scale per
state point, decision 7). Writes one result file per frame (``frame_0000.h5``...),
``summary.csv`` (one row per frame) and ``statepoints.csv`` (one row per state
point: means and standard errors over its frames), and prints a one-line summary.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from forcespace.commands._config import check_output
from forcespace.errors import DataFormatError, ParameterError

NAME = "tile"
HELP = "force tilings of a trajectory or of LF_DEM par_/int_ files"

FRAME_COLUMNS = (
    "strain",
    "imposed_sigma",
    "n_particles",
    "n_v",
    "force_scale",
    "sigma",
    "pressure",
    "n1",
    "area",
    "rho_v",
    "mu",
    "stress_ratio",
    "n_crossings",
    "n_dropped_components",
    "mean_degree",
    "drag_correction",
    "torque_asymmetry",
    "period_error",
    "folded",
)
MEAN_COLUMNS = ("n_v", "sigma", "pressure", "n1", "area", "rho_v", "mu", "stress_ratio")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace tile``."""
    from forcespace.commands._flags import add_param_flag
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.tiling.build import TilingParams as P

    parser.add_argument("trajectory", nargs="?", type=Path, help="a stored Trajectory (.h5)")
    parser.add_argument(
        "--lfdem", nargs=2, type=Path, metavar=("PAR", "INT"), help="LF_DEM par_ and int_ files"
    )
    parser.add_argument("-o", "--output", type=Path, required=True, help="output folder")
    add_force_argument(parser)
    add_param_flag(parser, P, "sigma_box", "mean Gamma_yy of each state point", type=float)
    add_param_flag(
        parser, P, "scale", "force scale of the heights (decision 7)",
        choices=("sigma_box", "imposed_stress", "fixed"),
    )  # fmt: skip
    add_param_flag(parser, P, "min_force", "edge threshold [F0]", type=float)
    parser.add_argument(
        "--strain-min",
        type=float,
        default=None,
        metavar="GAMMA",
        help="tile only the frames at strain >= GAMMA (e.g. past the start-up transient)",
    )
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")


def _snapshots(args: argparse.Namespace) -> tuple[tuple, str]:
    """The frames to tile (those at strain >= ``--strain-min``) and a note on the input."""
    if (args.trajectory is None) == (args.lfdem is None):
        raise DataFormatError("give either a trajectory file or --lfdem PAR INT")
    if args.strain_min is not None and not math.isfinite(args.strain_min):
        raise ParameterError(f"--strain-min={args.strain_min} must be a finite number")
    if args.lfdem is not None:
        from forcespace.io.lfdem import load_lfdem

        run = load_lfdem(*args.lfdem)
        snaps, worst = run.snapshots, run.drag_error_max
    else:
        from forcespace.suspension.run import Trajectory

        snaps, worst = Trajectory.load(args.trajectory).snapshots, None
    keep = [
        k for k, s in enumerate(snaps) if args.strain_min is None or s.strain >= args.strain_min
    ]
    if snaps and not keep:
        strains = [s.strain for s in snaps]
        raise ParameterError(
            f"--strain-min={args.strain_min}: no frame at or above it (frames span strain "
            f"{min(strains):.4g} to {max(strains):.4g})"
        )
    skipped = len(snaps) - len(keep)
    note = f", {skipped} frames below strain {args.strain_min} skipped" if skipped else ""
    if worst is not None:
        note += f", {sum(run.n_repaired[k] for k in keep)} contact signs repaired"
        if keep:
            k = max(keep, key=lambda k: worst[k])
            note += f", worst drag mismatch left {worst[k]:.3g} rms|d| (frame {k})"
    return tuple(snaps[k] for k in keep), note


def _write_csv(path: Path, header: tuple[str, ...], rows: list[list[object]]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
    tmp.replace(path)


def run(args: argparse.Namespace) -> int:
    """Build, save and summarize the tilings."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.progress import tqdm_progress
    from forcespace.tiling.build import TilingParams, build_tilings

    refuse_overwrite(args.output, args.force, folder=True)
    flags = {k: getattr(args, k) for k in ("scale", "sigma_box", "min_force")}
    params = TilingParams.from_mapping({k: v for k, v in flags.items() if v is not None})
    check_output(args.output, folder=True)
    snaps, note = _snapshots(args)
    if not snaps:
        source = args.trajectory if args.trajectory is not None else args.lfdem[0]
        raise DataFormatError(f"{source}: no snapshot to tile")
    progress, close = (None, lambda: None) if args.no_progress else tqdm_progress("tile")
    try:
        source = args.trajectory or args.lfdem[0]
        labels = [f"{source}: frame at strain {s.strain:g}" for s in snaps]
        tilings = build_tilings(snaps, params, progress, labels=labels)
    finally:
        close()
    out: Path = args.output
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, t in enumerate(tilings):
        t.save(out / f"frame_{k:04d}.h5")
        rows.append([getattr(t, c) for c in FRAME_COLUMNS])
    _write_csv(
        out / "summary.csv", ("frame", *FRAME_COLUMNS), [[k, *r] for k, r in enumerate(rows)]
    )
    groups: dict[tuple[int, float], list] = {}
    for t in tilings:
        groups.setdefault((t.n_particles, t.imposed_sigma), []).append(t)
    point_rows = []
    for (n, sig), ts in groups.items():
        row: list[object] = [n, sig, len(ts), ts[0].force_scale]
        for c in MEAN_COLUMNS:
            v = np.array([getattr(t, c) for t in ts], dtype=float)
            err = float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
            row += [float(np.mean(v)), err]
        point_rows.append(row)
    header = ("n_particles", "imposed_sigma", "n_frames", "force_scale")
    header += tuple(x for c in MEAN_COLUMNS for x in (c, f"{c}_err"))
    _write_csv(out / "statepoints.csv", header, point_rows)
    mu = np.mean([t.mu for t in tilings])
    nv = np.mean([t.n_v for t in tilings])
    print(
        f"tiled {len(tilings)} frames into {out}: mean N_v {nv:.1f}, mean mu {mu:.4f}, "
        f"{sum(t.n_crossings for t in tilings)} crossings{note}{_folded_note(tilings)}"
    )
    return 0


def _folded_note(tilings: tuple) -> str:
    """``"; 2 folded frames (det sigma~ < 0): 0, 3"`` or ``""``: frames whose balanced
    stress has a negative determinant (a folded tiling, e.g. a random start at strain 0)."""
    bad = [k for k, t in enumerate(tilings) if t.folded]
    if not bad:
        return ""
    shown = ", ".join(str(k) for k in bad[:10]) + (", ..." if len(bad) > 10 else "")
    return f"; {len(bad)} folded frame(s) (det sigma~ < 0, try --strain-min): {shown}"
