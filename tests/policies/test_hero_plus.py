"""HERO+: HERO's value network deciding by a deeper search (``search_depth`` > 1)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from heronav.bench.methods import SEARCH, methods
from heronav.bench.runners import MethodSpec
from heronav.cli import main
from heronav.policies.lookahead import HeroConfig, HeroModel, HeroPolicy, shipped_checkpoint
from heronav.sim import EnvConfig, Simulator, crowd_preset

CROWD = crowd_preset(5).replace(action="discrete")
LAYOUT = EnvConfig(scenario={"layouts": ["procthor/houses_20/house_3"], "n_humans": 6})


def _policy(cfg: EnvConfig, **search) -> HeroPolicy:
    torch.manual_seed(0)
    return HeroPolicy(HeroModel(HeroConfig(), cfg), cfg, **search)


def _world(cfg: EnvConfig, n_env: int = 3, steps: int = 3):
    sim = Simulator(cfg, n_env)
    st = sim.new_state()
    rngs = [np.random.default_rng(20 + e) for e in range(n_env)]
    for e in range(n_env):
        sim.reset_env(st, e, rngs[e])
    for _ in range(steps):
        st, _ = sim.step(st, np.zeros((n_env, 2)), rngs)
    return sim, st


class _GoalDistance(torch.nn.Module):
    """V(S') = -(distance to the goal), the robot node's first input: a known value."""

    hidden_size = 4

    def encode(self, c):
        return None

    def forward(self, c, h, feats=None):
        b, a = c.angle.shape
        return -c.robot[..., 0], torch.zeros(b, a, self.hidden_size)

    def lookahead(self, cur, cand, h, feats=None, *, states=False):
        v, hh = self(cand, h)
        return (torch.zeros_like(h), v, hh) if states else (torch.zeros_like(h), v)


def test_one_step_search_is_the_paper_rule_and_deeper_predicts_more_steps():
    sim, st = _world(LAYOUT)
    plain, deep = _policy(LAYOUT), _policy(LAYOUT, search_depth=3, search_width=4)
    o, od = plain.observe(sim, st), deep.observe(sim, st)
    k = plain.cfg.net.horizon
    assert o.futures.shape[2] == k + 2 and od.futures.shape[2] == k + 4
    # the extra steps extend the same prediction: the first ones are unchanged
    assert torch.equal(od.futures[:, :, : k + 2], o.futures)
    assert plain.display_name == "HERO-k" and deep.display_name == "HERO+-k"


def test_a_node_one_step_ahead_is_the_root_of_the_shifted_state():
    """The node path (a search's level 1) equals the root path on the state one step later,
    with the predicted pedestrians one step on: same transition, same node inputs."""
    pol = _policy(LAYOUT, search_depth=2)
    sim, st = _world(LAYOUT)
    o = pol.observe(sim, st)
    root = pol.lookahead(sim, st, o)
    a = np.array([7, 60, 125])  # one action per env
    e = np.arange(st.n_env)
    p, th = root.p1[e, a], root.theta[e, a]
    node = pol.lookahead(sim, st, o, e, 1, p, th)
    later = st.copy()
    later.robot_pos[:] = p
    later.robot_theta[:] = th
    later.t = st.t + 1
    shifted = dataclasses.replace(o, futures=o.futures[:, :, 1:])
    ref = pol.lookahead(sim, later, shifted)
    for f in dataclasses.fields(ref):
        assert np.array_equal(getattr(node, f.name), getattr(ref, f.name)), f.name
    cn = pol.candidates(st, o, node, e, 1)
    cr = pol.candidates(later, shifted, ref)
    for name in ("robot", "humans", "node_pos", "mask", "angle", "adj"):
        assert torch.equal(getattr(cn, name), getattr(cr, name)), name
    # the node keeps the decision's window: its poses are offsets from the root's centre
    shift = torch.as_tensor(p - st.robot_pos, dtype=torch.float32)
    assert torch.allclose(cn.offset, cr.offset + shift[:, None], atol=1e-5)


@pytest.mark.parametrize("cfg", [CROWD, LAYOUT], ids=["crowd", "layout"])
def test_full_width_two_step_search_is_the_exhaustive_two_step_optimum(cfg):
    pol = _policy(cfg, search_depth=2, search_width=126)
    pol.model.value = _GoalDistance()
    sim, st = _world(cfg, n_env=2)
    o = pol.observe(sim, st)
    score = pol.q_values(sim, st, o)
    g = pol.gamma_step
    root = pol.lookahead(sim, st, o)
    shifted = dataclasses.replace(o, futures=o.futures[:, :, 1:])
    expect = np.empty_like(score)
    for a in range(pol.table.shape[0]):
        later = st.copy()
        later.robot_pos[:] = root.p1[:, a]
        later.robot_theta[:] = root.theta[:, a]
        later.t = st.t + 1
        nxt = pol.lookahead(sim, later, shifted)
        goal_d = np.linalg.norm(st.robot_goal[:, None] - nxt.p1, axis=-1)
        q2 = nxt.reward + g * np.where(nxt.terminal, 0.0, -goal_d)
        if pol.cfg.avoid_known_obstacles:
            q2[nxt.obstacle_hit] = -np.inf
        expect[:, a] = root.reward[:, a] + g * np.where(root.terminal[:, a], 0.0, q2.max(1))
    if pol.cfg.avoid_known_obstacles:
        expect[root.obstacle_hit] = -np.inf
    assert np.allclose(score, expect, atol=1e-5)
    assert np.array_equal(pol.act(sim, st, observed=o), np.argmax(expect, axis=1))


def test_the_search_scores_only_its_widest_actions_and_explores_all_that_are_left_in():
    pol = _policy(LAYOUT, search_depth=2, search_width=4)
    sim, st = _world(LAYOUT)
    o = pol.observe(sim, st)
    score = pol.q_values(sim, st, o)
    assert (np.isfinite(score).sum(axis=1) <= 4).all() and np.isfinite(score).any(axis=1).all()
    one = _policy(LAYOUT).q_values(sim, st, _policy(LAYOUT).observe(sim, st))
    # the searched actions are the one-step rule's best four
    top = np.argsort(-one, axis=1, kind="stable")[:, :4]
    assert all(
        set(np.flatnonzero(np.isfinite(s))) <= set(t) for s, t in zip(score, top, strict=True)
    )
    allowed = pol.explore_mask(score)
    assert allowed is None or np.array_equal(allowed, np.isfinite(one))


def test_bad_search_settings_are_refused():
    with pytest.raises(ValueError, match="search_depth: 0"):
        _policy(CROWD, search_depth=0)
    with pytest.raises(ValueError, match="search_width: 0"):
        _policy(CROWD, search_depth=2, search_width=0)
    with pytest.raises(ValueError, match="search_depth: 12 needs 16 predicted steps"):
        _policy(CROWD, search_depth=12)


def test_hero_plus_rows_run_the_chosen_model_with_the_search():
    rows = {m.label: m for m in methods("dataset", table=3)}
    plus = rows["HERO+-l"]
    assert [r.seed for r in plus.runs] == [r.seed for r in rows["HERO-l"].runs if r.chosen]
    spec = plus.runs[0].spec
    assert spec == MethodSpec(
        "hero", checkpoint=str(shipped_checkpoint("crowd", "l")), options=SEARCH
    )
    policy, _ = spec.build(EnvConfig(scenario={"kind": "crowd"}))
    assert (policy.search_depth, policy.search_width) == (2, 4)
    env = {m.label for m in methods("crowd+env", table=1)}
    assert {"HERO+-k (local map)", "HERO+-k (cumulative map)"} <= env
    assert not any(x.startswith("HERO+-l") or x.startswith("HERO+-g") for x in env)


def test_eval_cli_search_flags(tmp_path, capsys):
    argv = ["eval", "--policy", "hero", "--episodes", "2", "--search-depth", "2",
            "--search-width", "2", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    assert "hero+ (search depth 2, width 2) / crowd" in capsys.readouterr().out
    assert main(["eval", "--policy", "orca", "--episodes", "1", "--search-depth", "2"]) == 2
    assert "error: --search-depth: only for --policy hero" in capsys.readouterr().err
