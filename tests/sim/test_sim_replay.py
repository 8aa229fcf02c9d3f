"""The ``dataset`` scenario: ETH/UCY recordings replayed as the crowd (heronav.sim.replay)."""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from heronav.envs import HeroNavEnv
from heronav.predict import eth_ucy
from heronav.sim import Simulator, dataset_preset, load_tracks, resample
from heronav.sim.replay import SCENES, time_units

STEPS = 50


def _annotations(name: str) -> np.ndarray:
    return eth_ucy.read_annotations(eth_ucy.data_dir() / f"{name}.gz")


def _episode(scene: str, seed: int, **kw):
    """A replayed episode of ``scene`` and its states over ``STEPS`` steps under random
    actions drawn from ``action_seed`` (``kw``)."""
    cfg = dataset_preset(scene)
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    sim.reset_env(st, 0, np.random.default_rng(seed))
    ep = sim.replay.episodes[0]
    rng = np.random.default_rng(kw.get("action_seed", 0))
    states = [st.copy()]
    for _ in range(STEPS):
        sim.step(st, rng.uniform(-1, 1, (1, 2)), inplace=True)
        states.append(st.copy())
    return sim, ep, states


def test_time_units_and_scene_names():
    assert time_units(0.25, 0.4) == (8, 5)
    assert time_units(0.1, 0.4) == (4, 1)
    assert SCENES == eth_ucy.SCENES


def test_resampled_tracks_equal_the_annotations_at_shared_times():
    ann = _annotations("biwi_hotel.txt")
    tr = resample(ann, 0.25)
    a, b = tr.units
    j = np.rint((ann[:, 0] - tr.frame0) / tr.frame_step).astype(np.int64)
    on_grid = (j * a) % b == 0
    col = np.searchsorted(tr.ped_ids, ann[:, 1])
    n = j * a // b
    got = tr.pos[n[on_grid], col[on_grid]]
    assert on_grid.sum() > 1000
    assert np.array_equal(got, ann[on_grid, 2:4])


@pytest.mark.parametrize("scene", ["hotel", "univ"])
def test_replayed_positions_and_presence_follow_the_recording(scene):
    sim, ep, states = _episode(scene, 3)
    assert ep.name in eth_ucy.split_files(scene, "test")  # the held-out recordings
    ann = _annotations(ep.name)
    tr = load_tracks(scene, "test", 0.25)[ep.recording]
    a, b = tr.units
    j = np.rint((ann[:, 0] - tr.frame0) / tr.frame_step).astype(np.int64)
    checked = 0
    for slot, p in enumerate(ep.columns):
        rows = ann[:, 1] == tr.ped_ids[p]
        jj, xy = j[rows], ann[rows, 2:4]
        for k, st in enumerate(states):
            units = (ep.start_step + k) * b
            present = jj.min() * a <= units <= jj.max() * a  # first to last annotated frame
            assert st.ped_active[0, slot] == present
            hit = np.nonzero(jj * a == units)[0]
            if hit.size:  # an annotated time: the annotation itself
                assert np.array_equal(st.ped_pos[0, slot], xy[hit[0]])
                checked += 1
            elif present:  # between two annotated frames: the linear interpolation
                want = [np.interp(units, jj * a, xy[:, c]) for c in (0, 1)]
                assert np.allclose(st.ped_pos[0, slot], want, rtol=0, atol=1e-12)
    assert checked > 5
    assert not states[-1].ped_active[0, len(ep.columns) :].any()


def test_velocities_are_finite_differences_and_histories_agree():
    sim, ep, states = _episode("zara2", 5)
    dt = sim.cfg.dt_s
    for prev, st in zip(states, states[1:], strict=False):
        act = st.ped_active[0]
        stay = act & prev.ped_active[0]
        want = (st.ped_pos[0, stay] - prev.ped_pos[0, stay]) / dt
        assert np.allclose(st.ped_vel[0, stay], want, rtol=0, atol=1e-12)
        new = act & ~prev.ped_active[0]
        assert np.all(st.ped_vel[0, new] == 0)
        assert np.all(st.ped_hist[0, new] == st.ped_pos[0, new][:, None])  # entry repeated
        assert np.array_equal(st.ped_hist[0, act, -1], st.ped_pos[0, act])
        assert np.array_equal(st.ped_hist[0, stay, -2], prev.ped_pos[0, stay])


def test_the_robot_never_moves_the_pedestrians():
    _, ep1, a = _episode("eth", 11, action_seed=1)
    _, ep2, b = _episode("eth", 11, action_seed=2)
    assert not np.array_equal(a[-1].robot_pos, b[-1].robot_pos)
    for x, y in zip(a, b, strict=True):
        for k in ("ped_pos", "ped_vel", "ped_active", "ped_hist"):
            assert np.array_equal(getattr(x, k), getattr(y, k)), k


def test_episode_rules():
    cfg = dataset_preset("all")
    sim = Simulator(cfg, 1)
    assert sim.layout_names == SCENES
    st = sim.new_state()
    sc = cfg.scenario
    lim = cfg.robot.radius_m + cfg.crowd.radius_m + sc.replay_gap_m
    for k in range(10):
        sim.reset_env(st, 0, np.random.default_rng(100 + k), layout=k % 5)
        ep = sim.replay.episodes[0]
        assert ep.scene == SCENES[k % 5] and st.layout[0] == -1
        d = np.linalg.norm(ep.goal - ep.start)
        assert sc.min_geodesic_m <= d <= sc.max_geodesic_m
        peds = st.ped_pos[0, st.ped_active[0]]
        assert np.all(np.linalg.norm(peds - ep.start, axis=1) >= lim)
        tr = sim.replay.tracks(ep.scene)[ep.recording]
        win = tr.pos[ep.start_step : ep.start_step + cfg.max_steps + 1]
        lo, hi = np.nanmin(win, axis=(0, 1)), np.nanmax(win, axis=(0, 1))
        assert np.all(ep.start >= lo + sc.replay_margin_m) and np.all(ep.goal <= hi)


def test_the_cap_keeps_the_pedestrians_nearest_to_the_start_goal_segment():
    cfg = dataset_preset("univ")
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    sim.reset_env(st, 0, np.random.default_rng(2), n_humans=5)
    ep = sim.replay.episodes[0]
    assert len(ep.columns) == 5 and ep.dropped > 0
    full = sim.replay.draw(np.random.default_rng(2), None, cfg.scenario.max_humans)
    assert np.array_equal(full.columns[:5], ep.columns)


def test_same_seed_same_episode_and_check_env():
    def roll(seed):
        env = HeroNavEnv("dataset")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in range(20):
            out.append(env.step(a * 5)[0])
        return out

    x, y, z = roll(7), roll(7), roll(8)
    assert all(np.array_equal(p[k], q[k]) for p, q in zip(x, y, strict=True) for k in p)
    assert not all(np.array_equal(p["humans"], q["humans"]) for p, q in zip(x, z, strict=True))
    env = gym.make("HeroNav-Dataset-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_heronav_eval_dataset_orca(capsys):
    from heronav.cli import main

    args = ["eval", "--scenario", "dataset", "--policy", "orca", "--episodes", "3", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["episodes"] == 3 and 0.0 <= out["sr"] <= 1.0
    assert main(["eval", "--scene", "eth", "--episodes", "1"]) != 0
    assert "--scene: only with --scenario dataset" in capsys.readouterr().err


def test_vector_env_equals_single_envs():
    from heronav.envs import HeroNavVectorEnv

    seeds = [21, 22]
    venv = HeroNavVectorEnv(2, "dataset")
    envs = [HeroNavEnv("dataset") for _ in seeds]
    vobs, _ = venv.reset(seed=seeds)
    sobs = [e.reset(seed=s)[0] for e, s in zip(envs, seeds, strict=True)]
    assert all(np.array_equal(vobs[k][i], o[k]) for i, o in enumerate(sobs) for k in o)
    rng = np.random.default_rng(3)
    for _ in range(12):
        acts = rng.integers(0, 126, 2)
        vobs, vr, vt, vtr, _ = venv.step(acts)
        for i, env in enumerate(envs):
            o, r, t, tr, _ = env.step(int(acts[i]))
            assert all(np.array_equal(vobs[k][i], o[k]) for k in o)
            assert (vr[i], vt[i], vtr[i]) == (r, t, tr)
            if t or tr:
                return
