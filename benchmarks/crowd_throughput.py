"""Crowd-core throughput: agent-steps per second of heronav's ORCA against RVO2 (pyrvo).

Circle crossing with N = 5, 10, 20, 50, 100 agents (radius max(4, N / 2 pi) m, radius 0.3 m,
max speed 1 m/s, neighbor_dist 10, max_neighbors 10, tau = tau_o = 5 s, dt = 0.25 s), without
obstacles and with 40 segments (ten 1.0 x 0.6 m rectangles). Each repetition builds fresh
simulators and times 100 steps of the same 64 seeded scenarios for every backend; the figures
are medians over repetitions, interleaved so that machine load hits every backend alike. One
thread for every backend; times are the CPU time of that thread (``time.thread_time``), so that
other processes on a shared machine distort the figures less than wall-clock time would.

* ``pyrvo doStep``: RVO2's C++ step alone (the reference of the ratios);
* ``pyrvo loop``: plus setting preferred velocities from Python, as a simulator must;
* ``heronav E=1``: ``Crowd.step()`` called once per step from Python (preferred velocities,
  ORCA and integration in one compiled call), contact guard off so both run plain ORCA;
* ``heronav E=64``: the same call stepping the 64 scenarios as one batch of envs;
* ``orca_velocities``: the functional call of the README, called once per step from Python
  for one env (preferred velocities and ``p <- p + v dt`` in NumPy between calls, untimed,
  each call timed alone as ``doStep`` is), for the sizes of ``--call-sizes``.

A second table gives, for those sizes, the microseconds per call of ``doStep``,
``Crowd.step()`` (E=1) and ``orca_velocities``, and the latter two as ratios against
``doStep``.

Usage: ``python benchmarks/crowd_throughput.py [--reps 7] [--sizes 5 10 20 50 100]
[--call-sizes 20] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from heronav.crowd import Crowd, ObstacleSet, OrcaParams, orca_velocities  # noqa: E402
from heronav.crowd.reference import have_pyrvo, rvo2_simulator  # noqa: E402
from heronav.crowd.scenarios import circle_crossing, pref_toward, ring_of_rectangles  # noqa: E402

PARAMS = OrcaParams(
    neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, time_horizon_obst=5.0, time_step=0.25
)
STEPS = 100
BATCH = 64


def scenario(n: int, seed: int, obstacles: bool):
    starts, goals = circle_crossing(n, np.random.default_rng(seed))
    radius = max(4.0, n / (2 * np.pi))
    polys = ring_of_rectangles(radius) if obstacles else []
    return starts, goals, polys


def time_pyrvo(starts, goals, polys) -> tuple[float, float]:
    n = len(starts)
    sim = rvo2_simulator(starts, np.zeros((n, 2)), np.full(n, 0.3), np.ones(n), polys, PARAMS)
    t_step = 0.0
    t0 = time.thread_time()
    for _ in range(STEPS):
        for i in range(n):
            p = sim.get_agent_position(i)
            dx, dy = goals[i, 0] - p.x, goals[i, 1] - p.y
            d = (dx * dx + dy * dy) ** 0.5
            if d > 1.0:
                dx, dy = dx / d, dy / d
            sim.set_agent_pref_velocity(i, (dx, dy))
        t1 = time.thread_time()
        sim.do_step()
        t_step += time.thread_time() - t1
    return t_step, time.thread_time() - t0


def time_heronav(starts, goals, obstacles) -> float:
    crowd = Crowd(starts, goals, obstacles=obstacles, params=PARAMS, contact_guard=False)
    t0 = time.thread_time()
    for _ in range(STEPS):
        crowd.step()
    return time.thread_time() - t0


def time_orca_call(starts, goals, obstacles) -> float:
    """``orca_velocities`` once per step: the thread time of the calls alone."""
    n = len(starts)
    pos, vel = starts.copy(), np.zeros((n, 2))
    radii, vmax = np.full(n, 0.3), np.ones(n)
    t_call = 0.0
    for _ in range(STEPS):
        pref = pref_toward(goals, pos)
        t0 = time.thread_time()
        vel = orca_velocities(pos, vel, pref, radii, vmax, obstacles, PARAMS)
        t_call += time.thread_time() - t0
        pos = pos + vel * PARAMS.time_step
    return t_call


def run(sizes, reps: int, seeds: int = BATCH, call_sizes=(20,)) -> list[dict]:
    rows = []
    for obstacles in (False, True):
        for n in sizes:
            cases = [scenario(n, s, obstacles) for s in range(seeds)]
            obs = ObstacleSet.from_polygons(cases[0][2])
            b_starts = np.stack([c[0] for c in cases])
            b_goals = np.stack([c[1] for c in cases])
            time_heronav(b_starts[0], b_goals[0], obs)  # compile / load the cache untimed
            time_heronav(b_starts[:2], b_goals[:2], obs)
            with_call = n in call_sizes
            if with_call:
                time_orca_call(b_starts[0], b_goals[0], obs)
            t = {"rvo_step": [], "rvo_loop": [], "single": [], "batch": [], "call": []}
            for _ in range(reps):
                if have_pyrvo():
                    rs, rl = np.sum([time_pyrvo(*c) for c in cases], axis=0)
                else:
                    rs = rl = np.nan
                t["rvo_step"].append(rs)
                t["rvo_loop"].append(rl)
                t["single"].append(sum(time_heronav(c[0], c[1], obs) for c in cases))
                t["batch"].append(time_heronav(b_starts, b_goals, obs))
                if with_call:
                    t["call"].append(sum(time_orca_call(c[0], c[1], obs) for c in cases))
            med = {k: float(np.median(v)) if v else np.nan for k, v in t.items()}
            work = seeds * n * STEPS
            calls = seeds * STEPS
            row = {
                "obstacles": 4 * len(cases[0][2]),
                "n": n,
                "vertices_after_split": obs.num_vertices,
                "pyrvo_step": work / med["rvo_step"],
                "pyrvo_loop": work / med["rvo_loop"],
                "heronav_single": work / med["single"],
                "heronav_batch": work / med["batch"],
            }
            row["ratio_single"] = row["heronav_single"] / row["pyrvo_step"]
            row["ratio_batch"] = row["heronav_batch"] / row["pyrvo_step"]
            if with_call:
                row["orca_call"] = work / med["call"]
                row["ratio_call"] = row["orca_call"] / row["pyrvo_step"]
                row["us_pyrvo_step"] = med["rvo_step"] / calls * 1e6
                row["us_single"] = med["single"] / calls * 1e6
                row["us_call"] = med["call"] / calls * 1e6
            rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20, 50, 100])
    ap.add_argument("--seeds", type=int, default=BATCH, help="scenarios (= batch size E)")
    ap.add_argument(
        "--call-sizes",
        type=int,
        nargs="*",
        default=[20],
        help="sizes (among --sizes) that also time orca_velocities called once per step",
    )
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()
    if not have_pyrvo():
        print("pyrvo is not installed: ratios are NaN (pip install --no-deps pyrvo==0.4.3)")
    rows = run(args.sizes, args.reps, args.seeds, tuple(args.call_sizes))
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"agent-steps per second (median of {args.reps} reps x {STEPS} steps, one thread)")
    head = (
        f"{'segs':>4} {'N':>4} {'pyrvo doStep':>13} {'pyrvo loop':>11} {'heronav E=1':>12} "
        f"{'heronav E=' + str(args.seeds):>13} {'E=1/pyrvo':>10} {'batch/pyrvo':>11}"
    )
    print(head)
    for r in rows:
        print(
            f"{r['obstacles']:>4} {r['n']:>4} {r['pyrvo_step']:>13,.0f} {r['pyrvo_loop']:>11,.0f} "
            f"{r['heronav_single']:>12,.0f} {r['heronav_batch']:>13,.0f} "
            f"{r['ratio_single']:>9.2f}x {r['ratio_batch']:>10.2f}x"
        )
    call_rows = [r for r in rows if "orca_call" in r]
    if not call_rows:
        return
    print()
    print("once per step from Python, one env: microseconds per call and ratios against doStep")
    print(
        f"{'segs':>4} {'N':>4} {'doStep us':>10} {'Crowd.step us':>14} "
        f"{'orca_velocities us':>19} {'Crowd.step/pyrvo':>17} {'orca_velocities/pyrvo':>22}"
    )
    for r in call_rows:
        print(
            f"{r['obstacles']:>4} {r['n']:>4} {r['us_pyrvo_step']:>10.2f} {r['us_single']:>14.2f} "
            f"{r['us_call']:>19.2f} {r['ratio_single']:>16.2f}x {r['ratio_call']:>21.2f}x"
        )


if __name__ == "__main__":
    main()
