"""Frames, recorder and the trajectory figure write what they should."""

from __future__ import annotations

import numpy as np

from heronav.envs import HeroNavEnv
from heronav.envs.render import record, run_episode, trajectory_figure


def test_rgb_frames_recorder_and_figure(tmp_path):
    env = HeroNavEnv("crowd", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    # The robot (red) is drawn.
    assert ((frame[..., 0] > 200) & (frame[..., 1] < 60)).sum() > 50
    states, infos = run_episode(env, lambda env, obs: 1 + 4 * 25 + 6, seed=1)
    gif = record(env.sim, states, infos, tmp_path / "ep.gif")
    png = trajectory_figure(env.sim, states, tmp_path / "ep.png")
    assert gif.stat().st_size > 1000 and png.stat().st_size > 1000


def test_mp4_recording_reads_back_one_frame_per_state(tmp_path):
    import imageio.v3 as iio

    env = HeroNavEnv("crowd", render_mode="rgb_array")
    states, infos = run_episode(env, lambda env, obs: 1 + 4 * 25 + 6, seed=1)
    mp4 = record(env.sim, states, infos, tmp_path / "ep.mp4")
    frames = iio.imread(mp4)
    assert frames.ndim == 4 and frames.shape[-1] == 3
    assert frames.shape[0] >= len(states)
