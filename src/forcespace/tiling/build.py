"""Force tilings of snapshots: ``build_tiling`` and ``build_tilings`` (stage 2).

Pipeline (METHODS.md 1.2-1.5, decisions 5-7):

1. the force network: every pair with |f_ij| > ``min_force`` (contact, lubrication,
   repulsion), reflected y -> -y so that Gamma_yy = sigma > 0 (decision 5);
2. planarized with virtual crossing vertices, restricted to the giant component;
3. balanced forces f~ = f + B^T psi, L psi = b (least-squares projection);
4. faces traced on the Lees-Edwards torus, heights integrated over the dual graph,
   the true lattice periods Gamma(a1), Gamma(a2) fitted from the windings;
5. the paper's box: Gamma_x = Gamma(a1) = (Gamma_xx, Gamma_xy),
   Gamma_y = Gamma((0, L_y)) = Gamma(a2) - (delta/L_x) Gamma(a1) = (Gamma_yx, Gamma_yy),
   sigma = Gamma_yy, P-script = Gamma_yx - Gamma_xy, N1-script = Gamma_yx + Gamma_xy,
   mu = 2 sigma / P-script, A = |Gamma_x x Gamma_y|, rho_v = N_v / A (seed SI);
6. forces divided by a force scale (decision 7): one constant per state point such
   that the mean Gamma_yy of its frames is ``sigma_box`` (15, the paper's value).

Identities checked on every frame (METHODS.md 1.5, T4): Gamma(a) = sigma~^T R a with
R(a_x, a_y) = (a_y, -a_x) and sigma~ the virial of f~, so A = L_x L_y det sigma~.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from forcespace import paper
from forcespace.datachecks import require_finite
from forcespace.errors import DataFormatError, ParameterError
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result
from forcespace.tiling.faces import Faces, trace_faces
from forcespace.tiling.heights import Heights, integrate_heights
from forcespace.tiling.network import (
    ForceNetwork,
    SnapshotLike,
    balance_forces,
    giant_component,
    network_from_snapshot,
    reflect_network_y,
)
from forcespace.tiling.planarize import find_crossings, planarize
from forcespace.units import stress_to_code

__all__ = [
    "ForceTiling",
    "TilingParams",
    "build_tiling",
    "build_tilings",
    "check_snapshot_finite",
    "rescale_tiling",
]


@dataclasses.dataclass(frozen=True)
class TilingParams(Params):
    """Parameters of the tiling stage (defaults: METHODS.md 00, decisions 5-7).

    >>> TilingParams().scale, TilingParams().sigma_box
    ('sigma_box', 15.0)
    """

    STAGE = "tiling"

    min_force: float = 0.0  # [F0] pairs with |f_ij| <= min_force are not edges (decision 6)
    weighting: Literal["unweighted", "inverse_force"] = "unweighted"  # METHODS.md 1.2
    weight_epsilon: float = 1e-6  # [F0] eps_f of the weights w_e = 1/(|f_e| + eps_f)
    reflect_y: bool = True  # mirror y -> -y so that Gamma_yy > 0 for u_x = +gamma_dot y
    planarize: bool = True  # insert crossing vertices; False: a crossing is an error
    scale: Literal["sigma_box", "imposed_stress", "fixed"] = "sigma_box"  # decision 7
    sigma_box: float = paper.SIGMA_BOX  # target mean Gamma_yy [force_scale], scale = "sigma_box"
    force_scale: float = 1.0  # [F0] the scale for scale = "fixed"

    def validate(self) -> None:
        """Check ranges and choices."""
        require_range("min_force", self.min_force, 0.0)
        require_choice("weighting", self.weighting, ("unweighted", "inverse_force"))
        require_positive("weight_epsilon", self.weight_epsilon)
        require_choice("scale", self.scale, ("sigma_box", "imposed_stress", "fixed"))
        require_positive("sigma_box", self.sigma_box)
        require_positive("force_scale", self.force_scale)


@dataclasses.dataclass(frozen=True)
class ForceTiling(Result):
    """The force tiling of one snapshot.

    Units: heights, forces and box vectors in [force_scale] (F0 divided by the
    force scale), sigma~ in [force_scale / a], area in [force_scale^2].
    Shapes: N_v faces (voids), M nodes (grains + virtual crossing vertices),
    E edges of the planar network.
    """

    heights: np.ndarray  # (N_v, 2) one height vertex per void
    lattice: np.ndarray  # (2, 2) columns Gamma(a1), Gamma(a2): the true height periods
    gamma_x: np.ndarray  # (2,) Gamma_x = (Gamma_xx, Gamma_xy) = Gamma(a1)
    gamma_y: np.ndarray  # (2,) Gamma_y = (Gamma_yx, Gamma_yy) = Gamma((0, L_y))
    area: float  # A = |Gamma_x x Gamma_y| [force_scale^2]
    n_v: int  # number of voids N_v
    force_scale: float  # [F0] forces were divided by this
    sigma: float  # Gamma_yy [force_scale]
    pressure: float  # P-script = Gamma_yx - Gamma_xy
    n1: float  # N1-script = Gamma_yx + Gamma_xy
    rho_v: float  # N_v / A [force_scale^-2]
    mu: float  # 2 sigma / P-script
    sigma_tilde: np.ndarray  # (2, 2) virial (1/(L_x L_y)) sum r (x) f~ [force_scale/a]
    stress_ratio: float  # Gamma_yy / (L_y sigma_xy) at force_scale 1, sigma_xy in F0/a^2
    box_size: np.ndarray  # (2,) (L_x, L_y) [a]
    le_offset: float  # Lees-Edwards offset of the (reflected) cell [a]
    reflected: bool  # the configuration was mirrored y -> -y
    lattice_flipped: bool  # det(Gamma(a1), Gamma(a2)) < 0: column 2 is -Gamma(a2)
    strain: float
    shear_rate: float  # [gamma_dot0]
    imposed_sigma: float  # [sigma0]
    # diagnostics
    n_particles: int  # N of the snapshot
    n_crossings: int  # virtual vertices inserted
    n_dropped_components: int  # components other than the giant one (isolated grains too)
    n_dropped_particles: int
    mean_degree: float  # z = 2 E / N of the force network before planarization
    drag_correction: float  # rms |f~ - f| / rms |f| on the planar network
    torque_asymmetry: float  # (Sigma~_xy - Sigma~_yx) / |Sigma~_xy|
    balance_error: float  # max |B f~| / max |f|
    closure_error: float  # max height mismatch / max |f~|
    period_error: float  # max |Gamma(a_k) - sigma~^T R a_k| / max |Gamma(a_k)|
    # the planar network and the tiles (for plots)
    node_positions: np.ndarray  # (M, 2) [a] in the (reflected) cell
    node_particle: np.ndarray  # (M,) int64 snapshot index, -1 for a virtual vertex
    edge_tail: np.ndarray  # (E,) int64
    edge_head: np.ndarray  # (E,) int64
    edge_shift: np.ndarray  # (E, 2) int64
    edge_force: np.ndarray  # (E, 2) balanced force f~ by tail on head [force_scale]
    tile_offsets: np.ndarray  # (M + 1,) int64: tile of node k is rows offsets[k]:offsets[k+1]
    tile_faces: np.ndarray  # (2E,) int64 faces around each node, counter-clockwise
    tile_vertices: np.ndarray  # (2E, 2) polygon vertices of each tile (one consistent copy)
    params: TilingParams = dataclasses.field(default_factory=TilingParams)
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION = 1

    @property
    def folded(self) -> bool:
        """det sigma~ < 0: the tiling is folded (its tiles overlap with both orientations).

        A = L_x L_y det sigma~ (module docstring) is then the area of a box turned
        inside out (``area`` stores |A|): the balanced stress is not that of a
        sheared, compressed packing. Typical of a random-start frame at strain 0.
        """
        return bool(np.linalg.det(self.sigma_tilde) < 0.0)

    def tile(self, node: int) -> np.ndarray:
        """(k, 2) the polygon of node ``node`` (its force polygon), counter-clockwise."""
        return self.tile_vertices[self.tile_offsets[node] : self.tile_offsets[node + 1]]


def _rotate(a: np.ndarray) -> np.ndarray:
    """R(a_x, a_y) = (a_y, -a_x)."""
    return np.array([a[1], -a[0]])


def _raw_tiling(snapshot: SnapshotLike, params: TilingParams) -> ForceTiling:
    """The tiling at force scale 1 (forces in F0)."""
    net = network_from_snapshot(snapshot, params.min_force)
    n_part = int(snapshot.n_particles)
    mean_degree = 2.0 * net.n_edges / max(n_part, 1)
    net, n_cross = _planar_network(net, params)
    net, n_drop_comp, _ = giant_component(net)
    n_drop_part = n_part - int(np.count_nonzero(net.particle >= 0))
    weights = None
    if params.weighting == "inverse_force":
        weights = 1.0 / (np.hypot(net.force[:, 0], net.force[:, 1]) + params.weight_epsilon)
    bal = balance_forces(net, weights)
    f_t = bal.force
    faces = trace_faces(net)
    hts = integrate_heights(faces, net.shift, f_t)

    cell = net.cell
    lx, ly = float(cell.matrix[0, 0]), float(cell.matrix[1, 1])
    delta = float(cell.matrix[0, 1])
    g1, g2 = hts.periods[:, 0], hts.periods[:, 1]
    gamma_x = g1.copy()
    gamma_y = g2 - (delta / lx) * g1
    sig_t = net.virial(f_t)
    lattice = hts.periods.copy()
    flipped = bool(np.linalg.det(lattice) < 0)
    if flipped:
        lattice[:, 1] *= -1.0
    sigma_yy = float(gamma_y[1])
    pressure = float(gamma_y[0] - gamma_x[1])
    area = abs(float(gamma_x[0] * gamma_y[1] - gamma_x[1] * gamma_y[0]))
    imposed = float(snapshot.sigma)
    sxy = stress_to_code(imposed) if math.isfinite(imposed) else math.nan

    tile_faces, tile_vertices = _tiles(net, faces, hts, f_t)
    return ForceTiling(
        heights=hts.heights,
        lattice=lattice,
        gamma_x=gamma_x,
        gamma_y=gamma_y,
        area=area,
        n_v=int(faces.n_faces),
        force_scale=1.0,
        sigma=sigma_yy,
        pressure=pressure,
        n1=float(gamma_y[0] + gamma_x[1]),
        rho_v=faces.n_faces / area if area > 0 else math.inf,
        mu=2.0 * sigma_yy / pressure if pressure != 0 else math.nan,
        sigma_tilde=sig_t,
        stress_ratio=sigma_yy / (ly * sxy) if sxy else math.nan,
        box_size=np.array([lx, ly]),
        le_offset=delta,
        reflected=params.reflect_y,
        lattice_flipped=flipped,
        strain=float(snapshot.strain),
        shear_rate=float(snapshot.shear_rate),
        imposed_sigma=imposed,
        n_particles=n_part,
        n_crossings=n_cross,
        n_dropped_components=n_drop_comp,
        n_dropped_particles=n_drop_part,
        mean_degree=mean_degree,
        node_positions=net.positions,
        node_particle=net.particle,
        edge_tail=net.tail,
        edge_head=net.head,
        edge_shift=net.shift,
        edge_force=f_t,
        tile_offsets=faces.ring_offsets,
        tile_faces=tile_faces,
        tile_vertices=tile_vertices,
        params=params,
        provenance=Provenance.make("tiling", params),
        **_quality_fields(net, hts, f_t, sig_t),
    )


def _planar_network(net: ForceNetwork, params: TilingParams) -> tuple[ForceNetwork, int]:
    """The network reflected if asked, planarized (or checked planar); and its crossings."""
    if params.reflect_y:
        net = reflect_network_y(net)
    if params.planarize:
        net, n_cross = planarize(net)
    else:
        n_cross = 0
        n_found = int(find_crossings(net)[0].shape[0])
        if n_found:
            raise DataFormatError(
                f"the force network has {n_found} crossing edges and planarize=False"
            )
    return net, n_cross


def _tiles(
    net: ForceNetwork, faces: Faces, hts: Heights, f_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each node's tile: its faces and vertices, walking its ring of balanced forces."""
    h_force = np.empty((2 * net.n_edges, 2))
    h_force[0::2], h_force[1::2] = f_t, -f_t
    ring = faces.ring
    off = faces.ring_offsets
    tile_faces = faces.face[ring]
    steps = h_force[ring]
    cums = np.cumsum(steps, axis=0)
    node_of = np.repeat(np.arange(net.n_nodes), np.diff(off))
    first = off[:-1][node_of]
    base = hts.heights[tile_faces[first]] - cums[first]
    return tile_faces, base + cums


def _quality_fields(
    net: ForceNetwork, hts: Heights, f_t: np.ndarray, sig_t: np.ndarray
) -> dict[str, float]:
    """The :class:`ForceTiling` quality fields (drag correction, torque, balance, closure)."""
    cell = net.cell
    expect = np.column_stack([sig_t.T @ _rotate(cell.a1), sig_t.T @ _rotate(cell.a2)])
    scale_g = max(float(np.max(np.abs(hts.periods))), 1e-300)
    f_max = max(float(np.max(np.abs(net.force))), 1e-300)
    ft_max = max(float(np.max(np.abs(f_t))), 1e-300)
    big = sig_t * cell.area
    rms_f = math.sqrt(float(np.mean(np.sum(net.force**2, axis=1))))
    rms_d = math.sqrt(float(np.mean(np.sum((f_t - net.force) ** 2, axis=1))))
    return {
        "drag_correction": rms_d / rms_f if rms_f > 0 else 0.0,
        "torque_asymmetry": float((big[0, 1] - big[1, 0]) / abs(big[0, 1]))
        if big[0, 1] != 0
        else math.nan,
        "balance_error": float(np.max(np.abs(net.net_force(f_t)))) / f_max,
        "closure_error": hts.closure_error / ft_max,
        "period_error": float(np.max(np.abs(hts.periods - expect))) / scale_g,
    }


def rescale_tiling(tiling: ForceTiling, force_scale: float) -> ForceTiling:
    """The same tiling with forces divided by ``force_scale`` [in the tiling's current units].

    Heights, box vectors, P-script, N1-script and sigma~ scale as 1/s, the area as
    1/s^2, rho_v as s^2; mu and the diagnostics are unchanged.
    """
    s = float(force_scale)
    if not (math.isfinite(s) and s > 0):
        raise ParameterError(f"force_scale={s} must be positive and finite")
    t = tiling
    return dataclasses.replace(
        t,
        heights=t.heights / s,
        lattice=t.lattice / s,
        gamma_x=t.gamma_x / s,
        gamma_y=t.gamma_y / s,
        area=t.area / s**2,
        force_scale=t.force_scale * s,
        sigma=t.sigma / s,
        pressure=t.pressure / s,
        n1=t.n1 / s,
        rho_v=t.rho_v * s**2,
        sigma_tilde=t.sigma_tilde / s,
        edge_force=t.edge_force / s,
        tile_vertices=t.tile_vertices / s,
    )


#: The snapshot data a tiling reads, checked finite before any tiling is built.
_FINITE_FIELDS = (
    "positions",
    "radii",
    "box_size",
    "le_offset",
    "force_contact",
    "force_repulsion",
    "force_lubrication",
    "drag_force",
    "drag_torque",
)


def check_snapshot_finite(snapshot: SnapshotLike, label: str = "snapshot") -> None:
    """Raise :class:`DataFormatError` ``"{label}: positions[i, j] = nan: non-finite value"``
    for the first NaN or infinity in the data a tiling reads (positions, radii, box,
    pair forces, drag), so bad data is named, not misdiagnosed downstream."""
    for name in _FINITE_FIELDS:
        require_finite(getattr(snapshot, name), f"{label}: {name}")


def _state_key(snapshot: SnapshotLike) -> tuple[int, float, float]:
    radii = np.asarray(snapshot.radii)
    box = np.asarray(snapshot.box_size)
    phi = float(np.sum(np.pi * radii**2) / (box[0] * box[1]))
    return (int(radii.shape[0]), round(phi, 4), float(snapshot.sigma))


def _scale_for(raw: Sequence[ForceTiling], params: TilingParams) -> float:
    if params.scale == "fixed":
        return params.force_scale
    if params.scale == "imposed_stress":
        sig = raw[0].imposed_sigma
        if not (math.isfinite(sig) and sig > 0):
            raise ParameterError(
                f"scale='imposed_stress' needs a positive imposed stress, got sigma={sig}"
            )
        return stress_to_code(sig)  # force / (sigma_xy a^2)
    mean_gyy = float(np.mean([t.sigma for t in raw]))
    if not mean_gyy > 0:
        raise DataFormatError(
            f"mean Gamma_yy = {mean_gyy} <= 0: the tiling is mis-oriented "
            "(shear in -x? try reflect_y=False)"
        )
    return mean_gyy / params.sigma_box


def build_tiling(snapshot: SnapshotLike, params: TilingParams | None = None) -> ForceTiling:
    """The force tiling of one snapshot (:class:`~forcespace.suspension.snapshot.Snapshot`).

    With ``scale="sigma_box"`` the frame is its own state point: Gamma_yy = sigma_box.
    Use :func:`build_tilings` to share one force scale over a state point's frames.
    """
    params = TilingParams() if params is None else params
    check_snapshot_finite(snapshot)
    raw = _raw_tiling(snapshot, params)
    return rescale_tiling(raw, _scale_for([raw], params))


def build_tilings(
    snapshots: Sequence[SnapshotLike],
    params: TilingParams | None = None,
    progress: ProgressCallback | None = None,
    labels: Sequence[str] | None = None,
) -> tuple[ForceTiling, ...]:
    """Tilings of many snapshots, one force scale per state point (decision 7).

    State points are the distinct (N, phi, imposed sigma) of the snapshots; for
    ``scale="sigma_box"`` each gets the constant that makes its mean Gamma_yy equal
    ``sigma_box``. The raw ratio Gamma_yy/(L sigma_xy) is kept in ``stress_ratio``.
    Every snapshot is first checked finite (:func:`check_snapshot_finite`); ``labels``
    name them in that error (default ``"snapshot k"``; e.g. a file and its dataset).
    """
    params = TilingParams() if params is None else params
    total = len(snapshots)
    if labels is None:
        labels = [f"snapshot {k}" for k in range(total)]
    for snap, label in zip(snapshots, labels, strict=True):
        check_snapshot_finite(snap, label)
    raw: list[ForceTiling] = []
    for k, snap in enumerate(snapshots):
        raw.append(_raw_tiling(snap, params))
        report(progress, k + 1, total, f"N_v {raw[-1].n_v}")
    keys = [_state_key(s) for s in snapshots]
    scales: dict[tuple[int, float, float], float] = {}
    for key in dict.fromkeys(keys):
        scales[key] = _scale_for([t for t, k in zip(raw, keys) if k == key], params)
    return tuple(rescale_tiling(t, scales[k]) for t, k in zip(raw, keys))
