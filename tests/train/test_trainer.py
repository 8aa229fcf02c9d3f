"""HERO training: a tiny run lowers the TD loss, writes checkpoints and resumes exactly."""

from __future__ import annotations

import copy
import json

import pytest
import torch

from heronav.cli import main
from heronav.policies import make_policy
from heronav.policies.clairvoyant import ClairvoyantExpert
from heronav.policies.lookahead import load_checkpoint
from heronav.sim import EnvConfig, crowd_preset
from heronav.sim.config import ConfigError
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.trainer import Trainer, read_log


def _cfg(**rl) -> PolicyTrainConfig:
    env = crowd_preset(3).replace(action="discrete", max_steps=20)
    return PolicyTrainConfig(
        env=env,
        il=ILConfig(episodes=8, updates=20),
        rl=RLConfig(
            **{
                "episodes": 16,
                "n_env": 4,
                "val_every": 8,
                "val_episodes": 4,
                "buffer": 2000,
                "batch_size": 16,
                "updates_per_step": 0.2,
                **rl,
            }
        ),
        threads=1,
    )


def _td_loss(tr: Trainer, target) -> float:  # n-step targets, as Trainer.update
    idx = tr.buffer.valid(need_next=True)
    c, h, _ = tr._inputs(tr.model, idx)
    c2, h2, _ = tr._inputs(target, tr.buffer.n_idx[idx])
    with torch.no_grad():
        v = tr.model.value(c, h)[0][:, 0]
        v2 = target.value(c2, h2)[0][:, 0]
    y = torch.from_numpy(tr.buffer.n_ret[idx]) + torch.from_numpy(tr.buffer.n_disc[idx]) * v2
    return float(((v - y) ** 2).mean())


def test_td_updates_lower_the_td_loss(tmp_path):
    tr = Trainer(_cfg(target_every=10_000, lr=1e-3), tmp_path)
    for r in range(2):
        tr.collect(tr._seeds("rl", 4 * r, 4), epsilon=0.5)
    for g in tr.opt.param_groups:
        g["lr"] = 1e-3
    target = copy.deepcopy(tr.target)
    before = _td_loss(tr, target)
    tr.model.train()
    for _ in range(80):
        tr.update("rl")
    after = _td_loss(tr, target)
    assert after < 0.7 * before, (before, after)


def test_imitation_records_discounted_and_n_step_returns(tmp_path):
    tr = Trainer(_cfg(n_step=3), tmp_path)
    from heronav.policies import make_policy

    stats = tr.collect(tr._seeds("il", 0, 4), epsilon=0.0, expert=make_policy("orca"))
    buf, g = tr.buffer, tr.policy.gamma_step
    n = len(buf)
    assert stats["steps"] == int(buf.has_tr[:n].sum())
    # Follow each episode's chain: G_t = r_t + g G_{t+1}, the last step terminal or truncated.
    starts = [i for i in range(n) if buf.has_tr[i] and buf.robot[i, 5] == 0.0]
    assert len(starts) == 4
    for i in starts:
        chain = [i]
        while buf.has_tr[chain[-1]] and not buf.terminal[chain[-1]] and buf.nxt[chain[-1]] >= 0:
            chain.append(int(buf.nxt[chain[-1]]))
        chain = [j for j in chain if buf.has_tr[j]]
        ret = 0.0
        for j in reversed(chain):
            ret = buf.reward[j] + g * ret
            assert buf.ret[j] == pytest.approx(ret, rel=1e-5, abs=1e-6)
        # n = 3: three rewards, then g^3 V(record three steps on), none past the episode's end.
        for i, j in enumerate(chain):
            k = min(3, len(chain) - i)
            expect = sum(g**m * buf.reward[chain[i + m]] for m in range(k))
            assert buf.n_ret[j] == pytest.approx(expect, rel=1e-5, abs=1e-6)
            if i + 3 < len(chain):
                assert buf.n_idx[j] == chain[i + 3] and buf.n_disc[j] == pytest.approx(g**3)
            else:  # the episode ended (20-step limit terminal): no bootstrap
                assert buf.n_disc[j] == 0.0


def test_checkpoint_resumes_to_the_same_next_step(tmp_path):
    cfg = _cfg()
    a, b = tmp_path / "a", tmp_path / "b"
    Trainer(cfg, a).run(progress=False, max_rounds=3)  # 2 imitation rounds, the fit, 1 RL round
    assert (a / "resume" / "replay.npz").exists() and (a / "last.pt").exists()
    resumed = Trainer(cfg, a)
    resumed.run(resume=True, progress=False, max_rounds=1)
    straight = Trainer(cfg, b)
    straight.run(progress=False, max_rounds=4)
    sa, sb = resumed.model.state_dict(), straight.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert resumed.progress["updates"] == straight.progress["updates"] > 0

    assert read_log(a, timing=False) == read_log(b, timing=False)
    assert any(r["phase"] == "val" for r in read_log(a, timing=False))
    model, env_cfg, extra = load_checkpoint(a / "best.pt")
    assert env_cfg == cfg.env and "val" in extra
    # every validation keeps its model, named by the RL episodes, with the validation row
    val_rows = [r for r in read_log(a, timing=False) if r["phase"] == "val"]
    kept = sorted((a / "checkpoints").glob("rl_*.pt"))
    assert [p.name for p in kept] == [f"rl_{int(r['episodes']):06d}.pt" for r in val_rows]
    for p, r in zip(kept, val_rows, strict=True):
        _, _, ex = load_checkpoint(p)
        assert ex["episodes"] == int(r["episodes"])
        assert ex["val"]["sr"] == pytest.approx(float(r["sr"]))


def test_train_and_eval_command_line(tmp_path, capsys):
    cfg = _cfg(episodes=4, val_every=4)
    path = tmp_path / "tiny.yaml"
    cfg.to_yaml(path)
    out = tmp_path / "run"
    assert main(["train", "--config", str(path), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert '"sr"' in printed and (out / "best.pt").exists() and (out / "config.yaml").exists()
    args = ["eval", "--policy", "hero", "--checkpoint", str(out / "best.pt"), "--scenario",
            "crowd", "--humans", "3", "--episodes", "4", "--envs", "2", "--json"]  # fmt: skip
    assert main(args) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["episodes"] == 4 and 0.0 <= res["sr"] <= 1.0


def test_clairvoyant_demonstrations_follow_their_plans(tmp_path):
    env = EnvConfig().replace(action="discrete", scenario={"split": "train", "max_layouts": 3})
    il = ILConfig(episodes=4, updates=5, expert="clairvoyant", time_horizon_obst=0.5)
    cfg = PolicyTrainConfig(
        env=env, il=il, rl=RLConfig(episodes=4, n_env=4, buffer=2000), threads=1
    )
    tr = Trainer(cfg, tmp_path)
    expert = ClairvoyantExpert(make_policy("planner", time_horizon_obst=0.5), threads=2)
    st = tr.collect(tr._seeds("il", 0, 4), epsilon=0.0, expert=expert)
    # every found plan reaches the goal; the planner drives the other episodes
    assert expert.found >= 1 and st["sr"] >= expert.found / 4


def test_the_clairvoyant_expert_needs_layouts():
    with pytest.raises(ConfigError, match="clairvoyant"):
        _cfg().replace(il={"expert": "clairvoyant"})


def test_validation_never_runs_on_the_training_split():
    from heronav.sim import EnvConfig, crowd_preset, dataset_preset
    from heronav.train.config import validation_env

    assert validation_env(dataset_preset("all", "train")).scenario.split == "val"
    assert validation_env(EnvConfig().replace(scenario={"split": "train"})).scenario.split == "val"
    crowd = crowd_preset(5)
    assert validation_env(crowd) == crowd
    test = dataset_preset("all", "test")
    assert validation_env(test) == test
