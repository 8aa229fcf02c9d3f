"""Evaluation runner: a policy over fixed seeds on the batched env, per-episode rows out
(STYLE.md 11: benchmarks as data). Episodes are assigned to sub-envs statically in seed order;
episode ``k`` uses seed ``seeds[k]`` and, in ``crowd+env``, layout ``k mod L`` of the pool
(evenly over the test layouts, as the paper samples "evenly in the testing environments";
:func:`episode_layout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from heronav.envs import HeroNavVectorEnv
from heronav.envs.info import INFO_KEYS
from heronav.evaluation.metrics import EpisodeAccumulator
from heronav.sim import EnvConfig, Simulator, WorldState


def episode_layout(episode: int, n_layouts: int) -> int | None:
    """The pool layout of evaluation episode ``episode`` (None in open space): ``episode mod L``,
    whichever run the episode is in (:func:`evaluate`, ``heronav render --seed``)."""
    return episode % n_layouts if n_layouts else None


class ClassicalPolicy(Protocol):
    """A policy on the privileged world state, returning continuous env actions."""

    name: str

    def actions(self, sim: Simulator, state: WorldState) -> np.ndarray: ...


def evaluate(
    policy: ClassicalPolicy,
    cfg: EnvConfig,
    seeds: Sequence[int],
    *,
    n_env: int = 16,
    progress: bool = False,
    first_episode: int = 0,
) -> list[dict[str, Any]]:
    """Run one episode per seed; returns the rows in seed order.

    Episode ``first_episode + k`` takes ``seeds[k]`` and, in layouts, layout
    ``(first_episode + k) mod L`` of the pool, so an episode is the same whichever run it is in
    (``heronav eval --seed K --episodes 1`` repeats row K of a run from 0).

    Args:
        policy: e.g. :class:`heronav.policies.OrcaStar`.
        cfg: the env config (its action type is set to continuous).
        seeds: episode seeds (``heronav.evaluation.seeds``).
        n_env: sub-envs stepped together.
        progress: show a tqdm bar.
        first_episode: index of the episode of ``seeds[0]``
            (``heronav.evaluation.seeds.episode_seeds(split, n, first_episode)``).
    """
    cfg = cfg.replace(action="continuous")
    n_env = max(1, min(int(n_env), len(seeds)))
    venv = HeroNavVectorEnv(n_env, cfg)
    bind = getattr(policy, "bind_env", None)
    if bind is not None:  # e.g. HeroPolicy(true_futures=True) reads the env's generators
        bind(venv)
    n_layouts = len(venv.sim.layout_names)
    rows: list[dict[str, Any] | None] = [None] * len(seeds)
    episode_of = np.full(n_env, -1)
    acc: list[EpisodeAccumulator | None] = [None] * n_env
    next_ep = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seeds), desc=f"eval {policy.name}", unit="ep")

    def start(e: int) -> None:
        nonlocal next_ep
        k = next_ep
        next_ep += 1
        mask = np.zeros(n_env, dtype=bool)
        mask[e] = True
        sd: list[int | None] = [None] * n_env
        sd[e] = int(seeds[k])
        opts: dict[str, Any] = {"reset_mask": mask}
        layout = episode_layout(first_episode + k, n_layouts)
        if layout is not None:
            opts["layout"] = layout
        venv.reset(seed=sd, options=opts)
        episode_of[e] = k
        acc[e] = EpisodeAccumulator(cfg.reward.gamma, cfg.dt_s, cfg.robot.v_pref)

    venv.reset(seed=[None] * n_env, options={"reset_mask": np.zeros(n_env, dtype=bool)})
    for e in range(n_env):
        start(e)
    while any(episode_of >= 0):
        act = policy.actions(venv.sim, venv.state)
        _, _, term, trunc, info = venv.step(act.astype(np.float32))
        for e in range(n_env):
            if episode_of[e] < 0:
                continue
            a = acc[e]
            assert a is not None
            a.add({k: info[k][e] for k in INFO_KEYS})
            if term[e] or trunc[e]:
                k = int(episode_of[e])
                li = int(venv.state.layout[e])
                rows[k] = a.row(
                    episode=first_episode + k,
                    seed=int(seeds[k]),
                    layout=venv.sim.layout_names[li] if li >= 0 else "open",
                    n_humans=int(venv.state.ped_active[e].sum()),
                )
                if bar is not None:
                    bar.update(1)
                if next_ep < len(seeds):
                    start(e)
                else:
                    episode_of[e] = -1
    if bar is not None:
        bar.close()
    return [r for r in rows if r is not None]
