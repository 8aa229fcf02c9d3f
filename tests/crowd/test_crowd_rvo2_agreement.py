"""Agreement with RVO2 itself (PyPI ``pyrvo``) at responsibility 0.5."""

import numpy as np
import pytest

from heronav.crowd import ObstacleSet, OrcaParams, step
from heronav.crowd.reference import rvo2_simulator
from heronav.crowd.scenarios import circle_crossing, pref_toward, ring_of_rectangles
from heronav.crowd.validation import KINDS, agreement, f32, random_case, sensitivity

pytest.importorskip("pyrvo")

PARAMS = OrcaParams(
    neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, time_horizon_obst=5.0, time_step=0.25
)
CASES_PER_KIND = {"open": 300, "rectangles": 250, "l_u_shapes": 250, "room": 200}


@pytest.mark.parametrize("kind", KINDS)
def test_one_step_velocities_equal_rvo2(kind):
    rep = agreement(kind, range(CASES_PER_KIND[kind]), PARAMS, tol=1e-5)
    assert not rep.mismatched, f"well-conditioned agents differ: {rep.mismatched[:5]}"
    # the conditioning filter must not hollow the test out
    assert rep.well_conditioned >= 0.75 * rep.agents, rep
    assert rep.within_tol_all >= 0.9 * rep.agents, rep


def test_obstacle_processing_equals_rvo2():
    """BSP edge splitting: same vertex count, positions (float32) and links as RVO2."""
    import pyrvo

    for seed in range(40):
        polys = random_case(KINDS[1 + seed % 3], seed)[5]
        ours = ObstacleSet.from_polygons(polys)
        sim = pyrvo.RVOSimulator()
        for p in polys:
            sim.add_obstacle([tuple(v) for v in p])
        sim.process_obstacles()
        nv = sim.get_num_obstacle_vertices()
        assert ours.num_vertices == nv
        pts = np.array([sim.get_obstacle_vertex(i).to_tuple() for i in range(nv)])
        nxt = np.array([sim.get_next_obstacle_vertex(i) for i in range(nv)])
        np.testing.assert_allclose(ours.point, pts, atol=2e-6)
        np.testing.assert_array_equal(ours.next, nxt)


@pytest.mark.parametrize("obstacles", [False, True])
def test_closed_loop_circle_crossing_trajectories(obstacles):
    """40 steps of circle crossing with 5..24 agents, state stored in float32 as RVO2 does.

    Trajectories must agree to 1e-4 m; where one diverges, the step where it starts must have
    an agent on a float32 knife edge (its velocity moves under ulp-sized input changes).
    """
    full = 0
    sizes = [5, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24]
    for n in sizes:
        rng = np.random.default_rng(n)
        starts, goals = circle_crossing(n, rng)
        starts = f32(starts)
        polys = [f32(p) for p in ring_of_rectangles(4.0)] if obstacles else []
        obs = ObstacleSet.from_polygons(polys)
        radii, vmax = np.full(n, 0.3), np.ones(n)
        sim = rvo2_simulator(starts, np.zeros((n, 2)), radii, vmax, polys, PARAMS)
        pos, vel = starts.copy(), np.zeros((n, 2))
        diverged = False
        for _ in range(40):
            pref = f32(pref_toward(goals, pos))
            for i in range(n):
                sim.set_agent_pref_velocity(i, tuple(pref[i]))
            _, sens = sensitivity(pos, vel, pref, radii, vmax, obs, PARAMS)
            sim.do_step()
            pos, vel = step(pos, vel, pref, radii, vmax, obs, PARAMS, contact_guard=False)
            pos, vel = f32(pos), f32(vel)
            ref = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)])
            if np.abs(ref - pos).max() > 1e-4:
                assert sens.max() > 1e-5, f"n={n}: divergence without a knife-edge agent"
                diverged = True
                break
        full += not diverged
    assert full >= len(sizes) - 2, f"only {full}/{len(sizes)} trajectories agree over 40 steps"
