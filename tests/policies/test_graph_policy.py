"""The graph baselines on the simulator: their state, the expansion by the env's transition,
RGL's and SG-D3QN's planning rules against a direct recursion, the predictor's targets,
checkpoints, and a training run that resumes exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from heronav.bench.runners import MethodSpec
from heronav.policies.discrete import nearest_action
from heronav.policies.graph_checkpoint import load_graph_checkpoint, save_graph_checkpoint
from heronav.policies.graph_policy import (
    GraphConfig,
    GraphModel,
    GraphPolicy,
    Nodes,
    goal_frame,
    pedestrian_velocities,
)
from heronav.sim import EnvConfig, Simulator, action_table, crowd_preset
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.graph_update import predictor_loss
from heronav.train.trainer import Trainer, read_log


def _policy(method: str, env: EnvConfig, map_source: str = "none", **kw) -> GraphPolicy:
    torch.manual_seed(0)
    model = GraphModel(GraphConfig(method=method, map_source=map_source, **kw), env)
    return GraphPolicy(model, env)


def _crowd_state(n_env: int = 2, humans: int = 5):
    env = crowd_preset(humans).replace(action="discrete")
    sim = Simulator(env, n_env)
    st = sim.new_state()
    for e in range(n_env):
        sim.reset_env(st, e, np.random.default_rng(e))
    return env, sim, st


def test_pedestrian_velocities_are_the_last_displacement_over_dt():
    hist = np.zeros((1, 2, 3, 2), np.float32)
    hist[0, 0, :, 0] = [0.0, 0.1, 0.35]  # moving in x
    hist[0, 1] = 2.0  # padded with its start: standing
    v = pedestrian_velocities(hist, 0.25)
    assert v[0, 0] == pytest.approx([1.0, 0.0])
    assert v[0, 1] == pytest.approx([0.0, 0.0])


def test_goal_frame_puts_the_goal_on_the_x_axis():
    robot = torch.tensor([[0.0, 0.0, 0.0, 1.0, 0.3, 0.0, 4.0, 1.0, math.pi / 2]])
    humans = torch.tensor([[[0.0, 2.0, 1.0, 0.0, 0.3]]])
    r, h = goal_frame(robot, humans)
    assert r[0, 5] == pytest.approx(4.0)  # goal distance
    assert r[0, 2:4].tolist() == pytest.approx([1.0, 0.0], abs=1e-6)  # moving toward the goal
    assert r[0, 8] == pytest.approx(0.0, abs=1e-6)  # heading toward the goal
    assert h[0, 0, :2].tolist() == pytest.approx([2.0, 0.0], abs=1e-6)  # on the way to it
    assert h[0, 0, 2:4].tolist() == pytest.approx([0.0, -1.0], abs=1e-6)
    assert h[0, 0, 4] == pytest.approx(0.6)  # the radii summed


def test_observation_is_robot_relative_and_masked():
    env, sim, st = _crowd_state()
    pol = _policy("rgl", env)
    o = pol.observe(sim, st)
    assert o.robot.shape == (2, 9) and o.humans.shape[-1] == 5
    assert torch.all(o.robot[:, :2] == 0)
    goal = torch.as_tensor(st.robot_goal - st.robot_pos, dtype=torch.float32)
    assert torch.allclose(o.robot[:, 5:7], goal)
    vis = o.mask.numpy()
    rel = st.ped_pos - st.robot_pos[:, None]
    assert np.allclose(o.humans[..., :2].numpy()[vis], rel[vis], atol=1e-5)
    assert np.all(o.humans.numpy()[~vis] == 0)


def test_expansion_moves_the_robot_as_the_env_does():
    env, sim, st = _crowd_state(1)
    pol = _policy("sg-d3qn", env)
    o = pol.observe(sim, st)
    x = pol.expand(st, pol.root(st, o))
    for a in (0, 17, 64, 125):
        nxt, _ = sim.step(st, pol.table[[a]], [np.random.default_rng(0)], inplace=False)
        assert x.p1[0, a] == pytest.approx(nxt.robot_pos[0])
        assert x.theta[0, a] == pytest.approx(nxt.robot_theta[0])
        # the child's robot state is relative to its own position
        assert x.robot[0, a, 5:7].numpy() == pytest.approx(
            (st.robot_goal[0] - nxt.robot_pos[0]).astype(np.float32), abs=1e-5
        )


def _brute_rgl(pol, st, node, depth, width, v_node):
    """RGL's V_planning written out node by node."""
    if depth == 1:
        return v_node
    x = pol.expand(st, node)
    m = x.mask[:, None].expand(1, x.robot.shape[1], x.mask.shape[-1])
    v = pol.model.evaluate(x.robot, x.humans, m, None).numpy()[0].astype(np.float64)
    one = x.reward[0] + pol.gamma_step * np.where(x.terminal[0], 0.0, v)
    one = np.where(pol.allowed(x)[0], one, -np.inf)
    best = -np.inf
    for a in np.argsort(-one, kind="stable")[:width]:
        child = pol.children(node, x, np.array([[a]]))
        vc = _brute_rgl(pol, st, child, depth - 1, width, np.array([v[a]]))[0]
        ret = x.reward[0, a] + pol.gamma_step * (0.0 if x.terminal[0, a] else vc)
        best = max(best, ret)
    return np.array([v_node[0] / depth + (depth - 1) / depth * best])


def _single(nodes: Nodes, e: int) -> Nodes:
    s = slice(e, e + 1)
    return Nodes(nodes.env[s], nodes.pos[s], nodes.theta[s], nodes.t[s], nodes.robot[s],
                 nodes.humans[s], nodes.mask[s])  # fmt: skip


@torch.inference_mode()
def test_rgl_planning_equals_its_recursion_written_out():
    from heronav.policies.rgl import plan

    env, sim, st = _crowd_state(2)
    pol = _policy("rgl", env, planning_depth=3, planning_width=2)
    o = pol.observe(sim, st)
    root = pol.root(st, o)
    q = plan(pol, st, root, pol.expand(st, root), None)
    for e in range(2):
        node = _single(root, e)
        x = pol.expand(st, node)
        m = x.mask[:, None].expand(1, x.robot.shape[1], x.mask.shape[-1])
        v = pol.model.evaluate(x.robot, x.humans, m, None).numpy()[0].astype(np.float64)
        one = x.reward[0] + pol.gamma_step * np.where(x.terminal[0], 0.0, v)
        top = np.argsort(-one, kind="stable")[:2]
        assert np.isfinite(q[e]).sum() == 2 and set(np.flatnonzero(np.isfinite(q[e]))) == set(top)
        for a in top:
            child = pol.children(node, x, np.array([[a]]))
            vp = _brute_rgl(pol, st, child, 3, 2, np.array([v[a]]))[0]
            expect = x.reward[0, a] + pol.gamma_step * (0.0 if x.terminal[0, a] else vp)
            assert q[e, a] == pytest.approx(expect, rel=1e-5, abs=1e-6)


def _brute_sg(pol, st, node, depth, width):
    """SG-D3QN's V_planning written out node by node: the best score of the node."""
    q = pol.model.evaluate(node.robot, node.humans, node.mask, None).numpy()[0].astype(np.float64)
    x = pol.expand(st, node)
    qm = np.where(pol.allowed(x)[0], q, -np.inf)
    best = -np.inf
    for a in np.argsort(-qm, kind="stable")[:width]:
        child = pol.children(node, x, np.array([[a]]))
        if depth <= 1:
            qc = pol.model.evaluate(child.robot, child.humans, child.mask, None)
            vc = float(qc.max())
        else:
            vc = _brute_sg(pol, st, child, depth - 1, max(1, width // 2))
        ret = (x.reward[0, a] + pol.gamma_step * (0.0 if x.terminal[0, a] else vc) + q[a]) / 2
        best = max(best, ret)
    return best


@torch.inference_mode()
def test_sg_d3qn_tree_search_equals_its_recursion_written_out():
    from heronav.policies.sg_d3qn import plan

    env, sim, st = _crowd_state(2)
    pol = _policy("sg-d3qn", env, planning_depth=2, planning_width=4)
    o = pol.observe(sim, st)
    root = pol.root(st, o)
    q = plan(pol, st, root, pol.expand(st, root), None)
    for e in range(2):
        assert np.isfinite(q[e]).sum() == 4
        assert q[e].max() == pytest.approx(_brute_sg(pol, st, _single(root, e), 2, 4), rel=1e-5)


def test_exploration_draws_from_every_action_left_in_not_only_the_searched_ones():
    env, sim, st = _crowd_state(2)
    pol = _policy("rgl", env)  # width 2: two scored actions per env
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        seen |= set(pol.act(sim, st, epsilon=1.0, rng=rng).tolist())
    assert np.isfinite(pol.last_q).sum(axis=1).max() == 2
    assert len(seen) > 20  # uniform over the 126 actions (open space: none meets an obstacle)


def test_nearest_action_recovers_the_table_entries():
    table = action_table(1.0, "holonomic", 0.0)
    idx = np.array([0, 5, 77, 125])
    assert np.array_equal(nearest_action(table, table[idx] + 1e-4, np.ones(2)), idx)


def _train_cfg(method: str, map_source: str = "none") -> PolicyTrainConfig:
    if map_source == "none":
        env = crowd_preset(3).replace(action="discrete", max_steps=20)
    else:
        env = EnvConfig(
            action="discrete",
            max_steps=20,
            scenario={"kind": "crowd+env", "split": "train", "n_humans": 3, "max_humans": 8},
            observation={"local_map": False, "cumulative_map": map_source == "cumulative"},
        )
    return PolicyTrainConfig(
        env=env,
        method=method,
        graph=GraphConfig(method=method, map_source=map_source),
        il=ILConfig(episodes=4, updates=10),
        rl=RLConfig(
            episodes=8,
            n_env=4,
            val_every=4,
            val_episodes=4,
            buffer=2000,
            batch_size=16,
            updates_per_step=0.2,
        ),  # fmt: skip
        threads=1,
    )


def test_predictor_targets_follow_each_pedestrian(tmp_path):
    tr = Trainer(_train_cfg("rgl"), tmp_path)
    from heronav.policies import make_policy

    tr.collect(tr._seeds("il", 0, 4), epsilon=0.0, expert=make_policy("orca"))
    buf = tr.buffer
    idx = buf.valid(need_next=False)

    class Oracle(torch.nn.Module):  # the next record's pedestrians, in this record's frame
        def forward(self, robot, humans, mask):
            return self.out

    oracle = Oracle()
    ok = (buf.nxt[idx] >= 0) & (buf.gen[np.maximum(buf.nxt[idx], 0)] == buf.nxt_gen[idx])
    src, nxt = idx[ok], buf.nxt[idx[ok]]
    keep = buf.slots(src, nxt)
    shift = (buf.pos[nxt] - buf.pos[src]).astype(np.float32)[:, None]
    target = buf.humans[nxt][:, keep].copy()
    target[..., :2] += shift
    oracle.out = torch.from_numpy(target)
    tr.model.predictor = oracle
    loss = predictor_loss(tr.model, buf, idx)
    assert loss is not None and float(loss) == pytest.approx(0.0, abs=1e-10)
    oracle.out = torch.from_numpy(target + 0.5)
    assert float(predictor_loss(tr.model, buf, idx)) == pytest.approx(0.25, rel=1e-5)


@pytest.mark.parametrize(("method", "map_source"), [("rgl", "none"), ("ir-re3", "local")])
def test_graph_training_resumes_to_the_same_next_step(tmp_path, method, map_source):
    cfg = _train_cfg(method, map_source)
    a, b = tmp_path / "a", tmp_path / "b"
    Trainer(cfg, a).run(progress=False, max_rounds=2)  # 1 imitation round, the fit, 1 RL round
    resumed = Trainer(cfg, a)
    resumed.run(resume=True, progress=False, max_rounds=1)
    straight = Trainer(cfg, b)
    straight.run(progress=False, max_rounds=3)
    sa, sb = resumed.model.state_dict(), straight.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert resumed.progress["updates"] == straight.progress["updates"] > 0

    assert read_log(a, timing=False) == read_log(b, timing=False)
    assert any(r["phase"] == "val" for r in read_log(a, timing=False))
    model, env_cfg, extra = load_graph_checkpoint(a / "best.pt")
    assert model.cfg == cfg.graph and env_cfg == cfg.env and "val" in extra


def test_checkpoint_round_trip_and_the_runner_builds_it(tmp_path):
    env = crowd_preset(5).replace(action="discrete")
    pol = _policy("sg-d3qn", env)
    save_graph_checkpoint(tmp_path / "m.pt", pol.model, env)
    model, env_back, _ = load_graph_checkpoint(tmp_path / "m.pt")
    sa, sb = pol.model.state_dict(), model.state_dict()
    assert env_back == env and all(torch.equal(sa[k], sb[k]) for k in sa)
    built, _ = MethodSpec("sg-d3qn", checkpoint=str(tmp_path / "m.pt")).build(env)
    assert built.display_name == "SG-D3QN" and built.information == "l"
    with pytest.raises(ValueError, match="is a sg-d3qn model, not rgl"):
        MethodSpec("rgl", checkpoint=str(tmp_path / "m.pt")).build(env)


def test_information_sets_and_names():
    env = EnvConfig(scenario={"split": "val"}, observation={"cumulative_map": True})
    assert _policy("rgl", env, "local").display_name == "RGL-l"
    assert _policy("ir-re3", env, "cumulative").display_name == "IR-RE3-g"
    with pytest.raises(ValueError, match="cumulative_map"):
        _policy("rgl", EnvConfig(scenario={"split": "val"}), "cumulative")
