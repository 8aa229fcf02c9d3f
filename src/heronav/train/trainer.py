"""Imitation + RL training of the HERO value network (paper section 5.2; DESIGN.md "Learning").

1. **Imitation warm start** (CrowdNav): expert episodes (ORCA* in open crowds, geodesic planner
   + ORCA in layouts) fill the replay memory; the value is fitted to their discounted returns
   ``G_t = r_t + gamma^(dt v_p) G_{t+1}``.
2. **RL**: collection rounds on the batched simulator, one episode per env and round, the
   policy's one-step lookahead choosing actions epsilon-greedily over the action set; after each
   round, gradient steps on n-step TD targets
   ``sum_k<n g^k r_{t+k} + g^n V_target(s_{t+n})``, ``g = gamma^(dt v_p)`` (no bootstrap on
   terminal steps, nor on the last step with ``timeout_terminal``), Adam, a target network copied
   every ``target_every`` steps; validation on fixed validation seeds, the best checkpoint kept.

Runs resume: everything a run depends on (networks, optimiser, replay memory, generator state,
counters, the log's length) is written at each checkpoint, and a resumed run continues exactly
as the uninterrupted one would (tested). Checkpoints sit at round boundaries, where no episode
is in flight.
"""

from __future__ import annotations

import copy
import csv
import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from heronav.common.checkpoints import load_torch, save_torch
from heronav.evaluation import evaluate, summarize
from heronav.evaluation.seeds import episode_seeds
from heronav.policies import make_policy
from heronav.policies.clairvoyant import ClairvoyantExpert
from heronav.policies.graph_checkpoint import save_graph_checkpoint
from heronav.policies.graph_policy import GraphModel, GraphPolicy
from heronav.policies.lookahead import HeroModel, HeroPolicy, save_checkpoint
from heronav.sim import OUTCOMES, Simulator, continuous_to_params
from heronav.train.config import PolicyTrainConfig, validation_env
from heronav.train.graph_update import graph_update
from heronav.train.replay import GraphReplay, ReplayBuffer

LOG_FIELDS = (
    "phase",
    "episodes",
    "env_steps",
    "updates",
    "epsilon",
    "loss",
    "sr",
    "cp",
    "co",
    "timeout",
    "ar",
    "wall_s",
)
"""Columns of ``log.csv`` (one row per collection round, IL fit and validation)."""


def read_log(out: str | Path, *, timing: bool = True) -> list[dict[str, str]]:
    """The rows of the run directory ``out``'s ``log.csv`` (:data:`LOG_FIELDS`);
    ``timing=False`` leaves out ``wall_s``, what differs between two runs of the same
    computation."""
    with (Path(out) / "log.csv").open(newline="") as f:
        return [{k: v for k, v in r.items() if timing or k != "wall_s"} for r in csv.DictReader(f)]


IL_SEED_OFFSET = 150_000
"""Imitation episode ``k`` of training seed ``s`` uses seed ``200,000 s + 150,000 + k``."""


class Trainer:
    """A training run writing into ``out``.

    Args:
        cfg: the run's configuration.
        out: output directory (config, logs, checkpoints).
        predictor: optional STGCN predictor (default: ``cfg.hero.predictor``).
    """

    def __init__(self, cfg: PolicyTrainConfig, out: str | Path, *, predictor=None) -> None:
        self.cfg = cfg
        self.out = Path(out)
        self.env_cfg = cfg.env
        torch.manual_seed(cfg.seed)
        self.graph = cfg.method != "hero"
        self.device = resolve_device(cfg.device)
        if self.graph:
            self.model: Any = GraphModel(cfg.graph, cfg.env)
            self.policy: Any = GraphPolicy(self.model, cfg.env)
        else:
            self.model = HeroModel(cfg.hero, cfg.env)
            self.policy = HeroPolicy(self.model, cfg.env, predictor=predictor)
        # The decisions of collection and validation run on the CPU model; the gradient steps
        # on ``self.model``, the same object on the CPU, a copy on another device.
        self.act_model = self.model
        if self.device.type != "cpu":
            self.model = copy.deepcopy(self.model).to(self.device)
        self.target = copy.deepcopy(self.model).eval()
        params = self.model.value_params() if self.graph else list(self.model.parameters())
        # foreach: one multi-tensor update for all ~50 parameter tensors (the same Adam).
        self.opt = torch.optim.Adam(params, lr=cfg.il.lr, foreach=True)
        self.pred_opt = (
            torch.optim.Adam(self.model.predictor.parameters(), lr=cfg.graph.predictor_lr)
            if self.graph
            else None
        )
        self.sim = Simulator(cfg.env, cfg.rl.n_env)
        self.state = self.sim.new_state()
        map_shape = None
        if (cfg.graph.map_source if self.graph else cfg.hero.map_source) != "none":
            o = self._probe()
            assert o.window is not None
            map_shape = tuple(o.window.shape[1:])
        if self.graph:
            self.buffer: Any = GraphReplay(
                cfg.rl.buffer,
                n_humans=cfg.env.scenario.max_humans,
                map_shape=map_shape,  # type: ignore[arg-type]
            )
        else:
            self.buffer = ReplayBuffer(
                cfg.rl.buffer,
                n_humans=cfg.env.scenario.max_humans,
                human_features=cfg.hero.net.human_features,
                hidden=self.model.value.hidden_size,
                map_shape=map_shape,  # type: ignore[arg-type]
            )
        self.rng = np.random.default_rng([cfg.seed, 20_231])
        self.progress: dict[str, Any] = {
            "il_episodes": 0,
            "il_updates": 0,
            "episodes": 0,
            "env_steps": 0,
            "updates": 0,
            "best_sr": -1.0,
            "best_ar": -np.inf,
            "log_rows": 0,
            "val_done": 0,
        }
        self._writer = None
        self._t0 = time.perf_counter()
        self._wall0 = 0.0

    def _probe(self):
        rng = np.random.default_rng(0)
        for e in range(self.sim.n_env):
            self.sim.reset_env(self.state, e, rng)
        return self.policy.observe(self.sim, self.state)

    # ------------------------------------------------------------------ collection
    def _seeds(self, phase: str, start: int, n: int) -> list[int]:
        base = 200_000 * self.cfg.seed + (IL_SEED_OFFSET if phase == "il" else 0)
        return episode_seeds("train", n, base + start)

    def collect(self, seeds: list[int], *, epsilon: float, expert=None) -> dict[str, Any]:
        """Play one episode per seed (at most ``n_env``) into the replay memory.

        Returns the round's statistics (outcomes, steps, discounted returns).
        """
        sim, st, pol, buf = self.sim, self.state, self.policy, self.buffer
        ne = sim.n_env
        k = len(seeds)
        rngs = [np.random.default_rng(s) for s in seeds] + [
            np.random.default_rng(0) for _ in range(ne - k)
        ]
        for e in range(ne):
            sim.reset_env(st, e, rngs[e])
        if isinstance(expert, ClairvoyantExpert):
            expert.begin(sim, st, rngs[:k])
        running = np.arange(ne) < k
        prev = np.full(ne, -1)
        recs: list[list[int]] = [[] for _ in range(ne)]
        rews: list[list[float]] = [[] for _ in range(ne)]
        outcome = np.zeros(ne, dtype=np.int64)
        pending: list[int] = []
        after = np.full(ne, -1)
        table = pol.table
        rb = self.env_cfg.robot
        steps = 0
        while True:
            o = pol.observe(sim, st)
            if expert is None:
                act = pol.act(sim, st, epsilon=epsilon, rng=self.rng, observed=o)
                params = table[act]
            else:
                pol.advance(st, o)
                cont = expert.actions(sim, st)
                params = continuous_to_params(cont, rb.v_pref, rb.kinematics, rb.rotation_max_rad)
                act = pol.action_index(params)
            for e in pending:
                after[e] = self._add(o, e)
                buf.link(prev[e], after[e])
            pending = []
            if not running.any():
                break
            for e in np.flatnonzero(running):
                j = self._add(o, e)
                if prev[e] >= 0:
                    buf.link(prev[e], j)
                prev[e] = j
                recs[e].append(j)
            params = np.where(running[:, None], params, 0.0)
            st, ev = sim.step(st, params, rngs, inplace=True)
            timeout_terminal = self.cfg.hero.timeout_terminal
            for e in np.flatnonzero(running):
                steps += 1
                end = bool(ev.terminated[e]) or (timeout_terminal and bool(ev.truncated[e]))
                buf.set_transition(prev[e], float(ev.reward[e]), end, int(act[e]))
                rews[e].append(float(ev.reward[e]))
                if ev.terminated[e] or ev.truncated[e]:
                    running[e] = False
                    outcome[e] = ev.outcome[e]
                    if not end:  # a bootstrapped timeout needs the state after it
                        pending.append(e)
        g = pol.gamma_step
        disc = []
        for e in range(k):
            buf.set_n_step(recs[e], rews[e], int(after[e]), self.cfg.rl.n_step, g)
            ret = 0.0
            for j, r in zip(reversed(recs[e]), reversed(rews[e]), strict=True):
                ret = r + g * ret
                buf.ret[j] = ret
                buf.success[j] = OUTCOMES[int(outcome[e])] == "success"
            disc.append(ret)
        names = [OUTCOMES[int(c)] for c in outcome[:k]]
        return {
            "steps": steps,
            "sr": names.count("success") / k,
            "cp": names.count("collision_human") / k,
            "co": names.count("collision_obstacle") / k,
            "timeout": names.count("timeout") / k,
            "ar": float(np.mean(disc)),
        }

    def _add(self, o: Any, e: int) -> int:
        """Store env ``e`` of the observation ``o`` (HERO: with the GRU state entering it)."""
        if self.graph:
            return self.buffer.add(o, e)
        return self.buffer.add(o.current, e, self.policy.h_in, o.window)

    # ------------------------------------------------------------------ updates
    def _inputs(self, net_model: HeroModel, idx: np.ndarray):
        c, h = self.buffer.candidates(idx)
        if self.device.type != "cpu":
            c, h = _candidates_to(c, self.device), h.to(self.device)
        map_loss = None
        mp = net_model.map_predictor
        if mp is not None and c.maps is not None:
            p = mp.pad
            inner = c.maps[..., p:-p, p:-p]
            if net_model is self.model:
                map_loss = mp.loss(inner, c.maps)
            with torch.no_grad():
                c.maps = mp(inner)
        return c, h, map_loss

    def pool(self, phase: str) -> np.ndarray:
        """The replay slots a gradient step of ``phase`` samples from."""
        return self.buffer.valid(
            need_next=phase == "rl", successful=phase == "il" and self.cfg.il.successful_only
        )

    def update(self, phase: str, pool: np.ndarray | None = None) -> float:
        """One gradient step; returns the loss. ``pool``: :meth:`pool` of the unchanged replay
        memory (computed here when omitted)."""
        buf, b = self.buffer, self.cfg.rl.batch_size
        pool = self.pool(phase) if pool is None else pool
        if pool.size == 0:
            return float("nan")
        idx = self.rng.choice(pool, size=min(b, pool.size), replace=pool.size < b)
        if self.graph:
            loss = graph_update(self, phase, idx)
            self._count_update(phase)
            return loss
        c, h, map_loss = self._inputs(self.model, idx)
        v = self.model.value(c, h)[0][:, 0]
        if phase == "il":
            y = torch.from_numpy(buf.ret[idx]).to(self.device)
        else:
            disc = torch.from_numpy(buf.n_disc[idx]).to(self.device)
            with torch.no_grad():
                c2, h2, _ = self._inputs(self.target, buf.n_idx[idx])
                v2 = self.target.value(c2, h2)[0][:, 0]
            y = torch.from_numpy(buf.n_ret[idx]).to(self.device) + disc * v2
        loss = F.mse_loss(v, y)
        total = loss if map_loss is None else loss + map_loss
        self.opt.zero_grad(set_to_none=True)
        total.backward()
        if self.cfg.rl.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(
                self.model.parameters(), self.cfg.rl.grad_clip, foreach=True
            )
        self.opt.step()
        self._count_update(phase)
        return float(loss.detach())

    def _count_update(self, phase: str) -> None:
        self.progress["updates" if phase == "rl" else "il_updates"] += 1
        if phase == "rl" and self.progress["updates"] % self.cfg.rl.target_every == 0:
            self.target.load_state_dict(self.model.state_dict())

    def epsilon(self) -> float:
        """Linear decay over ``epsilon_episodes`` RL episodes."""
        r = self.cfg.rl
        f = min(self.progress["episodes"] / r.epsilon_episodes, 1.0)
        return r.epsilon_start + f * (r.epsilon_end - r.epsilon_start)

    # ------------------------------------------------------------------ validation
    def validate(self) -> dict[str, Any]:
        """SR and the other table columns on the fixed validation seeds (greedy policy)."""
        cfg = validation_env(self.env_cfg)
        self.sync()
        self.act_model.eval()
        rows = evaluate(
            self.policy,
            cfg,
            episode_seeds("val", self.cfg.rl.val_episodes),
            n_env=self.cfg.rl.n_env,
        )
        return summarize(rows)

    # ------------------------------------------------------------------ logging
    def _log(self, row: dict[str, Any]) -> None:
        path = self.out / "log.csv"
        new = not path.exists()
        full = {k: row.get(k, "") for k in LOG_FIELDS}
        full["wall_s"] = round(self._wall0 + time.perf_counter() - self._t0, 2)
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS)
            if new:
                w.writeheader()
            w.writerow(full)
        self.progress["log_rows"] += 1
        if self._writer is not None:
            step = int(self.progress["episodes"] + self.progress["il_episodes"])
            for k in ("loss", "sr", "cp", "co", "timeout", "ar", "epsilon"):
                v = row.get(k, "")
                if v != "" and v is not None and np.isfinite(v):
                    self._writer.add_scalar(f"{row['phase']}/{k}", float(v), step)

    def _open_writer(self) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # tensorboard is a dependency; keep CSV logs if it is absent
            self._writer = None
            return
        self._writer = SummaryWriter(str(self.out / "tb"))

    # ------------------------------------------------------------------ checkpoints
    def save(self) -> None:
        """Write the resume state (atomically, as a directory switch) and ``last.pt``."""
        tmp = self.out / "resume.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        states = {
            "model": self.model.state_dict(),
            "target": self.target.state_dict(),
            "opt": self.opt.state_dict(),
        }
        if self.pred_opt is not None:
            states["pred_opt"] = self.pred_opt.state_dict()
        save_torch(states, tmp / "train_state.pt")
        self.buffer.save(tmp / "replay.npz")
        prog = dict(self.progress)
        prog["rng"] = self.rng.bit_generator.state
        prog["wall_s"] = self._wall0 + time.perf_counter() - self._t0
        (tmp / "progress.json").write_text(json.dumps(prog, default=_jsonable))
        cur, old = self.out / "resume", self.out / "resume.old"
        if cur.exists():
            if old.exists():
                shutil.rmtree(old)
            cur.rename(old)
        tmp.rename(cur)
        if old.exists():
            shutil.rmtree(old)
        self._checkpoint(self.out / "last.pt", progress=_plain(prog))

    def load(self) -> bool:
        """Restore the last resume state; False when there is none."""
        cur = self.out / "resume"
        if not (cur / "progress.json").exists():
            cur = self.out / "resume.old"
            if not (cur / "progress.json").exists():
                return False
        keys = ("model", "target", "opt", *(("pred_opt",) if self.pred_opt is not None else ()))
        st = load_torch(cur / "train_state.pt", keys=keys)
        self.model.load_state_dict(st["model"])
        self.target.load_state_dict(st["target"])
        self.opt.load_state_dict(st["opt"])
        if self.pred_opt is not None:
            self.pred_opt.load_state_dict(st["pred_opt"])
        self.buffer.load(cur / "replay.npz")
        prog = json.loads((cur / "progress.json").read_text())
        self.rng.bit_generator.state = prog.pop("rng")
        self._wall0 = float(prog.pop("wall_s"))
        self.progress.update(prog)
        log = self.out / "log.csv"
        if log.exists():  # drop rows written after the checkpoint
            lines = log.read_text().splitlines(keepends=True)
            log.write_text("".join(lines[: 1 + self.progress["log_rows"]]))
        return True

    # ------------------------------------------------------------------ the run
    def run(self, *, resume: bool = False, progress: bool = True, max_rounds: int | None = None):
        """Train (or continue a run); returns the last validation summary (or None).

        Args:
            resume: continue from ``out/resume`` when present.
            progress: show a progress bar.
            max_rounds: stop after this many collection rounds (tests; the state is saved).
        """
        cfg = self.cfg
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and self.load():
            pass
        else:
            for stale in ("log.csv", "resume", "resume.old", "tb"):
                p = self.out / stale
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
        cfg.to_yaml(self.out / "config.yaml")
        self._open_writer()
        torch.set_num_threads(cfg.threads)
        total = cfg.il.episodes + cfg.rl.episodes
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, desc="train", unit="ep")
            bar.update(self.progress["il_episodes"] + self.progress["episodes"])
        rounds = 0
        summary = None
        ne = cfg.rl.n_env
        pr = self.progress
        try:
            # Imitation: demonstrations, then the fit.
            if cfg.il.episodes and pr["il_episodes"] < cfg.il.episodes:
                expert = make_policy(
                    "planner" if cfg.expert == "clairvoyant" else cfg.expert,
                    responsibility=cfg.il.responsibility,
                    time_horizon_obst=cfg.il.time_horizon_obst,
                )
                if cfg.expert == "clairvoyant":
                    expert = ClairvoyantExpert(expert, threads=cfg.il.plan_threads)
                while pr["il_episodes"] < cfg.il.episodes:
                    n = min(ne, cfg.il.episodes - pr["il_episodes"])
                    st = self.collect(self._seeds("il", pr["il_episodes"], n), epsilon=0.0,
                                      expert=expert)  # fmt: skip
                    pr["il_episodes"] += n
                    self._log({"phase": "il_collect", **st, "episodes": pr["il_episodes"]})
                    if bar is not None:
                        bar.update(n)
                    rounds += 1
                    if max_rounds is not None and rounds >= max_rounds:
                        self.save()
                        return None
                self.save()
            if pr["il_updates"] < cfg.il.updates:
                for g in self.opt.param_groups:
                    g["lr"] = cfg.il.lr
                pool = self.pool("il")
                losses = [self.update("il", pool) for _ in range(cfg.il.updates - pr["il_updates"])]
                self.target.load_state_dict(self.model.state_dict())
                self._log({"phase": "il_fit", "loss": float(np.mean(losses))})
                self.save()
            for g in self.opt.param_groups:
                g["lr"] = cfg.rl.lr
            # RL.
            while pr["episodes"] < cfg.rl.episodes:
                n = min(ne, cfg.rl.episodes - pr["episodes"])
                eps = self.epsilon()
                self.sync()
                self.act_model.eval()
                st = self.collect(self._seeds("rl", pr["episodes"], n), epsilon=eps)
                pr["episodes"] += n
                pr["env_steps"] += st["steps"]
                self.model.train()
                n_up = int(round(cfg.rl.updates_per_step * st["steps"]))
                pool = self.pool("rl")
                losses = [self.update("rl", pool) for _ in range(n_up)]
                loss = float(np.mean(losses)) if losses else float("nan")
                self._log({"phase": "rl", **st, "epsilon": eps, "loss": loss,
                           "episodes": pr["episodes"], "env_steps": pr["env_steps"],
                           "updates": pr["updates"]})  # fmt: skip
                if bar is not None:
                    bar.update(n)
                    bar.set_postfix(eps=f"{eps:.2f}", loss=f"{loss:.4f}", sr=f"{st['sr']:.2f}")
                rounds += 1
                due = pr["episodes"] // cfg.rl.val_every > pr["val_done"]
                if due or pr["episodes"] >= cfg.rl.episodes:
                    summary = self._validate_and_keep()
                    pr["val_done"] = pr["episodes"] // cfg.rl.val_every
                    self.save()
                if max_rounds is not None and rounds >= max_rounds:
                    self.save()
                    return summary
        finally:
            if bar is not None:
                bar.close()
            if self._writer is not None:
                self._writer.close()
        return summary

    def _validate_and_keep(self) -> dict[str, Any]:
        s = self.validate()
        pr = self.progress
        self._log({"phase": "val", **{k: s[k] for k in ("sr", "cp", "co", "timeout", "ar")},
                   "episodes": pr["episodes"], "env_steps": pr["env_steps"],
                   "updates": pr["updates"]})  # fmt: skip
        extra = {
            "val": {k: _plain(s[k]) for k in ("sr", "cp", "co", "timeout", "ar", "episodes")},
            "episodes": pr["episodes"],
        }
        # Every validated model is kept (~0.5 MB each), so that the choice among them can be
        # re-made on more episodes than the periodic validation's (docs/decisions.md
        # "Training length").
        self._checkpoint(self.out / "checkpoints" / f"rl_{pr['episodes']:06d}.pt", **extra)
        if (s["sr"], s["ar"]) > (pr["best_sr"], pr["best_ar"]):
            pr["best_sr"], pr["best_ar"] = float(s["sr"]), float(s["ar"])
            self._checkpoint(self.out / "best.pt", **extra)
        return s

    def _checkpoint(self, path: Path, **extra: Any) -> None:
        self.sync()
        if self.graph:
            save_graph_checkpoint(path, self.act_model, self.env_cfg, **extra)
        else:
            save_checkpoint(path, self.act_model, self.env_cfg, **extra)

    def sync(self) -> None:
        """Copy the trained networks to the CPU model of the decisions (a no-op on the CPU)."""
        if self.act_model is not self.model:
            self.act_model.load_state_dict(self.model.state_dict())


def resolve_device(name: str) -> torch.device:
    """``auto``: ``cuda`` where a CUDA GPU is visible, else ``cpu``; ``cuda`` without one is an
    error naming the setting."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: 'cuda', but torch sees no CUDA GPU (use 'auto' or 'cpu')")
    return torch.device(name)


def _candidates_to(c: Any, device: torch.device) -> Any:
    """A :class:`~heronav.policies.hero_net.Candidates` with every tensor on ``device``."""
    import dataclasses

    return dataclasses.replace(
        c,
        **{
            f.name: getattr(c, f.name).to(device)
            for f in dataclasses.fields(c)
            if isinstance(getattr(c, f.name), torch.Tensor)
        },  # fmt: skip
    )


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    raise TypeError(f"not JSON serialisable: {type(v)}")


def _plain(v: Any) -> Any:
    return json.loads(json.dumps(v, default=_jsonable))
