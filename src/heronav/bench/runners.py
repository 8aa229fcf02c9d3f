"""Runners: a method over a range of evaluation episodes, serially, in a process pool or on Ray.

A run of episodes ``start .. start + n - 1`` is cut into chunks of ``chunk`` consecutive
episodes; every chunk is one :func:`run_chunk` (a fresh batched env of ``n_env`` sub-envs, one
torch thread), whichever runner executes it. The chunks are the same for every runner, and an
episode's seed and layout depend only on its index (:func:`heronav.evaluation.evaluate`), so
the serial, process and Ray runners return the same rows, in episode order, for the same
episodes (DESIGN.md "Performance design": identical results on every runner).

- ``serial``: the chunks one after another in this process;
- ``process``: a pool of ``workers`` processes (``spawn``; one torch and numba thread each);
- ``ray``: one Ray task per chunk; ``ray.init()`` on this machine with ``workers`` CPUs, or
  joining the cluster at ``ray_address``. Ray is the ``ray`` extra (``pip install heronav[ray]``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from heronav.common.parallel import BACKENDS, run_tasks
from heronav.sim import EnvConfig

CHUNK_EPISODES: int = 100
"""Episodes per chunk (a unit of work of every runner)."""
METHOD_KINDS: tuple[str, ...] = (
    "orca", "planner", "hero", "rgl", "sg-d3qn", "ir-re3", "clairvoyant",
)  # fmt: skip
LEARNED_KINDS: tuple[str, ...] = ("hero", "rgl", "sg-d3qn", "ir-re3")
"""Kinds evaluated from a checkpoint."""
"""Methods a :class:`MethodSpec` can build."""


@dataclass(frozen=True)
class MethodSpec:
    """What to evaluate, as plain data that pickles to any worker.

    Args:
        kind: ``orca`` (ORCA*), ``planner`` (geodesic waypoints + ORCA), ``hero`` (a HERO
            checkpoint), ``rgl`` / ``sg-d3qn`` / ``ir-re3`` (a graph baseline's checkpoint) or
            ``clairvoyant`` (the ceiling: plans that know the crowd's future,
            :mod:`heronav.bench.clairvoyant`).
        checkpoint: the learned kinds' checkpoint file.
        options: keyword arguments of the policy (``orca``/``planner``:
            ``responsibility``, ``time_horizon_obst``; ``hero``: ``true_futures``).
    """

    kind: str
    checkpoint: str | None = None
    options: tuple[tuple[str, Any], ...] = field(default=())

    def __post_init__(self) -> None:
        if self.kind not in METHOD_KINDS:
            raise ValueError(f"MethodSpec.kind: {self.kind!r} is not one of {list(METHOD_KINDS)}")
        if (self.kind in LEARNED_KINDS) != (self.checkpoint is not None):
            raise ValueError(
                f"MethodSpec.checkpoint: required for the kinds {list(LEARNED_KINDS)} and only "
                "for them"
            )

    def build(self, cfg: EnvConfig) -> tuple[Any, EnvConfig]:
        """The policy and the env config to run it in (a HERO model keeps the observation it
        was trained with; its lookahead the reward it was trained with, while the rows' AR uses
        the env's reward, the same for every method)."""
        opts = dict(self.options)
        if self.kind == "hero":
            from heronav.policies.lookahead import HeroPolicy, load_checkpoint

            model, trained, _ = load_checkpoint(self.checkpoint)
            cfg = cfg.replace(observation=trained.observation)
            policy = HeroPolicy(model, cfg.replace(reward=trained.reward), **opts)
            return policy, cfg
        if self.kind in LEARNED_KINDS:
            from heronav.policies.graph_checkpoint import load_graph_checkpoint
            from heronav.policies.graph_policy import GraphPolicy

            model, trained, _ = load_graph_checkpoint(self.checkpoint)
            if model.cfg.method != self.kind:
                raise ValueError(
                    f"checkpoint: {self.checkpoint} is a {model.cfg.method} model, not {self.kind}"
                )
            cfg = cfg.replace(observation=trained.observation)
            return GraphPolicy(model, cfg.replace(reward=trained.reward), **opts), cfg
        if self.kind == "clairvoyant":
            raise ValueError("MethodSpec.build: the clairvoyant ceiling is run, not built")
        from heronav.policies import make_policy

        return make_policy(self.kind, **opts), cfg


@dataclass(frozen=True)
class Chunk:
    """Episodes ``start .. start + n - 1`` of ``split`` for one method and env config."""

    method: MethodSpec
    cfg: EnvConfig
    split: str
    start: int
    n: int
    n_env: int = 16


def run_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """The rows of one chunk's episodes, in episode order, with one torch thread."""
    import torch

    from heronav.evaluation import evaluate
    from heronav.evaluation.seeds import episode_seeds

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        seeds = episode_seeds(chunk.split, chunk.n, chunk.start)
        if chunk.method.kind == "clairvoyant":
            from heronav.bench.clairvoyant import run

            return run(chunk.cfg, seeds, first_episode=chunk.start)
        policy, cfg = chunk.method.build(chunk.cfg)
        return evaluate(policy, cfg, seeds, n_env=chunk.n_env, first_episode=chunk.start)
    finally:
        torch.set_num_threads(threads)


def chunks(
    method: MethodSpec,
    cfg: EnvConfig,
    split: str,
    start: int,
    n: int,
    *,
    chunk: int = CHUNK_EPISODES,
    n_env: int = 16,
) -> list[Chunk]:
    """The chunks of episodes ``start .. start + n - 1`` (the last one may be shorter)."""
    if n < 1 or start < 0:
        raise ValueError(f"episodes: need n >= 1 and start >= 0, got n={n}, start={start}")
    if chunk < 1:
        raise ValueError(f"chunk: need at least 1 episode per chunk, got {chunk}")
    return [
        Chunk(method, cfg, split, s, min(chunk, start + n - s), n_env)
        for s in range(start, start + n, chunk)
    ]


def run_episodes(
    method: MethodSpec,
    cfg: EnvConfig,
    split: str,
    start: int,
    n: int,
    *,
    backend: str = "serial",
    workers: int = 1,
    chunk: int = CHUNK_EPISODES,
    n_env: int = 16,
    ray_address: str | None = None,
    on_chunk: Callable[[int], None] | None = None,
    cached: Callable[[Chunk], list[dict[str, Any]] | None] | None = None,
    store: Callable[[Chunk, list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """Rows of episodes ``start .. start + n - 1`` of ``split`` in episode order.

    Args:
        backend: ``serial``, ``process`` or ``ray`` (:data:`BACKENDS`).
        workers: processes (``process``) or CPUs of the local Ray instance (``ray``).
        chunk: episodes per chunk; part of what a result depends on (a HERO network's batch).
        n_env: sub-envs of a chunk's batched env.
        ray_address: ``ray``: the cluster to join (default: start Ray on this machine).
        on_chunk: called with each finished chunk's episode count (a progress bar).
        cached: the rows of a chunk computed before, or None (a results cache); those chunks
            are not run.
        store: called with each chunk computed here and its rows, as soon as it finishes.
    """
    if backend not in BACKENDS:  # before any chunk is read from the cache
        raise ValueError(f"backend: {backend!r} is not one of {list(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"workers: need at least 1, got {workers}")
    todo = chunks(method, cfg, split, start, n, chunk=chunk, n_env=n_env)
    done: list[list[dict[str, Any]] | None] = [None] * len(todo)

    def finished(i: int, rows: list[dict[str, Any]]) -> None:
        done[i] = rows
        if on_chunk is not None:
            on_chunk(todo[i].n)

    for i, c in enumerate(todo):
        rows = None if cached is None else cached(c)
        if rows is not None:
            finished(i, rows)
    left = [i for i in range(len(todo)) if done[i] is None]

    def computed(j: int, rows: list[dict[str, Any]]) -> None:
        i = left[j]
        if store is not None:
            store(todo[i], rows)
        finished(i, rows)

    run_tasks(
        run_chunk,
        [todo[i] for i in left],
        computed,
        backend=backend,
        workers=workers,
        ray_address=ray_address,
    )
    return [r for rows in done for r in (rows or [])]
