"""Study files shipped with forcespace: ``tiny``, ``demo``, ``workstation`` and ``paper``.

* ``tiny``: every stage in seconds (the end-to-end tests; not physics);
* ``demo``: 200 particles on a 2 x 3 grid that reaches DST, 11-27 minutes on a 2-core
  laptop (``forcespace demo``);
* ``workstation``: the paper's grid at N = 500 (the points that flow), about 2 hours on
  2 cores by ``forcespace estimate``;
* ``paper``: the paper's study (N = 2000, phi in {0.76, ..., 0.80}, sigma/sigma0 in
  {1, 2, 5, 10, 20, 50, 100}, 200 snapshots per state point, N_v physical).

>>> study_path("tiny").name
'tiny.toml'
>>> sorted(available_studies())
['demo', 'paper', 'tiny', 'workstation']
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from forcespace.errors import ParameterError

__all__ = ["available_studies", "study_path"]


def available_studies() -> tuple[str, ...]:
    """Names of the shipped study files (without ``.toml``)."""
    root = resources.files(__name__)
    return tuple(
        sorted(p.name[: -len(".toml")] for p in root.iterdir() if p.name.endswith(".toml"))
    )


def study_path(name: str) -> Path:
    """Path of the shipped study file ``name`` (one of :func:`available_studies`).

    Raises :class:`~forcespace.errors.ParameterError` naming the known studies.
    """
    names = available_studies()
    if name not in names:
        raise ParameterError(f"study={name!r} is not shipped; known studies: {', '.join(names)}")
    resource = resources.files(__name__).joinpath(f"{name}.toml")
    return Path(str(resource))
