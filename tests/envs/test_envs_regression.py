"""Fixed-seed rollouts equal arrays recorded before the throughput work of issue #4.

The reference ``data/rollouts.npz`` was written by the transition and envs as they were before
the fused kernels (``python tests/envs/test_envs_regression.py --record``): robot and pedestrian
positions, rewards, terminations, every ``info`` value and every observation leaf (maps
bit-packed), for single envs and vector envs, crowd-only and in a layout. The layout cases
were recorded with exactly ``n_humans`` pedestrians and keep that (``humans_per_m2: 0``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from heronav.envs import INFO_KEYS, HeroNavEnv, HeroNavVectorEnv
from heronav.sim import EnvConfig, crowd_preset

DATA = Path(__file__).parent / "data" / "rollouts.npz"

CASES: dict[str, tuple[str, EnvConfig, int]] = {
    "single_crowd": ("single", crowd_preset(10).replace(observation={"velocities": True}), 90),
    "single_crowd_square_goals": (
        "single",
        crowd_preset(2, "square_crossing").replace(
            crowd={"new_goal_on_arrival": True, "nash": True},
            observation={"relative": True},
        ),
        90,
    ),
    "single_layout": (
        "single",
        EnvConfig().replace(observation={"velocities": True}, scenario={"humans_per_m2": 0.0}),
        90,
    ),
    "single_layout_unicycle": (
        "single",
        EnvConfig().replace(
            action="continuous",
            max_steps=15,
            robot={"kinematics": "unicycle"},
            scenario={"n_humans": 6, "humans_per_m2": 0.0},
            observation={"relative": True, "cumulative_map": True},
        ),
        60,
    ),
    "vector_crowd": ("vector", crowd_preset(10), 70),
    "vector_layout": (
        "vector",
        EnvConfig().replace(scenario={"n_humans": 8, "humans_per_m2": 0.0}),
        70,
    ),
}


def _obs_arrays(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for k, v in obs.items():
        v = np.asarray(v)
        out[k] = np.packbits(v, axis=-1) if k.endswith("_map") else v.copy()
    return out


def rollout(kind: str, cfg: EnvConfig, steps: int, seed: int = 7) -> dict[str, np.ndarray]:
    """Per-step arrays of a fixed-seed rollout (random actions from ``default_rng(0)``)."""
    rng = np.random.default_rng(0)
    rec: dict[str, list[np.ndarray]] = {}

    def add(key: str, value) -> None:
        rec.setdefault(key, []).append(np.asarray(value).copy())

    def act(n: int | None, state):
        if cfg.action == "discrete":
            a = rng.integers(0, 126, n or 1)
            if cfg.scenario.kind == "crowd":  # mostly straight at the goal: some successes
                d = state.robot_goal - state.robot_pos
                h = np.round(np.arctan2(d[:, 1], d[:, 0]) / (2 * np.pi / 25)).astype(int) % 25
                a = np.where(rng.random(n or 1) < 0.7, 1 + 4 * 25 + h, a)
            return a if n else int(a[0])
        return rng.uniform(-1, 1, (n, 2) if n else 2).astype(np.float32)

    if kind == "single":
        env = HeroNavEnv(cfg)
        obs, info = env.reset(seed=seed)
        for t in range(steps + 1):
            if t:
                obs, r, term, trunc, info = env.step(act(None, env.state))
                add("reward", r)
                add("done", [term, trunc])
            for k, v in _obs_arrays(obs).items():
                add("obs/" + k, v)
            add("info", [float(info[k]) for k in INFO_KEYS])
            add("robot_pos", env.state.robot_pos)
            add("ped_pos", env.state.ped_pos)
            add("ped_goal", env.state.ped_goal)
            if t and (term or trunc):
                obs, info = env.reset()
                for k, v in _obs_arrays(obs).items():
                    add("reset_obs/" + k, v)
    else:
        venv = HeroNavVectorEnv(3, cfg)
        obs, info = venv.reset(seed=seed)
        for t in range(steps + 1):
            if t:
                obs, r, term, trunc, info = venv.step(act(3, venv.state))
                add("reward", r)
                add("done", np.stack([term, trunc]))
            for k, v in _obs_arrays(obs).items():
                add("obs/" + k, v)
            add("info", np.stack([np.asarray(info[k], dtype=np.float64) for k in INFO_KEYS]))
            add("robot_pos", venv.state.robot_pos)
            add("ped_pos", venv.state.ped_pos)
            add("ped_goal", venv.state.ped_goal)
    return {k: np.stack(v) for k, v in rec.items()}


def _record() -> None:
    arrays = {}
    for name, (kind, cfg, steps) in CASES.items():
        for k, v in rollout(kind, cfg, steps).items():
            arrays[f"{name}/{k}"] = v
    DATA.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(DATA, **arrays)


@pytest.mark.parametrize("name", sorted(CASES))
def test_rollout_equals_the_recorded_reference(name):
    kind, cfg, steps = CASES[name]
    got = rollout(kind, cfg, steps)
    with np.load(DATA) as ref:
        want = {k.split("/", 1)[1]: ref[k] for k in ref.files if k.startswith(name + "/")}
    assert sorted(got) == sorted(want)
    for k in want:
        assert got[k].dtype == want[k].dtype, k
        assert np.array_equal(got[k], want[k]), k


def _two_layouts() -> EnvConfig:
    """Two layouts of different grid sizes (a ProcTHOR house and an R2V flat), no crowd."""
    names = ("procthor/house_100", "r2v/09a30b61b563f93faf6a6466ffab")
    return EnvConfig().replace(scenario={"n_humans": 0, "layouts": names})


def test_compiled_local_maps_equal_the_layouts_local_map():
    from heronav.envs import HeroNavVectorEnv as Venv
    from heronav.envs.window_maps import local_maps
    from heronav.layouts import WALL, local_map

    venv = Venv(4, _two_layouts())
    venv.reset(seed=0)
    obs = venv.observer
    rng = np.random.default_rng(1)
    for window_m, cells in ((6.4, 64), (6.4, 32), (3.2, 64), (7.2, 72)):  # k = 2, 4, 1, 2
        out = np.empty((8, 16, cells, cells), dtype=np.uint8)
        for li in (0, 1):
            lay = venv.sim.layout(li)
            env_layout = np.array([li] * 7 + [-1])
            blocks, grid = obs.windows.grids(env_layout, window_m, cells)
            for _ in range(10):  # inside, across the border and far outside the grid
                pos = rng.uniform(-6.0, 13.0, (8, 2))
                local_maps(blocks, grid, pos, env_layout, np.uint16(1 << WALL), out)
                for e in range(7):
                    want = local_map(lay, pos[e], size_m=window_m, out_cells=cells)
                    assert np.array_equal(out[e], want), (lay.name, window_m, cells, pos[e])
                assert out[7, 0].all() and not out[7, 1:].any()


def test_window_maps_mixes_layouts_and_rejects_a_window_off_the_grid():
    from heronav.envs import HeroNavVectorEnv as Venv
    from heronav.layouts import local_map

    venv = Venv(6, _two_layouts())
    venv.reset(seed=3)
    assert len(set(venv.state.layout.tolist())) == 2
    st = venv.state
    got = venv.observer.window_maps(st, 6.4, 64)
    for e in range(6):
        lay = venv.sim.layout(st.layout[e])
        assert np.array_equal(got[e], local_map(lay, st.robot_pos[e], size_m=6.4, out_cells=64))
    with pytest.raises(ValueError, match="window_m: 6.43 m is not a multiple of 64 cells"):
        venv.observer.window_maps(st, 6.43, 64)


def test_window_maps_of_layouts_added_one_by_one_stay_correct():
    """Block grids appended to a shared, growing buffer: every layout's maps stay those of
    ``local_map`` after later layouts were added (the buffer grown or filled in place)."""
    from heronav.envs import HeroNavVectorEnv as Venv
    from heronav.layouts import layout_names, local_map

    names = tuple(layout_names("procthor")[:3]) + (
        "r2v/09a30b61b563f93faf6a6466ffab",
        "procthor/house_100",
    )
    venv = Venv(1, EnvConfig().replace(scenario={"n_humans": 0, "layouts": names}))
    venv.reset(seed=0)
    st = venv.state
    rng = np.random.default_rng(2)
    seen = []
    for li in range(len(names)):
        seen.append(li)
        for lj in seen:
            st.layout[0] = lj
            lay = venv.sim.layout(lj)
            st.robot_pos[0] = rng.uniform(0.0, 8.0, 2)
            got = venv.observer.window_maps(st, 6.4, 64)[0]
            assert np.array_equal(got, local_map(lay, st.robot_pos[0], size_m=6.4, out_cells=64))


if __name__ == "__main__" and "--record" in sys.argv:
    _record()
