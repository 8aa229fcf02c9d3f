"""orca_velocities' compiled call: exactly the velocities of a fresh neighbour selection, and
bad input named on every call with a shape, the first and the later ones."""

import numpy as np
import pytest

from heronav.crowd import (
    ObstacleBatch,
    ObstacleSet,
    OrcaParams,
    nash_responsibility,
    orca_velocities,
    personalities,
)
from heronav.crowd.orca import (
    OBS_HEADER,
    _check_params,
    _velocities,
    obstacle_range,
    prepare_agents,
)
from heronav.crowd.scenarios import circle_crossing, pref_toward, rectangle, ring_of_rectangles
from heronav.crowd.validation import KINDS, random_case

PARAMS = OrcaParams(
    neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, time_horizon_obst=5.0, time_step=0.25
)


def _fresh(pos, vel, pref, radii, vmax, obstacles, params=None, alpha=None, **masks):
    """The velocities of :func:`heronav.crowd.kernel.orca_batch`: validated copies, every
    agent's neighbours selected anew."""
    ag = prepare_agents(
        pos, vel, pref, radii, vmax, alpha, masks.get("active"), masks.get("visible")
    )
    out = _velocities(ag, obstacles, _check_params(params))
    return out[0] if ag.single else out


@pytest.mark.parametrize("obstacles", [False, True])
@pytest.mark.parametrize("nash", [False, True])
def test_closed_loop_equals_fresh_selection(obstacles, nash):
    """40 steps of circle crossing: every call equals the fresh selection bit for bit."""
    n = 16
    starts, goals = circle_crossing(n, np.random.default_rng(3))
    obs = ObstacleSet.from_polygons(ring_of_rectangles(4.0)) if obstacles else None
    alpha = nash_responsibility(personalities(np.arange(n), seed=4)) if nash else None
    pos, vel = starts.copy(), np.zeros((n, 2))
    radii, vmax = np.full(n, 0.3), np.ones(n)
    for _ in range(40):
        pref = pref_toward(goals, pos)
        new = orca_velocities(pos, vel, pref, radii, vmax, obs, PARAMS, alpha)
        np.testing.assert_array_equal(new, _fresh(pos, vel, pref, radii, vmax, obs, PARAMS, alpha))
        pos, vel = pos + new * PARAMS.time_step, new


@pytest.mark.parametrize("kind", KINDS)
def test_random_crowds_equal_fresh_selection(kind):
    """Seeded crowds of 2-24 agents, one after the other (the history is another crowd's),
    under three parameter sets, with and without a responsibility matrix."""
    rng = np.random.default_rng(KINDS.index(kind))
    settings = [PARAMS, None, OrcaParams(neighbor_dist=2.0, max_neighbors=3)]
    for seed in range(12):
        pos, vel, pref, radii, vmax, polys = random_case(kind, seed)
        obs = ObstacleSet.from_polygons(polys)
        alpha = rng.uniform(0, 1, (len(pos), len(pos)))
        for params in settings:
            for resp in (None, alpha):
                np.testing.assert_array_equal(
                    orca_velocities(pos, vel, pref, radii, vmax, obs, params, resp),
                    _fresh(pos, vel, pref, radii, vmax, obs, params, resp),
                )


def test_equidistant_neighbours_keep_the_fresh_order():
    """Agents on a 0.25 m lattice are often exactly equidistant: a history sorted at the last
    call can list them out of index order, and the call must still equal a fresh selection
    (which takes the lower index first)."""
    grid = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0)), -1).reshape(-1, 2)
    pos = grid[np.random.default_rng(1).permutation(len(grid))]
    goals = -pos[::-1]
    vel = np.zeros_like(pos)
    radii, vmax = np.full(len(pos), 0.3), np.ones(len(pos))
    params = OrcaParams(max_neighbors=4)
    for _ in range(60):
        pref = pref_toward(goals, pos)
        new = orca_velocities(pos, vel, pref, radii, vmax, None, params)
        np.testing.assert_array_equal(new, _fresh(pos, vel, pref, radii, vmax, None, params))
        pos, vel = np.round((pos + new * 0.25) * 4) / 4, new


def test_batch_with_masks_layouts_and_responsibility_equals_fresh_selection():
    rng = np.random.default_rng(8)
    sets = [
        ObstacleSet.from_polygons([rectangle(rng.uniform(-2, 2, 2), 1.0, 0.6, k)]) for k in range(3)
    ]
    e, n = 5, 12
    pos, vel = rng.uniform(-4, 4, (e, n, 2)), rng.uniform(-1, 1, (e, n, 2))
    radii, vmax = rng.uniform(0.2, 0.4, (e, n)), rng.uniform(0.5, 1.5, (e, n))
    batch = ObstacleBatch(sets, rng.integers(0, 3, e))
    for _ in range(20):
        pref = rng.uniform(-1, 1, (e, n, 2))
        masks = {"active": rng.random((e, n)) < 0.8, "visible": rng.random((e, n)) < 0.9}
        batch.env_layout[:] = rng.integers(0, 3, e)  # a live edit, as the simulator makes
        for alpha in (None, rng.uniform(0, 1, (e, n, n))):
            new = orca_velocities(pos, vel, pref, radii, vmax, batch, PARAMS, alpha, **masks)
            fresh = _fresh(pos, vel, pref, radii, vmax, batch, PARAMS, alpha, **masks)
            np.testing.assert_array_equal(new, fresh)
        pos, vel = pos + new * 0.25, new


def test_plain_and_full_calls_share_a_shape():
    """Calls without masks and responsibilities take the plan's plain kernel, the others the
    full one; interleaved on one shape (one neighbour history), with other parameters and
    obstacles between them, every call equals the fresh selection."""
    from heronav.crowd import orca

    pos, vel, pref, radii, vmax, polys = random_case("rectangles", 7)
    n = len(pos)
    obs = ObstacleSet.from_polygons(polys)
    rng = np.random.default_rng(2)
    alpha = rng.uniform(0, 1, (n, n))
    calls = [
        ({}, obs, PARAMS),
        ({"active": np.arange(n) % 3 != 0}, obs, PARAMS),
        ({}, None, None),
        ({"alpha": alpha}, obs, None),
        ({}, obs, OrcaParams(max_neighbors=3)),
        ({"visible": np.arange(n) % 4 != 1}, None, PARAMS),
    ]
    for step in range(3 * len(calls)):
        extra, obstacles, params = calls[step % len(calls)]
        masks = {k: v for k, v in extra.items() if k != "alpha"}
        a = extra.get("alpha")
        new = orca_velocities(pos, vel, pref, radii, vmax, obstacles, params, a, **masks)
        want = _fresh(pos, vel, pref, radii, vmax, obstacles, params, a, **masks)
        np.testing.assert_array_equal(new, want)
        pos, vel = pos + new * 0.1, new
    assert pos.shape in orca._plain_calls


def test_converted_arguments_give_the_same_velocities():
    """float32, lists, strided views, read-only arrays and int masks are copied into the
    kernel's types; the result is that of the equivalent float64 arrays."""
    pos, vel, pref, radii, vmax, polys = random_case("rectangles", 3)
    obs = ObstacleSet.from_polygons(polys)
    n = len(pos)
    active = np.arange(n) % 5 != 0
    want = orca_velocities(pos, vel, pref, radii, vmax, obs, active=active)
    wide = np.zeros((n, 4))
    wide[:, ::2] = vel
    frozen = pref.copy()
    frozen.flags.writeable = False
    got = [
        orca_velocities(pos.astype(np.float32).astype(np.float64), vel, pref, radii, vmax, obs,
                        active=active),
        orca_velocities(pos.tolist(), vel, pref, list(radii), vmax, obs, active=active.tolist()),
        orca_velocities(pos, wide[:, ::2], frozen, radii, vmax, obs, active=active.astype(int)),
    ]  # fmt: skip
    for g in got:
        np.testing.assert_array_equal(g, want)


def test_range_and_params_changes_between_calls():
    """The same shape with other speeds (another obstacle range, other cell lists) and other
    parameters: still the fresh selection's velocities, and the cell lists of obstacle_range."""
    pos, vel, pref, radii, vmax, polys = random_case("l_u_shapes", 5)
    obs = ObstacleSet.from_polygons(polys)
    for scale, params in [(1.0, PARAMS), (2.5, PARAMS), (1.0, OrcaParams(time_horizon_obst=2.0))]:
        speeds = vmax * scale
        new = orca_velocities(pos, vel, pref, radii, speeds, obs, params)
        np.testing.assert_array_equal(new, _fresh(pos, vel, pref, radii, speeds, obs, params))
        used = obs._shared_batch._call_buffer[OBS_HEADER : OBS_HEADER + 1].view(np.float64)[0]
        assert used == obstacle_range(params, speeds, radii)


def test_one_and_no_agents():
    one = orca_velocities(np.zeros((1, 2)), np.zeros((1, 2)), np.ones((1, 2)), [0.3], [1.0], None)
    np.testing.assert_allclose(one, [[2**-0.5, 2**-0.5]])  # the preferred velocity, clipped
    none = orca_velocities(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), [], [], None)
    assert none.shape == (0, 2)


@pytest.mark.parametrize(
    "obstacles", [None, ObstacleSet.from_polygons([rectangle((5, 5), 1, 1, 0)])]
)
@pytest.mark.parametrize(
    ("index", "where", "value", "message"),
    [
        (0, (1, 0), np.nan, r"positions: expected finite values, found nan at index \(1, 0\)"),
        (1, (3, 1), np.inf, r"velocities: expected finite values, found inf at index \(3, 1\)"),
        (2, (0, 0), -np.inf, r"pref_velocities: .* found -inf at index \(0, 0\)"),
        (3, (2,), 0.0, r"radii: expected finite radii > 0, found 0.0 at index \(2,\)"),
        (3, (1,), -0.1, r"radii: .* found -0.1 at index \(1,\)"),
        (3, (0,), np.nan, r"radii: .* found nan"),
        (4, (3,), -0.5, r"max_speeds: expected finite speeds >= 0, found -0.5 at index \(3,\)"),
        (4, (0,), np.inf, r"max_speeds: .* found inf"),
    ],
)
def test_bad_values_are_named_on_every_call(obstacles, index, where, value, message, agents):
    orca_velocities(*agents, obstacles)  # the shape is known from here on
    bad = [a.copy() for a in agents]
    bad[index][where] = value
    for _ in range(2):
        with pytest.raises(ValueError, match=message):
            orca_velocities(*bad, obstacles)
    np.testing.assert_array_equal(orca_velocities(*agents, obstacles), _fresh(*agents, obstacles))


def test_bad_responsibility_is_named_on_every_call(agents):
    alpha = np.full((4, 4), 0.5)
    orca_velocities(*agents, None, None, alpha)
    for value in (1.5, -0.2, np.nan):
        bad = alpha.copy()
        bad[2, 1] = value
        for _ in range(2):
            with pytest.raises(ValueError, match=r"responsibility: .*\[0, 1\].* index \(2, 1\)"):
                orca_velocities(*agents, None, None, bad)


@pytest.mark.parametrize(
    ("index", "value", "message"),
    [
        (0, np.zeros((4, 3)), r"positions: expected shape \(N, 2\) or \(E, N, 2\), got \(4, 3\)"),
        (
            1,
            np.zeros((3, 2)),
            r"velocities: expected shape \(4, 2\) \(like positions\), got \(3, 2\)",
        ),
        (2, np.zeros((4, 2, 1)), r"pref_velocities: expected shape \(4, 2\).*got \(4, 2, 1\)"),
        (3, np.full(5, 0.3), r"radii: expected shape \(4,\) \(one per agent .*\), got \(5,\)"),
        (3, np.full((4, 1), 0.3), r"radii: expected shape \(4,\).*got \(4, 1\)"),
        (4, np.float64(1.0), r"max_speeds: expected shape \(4,\).*got \(\)"),
    ],
)
def test_bad_shapes_are_named_on_every_call(index, value, message, agents):
    orca_velocities(*agents, None)
    bad = list(agents)
    bad[index] = value
    for _ in range(2):
        with pytest.raises(ValueError, match=message):
            orca_velocities(*bad, None)


def test_bad_optional_shapes_are_named_on_every_call(agents):
    orca_velocities(*agents, None, None, np.full((4, 4), 0.5), active=np.ones(4, bool))
    for kwargs, message in [
        ({"responsibility": np.full((3, 3), 0.5)}, r"responsibility: expected shape \(4, 4\)"),
        ({"active": np.ones(5, bool)}, r"active: expected shape \(4,\).*got \(5,\)"),
        ({"visible": np.ones((1, 4), bool)}, r"visible: expected shape \(4,\).*got \(1, 4\)"),
    ]:
        for _ in range(2):
            with pytest.raises(ValueError, match=message):
                orca_velocities(*agents, None, **kwargs)


def test_env_layout_out_of_range_is_named(agents):
    sets = [ObstacleSet.from_polygons([rectangle((0, 0), 1, 1, 0)]) for _ in range(2)]
    batch = ObstacleBatch(sets, np.array([0, 1]))
    args = [np.stack([a, a]) for a in agents]
    orca_velocities(*args, batch)
    batch.env_layout[1] = 2
    with pytest.raises(ValueError, match=r"obstacles: env_layout \[0, 2\] .* \[0, 2\)"):
        orca_velocities(*args, batch)
    with pytest.raises(ValueError, match="obstacles: 2 layouts given for 3 envs"):
        orca_velocities(*[np.concatenate([a, a[:1]]) for a in args], batch)
