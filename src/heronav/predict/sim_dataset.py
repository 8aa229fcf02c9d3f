"""Simulated-crowd trajectory dataset from HERO-Sim's own pedestrian model (paper sections 4, 5.1).

The navigation policy feeds the predictor pedestrian histories from HERO-Sim, so the predictor is
also trained and scored on HERO-Sim pedestrians. Episodes are rolled out with
:class:`heronav.sim.Simulator` (the robot stands still: it is invisible to pedestrians, section
4.3), in both settings of the paper:

- ``crowd``: CrowdNav's open-space generators (:func:`heronav.sim.crowd_preset`, circle crossing
  and square crossing, classic ORCA), except that pedestrians take a new goal on arrival instead
  of stopping, so that they keep walking;
- ``layouts``: furnished layouts of the published layout splits (train layouts for ``train``,
  validation layouts for ``val``, test layouts for ``test``), pedestrians routing by geodesic
  waypoints, lingering at semantic attractors, Nash-split ORCA (Eq. 3-4).

Each at several crowd densities (5, 10, 20 pedestrians by default). Positions are recorded at
the simulator's step (0.25 s) or, for another ``dt_s``, linearly resampled from it. Windows are
cut with the ETH/UCY rules (:func:`heronav.predict.eth_ucy.windows_from_annotations`): a
pedestrian is kept only if present throughout the window, a window needs at least 2 pedestrians;
windows start every ``stride`` steps.

Every draw comes from one :class:`numpy.random.Generator`, made from a fixed per-split seed
(:data:`SPLIT_SEEDS`, disjoint) and per-scene key, and passed down (one child generator per
episode, spawned from it), so a split is identical on every run. Generated splits are cached as
``.npz`` under :func:`cache_dir` by the registry loader (:func:`load_split`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from heronav.common.config import ConfigBase, ConfigError, bounded
from heronav.common.files import atomic_file
from heronav.predict.eth_ucy import windows_from_annotations
from heronav.predict.windows import TrajectoryWindows

SCENES: tuple[str, ...] = ("crowd", "layouts")
"""The two settings of HERO-Sim (section 4.1): open-space crowds and furnished layouts."""
SPLITS: tuple[str, ...] = ("train", "val", "test")
SPLIT_SEEDS: dict[str, int] = {"train": 50_001, "val": 50_002, "test": 50_003}
"""Fixed, distinct seeds of the three splits."""
SCENE_KEYS: dict[str, int] = {"crowd": 1, "layouts": 2}
"""Second seed word per scene, so each scene's data does not depend on the other's."""
CrowdRule = Literal["circle_crossing", "square_crossing"]
"""The type of :attr:`SimDataConfig.crowd_rules` items."""
CROWD_RULES: tuple[str, ...] = get_args(CrowdRule)
DT_S: float = 0.25
"""HERO-Sim's step, the default window step (what the policy feeds at every decision)."""
GENERATOR_VERSION: int = 1
"""Bumped when generation changes; part of the cache key."""


@dataclass(frozen=True)
class SimDataConfig(ConfigBase):
    """Size and protocol of the simulated-crowd dataset (defaults: the shipped ``sim`` model's)."""

    densities: tuple[int, ...] = (5, 10, 20)
    """Crowd sizes (each >= 1, at least one); every setting is generated at each."""
    crowd_rules: tuple[CrowdRule, ...] = CROWD_RULES
    """``crowd`` setting: CrowdNav generators used (at least one; each at every density)."""
    episodes: tuple[int, int, int] = (40, 10, 10)
    """Episodes (each >= 0) per (setting or rule, density) group for train, val, test."""
    episode_steps: int = bounded(80, 1)
    """Simulator steps per episode (0.25 s each: 20 s)."""
    stride: int = bounded(2, 1)
    """Steps between consecutive window starts of an episode (the ETH/UCY protocol uses 1)."""
    dt_s: float = DT_S
    """Window step (s, > 0); other than the simulator's 0.25 s, tracks are linearly resampled."""
    batch_envs: int = bounded(16, 1)
    """Episodes simulated together in one batched :class:`heronav.sim.Simulator`."""
    min_peds: int = bounded(2, 1)
    """A window is kept with at least this many pedestrians present throughout (ETH/UCY: 2)."""

    def _validate(self) -> None:
        if not self.densities or any(n < 1 for n in self.densities):
            raise ConfigError(f"SimDataConfig.densities: {self.densities}, expected ints >= 1")
        if not self.crowd_rules:
            raise ConfigError(f"SimDataConfig.crowd_rules: empty, expected some of {CROWD_RULES}")
        if len(self.episodes) != 3 or any(e < 0 for e in self.episodes):
            raise ConfigError(
                f"SimDataConfig.episodes: {self.episodes}, expected 3 counts >= 0 "
                "(train, val, test)"
            )
        if not self.dt_s > 0:
            raise ConfigError(f"SimDataConfig.dt_s: {self.dt_s}, expected > 0")

    def key(self, scene: str, split: str, obs_len: int, pred_len: int) -> str:
        """Cache key of one generated split."""
        what = [GENERATOR_VERSION, self.to_dict(), scene, split, SPLIT_SEEDS[split]]
        blob = json.dumps([*what, obs_len, pred_len], sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_scene_split(scene: str, split: str) -> None:
    """``ValueError`` naming the allowed values for an unknown scene or split."""
    if scene not in SCENES:
        raise ValueError(f"unknown sim scene {scene!r}: expected one of {SCENES + ('all',)}")
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}: expected one of {SPLITS}")


def split_rng(scene: str, split: str) -> np.random.Generator:
    """The generator of one (scene, split): seeded by :data:`SPLIT_SEEDS` and :data:`SCENE_KEYS`."""
    check_scene_split(scene, split)
    return np.random.default_rng([SPLIT_SEEDS[split], SCENE_KEYS[scene]])


def _env_config(scene: str, rule: str, n: int, split: str) -> Any:
    from heronav.sim import EnvConfig, ObservationConfig, ScenarioConfig, crowd_preset

    if scene == "crowd":
        cfg = crowd_preset(n, rule)
        return cfg.replace(crowd={"new_goal_on_arrival": True})
    return EnvConfig(
        scenario=ScenarioConfig(kind="crowd+env", split=split, n_humans=n, max_humans=max(n, 1)),
        observation=ObservationConfig(local_map=False),
    )


def _rollout(
    sim: Any, state: Any, rngs: list[np.random.Generator], steps: int, n: int
) -> np.ndarray:
    """Step the reset worlds ``state`` of ``sim``; ``[E, steps + 1, n, 2]`` positions."""
    still = np.zeros((sim.n_env, 2))  # the robot is invisible to pedestrians: its action is moot
    track = np.empty((sim.n_env, steps + 1, n, 2))
    track[:, 0] = state.ped_pos[:, :n]
    for t in range(steps):
        state, _ = sim.step(state, still, rngs, inplace=True)
        track[:, t + 1] = state.ped_pos[:, :n]
    return track


def resample(track: np.ndarray, src_dt_s: float, dst_dt_s: float) -> np.ndarray:
    """Linearly resample positions ``[T, ..., 2]`` from a step of ``src_dt_s`` to ``dst_dt_s``."""
    if src_dt_s <= 0 or dst_dt_s <= 0:
        raise ValueError(f"resample: steps {src_dt_s}, {dst_dt_s} must be > 0")
    if abs(src_dt_s - dst_dt_s) < 1e-12:
        return track
    t_src = np.arange(track.shape[0]) * src_dt_s
    t_dst = np.arange(int(np.floor(t_src[-1] / dst_dt_s + 1e-9)) + 1) * dst_dt_s
    flat = track.reshape(track.shape[0], -1)
    out = np.stack([np.interp(t_dst, t_src, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t_dst),) + track.shape[1:])


def _episode_windows(
    track: np.ndarray, cfg: SimDataConfig, obs_len: int, pred_len: int, sim_dt_s: float, name: str
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Windows of one episode's ``[T, n, 2]`` track with the ETH/UCY rules."""
    tr = resample(track, sim_dt_s, cfg.dt_s)
    t, n = tr.shape[:2]
    frames = np.repeat(np.arange(t), n)
    peds = np.tile(np.arange(n), t)
    ann = np.column_stack((frames, peds, tr.reshape(-1, 2)))
    return windows_from_annotations(
        ann, obs_len=obs_len, pred_len=pred_len, min_peds=cfg.min_peds, name=name, stride=cfg.stride
    )


def generate(
    scene: str,
    split: str,
    rng: np.random.Generator,
    config: SimDataConfig | None = None,
    *,
    obs_len: int = 8,
    pred_len: int = 12,
) -> TrajectoryWindows:
    """Simulate one (scene, split) of the dataset and cut it into windows.

    Args:
        scene: ``"crowd"`` or ``"layouts"`` (see the module docstring).
        split: ``"train"``, ``"val"`` or ``"test"``; selects the episode count and, for
            ``layouts``, the layout split.
        rng: the only source of randomness (one child generator is spawned per episode).
        config: sizes; :class:`SimDataConfig` defaults when None.
        obs_len: observed steps per window.
        pred_len: predicted steps per window.

    Returns:
        The windows, groups in the order (rule or layouts, density), episodes in order.
    """
    from heronav.sim import Simulator, layout_pool

    check_scene_split(scene, split)
    cfg = config or SimDataConfig()
    if obs_len < 1 or pred_len < 1:
        raise ValueError(f"obs_len {obs_len}, pred_len {pred_len}: expected >= 1")
    n_ep = cfg.episodes[SPLITS.index(split)]
    if n_ep == 0:
        raise ValueError(f"SimDataConfig.episodes: no {split} episodes for sim/{scene}")
    windows: list[tuple[np.ndarray, np.ndarray]] = []
    rules = cfg.crowd_rules if scene == "crowd" else ("layouts",)
    loaded: dict[str, Any] = {}
    full: set[tuple[str, int]] = set()
    for rule in rules:
        for n in cfg.densities:
            env_cfg = _env_config(scene, rule, n, split)
            names = layout_pool(env_cfg)
            order = list(rng.permutation(len(names))) if names else []
            cursor = 0
            for b0 in range(0, n_ep, cfg.batch_envs):
                e_n = min(cfg.batch_envs, n_ep - b0)
                rngs = rng.spawn(e_n)
                if scene == "crowd":
                    sim = Simulator(env_cfg, n_env=e_n)
                    state = sim.new_state()
                    for e, r in enumerate(rngs):
                        sim.reset_env(state, e, r, n_humans=n)
                else:
                    sim, state, cursor = _layout_batch(
                        env_cfg, names, order, cursor, rngs, n, loaded, full
                    )
                track = _rollout(sim, state, rngs, cfg.episode_steps, n)
                for e in range(e_n):
                    windows += _episode_windows(
                        track[e], cfg, obs_len, pred_len, env_cfg.dt_s, f"sim/{scene}/{split}"
                    )
    if not windows:
        raise ValueError(f"sim/{scene}/{split}: no windows (episode_steps {cfg.episode_steps})")
    return TrajectoryWindows.from_windows(windows, name=f"sim/{scene}/{split}")


def _layout_batch(
    env_cfg: Any,
    names: tuple[str, ...],
    order: list[int],
    cursor: int,
    rngs: list[np.random.Generator],
    n: int,
    loaded: dict[str, Any],
    full: set[tuple[str, int]],
) -> tuple[Any, Any, int]:
    """Reset one batch of layout episodes; layouts cycle through the split's shuffled ``order``.

    A layout that cannot hold ``n`` pedestrians with the spawn separation (a small house at
    density 20) is passed over for the next one in the order, with the same episode generator,
    and remembered in ``full``. Returns ``(simulator, state, next cursor)``.
    """
    from heronav.layouts import load_layout
    from heronav.sim import Simulator

    picked, singles = [], []
    k = cursor
    for rng in rngs:
        for _ in range(len(names)):
            name = names[order[k % len(names)]]
            k += 1
            if (name, n) in full:
                continue
            if name not in loaded:
                loaded[name] = load_layout(name)
            one = Simulator(env_cfg, n_env=1, layouts=[loaded[name]])
            st = one.new_state()
            try:
                one.reset_env(st, 0, rng, layout=0, n_humans=n)
            except ValueError:
                full.add((name, n))
                continue
            picked.append(loaded[name])
            singles.append(st)
            break
        else:
            raise ValueError(f"no layout of the split holds {n} pedestrians")
    sim = Simulator(env_cfg, n_env=len(rngs), layouts=picked)
    state = sim.new_state()
    for e, st in enumerate(singles):
        state.put(e, st)
        state.layout[e] = e
    return sim, state, k


def cache_dir() -> Path:
    """Cache folder: ``$HERONAV_CACHE/predict_sim``, else ``$XDG_CACHE_HOME/heronav/predict_sim``
    (``~/.cache`` when unset)."""
    root = os.environ.get("HERONAV_CACHE")
    if root:
        return Path(root) / "predict_sim"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "heronav" / "predict_sim"


def load_split(
    scene: str,
    split: str,
    *,
    obs_len: int = 8,
    pred_len: int = 12,
    config: SimDataConfig | None = None,
    cache: bool = True,
) -> TrajectoryWindows:
    """Windows of a sim split (the ``--dataset sim`` loader); ``scene="all"`` joins both scenes.

    Args:
        scene: ``"crowd"``, ``"layouts"`` or ``"all"``.
        split: ``"train"``, ``"val"`` or ``"test"``.
        obs_len: observed steps.
        pred_len: predicted steps.
        config: dataset sizes (default :class:`SimDataConfig`).
        cache: read and write the generated arrays under :func:`cache_dir` (atomic writes).
    """
    cfg = config or SimDataConfig()
    if scene == "all":
        parts = [
            load_split(s, split, obs_len=obs_len, pred_len=pred_len, config=cfg, cache=cache)
            for s in SCENES
        ]
        return TrajectoryWindows.concat(parts, name=f"sim/all/{split}")
    check_scene_split(scene, split)
    path = cache_dir() / f"{scene}_{split}_{cfg.key(scene, split, obs_len, pred_len)}.npz"
    name = f"sim/{scene}/{split}"
    if cache and path.exists():
        with np.load(path) as z:
            return TrajectoryWindows(z["obs"], z["future"], z["offsets"], name)
    data = generate(scene, split, split_rng(scene, split), cfg, obs_len=obs_len, pred_len=pred_len)
    if cache:
        with atomic_file(path) as f:
            np.savez(f, obs=data.obs, future=data.future, offsets=data.offsets)
    return data
