import json

import numpy as np
import pytest
import torch

from heronav.layouts import splits
from heronav.predict import sim_dataset
from heronav.predict.datasets import get_source, resolve_scenes, training_runs
from heronav.predict.evaluate import evaluate
from heronav.predict.predictor import DEFAULT_WEIGHTS, Predictor, weights_path
from heronav.predict.sim_dataset import SimDataConfig, generate, split_rng
from heronav.predict.train import load_weights
from heronav.predict.windows import TrajectoryWindows, resample_windows

SMALL = SimDataConfig(densities=(3, 6), episodes=(2, 2, 2), episode_steps=30, batch_envs=2)


@pytest.fixture(scope="module")
def small() -> dict[tuple[str, str], TrajectoryWindows]:
    return {
        (scene, split): generate(scene, split, split_rng(scene, split), SMALL)
        for scene in sim_dataset.SCENES
        for split in ("train", "test")
    }


def test_same_seed_gives_identical_arrays(small):
    for scene in sim_dataset.SCENES:
        again = generate(scene, "test", split_rng(scene, "test"), SMALL)
        ref = small[scene, "test"]
        assert np.array_equal(again.obs, ref.obs) and np.array_equal(again.future, ref.future)
        assert np.array_equal(again.offsets, ref.offsets)
    other = generate("crowd", "test", np.random.default_rng(123), SMALL)
    assert not np.array_equal(other.obs, small["crowd", "test"].obs)


def test_window_shapes_and_inclusion_rules(small):
    # 2 episodes x 30 steps -> 31 positions, windows of 20 every 2 steps: starts 0, 2, ..., 10
    per_episode = (31 - 20) // SMALL.stride + 1
    for (scene, _), d in small.items():
        groups = len(SMALL.crowd_rules) if scene == "crowd" else 1
        assert len(d) == groups * len(SMALL.densities) * 2 * per_episode
        assert d.obs.shape[1:] == (8, 2) and d.future.shape[1:] == (12, 2)
        assert d.obs.dtype == np.float32 and np.isfinite(d.obs).all()
        # every HERO-Sim pedestrian is present throughout, so a window holds the whole crowd
        assert set(np.unique(d.sizes)) == set(SMALL.densities)
        # consecutive windows of an episode overlap by obs_len + pred_len - stride steps
        o0, f0 = d.window(0)
        o1, _ = d.window(1)
        full0 = np.concatenate((o0, f0), axis=1)
        assert np.array_equal(o1[:, : 8 - SMALL.stride], o0[:, SMALL.stride :])
        assert np.array_equal(o1[:, 8 - SMALL.stride :], full0[:, 8 : 8 + SMALL.stride])
        step = np.linalg.norm(np.diff(np.concatenate((d.obs, d.future), 1), axis=1), axis=-1)
        assert step.max() <= 1.0 * 0.25 + 1e-4  # v_pref 1 m/s, 0.25 s steps
    # a single pedestrian is not a window (min 2 pedestrians, the ETH/UCY rule)
    with pytest.raises(ValueError, match="no windows"):
        generate("crowd", "val", split_rng("crowd", "val"), SimDataConfig(
            densities=(1,), episodes=(1, 1, 1), episode_steps=30))  # fmt: skip


def test_crowd_pedestrians_keep_walking(small):
    d = small["crowd", "train"]
    speed = np.linalg.norm(np.diff(d.future, axis=1), axis=-1).mean(1) / 0.25
    assert np.median(speed) > 0.5  # new goals on arrival: nobody parks at a CrowdNav goal


def test_splits_are_disjoint(small):
    assert len(set(sim_dataset.SPLIT_SEEDS.values())) == 3
    s = splits()
    assert not set(s["train"]) & set(s["test"]) and not set(s["val"]) & set(s["test"])
    for scene in sim_dataset.SCENES:
        tr = {row.tobytes() for row in small[scene, "train"].obs[:, 0]}
        te = {row.tobytes() for row in small[scene, "test"].obs[:, 0]}
        assert not tr & te


def test_bad_values_raise():
    with pytest.raises(ValueError, match="unknown sim scene 'park'"):
        sim_dataset.split_rng("park", "train")
    with pytest.raises(ValueError, match="unknown split 'dev'"):
        sim_dataset.load_split("crowd", "dev", cache=False)
    with pytest.raises(ValueError, match="densities"):
        SimDataConfig(densities=(0,))
    with pytest.raises(ValueError, match="stride"):
        SimDataConfig(stride=0)


def test_resample_matches_a_native_coarser_step():
    cfg = SimDataConfig(densities=(4,), episodes=(1, 1, 1), episode_steps=40, stride=8)
    fine = sim_dataset.resample(np.arange(9.0)[:, None, None] * np.ones((9, 2, 2)), 0.25, 0.5)
    assert np.allclose(fine[:, 0, 0], [0, 2, 4, 6, 8])
    coarse = generate("crowd", "test", split_rng("crowd", "test"), cfg.__class__(
        densities=(4,), episodes=(1, 1, 1), episode_steps=40, stride=8, dt_s=0.5))  # fmt: skip
    native = generate("crowd", "test", split_rng("crowd", "test"), cfg)
    # window 0 of the 0.5 s data holds every other position of the 0.25 s episode
    full = np.concatenate(native.window(0), axis=1)
    assert np.allclose(coarse.obs[:4, :5], full[:, ::2][:, :5], atol=1e-5)
    re = resample_windows(native, 0.25, 0.5, 4, 5)
    assert np.allclose(re.obs[:4], full[:, ::2][:, :4], atol=1e-5)


def test_registered_as_sim():
    src = get_source("sim")
    assert src.dt_s == 0.25 and src.one_model and src.scenes == ("crowd", "layouts")
    assert resolve_scenes(src, "all") == ("crowd", "layouts")
    assert training_runs(src, "all") == ("all",) and training_runs(src, "crowd") == ("crowd",)
    assert training_runs(get_source("eth_ucy"), "all") == ("eth", "hotel", "univ", "zara1", "zara2")


def test_sim_model_loads_weights_only_and_is_the_default():
    path = weights_path("sim")
    assert path.name == "sim.pt" and path.stat().st_size < 400_000
    blob = torch.load(path, weights_only=True)
    assert blob["meta"]["dataset"] == "sim" and blob["meta"]["dt_s"] == 0.25
    assert DEFAULT_WEIGHTS == "sim"
    p = Predictor.load()
    assert p.dt_s == 0.25 and (p.obs_len, p.pred_len) == (8, 12)
    assert Predictor.load("eth").dt_s == 0.4


# Full-length episodes: windows from the first seconds only (pedestrians walking straight from
# the CrowdNav circle) favour constant velocity, unlike the test split (docs/predict.md).
EVAL = SimDataConfig(densities=(5, 10), episodes=(1, 1, 3), episode_steps=80, stride=4)


def test_sim_model_beats_constant_velocity_on_fresh_sim_data():
    model = load_weights(weights_path("sim"))
    for scene in sim_dataset.SCENES:
        data = generate(scene, "test", np.random.default_rng(7), EVAL)
        s = evaluate(model, data, num_samples=20, seed=0)
        assert s.ade < 0.8 * s.ade_cv and s.fde < 0.7 * s.fde_cv, (scene, s)
        assert s.fde_ml < s.fde_cv, (scene, s)


def test_cli_eval_sim_and_cross_step(monkeypatch, tmp_path, capsys):
    from heronav import cli

    monkeypatch.setenv("HERONAV_CACHE", str(tmp_path))
    argv = ["predict", "eval", "--dataset", "sim", "--test-scene", "crowd", "--json"]
    assert cli.main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    crowd = res["scenes"]["crowd"]
    assert crowd["windows"] == 1860 and crowd["pedestrians"] == 21700
    assert crowd["ade"] < crowd["ade_ml"] < crowd["ade_cv"]
    assert list(tmp_path.glob("predict_sim/crowd_test_*.npz"))  # cached
    # the 0.25 s model on ETH/UCY's 0.4 s hotel windows, resampled to its step
    argv = ["predict", "eval", "--test-scene", "hotel", "--weights", str(weights_path("sim"))]
    assert cli.main([*argv, "--samples", "5"]) == 0
    out = capsys.readouterr().out
    assert "resampled from 0.4 s to the model's 0.25 s" in out and "hotel" in out
