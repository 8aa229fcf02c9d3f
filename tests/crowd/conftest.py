import numpy as np
import pytest


@pytest.fixture
def agents():
    """Four agents' ``(positions, velocities, pref_velocities, radii, max_speeds)``, seeded:
    valid arguments of ``orca_velocities`` for the bad-input tests to spoil."""
    rng = np.random.default_rng(0)
    n = 4
    return (
        rng.uniform(-2, 2, (n, 2)),
        rng.uniform(-1, 1, (n, 2)),
        rng.uniform(-1, 1, (n, 2)),
        np.full(n, 0.3),
        np.ones(n),
    )
