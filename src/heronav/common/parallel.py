"""Independent tasks serially, in a process pool or as Ray tasks (the benchmark's episode
chunks, the sweep's training runs).

Every backend calls the same top-level function on the same items, so results do not depend on
the backend. A worker runs with one torch and one numba thread. ``retries``: a task whose
worker process dies (a killed process, a lost Ray node) runs again, up to that many times; the
task itself must make a retry safe (the sweep's runs resume from their last checkpoint).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

BACKENDS: tuple[str, ...] = ("serial", "process", "ray")
"""The backends."""

_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def run_tasks(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    finished: Callable[[int, Any], None],
    *,
    backend: str = "serial",
    workers: int = 1,
    ray_address: str | None = None,
    retries: int = 0,
    num_cpus: float = 1,
    num_gpus: float = 0,
) -> None:
    """Call ``fn(items[i])`` for every ``i`` and ``finished(i, result)`` as each returns.

    Args:
        fn: a picklable top-level function.
        items: its arguments.
        finished: called in this process, in completion order.
        backend: ``serial``, ``process`` (``workers`` spawned processes) or ``ray`` (one task per
            item; ``ray.init()`` here with ``workers`` CPUs, or joining ``ray_address``).
        retries: runs of an item whose worker died, after the first (``process``, ``ray``).
        num_cpus, num_gpus: ``ray``: each task's resource request.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: {backend!r} is not one of {list(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"workers: need at least 1, got {workers}")
    if not items:
        return
    if backend == "serial" or (backend == "process" and workers == 1 and retries == 0):
        for i, x in enumerate(items):
            finished(i, fn(x))
    elif backend == "process":
        _run_processes(fn, items, finished, workers, retries)
    else:
        _run_ray(fn, items, finished, workers, ray_address, retries, num_cpus, num_gpus)


def _run_processes(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    finished: Callable[[int, Any], None],
    workers: int,
    retries: int,
) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    # the workers inherit one numba thread; spawn, not fork: torch and numba hold threads
    for k, v in _THREAD_ENV.items():
        os.environ.setdefault(k, v)
    ctx = multiprocessing.get_context("spawn")
    left = list(range(len(items)))
    tries = dict.fromkeys(left, 0)
    while left:
        broken: list[int] = []
        with ProcessPoolExecutor(
            max_workers=min(workers, len(left)), mp_context=ctx, initializer=_worker_init
        ) as pool:
            futures = {pool.submit(fn, items[i]): i for i in left}
            for f in as_completed(futures):
                i = futures[f]
                try:
                    res = f.result()
                except BrokenProcessPool:
                    broken.append(i)  # a worker died: this pool's unfinished items again
                    continue
                finished(i, res)
        for i in broken:
            tries[i] += 1
            if tries[i] > retries:
                raise RuntimeError(
                    f"task {i}: its worker process died {tries[i]} times (retries={retries})"
                )
        left = sorted(broken)


def _run_ray(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    finished: Callable[[int, Any], None],
    workers: int,
    address: str | None,
    retries: int,
    num_cpus: float,
    num_gpus: float,
) -> None:
    try:
        import ray
    except ImportError as e:
        raise RuntimeError(
            "backend 'ray' needs Ray: pip install 'heronav[ray]' (or pip install ray)"
        ) from e
    if not ray.is_initialized():
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address:
            kw["address"] = address
        else:
            kw["num_cpus"] = workers
        ray.init(runtime_env={"env_vars": dict(_THREAD_ENV)}, **kw)
    task = ray.remote(num_cpus=num_cpus, num_gpus=num_gpus, max_retries=retries)(fn)
    refs = {task.remote(x): i for i, x in enumerate(items)}
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            finished(refs[ref], ray.get(ref))


__all__ = ["BACKENDS", "run_tasks"]
