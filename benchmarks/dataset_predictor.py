"""Which STGCN the crowd HERO model should read in the ETH/UCY replay: the simulator model at the
env's 0.25 s (what it was trained with), or the ETH/UCY model of the scene's fold at 0.4 s.

The replay steps at 0.25 s, the ETH/UCY models were trained at 0.4 s. The second variant
resamples each pedestrian's observed history (9 positions, 2 s) by linear interpolation onto
the model's 0.4 s grid (8 positions, 2.8 s; the times before the history repeat its earliest
position, as a short history is padded everywhere), predicts at 0.4 s, and interpolates the
predicted positions back onto the env's steps. Each scene's episodes use the model trained
with that scene held out (``heronav.predict`` weights ``eth``, ``hotel``, ...), which has not
seen the scene's test recordings; the comparison runs on validation episodes only.

Prints SR, CP, timeout and AR per scene and pooled for both variants, on the same episodes.

    python benchmarks/dataset_predictor.py [--episodes 100] [--split val]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

import heronav.policies.lookahead as lookahead
from heronav.bench.runners import MethodSpec
from heronav.evaluation import evaluate, summarize
from heronav.evaluation.seeds import episode_seeds
from heronav.policies.lookahead import shipped_checkpoint
from heronav.predict import Predictor
from heronav.predict.gaussian import to_positions
from heronav.sim import dataset_preset

SCENES = ("eth", "hotel", "univ", "zara1", "zara2")


def _interp(x: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``x [E, N, T, 2]`` linearly interpolated at fractional step indices ``f`` (clipped)."""
    top = x.shape[2] - 1
    lo = np.clip(np.floor(f).astype(np.int64), 0, top)
    hi = np.minimum(lo + 1, top)
    w = np.clip(f - lo, 0.0, 1.0)[None, None, :, None]
    return x[:, :, lo] * (1.0 - w) + x[:, :, hi] * w


def resampled_futures(model: Predictor, env_dt: float):
    """A ``predict_futures`` that runs ``model`` (another step) on resampled histories."""

    def futures(_predictor, histories, mask, steps):
        h = np.asarray(histories, np.float64)
        span = h.shape[2] - 1
        t_model = -(model.obs_len - 1 - np.arange(model.obs_len)) * model.dt_s
        h_m = _interp(h, np.clip((t_model + span * env_dt) / env_dt, 0.0, span))
        h_m = np.ascontiguousarray(h_m, np.float32)
        m = torch.from_numpy(np.asarray(mask, dtype=bool))
        e, n = m.shape
        now = h_m[:, :, -1:]
        if n == 0 or not bool(m.any()):
            return torch.from_numpy(np.repeat(now, steps, axis=2))
        with torch.inference_mode():
            params = model.model(torch.from_numpy(h_m), m)
            pos = to_positions(params[..., :2], torch.from_numpy(h_m[:, :, -1])).numpy()
        track = np.concatenate([now, pos], axis=2)  # t = 0, dt_m, 2 dt_m, ...
        f = np.arange(1, steps + 1) * env_dt / model.dt_s
        return torch.from_numpy(np.ascontiguousarray(_interp(track, f), np.float32))

    return futures


def run(episodes: int, split: str) -> dict[str, dict[str, list]]:
    plain = lookahead.predict_futures
    rows: dict[str, dict[str, list]] = {"simulator (0.25 s)": {}, "ETH/UCY fold (0.4 s)": {}}
    for scene in SCENES:
        cfg = dataset_preset(scene, split)
        seeds = episode_seeds("val" if split == "val" else "test", episodes)
        spec = MethodSpec("hero", checkpoint=str(shipped_checkpoint("crowd", "l")))
        for variant in rows:
            policy, run_cfg = spec.build(cfg)
            if variant.startswith("ETH"):
                lookahead.predict_futures = resampled_futures(Predictor.load(scene), cfg.dt_s)
            try:
                rows[variant][scene] = evaluate(policy, run_cfg, seeds)
            finally:
                lookahead.predict_futures = plain
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100, help="episodes per scene")
    ap.add_argument("--split", choices=["val", "test"], default="val")
    args = ap.parse_args()
    rows = run(args.episodes, args.split)
    print(f"{args.episodes} {args.split} episodes per scene, shipped crowd HERO model")
    print(f"{'predictor':22s} {'scene':7s} {'SR':>6s} {'CP':>6s} {'timeout':>8s} {'AR':>7s}")
    for variant, by_scene in rows.items():
        pooled = [r for rs in by_scene.values() for r in rs]
        for scene, rs in (*by_scene.items(), ("pooled", pooled)):
            s = summarize(rs)
            print(f"{variant:22s} {scene:7s} {s['sr']:6.3f} {s['cp']:6.3f} {s['timeout']:8.3f} "
                  f"{s['ar']:7.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
