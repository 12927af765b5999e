"""Small configurations shared by the suspension tests."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.step import Model, initial_state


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
