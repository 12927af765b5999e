"""Small configurations shared by the suspension tests."""

from __future__ import annotations

import types

import numpy as np
import pytest

from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.rheology import Rheology
from forcespace.suspension.state import Model, initial_state


def make_state(n=60, phi=0.7, seed=3, **kw):
    """A random state at rest with its model."""
    p = SuspensionParams(n_particles=n, phi=phi, **kw)
    m = Model.from_params(p)
    x, r, side = random_configuration(n, phi, np.random.default_rng(seed))
    return initial_state(x, r, (side, side), m), m, p


@pytest.fixture
def dense_state():
    """A 60-disk state at phi = 0.7 under sigma = 10."""
    return make_state()


def fake_trajectory(rate: np.ndarray, dt: np.ndarray, sxy: np.ndarray, press: np.ndarray):
    """A trajectory stand-in whose rheology rows hold the given rate, dt, sigma_xy and P."""
    t = rate.size
    parts = np.zeros((t, 4, 3))
    parts[:, 0, 0] = parts[:, 0, 2] = -press  # P = -(sxx + syy)/2
    parts[:, 0, 1] = sxy
    rh = Rheology(
        strain=np.cumsum(rate * dt), time=np.cumsum(dt), shear_rate=rate, dt=dt,
        sigma_parts=parts, n_contacts=np.full(t, 10), n_frictional=np.full(t, 5),
        n_sliding=np.zeros(t, int), max_overlap=np.zeros(t), stress_error=np.zeros(t),
        residual=np.zeros(t),
    )  # fmt: skip
    params = SuspensionParams(n_particles=50, equilibration_strain=0.0)
    return types.SimpleNamespace(rheology=rh, params=params, max_overlap=0.0)
