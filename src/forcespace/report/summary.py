"""Per-state-point summary of a finished study: the numbers behind the report's figures.

A :class:`StudySummary` holds, for every state point of the grid (in grid order),
one value and one standard error per *column* (see :data:`COLUMNS`): the steady
simulated rheology (stage ``summarize``), frame averages over the force tilings
(stage ``tile``: the tiling box Gamma_yy = sigma_box (``TilingParams.scale``), the P-script
P = -(Gamma_xx + Gamma_yy)/2, the N1-script, the vertex density rho_v = N_v/A, the
tiling's mu), the clustering fit of the radial g2 (stage ``correlate``: H, xi, I,
C, a, b; SI "Clustering") and the lobe angles, the Monte Carlo run (stage ``mc``)
and mu* before and after the grid's f_p* calibration (stages ``freeenergy``,
``calibrate``). Errors of frame averages are standard errors of the mean over frames
(frames are spaced by the snapshot interval and treated as independent).

Results are read one state point at a time, so a study with large tilings (the
paper's N = 2000, 200 frames) is summarized in bounded memory.

>>> s = StudySummary(phi=np.array([0.76]), sigma=np.array([10.0]),
...                  values={"eta_r": np.array([12.0])}, errors={"eta_r": np.array([0.5])})
>>> s.column("eta_r")
(array([12.]), array([0.5]))
>>> s.n_points
1
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["COLUMNS", "Column", "StudySummary", "summarize_point"]


@dataclasses.dataclass(frozen=True)
class Column:
    """One summary column: where it comes from and how it is labelled.

    ``stage`` is the result it is read from; ``label`` a matplotlib label (with the unit
    in brackets where there is one); ``unit`` a plain-text unit for the tables (``F_s``:
    the tiling's force unit, see :data:`forcespace.report.catalog.FORCE_UNIT_NOTE`).
    """

    name: str
    stage: str
    label: str
    unit: str = ""


COLUMNS: tuple[Column, ...] = (
    Column("eta_r", "summarize", r"$\eta_r = \eta/\eta_0$ (simulation)", "eta0"),
    Column("shear_rate", "summarize", r"$\dot\gamma/\dot\gamma_0$", "gamma_dot0"),
    Column("mu_sim", "summarize", r"$\mu = \sigma_{xy}/P$ (simulation)"),
    Column(
        "mu_strain", "summarize", r"$\mu = \langle\sigma_{xy}/P\rangle_\gamma$ (LF_DEM's tables)"
    ),
    Column("pressure", "summarize", r"$P/\sigma_0$ (simulation)", "sigma0"),
    Column("n1", "summarize", r"$N_1/\sigma_0$ (simulation)", "sigma0"),
    Column("frictional_fraction", "summarize", "frictional fraction of contacts"),
    Column("contacts_per_particle", "summarize", "contacts per particle"),
    Column("max_overlap", "summarize", "largest overlap / a"),
    Column("steady_start_strain", "summarize", r"start of the steady window (strain $\gamma$)"),
    Column("n_independent", "summarize", "independent samples of the averages ($N/g$)"),
    Column("sigma_box", "tile", r"$\Gamma_{yy}$ (tiling box $\sigma$) [$F_s$]", "F_s"),
    Column("p_script", "tile", r"$\mathcal{P}$ (tiling pressure) [$F_s$]", "F_s"),
    Column("n1_script", "tile", r"$\mathcal{N}_1$ (tiling) [$F_s$]", "F_s"),
    Column("rho_v", "tile", r"$\rho_v = N_v/A$ [$F_s^{-2}$]", "1/F_s^2"),
    Column("mu_tiling", "tile", r"$\mu$ of the tiling box"),
    Column("n_v", "tile", r"$N_v$"),
    Column("n_v_per_particle", "tile", r"$N_v/N$"),
    Column("stress_ratio", "tile", r"$\Gamma_{yy}/(L\,\sigma_{xy})$ (raw scale ratio)"),
    Column("peak_height", "correlate", r"clustering peak $H = g_2(0) - 1$"),
    Column("xi_hwhm", "correlate", r"clustering width $\xi$ (HWHM) [$F_s$]", "F_s"),
    Column("intensity", "correlate", r"clustering intensity $\mathcal{I}$ [$F_s$]", "F_s"),
    Column("fit_c", "correlate", "radial fit C"),
    Column("fit_a", "correlate", "radial fit a"),
    Column("fit_b", "correlate", r"radial fit $b$ [$F_s^{-2}$]", "1/F_s^2"),
    Column("theta_1", "correlate", r"lobe angle $\theta_1$ [deg]", "deg"),
    Column("theta_2", "correlate", r"lobe angle $\theta_2$ [deg]", "deg"),
    Column("mc_mu", "mc", r"$\langle\mu\rangle$ (NPT Monte Carlo; NaN for NVT)"),
    Column("mc_energy", "mc", r"$\langle U\rangle/N_v$ (Monte Carlo)"),
    Column("mc_acceptance", "mc", "vertex acceptance (Monte Carlo)"),
    Column("mc_g2_chi2", "mc", r"$\chi^2$/bin of the Monte Carlo $g_2$ against the data"),
    Column("mc_g2_chi2_transposed", "mc", r"$\chi^2$/bin against the data transposed"),
    Column("mc_n_eff_energy", "mc", "effective samples of the Monte Carlo energy"),
    Column("mc_converged", "mc", "Monte Carlo converged (1) or flagged (0)"),
    Column("mc_starts_z", "mc", "z of the energy between two starts (data, random gas)"),
    Column(
        "f_p_star_implied",
        "mc",
        r"$f_p^*$ making the data's box the minimum of $f$",
        "1/F_s^2",
    ),
    Column("refine_g2_chi2", "refine", r"$\chi^2$/bin of $g_2$ after the inversion"),
    Column("refine_converged", "refine", r"inversion met its $\chi^2$ target (1) or not (0)"),
    Column("mu_star_raw", "freeenergy", r"$\mu^*$ at the stage's own $f_p^*$"),
    Column("mu_star", "calibrate", r"$\mu^*$ (theory, corrected route, grid's $f_p^*$)"),
    Column("mu_star_paper", "calibrate", r"$\mu^*$ (theory, the paper's literal route)"),
)
"""Every summary column, in table order."""

_BY_NAME = {c.name: c for c in COLUMNS}


@dataclasses.dataclass(frozen=True)
class StudySummary:
    """Summary columns of a study: ``values[name]`` and ``errors[name]``, each (P,).

    ``phi`` and ``sigma`` (P,) are the grid in grid order [-, sigma0]; a column
    missing for a point (its result absent or the fit failed) is NaN there.
    ``scalars`` holds study-wide numbers (f_p*, mu_c, phi_DST, ...).
    """

    phi: np.ndarray
    sigma: np.ndarray
    values: Mapping[str, np.ndarray]
    errors: Mapping[str, np.ndarray]
    scalars: Mapping[str, float] = dataclasses.field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of state points P."""
        return int(self.phi.size)

    def column(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(values, errors)`` of a column, each (P,) (NaN-filled if absent)."""
        nan = np.full(self.n_points, np.nan)
        return (
            np.asarray(self.values.get(name, nan), dtype=float),
            np.asarray(self.errors.get(name, nan), dtype=float),
        )

    def has(self, name: str) -> bool:
        """True if column ``name`` has at least one finite value."""
        return bool(np.any(np.isfinite(self.column(name)[0])))

    @staticmethod
    def label(name: str) -> str:
        """The matplotlib label of column ``name``."""
        return _BY_NAME[name].label if name in _BY_NAME else name

    @classmethod
    def from_rows(
        cls,
        phi: np.ndarray,
        sigma: np.ndarray,
        rows: list[dict[str, tuple[float, float]]],
        scalars: Mapping[str, float] | None = None,
    ) -> StudySummary:
        """Assemble from one ``{name: (value, error)}`` dict per point."""
        names = [c.name for c in COLUMNS] + sorted({n for row in rows for n in row} - set(_BY_NAME))
        values = {n: np.array([row.get(n, (math.nan, math.nan))[0] for row in rows]) for n in names}
        errors = {n: np.array([row.get(n, (math.nan, math.nan))[1] for row in rows]) for n in names}
        return cls(
            phi=np.asarray(phi, dtype=float),
            sigma=np.asarray(sigma, dtype=float),
            values=values,
            errors=errors,
            scalars=dict(scalars or {}),
        )


def _mean_sem(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of the mean of the finite entries."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def _f(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _from_summarize(r: Any) -> dict[str, tuple[float, float]]:
    return {
        "eta_r": (_f(r.eta_r), _f(r.eta_r_err)),
        "shear_rate": (_f(r.shear_rate), _f(r.shear_rate_err)),
        "mu_sim": (_f(r.mu), _f(r.mu_err)),
        "mu_strain": (
            _f(getattr(r, "mu_strain", math.nan)),
            _f(getattr(r, "mu_strain_err", math.nan)),
        ),
        "pressure": (_f(r.pressure), _f(r.pressure_err)),
        "n1": (_f(r.n1), _f(r.n1_err)),
        "frictional_fraction": (_f(r.frictional_fraction), _f(r.frictional_fraction_err)),
        "contacts_per_particle": (_f(r.contacts_per_particle), math.nan),
        "max_overlap": (_f(r.max_overlap), math.nan),
        "steady_start_strain": (_f(getattr(r, "steady_start_strain", math.nan)), math.nan),
        "n_independent": (_f(getattr(r, "n_independent", math.nan)), math.nan),
    }


def _from_tile(series: Any) -> dict[str, tuple[float, float]]:
    table = series.frame_table()
    n_particles = np.array([t.n_particles for t in series.tilings], dtype=float)
    return {
        "sigma_box": _mean_sem(table["sigma"]),
        "p_script": _mean_sem(table["pressure"]),
        "n1_script": _mean_sem(table["n1"]),
        "rho_v": _mean_sem(table["rho_v"]),
        "mu_tiling": _mean_sem(table["mu"]),
        "n_v": _mean_sem(table["n_v"]),
        "n_v_per_particle": _mean_sem(table["n_v"] / n_particles),
        "stress_ratio": _mean_sem(table["stress_ratio"]),
    }


def _from_correlate(corr: Any) -> dict[str, tuple[float, float]]:
    fit, lob = corr.clustering, corr.lobes
    ok = bool(getattr(fit, "converged", False))

    def g(name: str) -> tuple[float, float]:
        if not ok:
            return math.nan, math.nan
        return _f(getattr(fit, name)), _f(getattr(fit, f"{name}_err"))

    return {
        "peak_height": g("peak_height"),
        "xi_hwhm": g("xi_hwhm"),
        "intensity": g("intensity"),
        "fit_c": g("c"),
        "fit_a": g("a"),
        "fit_b": g("b"),
        "theta_1": (_f(lob.theta_1), _f(lob.theta_1_err)),
        "theta_2": (_f(lob.theta_2), _f(lob.theta_2_err)),
    }


def _from_mc(run: Any) -> dict[str, tuple[float, float]]:
    n_v = run.final_s.shape[0] if getattr(run, "final_s", None) is not None else 1
    half = max(1, len(run.mu) // 2)  # the second half of the recorded trace
    npt = getattr(run.params, "ensemble", "npt") == "npt"
    out = {
        "mc_mu": _mean_sem(np.asarray(run.mu)[half:]) if npt else (math.nan, math.nan),
        "mc_energy": _mean_sem(np.asarray(run.energy)[half:] / n_v),
        "mc_acceptance": (_f(run.vertex_acceptance), math.nan),
        "mc_g2_chi2": (_f(getattr(run, "g2_chi2", math.nan)), math.nan),
        "mc_g2_chi2_transposed": (_f(getattr(run, "g2_chi2_transposed", math.nan)), math.nan),
        "mc_n_eff_energy": (_f(getattr(run, "n_eff_energy", math.nan)), math.nan),
        "mc_converged": (float(bool(getattr(run, "converged", False))), math.nan),
        "mc_starts_z": (_f(getattr(run, "starts_energy_z", math.nan)), math.nan),
    }
    if not npt and len(run.du_dmu) >= 2:
        from forcespace.freeenergy.mechanical import implied_f_p_star

        out["f_p_star_implied"] = implied_f_p_star(run)
    return out


def _from_refine(refined: Any) -> dict[str, tuple[float, float]]:
    history = getattr(refined, "history", None)
    if history is None or not hasattr(history, "chi2"):
        return {}
    return {
        "refine_g2_chi2": (_f(history.chi2[history.best]), math.nan),
        "refine_converged": (float(bool(history.converged)), math.nan),
    }


def _from_freeenergy(curve: Any) -> dict[str, tuple[float, float]]:
    return {"mu_star_raw": (_f(curve.mu_star), _f(curve.mu_star_err))}


EXTRACTORS: dict[str, Callable[[Any], dict[str, tuple[float, float]]]] = {
    "summarize": _from_summarize,
    "tile": _from_tile,
    "correlate": _from_correlate,
    "mc": _from_mc,
    "refine": _from_refine,
    "freeenergy": _from_freeenergy,
}
"""Per-point stage -> function of its result giving ``{column: (value, error)}``."""


def summarize_point(stage: str, result: Any) -> dict[str, tuple[float, float]]:
    """The summary columns that one per-point result of ``stage`` provides ({} if none)."""
    extractor = EXTRACTORS.get(stage)
    return {} if extractor is None else extractor(result)
