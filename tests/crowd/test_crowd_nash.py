"""The Nash split (paper section 4.3, Eq. 3-4): dv_i + dv_j = u, with u computed independently."""

import numpy as np
import pytest

from heronav.crowd import OrcaParams, nash_responsibility, orca_velocities, personalities

PARAMS = OrcaParams(max_neighbors=10, time_horizon=5.0, time_step=0.25)


def independent_u(rp, rv, radius, tau):
    """Smallest change of relative velocity leaving the truncated velocity obstacle.

    VO = {v : |v t - rp| < R for some t in (0, tau]}; sample the boundaries of the discs
    centred rp / t with radius R / t, keep the samples outside the VO, take the closest to rv.
    """
    t = np.linspace(0.05, tau, 600)[:, None]
    ang = np.linspace(0, 2 * np.pi, 3000, endpoint=False)[None, :]
    y = np.stack([rp[0] / t + radius / t * np.cos(ang), rp[1] / t + radius / t * np.sin(ang)], -1)
    y = y.reshape(-1, 2)
    ts = np.clip((y @ rp) / np.maximum((y**2).sum(1), 1e-12), 1e-9, tau)
    closest = np.linalg.norm(y * ts[:, None] - rp, axis=1)
    outside = y[closest >= radius - 1e-5]  # tangent points lie exactly on R
    k = np.argmin(np.linalg.norm(outside - rv, axis=1))
    return outside[k] - rv


@pytest.mark.parametrize("offset", [0.1, 0.35])
def test_two_agent_split_sums_to_u(offset):
    pos = np.array([[-2.0, 0.0], [2.0, offset]])
    vel = np.array([[0.8, 0.0], [-0.8, 0.0]])
    radii = np.array([0.3, 0.3])
    vmax = np.array([2.0, 2.0])  # the speed limit never binds
    u = independent_u(pos[1] - pos[0], vel[0] - vel[1], 0.6, PARAMS.time_horizon)
    for a in [0.0, 0.2, 0.5, 0.7, 1.0]:
        alpha = np.array([[0.5, a], [1 - a, 0.5]])
        new = orca_velocities(pos, vel, vel, radii, vmax, None, PARAMS, responsibility=alpha)
        dv_a = new[0] - vel[0]
        dv_b = vel[1] - new[1]  # B's change, seen in the relative velocity v_A - v_B
        np.testing.assert_allclose(dv_a + dv_b, u, atol=3e-3)
        np.testing.assert_allclose(dv_a, a * u, atol=3e-3)
        np.testing.assert_allclose(dv_b, (1 - a) * u, atol=3e-3)
        # the sum is exactly the same u whatever the split
        if a == 0.5:
            ref_sum = dv_a + dv_b
        elif "ref_sum" in locals():
            np.testing.assert_allclose(dv_a + dv_b, ref_sum, atol=1e-12)


def test_none_is_classic_half():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-2, 2, (8, 2))
    vel = rng.uniform(-1, 1, (8, 2))
    pref = rng.uniform(-1, 1, (8, 2))
    r, s = np.full(8, 0.3), np.ones(8)
    half = np.full((8, 8), 0.5)
    np.testing.assert_array_equal(
        orca_velocities(pos, vel, pref, r, s, None, PARAMS),
        orca_velocities(pos, vel, pref, r, s, None, PARAMS, responsibility=half),
    )


def test_personalities_are_persistent_and_pairs_sum_to_one():
    k1 = personalities([3, 7, 11], seed=5)
    k2 = personalities([11, 3], seed=5)
    assert k1[0] == k2[1] and k1[2] == k2[0]  # per identity, whatever the episode's order
    assert not np.allclose(k1, personalities([3, 7, 11], seed=6))
    alpha = nash_responsibility(personalities(np.arange(20), seed=1))
    np.testing.assert_allclose(alpha + alpha.T, 1.0, atol=1e-15)
    assert alpha.min() > 0 and alpha.max() < 1
    assert np.std(alpha[np.triu_indices(20, 1)]) > 0.1  # heterogeneous, not all 0.5
