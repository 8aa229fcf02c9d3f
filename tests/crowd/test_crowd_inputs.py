"""Bad input raises ValueError naming the argument; batches equal single envs."""

import numpy as np
import pytest

from heronav.crowd import ObstacleBatch, ObstacleSet, OrcaParams, orca_velocities
from heronav.crowd.scenarios import rectangle


@pytest.mark.parametrize(
    ("index", "value", "name"),
    [
        (0, np.zeros((4, 3)), "positions"),
        (1, np.zeros((3, 2)), "velocities"),
        (2, np.full((4, 2), np.nan), "pref_velocities"),
        (3, np.array([0.3, 0.0, 0.3, 0.3]), "radii"),
        (3, np.array([0.3, -0.1, 0.3, 0.3]), "radii"),
        (4, np.ones(5), "max_speeds"),
    ],
)
def test_bad_agent_arrays_name_the_argument(index, value, name, agents):
    args = list(agents)
    args[index] = value
    with pytest.raises(ValueError, match=name):
        orca_velocities(*args, None, OrcaParams())


def test_bad_responsibility_and_params(agents):
    with pytest.raises(ValueError, match="responsibility"):
        orca_velocities(*agents, None, OrcaParams(), responsibility=np.full((4, 4), 1.5))
    with pytest.raises(ValueError, match="responsibility"):
        orca_velocities(*agents, None, OrcaParams(), responsibility=np.full((3, 3), 0.5))
    with pytest.raises(ValueError, match="time_step"):
        OrcaParams(time_step=0.0)
    with pytest.raises(ValueError, match="max_neighbors"):
        OrcaParams(max_neighbors=-1)


@pytest.mark.parametrize(
    ("poly", "message"),
    [
        (np.array([[0.0, 0.0]]), "at least 2 vertices"),
        (np.array([[0.0, 0.0], [1, 1], [1, 0], [0, 1]]), "self-intersecting"),
        (np.array([[0.0, 0.0], [1, 0], [1, 0], [0, 1]]), "coincide"),
        (np.array([[0.0, 0.0], [1, 0], [np.nan, 1]]), "finite"),
        (np.array([[0.0, 0.0], [1, 0], [2, 0]]), "self-intersecting"),  # degenerate ring
        (np.zeros((3, 3)), r"\(K, 2\)"),
    ],
)
def test_bad_polygons_name_the_polygon(poly, message):
    good = rectangle((0, 0), 1, 1, 0)
    with pytest.raises(ValueError, match=rf"polygons\[1\].*{message}"):
        ObstacleSet.from_polygons([good, poly])


def test_batch_equals_single_envs_with_mask_and_layouts():
    rng = np.random.default_rng(7)
    sets = [
        ObstacleSet.from_polygons([rectangle(rng.uniform(-2, 2, 2), 1.0, 0.6, k)]) for k in range(3)
    ]
    e, n = 3, 9
    pos = rng.uniform(-3, 3, (e, n, 2))
    vel = rng.uniform(-1, 1, (e, n, 2))
    pref = rng.uniform(-1, 1, (e, n, 2))
    radii, vmax = np.full((e, n), 0.3), np.ones((e, n))
    active = rng.random((e, n)) < 0.7
    out = orca_velocities(pos, vel, pref, radii, vmax, ObstacleBatch(sets), active=active)
    for k in range(e):
        m = active[k]
        single = orca_velocities(pos[k][m], vel[k][m], pref[k][m], radii[k][m], vmax[k][m], sets[k])
        np.testing.assert_array_equal(out[k][m], single)
        assert np.all(out[k][~m] == 0.0)
    # a list of sets means one per env, like the batch
    np.testing.assert_array_equal(
        out, orca_velocities(pos, vel, pref, radii, vmax, sets, active=active)
    )


def test_invisible_agent_is_ignored_by_others_but_avoids_them():
    pos = np.array([[-2.0, 0.0], [2.0, 0.05], [0.0, 3.0]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    r, s = np.full(3, 0.3), np.ones(3)
    visible = np.array([True, False, True])
    out = orca_velocities(pos, vel, vel, r, s, None, visible=visible)
    alone = orca_velocities(pos[[0, 2]], vel[[0, 2]], vel[[0, 2]], r[:2], s[:2], None)
    np.testing.assert_array_equal(out[[0, 2]], alone)  # nobody reacts to agent 1
    assert abs(out[1, 1]) > 1e-3  # agent 1 itself swerves around agent 0


@pytest.mark.parametrize("guard", [False, True])
def test_crowd_stepper_equals_step_function(guard):
    from heronav.crowd import Crowd, nash_responsibility, personalities, step
    from heronav.crowd.scenarios import circle_crossing, pref_toward, ring_of_rectangles

    rng = np.random.default_rng(11)
    starts, goals = circle_crossing(14, rng)
    obstacles = ObstacleSet.from_polygons(ring_of_rectangles(4.0))
    alpha = nash_responsibility(personalities(np.arange(14), seed=2))
    crowd = Crowd(
        starts, goals, radii=0.31, obstacles=obstacles, responsibility=alpha, contact_guard=guard
    )
    pos, vel = starts.copy(), np.zeros_like(starts)
    r, s = np.full(14, 0.31), np.ones(14)
    for _ in range(30):
        crowd.step()
        pos, vel = step(
            pos, vel, pref_toward(goals, pos), r, s, obstacles, None, alpha, contact_guard=guard
        )
        np.testing.assert_allclose(crowd.positions, pos, atol=1e-12)
        np.testing.assert_allclose(crowd.velocities, vel, atol=1e-12)


def test_crowd_live_masks_and_layouts_equal_a_fresh_crowd():
    from heronav.crowd import Crowd
    from heronav.crowd.scenarios import circle_crossing

    rng = np.random.default_rng(5)
    sets = [
        ObstacleSet.from_polygons([rectangle((0.5, 0.5), 1.0, 0.6, 0.3)]),
        ObstacleSet.from_polygons([rectangle((-0.5, 0.0), 1.2, 0.5, 1.0)]),
    ]
    starts = np.stack([circle_crossing(8, rng)[0] for _ in range(2)])
    goals = -starts
    crowd = Crowd(starts, goals, obstacles=ObstacleBatch(sets, np.array([0, 1])))
    crowd.step(5)
    # a new episode in place: other layouts, two agents dropped
    crowd.env_layout[:] = [1, 0]
    crowd.active[:, 6:] = False
    pos, vel = crowd.positions.copy(), crowd.velocities.copy()
    fresh = Crowd(
        pos,
        goals,
        velocities=vel,
        obstacles=ObstacleBatch(sets, np.array([1, 0])),
        active=crowd.active.copy(),
    )
    for _ in range(10):
        crowd.step_checked()
        fresh.step()
        np.testing.assert_array_equal(crowd.positions, fresh.positions)
    with pytest.raises(ValueError, match="env_layout"):
        crowd.env_layout[0] = 5
        crowd.step_checked()
