"""forcespace's two lubrication choices against LF_DEM's, at identical configurations.

Issue 17 item 5(b). Two parameters of :class:`~forcespace.suspension.params.SuspensionParams`
select them (docs/lfdem.md, "forcespace's model against LF_DEM's"):

* ``lubrication_stress``: "dipole" (forcespace's former default, -sym(r (x) f)/A of the pair
  force at the centre distance r) or "stresslet" (Jeffrey & Onishi's leading stresslet,
  LF_DEM's);
* ``lubrication_distance``: "centre" (forcespace's former default, the lubrication geometry at
  r: the affine drive of the relative velocity gamma_dot r E.n) or "radii_sum" (J&O's
  at-contact tensors at a1 + a2, LF_DEM's).

Three measurements, all on the three real LF_DEM frames of shared/lfdem-sample (N = 500,
phi = 0.76, sigma = 10, the paper's parameters; ``FORCESPACE_LFDEM_SAMPLE`` or the
default paths of tests/sample_paths.py):

1. **What LF_DEM does.** From LF_DEM's own velocities, the lubrication force of every
   non-contact pair with each ``lubrication_distance`` against the force LF_DEM wrote
   (median relative error of the normal and tangential parts), and LF_DEM's total
   sigma_xy rebuilt from its output with each ``lubrication_stress`` against the imposed
   10 sigma0 (LF_DEM's stress control holds sigma_xy at the target at every step).
2. **The hydrodynamic viscosity.** forcespace's rate-proportional stress at unit rate,
   eta_H = sigma_H,xy / (sigma0 gamma_dot) (solvent and contact dashpots included), at each
   frame's positions with the four combinations, as a ratio to LF_DEM's combination.
3. **Pair forces.** The normal lubrication force of the unit-rate solution U_H, centre over
   radii_sum, binned in the reduced gap xi.
4. **The shear rate.** forcespace's stress-controlled shear rate at each frame, with
   LF_DEM's contacts and their tangential springs (the spring force recovered from the
   file's contact force less the dashpot computed from LF_DEM's velocities), against
   the rate LF_DEM wrote for that frame; with P and mu.

5. **At forcespace's own sigma = 1 states** (only with ``--sigma1-strain S``): a run of
   S strain per phi in (0.76, 0.78) (N = 500, sigma = 1, forcespace's former choices),
   then, at its last state (positions, contacts and springs as the run left them),
   eta_r = sigma/rate, P and mu of the four combinations, each over the former choices'.
   This is the change at fixed configuration only: what the choices do to the structure
   (the contact number) needs runs with them (scripts/lfdem_sigma1_runs.py).

Usage (about 10 s; with ``--sigma1-strain 1`` about 10 minutes more on 2 busy cores):
``.venv/bin/python scripts/lfdem_choices.py``; the printed tables are the ones in
docs/lfdem.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from forcespace.io.lfdem import load_lfdem
from forcespace.suspension import kernels, laws
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.state import Model, State, build_pairs
from forcespace.suspension.step import simulator
from forcespace.units import SIGMA0

COMBINATIONS = (
    ("dipole", "centre"),
    ("stresslet", "centre"),
    ("dipole", "radii_sum"),
    ("stresslet", "radii_sum"),
)
LFDEM = ("stresslet", "radii_sum")
GAP_BINS = (0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5)
DELTA = 1e-3
KN = 2000.0  # the sample's k_n [F0/a]


def sample_files() -> tuple[Path, Path]:
    """The sample's par_ and int_ files (FORCESPACE_LFDEM_SAMPLE, ../shared, /work/shared)."""
    name = "D2N500VF0.76_stress10r.dat"
    roots = [os.environ.get("FORCESPACE_LFDEM_SAMPLE", ""), "../shared/lfdem-sample"]
    roots.append("/work/shared/lfdem-sample")
    for root in filter(None, roots):
        par, int_ = Path(root) / f"par_{name}", Path(root) / f"int_{name}"
        if par.is_file() and int_.is_file():
            return par, int_
    sys.exit("lfdem_choices: no LF_DEM sample found (set FORCESPACE_LFDEM_SAMPLE)")


def _non_affine(s) -> np.ndarray:
    """(3N,) LF_DEM's velocities less the imposed flow (U - rate (y, 0), Omega + rate/2)."""
    u = np.column_stack((s.velocities, s.angular_velocities)).copy()
    u[:, 0] -= s.shear_rate * s.positions[:, 1]
    u[:, 2] += 0.5 * s.shear_rate
    return u.ravel()


def lfdem_forces(s) -> dict[str, tuple[float, float]]:
    """Median |ours - LF_DEM's|/|LF_DEM's| of the normal and tangential lubrication forces."""
    br = s.branch_vectors
    r = np.linalg.norm(br, axis=1)
    nv = br / r[:, None]
    tv = np.column_stack((-nv[:, 1], nv[:, 0]))
    ai, aj = s.radii[s.pair_i], s.radii[s.pair_j]
    free = (s.contact_state == 0) & (s.gap < 0.5)
    coef = np.zeros((r.size, 6))
    for k in np.flatnonzero(free):
        c_n = 1.0 / (s.gap[k] + DELTA)
        coef[k] = laws.lubrication_form(ai[k], aj[k], r[k], c_n, max(math.log(c_n), 0.0), True)
    coef0 = kernels.contact_distance_forms(
        coef, s.gap, s.radii, s.pair_i, s.pair_j, free, DELTA, True
    )
    ly = float(s.box_size[1])
    u = np.column_stack((s.velocities, s.angular_velocities)).ravel()
    form = kernels.PairForm(s.pair_i, s.pair_j, s.pair_shift, nv, coef, free)
    form0 = form._replace(coef=coef0)
    ours = {
        "centre": kernels.resistive_forces(u, s.shear_rate, ly, form).force,
        "radii_sum": kernels.stresslet_forces(_non_affine(s), s.shear_rate, ly, form0, ai + aj),
    }
    ref = s.force_lubrication
    m = free & (np.linalg.norm(ref, axis=1) > 1e-6)
    out = {}
    for name, f in ours.items():
        errs = []
        for basis in (nv, tv):
            a, b = (f * basis).sum(axis=1)[m], (ref * basis).sum(axis=1)[m]
            errs.append(float(np.median(np.abs(a - b) / np.abs(b))))
        out[name] = (errs[0], errs[1])
    return out


def lfdem_total_stress(s) -> dict[str, float]:
    """LF_DEM's sigma_xy [sigma0] rebuilt from its output, lubrication as dipole or stresslet."""
    br = s.branch_vectors
    r = np.linalg.norm(br, axis=1)
    nv = br / r[:, None]
    ai, aj = s.radii[s.pair_i], s.radii[s.pair_j]
    area = float(s.box_size[0] * s.box_size[1])
    free = (s.contact_state == 0) & (s.gap < 0.5)
    rest = kernels.virial(br, s.force_contact + s.force_repulsion, area)[1]
    rest += kernels.virial(br, np.where(free[:, None], 0.0, s.force_lubrication), area)[1]
    rest += s.shear_rate * SIGMA0  # the solvent, 2 eta0 E_xy
    dipole = kernels.virial(br, np.where(free[:, None], s.force_lubrication, 0.0), area)[1]
    una = _non_affine(s).reshape(-1, 3)
    stresslet = 0.0
    for k in np.flatnonzero(free):
        i, j = s.pair_i[k], s.pair_j[k]
        c_n = 1.0 / (s.gap[k] + DELTA)
        c_l = max(math.log(c_n), 0.0)
        dv = (una[j, 0] - una[i, 0], una[j, 1] - una[i, 1])
        stresslet += laws.jeffrey_onishi_stresslet(
            ai[k], aj[k], c_n, c_l, (nv[k, 0], nv[k, 1]), dv, una[i, 2], una[j, 2],
            s.shear_rate,
        )[1]  # fmt: skip
    return {
        "dipole": (rest + dipole) / SIGMA0,
        "stresslet": (rest + stresslet / area) / SIGMA0,
    }


def state_of(s, model: Model) -> State:
    """A forcespace state at an LF_DEM frame's positions, Lees-Edwards offset and box."""
    box = (float(s.box_size[0]), float(s.box_size[1]))
    pos, pi, pj, sh = build_pairs(s.positions, s.radii, box, float(s.le_offset), model)
    e = pi.shape[0]
    return State(
        positions=pos, radii=np.asarray(s.radii, dtype=float), box=box,
        le_offset=float(s.le_offset), time=0.0, strain=float(s.strain), step=0,
        pair_i=pi, pair_j=pj, shift=sh, xi_t=np.zeros((e, 2)),
        contact_state=np.zeros(e, dtype=np.int8), disp_na=np.zeros_like(pos),
        strain_rebuild=float(s.strain),
    )  # fmt: skip


def hydrodynamic(s, base: SuspensionParams) -> tuple[dict, dict]:
    """eta_H per combination, and the unit-rate normal lubrication forces per distance."""
    eta, fn = {}, {}
    for stress, distance in COMBINATIONS:
        p = dataclasses.replace(base, lubrication_stress=stress, lubrication_distance=distance)
        model = Model.from_params(p)
        state = state_of(s, model)
        ev = simulator(model, "splu").evaluate(state)
        eta[stress, distance] = float(ev.stress_unit_rate[1] / SIGMA0)
        # the pair forces of U_H: linear in the rate, f(rate 2) - f(rate 1) at fixed springs
        ev1, ev2 = (
            simulator(Model.from_params(p.replace(control="rate", shear_rate=g)), "splu").evaluate(
                state
            )
            for g in (1.0, 2.0)
        )
        free = ev1.active & (ev1.contact_state == 0)
        f_h = ((ev2.f_lub - ev1.f_lub) * ev1.normal).sum(axis=1)
        fn[distance] = (ev1.gap[free], f_h[free])
    return eta, fn


def tangential_stretch(s, state: State) -> np.ndarray:
    """(E, 2) xi_t of ``state``'s pairs: LF_DEM's tangential spring force / (k_t abar)."""
    br = s.branch_vectors
    r = np.linalg.norm(br, axis=1)
    nv = br / r[:, None]
    tv = np.column_stack((-nv[:, 1], nv[:, 0]))
    ai, aj = s.radii[s.pair_i], s.radii[s.pair_j]
    c = s.contact_state != 0
    coef = np.zeros((r.size, 6))
    for k in np.flatnonzero(c):  # the contact dashpot, 4 k_n t_c and ln(1/delta)
        coef[k] = laws.lubrication_form(ai[k], aj[k], r[k], 4 * KN * 1e-3, -math.log(DELTA), True)
    u = np.column_stack((s.velocities, s.angular_velocities)).ravel()
    form = kernels.PairForm(s.pair_i, s.pair_j, s.pair_shift, nv, coef, c)
    dashpot = kernels.resistive_forces(u, s.shear_rate, float(s.box_size[1]), form).force
    # the spring by i on j is -k_t abar u t (kernels.pair_terms)
    u_t = -((s.force_contact - dashpot) * tv).sum(axis=1) / (0.5 * KN * 0.5 * (ai + aj))
    where = {
        (int(i), int(j), int(a), int(b)): k
        for k, (i, j, a, b) in enumerate(zip(s.pair_i, s.pair_j, *s.pair_shift.T))
        if c[k]
    }
    xi_t = np.zeros((state.pair_i.size, 2))
    for k, key in enumerate(zip(state.pair_i, state.pair_j, *state.shift.T)):
        q = where.get(tuple(int(v) for v in key))
        if q is not None:
            xi_t[k] = u_t[q] * tv[q]
    return xi_t


def shear_rates(s, base: SuspensionParams) -> dict:
    """(rate, P [sigma0], mu) of forcespace's stress-controlled evaluation, per combination."""
    out = {}
    for stress, distance in COMBINATIONS:
        p = base.replace(lubrication_stress=stress, lubrication_distance=distance)
        model = Model.from_params(p)
        state = state_of(s, model)
        state = dataclasses.replace(state, xi_t=tangential_stretch(s, state))
        ev = simulator(model, "splu").evaluate(state)
        total = ev.stress.total / SIGMA0
        press = -0.5 * (total[0] + total[2])
        out[stress, distance] = (ev.shear_rate, press, total[1] / press)
    return out


def sigma1_states(strain: float) -> dict:
    """Per phi: (eta_r, P, mu) per combination at the end of a sigma = 1 run made with
    forcespace's former choices (dipole, centre; the defaults until 2026-12-17)."""
    from forcespace.suspension.run import _load_checkpoint, simulate

    out = {}
    for phi in (0.76, 0.78):
        p = SuspensionParams(
            n_particles=500, phi=phi, sigma=1.0, equilibration_strain=strain, n_snapshots=1,
            checkpoint_interval=strain, seed=1, lubrication_stress="dipole",
            lubrication_distance="centre",
        )  # fmt: skip
        with tempfile.TemporaryDirectory() as tmp:
            ck = Path(tmp) / "run.npz"
            simulate(p, checkpoint=ck)
            state = _load_checkpoint(ck, p)[0]  # the state the run ended in
        rows = {}
        for stress, distance in COMBINATIONS:
            model = Model.from_params(
                p.replace(lubrication_stress=stress, lubrication_distance=distance)
            )
            ev = simulator(model, "splu").evaluate(state)
            total = ev.stress.total / SIGMA0
            press = -0.5 * (total[0] + total[2])
            rows[stress, distance] = (p.sigma / ev.shear_rate, press, total[1] / press)
        out[phi] = rows
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sigma1-strain", type=float, default=0.0,
        help="also run section 5 with this strain per phi (default 0: skip it)",
    )  # fmt: skip
    args = parser.parse_args()
    par, int_ = sample_files()
    run = load_lfdem(par, int_)
    base = SuspensionParams(n_particles=500, phi=0.76, sigma=10.0, kn=KN)
    print("1. LF_DEM's own output (3 frames)")
    print("  lubrication_distance  median |dF|/|F|, normal   tangential")
    errs = [lfdem_forces(s) for s in run.snapshots]
    for name in ("centre", "radii_sum"):
        en = np.mean([e[name][0] for e in errs])
        et = np.mean([e[name][1] for e in errs])
        print(f"  {name:20s}  {en:26.2e}   {et:10.2e}")
    tot = [lfdem_total_stress(s) for s in run.snapshots]
    print("  lubrication_stress    LF_DEM sigma_xy rebuilt [sigma0] (imposed 10), per frame")
    for name in ("dipole", "stresslet"):
        print(f"  {name:20s}  " + "  ".join(f"{t[name]:.4f}" for t in tot))
    print()
    print("2. eta_H at LF_DEM's positions (unit rate, solvent and dashpots included)")
    results = [hydrodynamic(s, base) for s in run.snapshots]
    print("  lubrication_stress  lubrication_distance   eta_H per frame        / LF_DEM's")
    for combo in COMBINATIONS:
        vals = np.array([res[0][combo] for res in results])
        ref = np.array([res[0][LFDEM] for res in results])
        frames = " ".join(f"{v:7.2f}" for v in vals)
        print(f"  {combo[0]:18s}  {combo[1]:20s}  {frames}   {np.mean(vals / ref):.4f}")
    print()
    print("3. normal lubrication force of U_H (unit rate), centre / radii_sum, by gap xi")
    print("  xi range        pairs   mean ratio")
    gaps = np.concatenate([res[1]["centre"][0] for res in results])
    f_c = np.concatenate([res[1]["centre"][1] for res in results])
    f_r = np.concatenate([res[1]["radii_sum"][1] for res in results])
    g_r = np.concatenate([res[1]["radii_sum"][0] for res in results])
    assert np.array_equal(gaps, g_r)
    for lo, hi in itertools.pairwise(GAP_BINS):
        m = (gaps >= lo) & (gaps < hi) & (np.abs(f_r) > 1e-9)
        ratio = np.sum(np.abs(f_c[m])) / np.sum(np.abs(f_r[m]))
        print(f"  [{lo:4.2f}, {hi:4.2f})  {m.sum():7d}   {ratio:.4f}")
    print()
    print("4. stress-controlled shear rate at LF_DEM's frames (its springs), over LF_DEM's rate")
    print("  lubrication_stress  lubrication_distance   rate / LF_DEM's per frame   P [sigma0]  mu")
    rates = [shear_rates(s, base) for s in run.snapshots]
    for combo in COMBINATIONS:
        ratio = " ".join(f"{r[combo][0] / s.shear_rate:.4f}" for r, s in zip(rates, run.snapshots))
        press = np.mean([r[combo][1] for r in rates])
        mu = np.mean([r[combo][2] for r in rates])
        print(f"  {combo[0]:18s}  {combo[1]:20s}  {ratio}     {press:7.3f}  {mu:.4f}")
    if args.sigma1_strain <= 0.0:
        return
    print()
    print(f"5. at forcespace's sigma = 1 states (N = 500, {args.sigma1_strain:g} strain, seed 1)")
    print("  phi   lubrication_stress  lubrication_distance   eta_r    P      mu     / former")
    for phi, rows in sigma1_states(args.sigma1_strain).items():
        ref = rows["dipole", "centre"]
        for combo, (eta, press, mu) in rows.items():
            rel = " ".join(f"{v / r:.4f}" for v, r in zip((eta, press, mu), ref))
            print(
                f"  {phi:.2f}  {combo[0]:18s}  {combo[1]:20s}  {eta:7.2f} {press:6.3f} "
                f"{mu:.4f}  {rel}"
            )


if __name__ == "__main__":
    main()
