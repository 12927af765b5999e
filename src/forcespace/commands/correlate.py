"""``forcespace correlate FRAMES... -o g2.h5``: stage 3 on saved height frames.

A thin layer over :func:`forcespace.correlation.g2.pair_correlation`. Inputs are
result files (HDF5) holding ``heights`` and ``lattice`` (e.g. saved
:class:`~forcespace.tiling.ForceTiling` values), ``.npz`` files with arrays of those
names, or folders of such files (taken in sorted order). Frames are loaded one at a
time. Parameters come from ``--params`` (a TOML file whose keys are the fields of
:class:`~forcespace.correlation.g2.CorrelationParams`, at top level or under a
``[correlation]`` table) and the flags below, which override it.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from forcespace.commands._config import check_output, read_stage_table
from forcespace.errors import DataFormatError

NAME = "correlate"
HELP = "pair correlation g2(h) of height frames (force tilings or MC configurations)"

_SUFFIXES = (".h5", ".hdf5", ".npz")
_FLAGS = ("h_max", "bin_width", "fit_h_max", "lobe_r_min", "lobe_r_max", "n_bootstrap", "seed")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``forcespace correlate``."""
    from forcespace.commands._flags import add_param_flag
    from forcespace.commands._overwrite import add_force_argument
    from forcespace.correlation.g2 import CorrelationParams as P

    parser.add_argument("inputs", nargs="+", type=Path, help="frame files (.h5, .npz) or folders")
    parser.add_argument("-o", "--output", type=Path, required=True, help="result file (.h5)")
    add_force_argument(parser)
    parser.add_argument("--params", type=Path, default=None, help="TOML file of CorrelationParams")
    add_param_flag(parser, P, "h_max", "window half-width", type=float)
    add_param_flag(parser, P, "bin_width", "Cartesian bin width", type=float)
    add_param_flag(parser, P, "fit_h_max", "clustering fit range", type=float)
    add_param_flag(parser, P, "lobe_r_min", "lobe annulus inner radius", type=float)
    add_param_flag(parser, P, "lobe_r_max", "lobe annulus outer radius", type=float)
    add_param_flag(parser, P, "n_bootstrap", "lobe-angle resamples", type=int)
    add_param_flag(parser, P, "seed", "bootstrap seed", type=int)
    parser.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    parser.add_argument("--no-progress", action="store_true", help="draw no progress bar")


def frame_paths(inputs: list[Path]) -> list[Path]:
    """Expand folders into their frame files (sorted); refuse missing paths."""
    paths: list[Path] = []
    for item in inputs:
        if item.is_dir():
            found = sorted(p for p in item.iterdir() if p.suffix in _SUFFIXES)
            if not found:
                raise DataFormatError(f"{item}: folder holds no .h5 or .npz frame files")
            paths.extend(found)
        elif item.is_file():
            paths.append(item)
        else:
            raise DataFormatError(f"{item}: no such file or folder")
    return paths


def load_frame(path: Path) -> Any:
    """One height frame (an object with ``.heights`` and ``.lattice``) from ``path``."""
    if path.suffix == ".npz":
        try:
            with np.load(path) as data:
                return SimpleNamespace(heights=data["heights"], lattice=data["lattice"])
        except (KeyError, ValueError, OSError) as exc:
            raise DataFormatError(f"{path}: needs arrays 'heights' and 'lattice' ({exc})") from exc
    from forcespace.io.hdf5 import load_result

    result = load_result(path)
    if not (hasattr(result, "heights") and hasattr(result, "lattice")):
        raise DataFormatError(
            f"{path}: holds a {type(result).__name__}, which has no heights and lattice; "
            "expected a ForceTiling (or a result with heights and lattice)"
        )
    return result


def _frames(paths: list[Path]) -> Iterator[Any]:
    for path in paths:
        yield load_frame(path)


def build_params(args: argparse.Namespace) -> Any:
    """CorrelationParams from ``--params`` and the flags (flags win)."""
    from forcespace.correlation.g2 import CorrelationParams

    table = read_stage_table(args.params, "correlate", "correlation")
    for name in _FLAGS:
        value = getattr(args, name)
        if value is not None:
            table[name] = value
    return CorrelationParams.from_mapping(table, context="correlation.")


def run(args: argparse.Namespace) -> int:
    """Compute g2 of the frames, save it, print a one-line summary."""
    from forcespace.commands._overwrite import refuse_overwrite
    from forcespace.correlation.g2 import pair_correlation
    from forcespace.progress import tqdm_progress

    refuse_overwrite(args.output, args.force)
    params = build_params(args)
    check_output(args.output)
    paths = frame_paths(list(args.inputs))
    frames = _FrameSequence(paths)
    progress, close = (None, lambda: None) if args.no_progress else tqdm_progress("correlate")
    try:
        corr = pair_correlation(frames, params, progress, n_threads=args.threads)
    finally:
        close()
    corr.save(args.output)
    fit, lobes = corr.clustering, corr.lobes
    print(
        f"g2 of {corr.n_frames} frames (mean N_v {corr.mean_n_v:.0f}, A {corr.mean_area:.4g}): "
        f"H = {fit.peak_height:.4g}, xi = {fit.xi_hwhm:.4g} (HWHM), I = {fit.intensity:.4g}, "
        f"theta = {lobes.theta_1:.1f}, {lobes.theta_2:.1f} deg -> {args.output}"
    )
    return 0


class _FrameSequence:
    """The frames of ``paths``, loaded lazily (has a length for the progress bar)."""

    def __init__(self, paths: list[Path]) -> None:
        self._paths = paths

    def __len__(self) -> int:
        return len(self._paths)

    def __iter__(self) -> Iterator[Any]:
        return _frames(self._paths)
