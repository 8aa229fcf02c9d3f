"""Per-pedestrian speeds (``CrowdConfig.v_pref_range``)."""

from __future__ import annotations

import numpy as np
import pytest

from heronav.common.config import ConfigError
from heronav.sim import EnvConfig, Simulator, crowd_preset

RANGE = (1.4, 2.2)


def _run(cfg: EnvConfig, steps: int, seed: int = 3, n_env: int = 2):
    sim = Simulator(cfg, n_env)
    st = sim.new_state()
    rngs = [np.random.default_rng(seed + e) for e in range(n_env)]
    for e in range(n_env):
        sim.reset_env(st, e, rngs[e])
    first = st.copy()
    speeds = []
    for _ in range(steps):
        st, _ = sim.step(st, np.zeros((n_env, 2)), rngs)
        speeds.append(np.linalg.norm(st.ped_vel, axis=-1))
    return first, st, np.array(speeds)


@pytest.mark.parametrize(
    "base",
    [
        crowd_preset(5),
        EnvConfig(scenario={"layouts": ["procthor/houses_20/house_3"], "n_humans": 6}),
    ],
    ids=["crowd", "layout"],
)
def test_each_pedestrian_walks_at_its_own_speed(base):
    cfg = base.replace(crowd={"v_pref_range": list(RANGE)})
    first, _, speeds = _run(cfg, 12)
    drawn = first.ped_speed[first.ped_active]
    assert ((drawn >= RANGE[0]) & (drawn <= RANGE[1])).all() and np.ptp(drawn) > 0.05
    own = np.broadcast_to(first.ped_speed, speeds.shape)
    assert (speeds <= own + 1e-9).all()  # never above its own maximum
    assert speeds.max() > base.crowd.v_pref + 0.3  # faster than the shared v_pref allows
    # the same episode (the speeds are drawn last), with other speeds
    plain, _, plain_speeds = _run(base, 12)
    assert np.array_equal(first.ped_pos, plain.ped_pos)
    assert np.array_equal(first.ped_goal, plain.ped_goal)
    assert np.array_equal(first.robot_goal, plain.robot_goal)
    assert (plain.ped_speed[plain.ped_active] == base.crowd.v_pref).all()
    assert plain_speeds.max() <= base.crowd.v_pref + 1e-9


def test_speeds_are_seeded():
    cfg = crowd_preset(5).replace(crowd={"v_pref_range": list(RANGE)})
    a, a_end, _ = _run(cfg, 5)
    b, b_end, _ = _run(cfg, 5)
    c, _, _ = _run(cfg, 5, seed=4)
    assert np.array_equal(a.ped_speed, b.ped_speed) and np.array_equal(a_end.ped_pos, b_end.ped_pos)
    assert not np.array_equal(a.ped_speed, c.ped_speed)


@pytest.mark.parametrize("bad", [[2.0, 1.0], [0.0, 1.0], [1.0]])
def test_bad_speed_ranges_are_refused(bad):
    with pytest.raises(ConfigError, match="CrowdConfig.v_pref_range"):
        crowd_preset(5).replace(crowd={"v_pref_range": bad})


def test_a_density_mix_draws_each_episodes_cap_from_its_values():
    """``humans_per_m2_mix``: each episode's crowd is capped by one of the mix's densities."""
    mix = (0.05, 0.1, 0.2)
    base = EnvConfig(scenario={"split": "train", "n_humans": 10, "max_humans": 20})
    cfg = base.replace(scenario={"humans_per_m2_mix": list(mix)})
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        sim.reset_env(st, 0, rng)
        area = sim.layout(int(st.layout[0])).free_area_m2
        caps = {min(10, round(d * area)) for d in mix}
        n = int(st.ped_active[0].sum())
        assert n in caps
        seen |= {d for d in mix if min(10, round(d * area)) == n}
    assert seen == set(mix)
    with pytest.raises(ConfigError, match="humans_per_m2_mix"):
        base.replace(scenario={"humans_per_m2_mix": [0.1, 0.0]})
