"""The HERO value network, features and one-step lookahead (paper section 5.2, Eq. 1, 7-10), and
HERO+, the same model deciding by a deeper search."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from heronav.bench.methods import SEARCH, methods
from heronav.bench.runners import MethodSpec
from heronav.cli import main
from heronav.geometry import cell_centres
from heronav.layouts import local_map
from heronav.policies.hero_net import (
    Candidates,
    HeroNetConfig,
    HeroValueNet,
    MapChannel,
    SocialChannel,
)
from heronav.policies.lookahead import (
    HeroConfig,
    HeroModel,
    HeroPolicy,
    load_checkpoint,
    save_checkpoint,
    shipped_checkpoint,
)
from heronav.sim import EnvConfig, Simulator, crowd_preset

CROWD = crowd_preset(5).replace(action="discrete")
LAYOUT = EnvConfig(scenario={"layouts": ["procthor/houses_20/house_3"], "n_humans": 6})


def _policy(
    cfg: EnvConfig, hero: HeroConfig | None = None, seed: int = 0, **search: int
) -> HeroPolicy:
    torch.manual_seed(seed)
    return HeroPolicy(HeroModel(hero or HeroConfig(), cfg), cfg, **search)


def _world(cfg: EnvConfig, n_env: int = 3, steps: int = 3):
    sim = Simulator(cfg, n_env)
    st = sim.new_state()
    rngs = [np.random.default_rng(10 + e) for e in range(n_env)]
    for e in range(n_env):
        sim.reset_env(st, e, rngs[e])
    for _ in range(steps):  # some history
        st, _ = sim.step(st, np.zeros((n_env, 2)), rngs)
    return sim, st


def test_value_network_shapes_for_126_candidates():
    cfg = HeroNetConfig()
    net = HeroValueNet(cfg, map_ch=16, window_m=7.2, sample_m=6.4)
    b, a, n = 3, 126, 7
    c = Candidates(
        robot=torch.randn(b, a, 8),
        humans=torch.randn(b, a, n, cfg.human_features),
        node_pos=torch.randn(b, a, n + 1, 2),
        mask=torch.rand(b, n) < 0.5,
        offset=torch.randn(b, a, 2) * 0.2,
        angle=torch.randn(b, a),
        goal_rel=torch.randn(b, 2),
        maps=(torch.rand(b, 16, 36, 36) < 0.2).to(torch.uint8),
    )
    v, h = net(c, torch.zeros(b, net.hidden_size))
    assert v.shape == (b, a) and h.shape == (b, a, net.hidden_size)
    assert torch.isfinite(v).all()
    # Invisible pedestrians do not change the value.
    c2 = Candidates(
        **{**c.__dict__, "humans": torch.where(c.mask[:, None, :, None], c.humans, 9.0)}
    )
    assert torch.allclose(net(c2, torch.zeros(b, net.hidden_size))[0], v, atol=1e-6)


def test_lookahead_pass_equals_the_observed_then_the_candidate_forward():
    cfg = HeroNetConfig()
    net = HeroValueNet(cfg, map_ch=16, window_m=7.2, sample_m=6.4)
    b, n = 2, 5

    def states(a):
        return Candidates(
            robot=torch.randn(b, a, 8),
            humans=torch.randn(b, a, n, cfg.human_features),
            node_pos=torch.randn(b, a, n + 1, 2),
            mask=torch.tensor([[True, False, True, True, False], [False] * n]),
            offset=torch.randn(b, a, 2) * 0.2,
            angle=torch.randn(b, a),
            goal_rel=torch.randn(b, 2),
            maps=(torch.rand(b, 16, 36, 36) < 0.2).to(torch.uint8),
        )

    cur, cand = states(1), states(126)
    cand = Candidates(**{**cand.__dict__, "goal_rel": cur.goal_rel, "maps": cur.maps})
    h = torch.randn(b, net.hidden_size)
    with torch.no_grad():
        feats = net.encode(cur)
        h_now, v = net.lookahead(cur, cand, h, feats)
        _, h_seq = net(cur, h, feats)
        v_seq, _ = net(cand, h_seq[:, 0], feats)
    assert torch.allclose(h_now, h_seq[:, 0], atol=1e-5)
    assert torch.allclose(v, v_seq, atol=1e-5)
    assert not torch.allclose(v, net(cand, h, feats)[0], atol=1e-3)  # the order matters


def test_social_channel_normalised_adjacency_by_hand():
    pos = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [5.0, 5.0]])
    mask = torch.tensor([True, True, False])  # the third pedestrian is not visible
    a = SocialChannel.adjacency(pos, mask)
    w = np.zeros((4, 4))
    p = pos.numpy()
    for i in range(3):
        for j in range(3):
            if i != j and (i, j) != (1, 2) and (i, j) != (2, 1):
                w[i, j] = 1.0 / max(np.linalg.norm(p[i] - p[j]), 0.1)
    w[2, 0] = w[0, 2] = 0.5  # robot - pedestrian 1 at 2 m
    w[1, 2] = w[2, 1] = 1.0 / np.sqrt(5.0)
    w[:, 3] = w[3, :] = 0.0
    ai = w + np.eye(4)
    d = ai.sum(1)
    expect = ai / np.sqrt(d[:, None] * d[None, :])
    assert np.allclose(a.numpy(), expect, atol=1e-6)


class _KnownValue(torch.nn.Module):
    """V(S') = -(distance to the goal): a value with a known optimum."""

    hidden_size = 4

    def encode(self, c):
        return None

    def forward(self, c, h, feats=None):
        b, a = c.angle.shape
        return -c.robot[..., 0], torch.zeros(b, a, self.hidden_size)

    def lookahead(self, cur, cand, h, feats=None, *, states=False):
        v, hh = self(cand, h)
        return (torch.zeros_like(h), v, hh) if states else (torch.zeros_like(h), v)


@pytest.mark.parametrize("cfg", [CROWD, LAYOUT], ids=["crowd", "layout"])
def test_lookahead_picks_the_best_action_of_a_known_value(cfg):
    pol = _policy(cfg)
    pol.model.value = _KnownValue()
    sim, st = _world(cfg)
    o = pol.observe(sim, st)
    q = pol.q_values(sim, st, o)
    act = pol.act(sim, st, observed=o)
    # Independently: exact motion, reward of Eq. 2 against the predicted pedestrians (via the
    # policy's own sweep), gamma^(dt v_p) times the known value unless terminal.
    table = pol.table
    p1 = st.robot_pos[:, None] + table[None] * cfg.dt_s
    dist = np.linalg.norm(st.robot_goal[:, None] - p1, axis=-1)
    step = pol.lookahead(sim, st, o)
    r, term = step.reward, step.terminal
    assert np.allclose(step.p1, p1)
    expect = r + cfg.reward.gamma ** (cfg.dt_s * cfg.robot.v_pref) * np.where(term, 0, -dist)
    assert np.allclose(q, expect, atol=1e-5)
    assert np.array_equal(act, np.argmax(expect, axis=1))
    # No action is rewarded above the alive term -0.005 (t + 1) unless it reaches the goal.
    alive = -cfg.reward.time_penalty * (st.t + 1.0)
    assert (
        r[dist >= cfg.robot.goal_tolerance_m]
        <= np.repeat(alive, r.shape[1])[(dist >= cfg.robot.goal_tolerance_m).ravel()] + 1e-12
    ).all()


def test_lookahead_reward_sees_a_collision_ahead():
    pol = _policy(CROWD)
    sim, st = _world(CROWD, n_env=1, steps=0)
    st.ped_active[0] = False
    st.ped_active[0, 0] = True
    ahead = st.robot_pos[0] + np.array([0.0, 0.75])
    st.ped_pos[0, 0] = ahead
    st.ped_hist[0, 0] = ahead  # standing still: predicted to stay
    o = pol.observe(sim, st)
    step = pol.lookahead(sim, st, o)
    r, term = step.reward, step.terminal
    fast_up = 1 + 4 * 25 + 6  # speed 1 m/s, heading 6/25 of a turn (86 deg): straight at it
    assert term[0, fast_up] and r[0, fast_up] == CROWD.reward.collision_human
    assert not term[0, 0]  # stopping is safe


def test_exact_warp_window_is_a_crop_of_the_global_map():
    cfg = LAYOUT
    pol = _policy(cfg)
    sim, st = _world(cfg, n_env=1, steps=0)
    st.robot_pos[0] += 0.011  # off the 5 cm cell boundaries, where float rounding would decide
    o = pol.observe(sim, st)
    lay = sim.layout(int(st.layout[0]))
    cell, pad = pol.cfg.map_cell_m, pol.cfg.pad_cells
    m = int(round(cfg.observation.window_m / cell))
    assert o.window is not None and o.window.shape[-1] == m + 2 * pad
    for dx in range(-pad, pad + 1):
        for dy in range(-pad, pad + 1):
            crop = o.window[0, :, pad + dy : pad + dy + m, pad + dx : pad + dx + m]
            pose = st.robot_pos[0] + np.array([dx, dy]) * cell
            ref = local_map(lay, pose, size_m=cfg.observation.window_m, out_cells=m)
            assert np.array_equal(crop, ref), (dx, dy)


def test_recurrent_state_restarts_with_the_episode():
    pol = _policy(CROWD)
    sim, st = _world(CROWD, n_env=2, steps=0)
    pol.act(sim, st)
    h_first = pol.hidden.clone()
    st, _ = sim.step(st, np.zeros((2, 2)), [np.random.default_rng(0)] * 2)
    pol.act(sim, st)
    assert not torch.allclose(pol.h_in, torch.zeros_like(pol.h_in))
    sim.reset_env(st, 0, np.random.default_rng(10))
    sim.reset_env(st, 1, np.random.default_rng(11))
    pol.act(sim, st)
    assert torch.equal(pol.h_in, torch.zeros_like(pol.h_in))
    assert torch.allclose(pol.hidden, h_first, atol=1e-6)


def test_checkpoint_round_trip(tmp_path):
    pol = _policy(LAYOUT, HeroConfig(next_map="learned"))
    path = tmp_path / "m.pt"
    save_checkpoint(path, pol.model, LAYOUT, note="x")
    model, env_cfg, extra = load_checkpoint(path)
    assert env_cfg == LAYOUT and extra["note"] == "x" and model.map_predictor is not None
    sim, st = _world(LAYOUT, n_env=2)
    q0 = _policy(LAYOUT, HeroConfig(next_map="learned")).q_values(sim, st, pol.observe(sim, st))
    pol2 = HeroPolicy(model, env_cfg)
    q1, q2 = (
        pol.q_values(sim, st, pol.observe(sim, st)),
        pol2.q_values(sim, st, pol2.observe(sim, st)),
    )
    assert np.array_equal(q1, q2) and np.array_equal(q0, q1)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt"):
        load_checkpoint(bad)
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_checkpoint(tmp_path / "missing.pt")


def _rotate(xy: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """World vectors ``xy [..., 2]`` in a frame turned by ``angle [...]`` (the reference)."""
    c, s = torch.cos(angle)[..., None], torch.sin(angle)[..., None]
    x, y = xy[..., :1], xy[..., 1:]
    return torch.cat((c * x + s * y, -s * x + c * y), dim=-1)


@pytest.mark.parametrize("motion", [False, True])
def test_node_inputs_equal_goal_frame_tensor_formulas(motion):
    from heronav.policies.hero_features import node_inputs

    g = torch.Generator().manual_seed(0)
    e, a, n, k1 = 2, 9, 4, 5
    pos, vel = torch.randn(e, a, 2, generator=g), torch.randn(e, a, 2, generator=g)
    theta, t_frac = torch.randn(e, a, generator=g), torch.rand(e, a, generator=g)
    goal, traj = torch.randn(e, 2, generator=g) * 3, torch.randn(e, n, k1, 2, generator=g) * 2
    mask = torch.tensor([[True, False, True, True], [False, True, False, False]])
    robot, humans, node_pos, angle = node_inputs(
        pos, vel, theta, t_frac, goal, traj, mask,
        robot_radius=0.3, v_pref=1.0, human_radius=0.25, motion=motion,
    )  # fmt: skip
    d = goal[:, None] - pos
    ang = torch.atan2(d[..., 1], d[..., 0])  # the goal frame's x axis
    assert torch.allclose(angle, ang, atol=1e-6)
    assert torch.allclose(robot[..., 0], d.norm(dim=-1), atol=1e-5)
    vg = _rotate(vel, ang) if motion else torch.zeros(e, a, 2)
    assert torch.allclose(robot[..., 1:3], vg, atol=1e-5)
    rh = theta - ang if motion else torch.zeros(e, a)
    assert torch.allclose(robot[..., 6], torch.cos(rh), atol=1e-5)
    assert torch.allclose(robot[..., 5], t_frac) and torch.all(robot[..., 3] == 1.0)
    rel = traj[:, None] - pos[:, :, None, None]
    want = _rotate(rel, ang[..., None, None]).reshape(e, a, n, -1)
    vis = mask[:, None, :, None]
    assert torch.allclose(humans[..., : 2 * k1], torch.where(vis, want, 0.0), atol=1e-5)
    gap = rel[..., 0, :].norm(dim=-1) - 0.55
    assert torch.allclose(humans[..., 2 * k1], torch.where(mask[:, None], gap, 0.0), atol=1e-5)
    assert torch.all(node_pos[..., 0, :] == 0)
    assert torch.allclose(node_pos[..., 1:, :], torch.where(vis, rel[..., 0, :], 0.0), atol=1e-6)


def test_social_channel_equals_eq7_layer_by_layer():
    """The folded embedding/GCN product computes Eq. 7's composition exactly."""
    torch.manual_seed(0)
    cfg = HeroNetConfig()
    s = SocialChannel(cfg)
    b, a, n = 2, 5, 6
    robot, humans = torch.randn(b, a, 8), torch.randn(b, a, n, cfg.human_features)
    pos, mask = torch.randn(b, a, n + 1, 2), torch.rand(b, a, n) < 0.6
    mask[0, 0] = False  # no visible pedestrian
    with torch.no_grad():
        adj = s.adjacency(pos, mask)
        h = torch.cat((s.embed_robot(robot).unsqueeze(-2), s.embed_human(humans)), dim=-2)
        for lin in s.gcn:
            h = torch.relu(adj @ lin(h))
        pooled = torch.stack(
            [
                h[i, j, 1:][mask[i, j]].max(0).values if mask[i, j].any() else torch.zeros(64)
                for i in range(b)
                for j in range(a)
            ]
        ).view(b, a, -1)
        want = s.out(torch.cat((h[..., 0, :], pooled), dim=-1))
        assert torch.allclose(s(robot, humans, pos, mask), want, atol=1e-6)


@pytest.mark.parametrize("channels", [16, 18])
def test_map_channel_encode_equals_eq9_layer_by_layer(channels):
    """The folded target embedding and first layer compute ``ReLU(W [m, phi(O)] + b)`` with
    ``phi`` the 1 x 1 lift, then the UNet and the 3 x 3 means, as written in Eq. 9; and the
    gradients reach the same parameters."""
    torch.manual_seed(1)
    m = MapChannel(HeroNetConfig(), channels, window_m=7.2, sample_m=6.4)
    maps = (torch.rand(3, channels, 18, 18) > 0.7).to(torch.uint8)
    goal = torch.randn(3, 2) * 3.0

    def layer_by_layer():
        x = maps.float()
        phi = m.goal_embed(m.goal_field(goal, 18))
        feats = m.unet(m.embed(torch.cat((x, phi), dim=1)))
        return [
            F.avg_pool2d(red(f), 3, stride=1, padding=1, count_include_pad=False)
            for red, f in zip(m.reduce, feats, strict=True)
        ]

    want, got = layer_by_layer(), m.encode(maps, goal)
    assert [t.shape for t in got] == [t.shape for t in want]
    for g, w in zip(got, want, strict=True):
        assert torch.allclose(g, w, atol=1e-5), (g - w).abs().max()
    grads = []
    for feats in (want, got):
        m.zero_grad()
        sum((f * f).sum() for f in feats).backward()
        grads.append([p.grad.clone() for p in m.parameters() if p.grad is not None])
    assert len(grads[0]) == len(grads[1]) > 0
    for a, b in zip(*grads, strict=True):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5)


def test_compiled_adjacency_equals_the_social_channel_graph():
    from heronav.policies.hero_features import make_candidates

    g = torch.Generator().manual_seed(1)
    e, a, n = 2, 7, 5
    pos = torch.randn(e, a, 2, generator=g)
    traj = torch.randn(e, n, 5, 2, generator=g)
    traj[0, 1, 0] = pos[0, 0] + 0.01  # closer than the clamp distance
    mask = torch.tensor([[True, True, False, True, False], [False] * n])
    c = make_candidates(
        pos, torch.zeros(e, a, 2), torch.zeros(e, a), torch.zeros(e, a), torch.ones(e, 2),
        traj, mask, pos[:, 0], None, robot_radius=0.3, v_pref=1.0, human_radius=0.3,
    )  # fmt: skip
    want = SocialChannel.adjacency(c.node_pos, mask[:, None].expand(e, a, n))
    assert c.adj is not None and torch.allclose(c.adj, want, atol=1e-6)


@pytest.mark.parametrize(
    ("kind", "variant"), [("crowd", "l"), ("crowd+env", "l"), ("crowd+env", "g")]
)
def test_shipped_checkpoints_load_and_decide(kind, variant):
    from heronav.policies.lookahead import shipped_checkpoint

    model, env_cfg, info = load_checkpoint(shipped_checkpoint(kind, variant))
    assert env_cfg.scenario.kind == kind
    assert model.cfg.map_source == ("local" if variant == "l" else "cumulative")
    assert 0.0 <= info["val"]["sr"] <= 1.0 and info["episodes"] > 0
    pol = HeroPolicy(model, env_cfg)
    sim, st = _world(env_cfg, n_env=2, steps=2)
    q = pol.q_values(sim, st, pol.observe(sim, st))
    assert q.shape == (2, 126) and not np.isnan(q).any() and np.isfinite(q[:, 0]).all()
    left_out = pol.last_obstacle_hit if model.cfg.avoid_known_obstacles else np.zeros_like(q, bool)
    assert np.array_equal(~np.isfinite(q), left_out)


def test_known_obstacle_actions_are_left_out_of_the_argmax_and_the_exploration():
    hero = HeroConfig(avoid_known_obstacles=True)
    pol, plain = _policy(LAYOUT, hero), _policy(LAYOUT)
    sim, st = _world(LAYOUT, n_env=1, steps=0)
    # Put the robot 0.35-0.45 m from the nearest obstacle: some steps reach it, some do not.
    lay = sim.layout(int(st.layout[0]))
    clear = lay.clearance_m()
    near = np.argwhere((clear > 0.35) & (clear < 0.45))
    rc = near[len(near) // 2]
    st.robot_pos[0] = cell_centres(rc, lay.origin_m, lay.resolution_m)
    st.ped_active[0] = False  # only the walls
    o = pol.observe(sim, st)
    q = pol.q_values(sim, st, o)
    hit = pol.last_obstacle_hit[0]
    assert hit.any() and not hit.all() and not hit[0]  # stopping never meets a wall
    assert np.isneginf(q[0, hit]).all() and np.isfinite(q[0, ~hit]).all()
    r = pol.lookahead(sim, st, o).reward
    assert np.all(r[0, hit] == LAYOUT.reward.collision_obstacle)
    assert not hit[pol.act(sim, st)[0]]
    rng = np.random.default_rng(0)
    explored = {int(pol.act(sim, st, epsilon=1.0, rng=rng)[0]) for _ in range(300)}
    assert not any(hit[a] for a in explored) and len(explored) > 20
    # Without the option the wall actions keep their Eq. 1 value.
    assert np.isfinite(plain.q_values(sim, st, plain.observe(sim, st))).all()


def test_geodesic_goal_distance_in_the_robot_node():
    from heronav.layouts import geodesic_path, path_length

    cfg = EnvConfig(scenario={"split": "test"}).replace(action="discrete")
    geo = _policy(cfg, HeroConfig(goal_distance="geodesic"))
    plain = _policy(cfg)
    sim = Simulator(cfg, 4)
    st = sim.new_state()
    for e in range(4):
        sim.reset_env(st, e, np.random.default_rng(e), layout=e)
    o, o_plain = geo.observe(sim, st), plain.observe(sim, st)
    straight = np.linalg.norm(st.robot_goal - st.robot_pos, axis=1)
    assert np.allclose(o_plain.current.robot[:, 0, 0].numpy(), straight, atol=1e-5)
    node = o.current.robot[:, 0, 0].numpy()
    for e in range(4):
        lay = sim.layout(int(st.layout[e]))
        path = path_length(geodesic_path(lay, st.robot_pos[e], st.robot_goal[e]))
        # The 8-connected grid distance: at least the smoothed path, within 8 % of it.
        assert path - 0.05 <= node[e] <= 1.08 * path + 0.05
    assert (node > straight + 1.0).any()  # env 1 goes round a wall (3.75 m straight, 5.6 m)
    # Every candidate pose gets its own lookup; the other features are unchanged.
    c = geo.candidates(st, o, geo.lookahead(sim, st, o))
    c_plain = plain.candidates(st, o_plain, plain.lookahead(sim, st, o_plain))
    assert (c.robot[..., 0] != c_plain.robot[..., 0]).any()
    assert torch.equal(c.robot[..., 1:], c_plain.robot[..., 1:])
    d = geo.goal_distances(sim, st, st.robot_pos[:, None])
    assert np.allclose(d[:, 0], node, atol=1e-4)
    # Open space: the straight line.
    assert geo.goal_distances(Simulator(CROWD, 1), st, st.robot_pos[:, None]) is None


def test_true_futures_are_the_positions_the_env_reaches():
    """The ``true_futures`` diagnostic: each visible pedestrian's futures are where the env puts
    it over the next steps, whatever the robot does; without ``bind_env`` it refuses."""
    from heronav.envs import HeroNavVectorEnv

    cfg = LAYOUT.replace(action="continuous")
    model = HeroModel(HeroConfig(), cfg)
    pol = HeroPolicy(model, cfg, true_futures=True)
    venv = HeroNavVectorEnv(8, cfg)
    pol.bind_env(venv)  # before the first reset, as the evaluation runner does
    venv.reset(seed=5)
    with pytest.raises(ValueError, match="bind_env"):
        HeroPolicy(model, cfg, true_futures=True).observe(venv.sim, venv.state)
    o = pol.observe(venv.sim, venv.state)
    mask = o.current.mask.numpy()
    order = np.argsort(~venv.observer.visible(venv.state), axis=1, kind="stable")
    steps = o.futures.shape[2] - 1
    reached = []
    ended = np.zeros(8, dtype=bool)
    rng = np.random.default_rng(0)
    for _ in range(steps):  # the robot moves at random
        _, _, term, trunc, _ = venv.step(rng.uniform(-0.5, 0.5, (8, 2)).astype(np.float32))
        reached.append(venv.state.ped_pos.copy())
        ended |= term | trunc
    want = np.stack(reached, axis=2)  # (E, N, steps, 2)
    n_checked = 0
    for e in np.flatnonzero(~ended):
        for s in range(mask.shape[1]):
            if mask[e, s]:
                i = order[e, s]
                got = o.futures[e, s, 1:].numpy()
                np.testing.assert_allclose(got, want[e, i].astype(np.float32), atol=1e-6)
                n_checked += 1
    assert n_checked >= 3


# ---------------------------------------------------------------- HERO+ (search_depth > 1)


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
    pol.model.value = _KnownValue()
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
