"""Train a Stable-Baselines3 agent on a heronav env and evaluate it on heronav's test seeds.

1. Training: the registered Gymnasium ids work with SB3 as they are (``gymnasium.make``,
   dict observations, ``MultiInputPolicy``).
2. Evaluation: heronav's runner (``heronav.evaluation.evaluate``) plays one episode per
   published test seed (``episode_seeds("test", n)``; in ``crowd+env`` the test layouts,
   unseen in training) and gives per-episode rows; ``summarize`` and ``format_table`` give
   the paper's metrics (SR, CO, CP, AS, AR, ...). The runner steps a batch of envs and asks a
   policy for ``actions(sim, state)``: :class:`SB3Policy` is the small adapter that observes
   the state as the env would and asks the SB3 model.

Run (about two minutes on one core with the defaults)::

    python examples/train_sb3.py
    python examples/train_sb3.py --env HeroNav-v0 --timesteps 20000 --episodes 50
    python examples/train_sb3.py --algo dqn
    python examples/train_sb3.py --load runs/sb3/ppo-HeroNav-Crowd-v0.zip   # evaluate only
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import heronav.envs  # noqa: F401  (registers the ids)
from heronav.envs import ENV_IDS, Observer, resolve_config
from heronav.evaluation import episode_seeds, evaluate, format_table, summarize
from heronav.policies import make_policy
from heronav.sim import EnvConfig, Simulator, WorldState, action_table


class SB3Policy:
    """An SB3 model as a policy of heronav's evaluation runner.

    The runner calls :meth:`actions` with the simulator and the batched world state and steps
    continuous actions (``[-1, 1]^2``, velocity / v_p). The adapter computes the observations
    the training env gives (its own :class:`heronav.envs.Observer` on the same config) and maps
    a discrete model's action indices to those velocities.

    Args:
        model: a trained SB3 model (``model.predict`` on a batch of dict observations).
        cfg: the env config the model was trained on (observation and action settings).
        name: the name in the rows.
    """

    def __init__(self, model, cfg: EnvConfig, name: str = "sb3") -> None:
        self.model, self.cfg, self.name = model, cfg, name
        rb = cfg.robot
        self.table = action_table(rb.v_pref, rb.kinematics, rb.rotation_max_rad)
        self._sim: Simulator | None = None
        self._observer: Observer | None = None

    def actions(self, sim: Simulator, state: WorldState) -> np.ndarray:
        if self._sim is not sim:
            self._sim, self._observer = sim, Observer(sim)
        ob = self._observer
        for e in np.flatnonzero(state.t == 0):  # a new episode (the cumulative map forgets)
            ob.reset_env(state, int(e))
        act, _ = self.model.predict(ob.observe(state), deterministic=True)
        if self.cfg.action == "continuous":
            return np.asarray(act, dtype=np.float64).reshape(-1, 2)
        params = self.table[np.asarray(act, dtype=np.int64).reshape(-1)]
        rb = self.cfg.robot
        if rb.kinematics == "holonomic":
            return params / rb.v_pref
        return np.stack(
            (params[:, 0] / rb.v_pref * 2.0 - 1.0, params[:, 1] / rb.rotation_max_rad), axis=1
        )


def test_config(env_id: str) -> EnvConfig:
    """The env's config for evaluation: in ``crowd+env`` the test layouts (split ``test``)."""
    cfg = resolve_config(ENV_IDS[env_id])
    if cfg.scenario.kind == "crowd+env":
        cfg = cfg.replace(scenario={"split": "test", "max_layouts": 0})
    return cfg


def make_model(algo: str, env: gym.Env, seed: int):
    from stable_baselines3 import DQN, PPO

    kw = {"seed": seed, "device": "cpu", "verbose": 0}
    if "local_map" in env.observation_space.spaces:
        # MultiInputPolicy flattens the 16 x 64 x 64 map (uint8 in [0, 1] is not an SB3 image
        # space): 65,536 inputs; keep the MLPs narrow, or write a features extractor.
        kw["policy_kwargs"] = {"net_arch": [32, 32]}
    if algo == "ppo":
        return PPO("MultiInputPolicy", env, n_steps=512, batch_size=64, n_epochs=4, **kw)
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise SystemExit("--algo dqn needs a discrete-action env (e.g. HeroNav-Crowd-v0)")
    return DQN(
        "MultiInputPolicy",
        env,
        buffer_size=20_000,
        learning_starts=500,
        target_update_interval=500,
        exploration_fraction=0.3,
        **kw,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="HeroNav-Crowd-v0", choices=sorted(ENV_IDS))
    ap.add_argument("--algo", default="ppo", choices=("ppo", "dqn"))
    ap.add_argument("--timesteps", type=int, default=10_000, help="training env steps")
    ap.add_argument("--episodes", type=int, default=100, help="test episodes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/sb3"), help="where the model goes")
    ap.add_argument("--load", type=Path, help="evaluate this saved model instead of training")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (small MLPs: 1)")
    ap.add_argument("--no-orca", action="store_true", help="skip ORCA* on the same seeds")
    args = ap.parse_args()

    import torch
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(args.threads)
    if args.load is not None:
        model = {"ppo": PPO, "dqn": DQN}[args.algo].load(args.load, device="cpu")
    else:
        env = Monitor(gym.make(args.env))
        model = make_model(args.algo, env, args.seed)
        t0 = time.perf_counter()
        model.learn(total_timesteps=args.timesteps, progress_bar=False)
        returns = [ep["r"] for ep in model.ep_info_buffer]
        print(
            f"trained {args.algo.upper()} on {args.env} for {args.timesteps:,d} steps in "
            f"{time.perf_counter() - t0:.0f} s; mean return of the last {len(returns)} "
            f"training episodes {np.mean(returns):.3f}"
        )
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / f"{args.algo}-{args.env}.zip"
        model.save(path)
        print(f"saved {path}")

    cfg = test_config(args.env)
    seeds = episode_seeds("test", args.episodes)
    t0 = time.perf_counter()
    rows = evaluate(SB3Policy(model, cfg, name=args.algo), cfg, seeds)
    title = f"{args.algo.upper()} on {args.env}, {len(seeds)} test episodes"
    print(format_table(summarize(rows), title) + f"  ({time.perf_counter() - t0:.0f} s)")
    if not args.no_orca:
        rows = evaluate(make_policy("orca"), cfg, seeds)
        print(format_table(summarize(rows), f"ORCA* on the same {len(seeds)} test episodes"))


if __name__ == "__main__":
    main()
