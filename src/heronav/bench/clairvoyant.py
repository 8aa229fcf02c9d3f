"""The clairvoyant reference of the benchmark: plans of :mod:`heronav.policies.clairvoyant`
(a robot that knows the crowd's future) replayed in the env on the evaluation episodes of
``heronav eval`` (``python benchmarks/clairvoyant.py``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from heronav.envs import HeroNavVectorEnv
from heronav.policies.clairvoyant import DEDUP_M, LATTICE_M, SAMPLE_M, LatticeCache, plan_episode
from heronav.sim import OUTCOMES, EnvConfig


def run(
    cfg: EnvConfig,
    seeds: Sequence[int],
    *,
    first_episode: int = 0,
    progress: bool = False,
    lattice_m: float = LATTICE_M,
    dedup_m: float = DEDUP_M,
    sample_m: float = SAMPLE_M,
) -> list[dict[str, Any]]:
    """Plan and replay the evaluation episodes ``first_episode + k`` (seed ``seeds[k]``, layout
    ``(first_episode + k) mod L``, as :func:`heronav.evaluation.evaluate`). One row per episode:
    the evaluation row (``heronav.evaluation.ROW_KEYS``) of the replayed plan, plus ``status``,
    ``planned_steps`` and ``alive_steps``; ``outcome`` is the env's at the end of the replay of
    a found plan, else ``not found`` (a failure, with no steps and NaN metrics). ``lattice_m``,
    ``dedup_m`` and ``sample_m``: :data:`LATTICE_M`, :data:`DEDUP_M`, :data:`SAMPLE_M`."""
    from heronav.envs.info import INFO_KEYS
    from heronav.evaluation.metrics import ROW_KEYS, EpisodeAccumulator
    from heronav.evaluation.runner import episode_layout

    cfg = cfg.replace(action="discrete")
    venv = HeroNavVectorEnv(1, cfg)
    n_layouts = len(venv.sim.layout_names)
    cache = LatticeCache(lattice_m)
    rows = []
    it = range(len(seeds))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="clairvoyant", unit="ep")
    venv.reset(seed=[None], options={"reset_mask": np.zeros(1, dtype=bool)})
    for k in it:
        opts: dict[str, Any] = {"reset_mask": np.ones(1, dtype=bool)}
        layout = episode_layout(first_episode + k, n_layouts)
        if layout is not None:
            opts["layout"] = layout
        venv.reset(seed=[int(seeds[k])], options=opts)
        li = int(venv.state.layout[0])
        name = venv.sim.layout_names[li] if li >= 0 else "open"
        plan = plan_episode(
            venv.sim,
            venv.state,
            0,
            venv.np_random_list[0],
            cache=cache,
            dedup_m=dedup_m,
            sample_m=sample_m,
        )
        acc = EpisodeAccumulator(cfg.reward.gamma, cfg.dt_s, cfg.robot.v_pref)
        outcome = "not found"
        for a in plan.actions:
            _, _, term, trunc, info = venv.step(np.array([a]))
            acc.add({key: info[key][0] for key in INFO_KEYS})
            if term[0] or trunc[0]:
                outcome = OUTCOMES[int(info["outcome"][0])]
                break
        else:
            if plan.status == "found":
                outcome = "running"  # the replay did not end where the plan did
        meta = {
            "episode": first_episode + k,
            "seed": int(seeds[k]),
            "layout": name,
            "n_humans": int(venv.state.ped_active[0].sum()),
        }
        if acc.rewards:
            row = acc.row(**meta)
        else:
            row = {key: meta.get(key, float("nan")) for key in ROW_KEYS}
            row.update(steps=0, discomfort_steps=0, intrusion_steps=0)
        row.update(
            outcome=outcome,
            status=plan.status,
            planned_steps=len(plan.actions),
            alive_steps=plan.alive_steps,
        )
        rows.append(row)
    return rows
