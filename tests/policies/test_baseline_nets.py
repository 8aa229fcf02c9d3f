"""The networks of the learned baselines RGL, SG-D3QN and IR-RE3 (notes baselines.md 3.2-3.4)."""

from __future__ import annotations

import math

import pytest
import torch

from heronav.common.config import ConfigError
from heronav.policies.ir_re3 import RandomEncoder, re3_intrinsic_reward
from heronav.policies.rgl import RelationalGraph, RGLNetConfig, RGLStatePredictor, RGLValueNet
from heronav.policies.sg_d3qn import (
    DuelingQNet,
    GraphAttention,
    SGD3QNNetConfig,
    SGD3QNStatePredictor,
)

N = 6
LEADS = [(4,), (3, 5)]


def _inputs(lead: tuple[int, ...], n: int = N, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    robot = torch.randn(*lead, 9, generator=g)
    humans = torch.randn(*lead, n, 5, generator=g)
    mask = torch.rand(*lead, n, generator=g) < 0.6
    if n:
        mask[..., 0] = True  # at least one visible pedestrian
        mask[..., -1] = False  # and one masked
    return robot, humans, mask


def _value_nets(map_features: int = 0):
    torch.manual_seed(0)
    return {
        "rgl": RGLValueNet(map_features=map_features),
        "sgd3qn": DuelingQNet(map_features=map_features),
    }


def _predictors():
    torch.manual_seed(0)
    return {"rgl": RGLStatePredictor(), "sgd3qn": SGD3QNStatePredictor()}


def _all_nets():
    return {**_value_nets(), **{f"{k}_sp": v for k, v in _predictors().items()}}


def _expected_shape(name: str, lead: tuple[int, ...], n: int = N) -> tuple[int, ...]:
    if name == "rgl":
        return lead
    if name == "sgd3qn":
        return (*lead, 126)
    return (*lead, n, 5)


@pytest.mark.parametrize("lead", LEADS)
def test_output_shapes_over_leading_dims(lead):
    robot, humans, mask = _inputs(lead)
    for name, net in _all_nets().items():
        out = net(robot, humans, mask)
        assert out.shape == _expected_shape(name, lead), name
        assert torch.isfinite(out).all(), name
    enc = RandomEncoder()
    assert enc(robot, humans, mask).shape == (*lead, 128)


def test_leading_dims_broadcast_like_candidates():
    """Per-candidate robot states [B, A, 9] against one set of humans [B, 1, N, 5]."""
    robot, humans, mask = _inputs((2, 5))
    humans1, mask1 = humans[:, :1], mask[:, :1]
    for name, net in _all_nets().items():
        a = net(robot, humans1, mask1)
        b = net(robot, humans1.expand(2, 5, N, 5), mask1.expand(2, 5, N))
        assert a.shape == _expected_shape(name, (2, 5)), name
        torch.testing.assert_close(a, b, rtol=0, atol=0)


@pytest.mark.parametrize("lead", LEADS)
def test_masked_slots_have_no_influence(lead):
    robot, humans, mask = _inputs(lead)
    changed = humans.clone()
    noise = 10 * torch.randn(changed.shape, generator=torch.Generator().manual_seed(7))
    changed[~mask] = noise[~mask]
    nan_filled = humans.masked_fill(~mask.unsqueeze(-1), float("nan"))
    nets = {**_all_nets(), "re3_encoder": RandomEncoder()}
    for name, net in nets.items():
        ref = net(robot, humans, mask)
        torch.testing.assert_close(net(robot, changed, mask), ref, rtol=0, atol=0, msg=name)
        torch.testing.assert_close(net(robot, nan_filled, mask), ref, rtol=0, atol=0, msg=name)
    for name, net in _predictors().items():
        out = net(robot, humans, mask)
        assert (out[~mask] == 0).all(), name


def test_masked_slot_equals_absent_pedestrian():
    """A masked slot is the same as the pedestrian not being there at all."""
    robot, humans, mask = _inputs((4,))
    mask[:, 1:] = True
    mask[:, 2] = False
    keep = [i for i in range(N) if i != 2]
    for name, net in _all_nets().items():
        full = net(robot, humans, mask)
        dropped = net(robot, humans[:, keep], mask[:, keep])
        if name.endswith("_sp"):
            full = full[:, keep]
        torch.testing.assert_close(full, dropped, rtol=1e-5, atol=1e-6, msg=name)


def test_no_pedestrians_and_all_masked():
    robot, humans, mask = _inputs((3,))
    empty_h, empty_m = humans[:, :0], mask[:, :0]
    all_masked = torch.zeros_like(mask)
    for name, net in _all_nets().items():
        out0 = net(robot, empty_h, empty_m)
        assert out0.shape == _expected_shape(name, (3,), n=0), name
        outm = net(robot, humans, all_masked)
        assert torch.isfinite(outm).all(), name
        if name.endswith("_sp"):
            assert (outm == 0).all(), name
        else:
            # all masked == nobody there
            torch.testing.assert_close(outm, out0, rtol=1e-5, atol=1e-6, msg=name)
    assert RandomEncoder()(robot, empty_h, empty_m).shape == (3, 128)


def test_permutation_invariance_and_equivariance():
    robot, humans, mask = _inputs((4,))
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    hp, mp = humans[:, perm], mask[:, perm]
    for name, net in _value_nets().items():
        torch.testing.assert_close(
            net(robot, hp, mp), net(robot, humans, mask), rtol=1e-5, atol=1e-5, msg=name
        )
    for name, net in _predictors().items():
        torch.testing.assert_close(
            net(robot, hp, mp), net(robot, humans, mask)[:, perm], rtol=1e-5, atol=1e-5, msg=name
        )


def test_rgl_adjacency_rows_sum_to_one_over_visible_nodes():
    torch.manual_seed(0)
    graph = RelationalGraph()
    robot, humans, mask = _inputs((3, 2))
    x, visible = graph.embed(robot, humans, mask)
    a = graph.adjacency(x, visible)
    assert a.shape == (3, 2, N + 1, N + 1)
    assert (a >= 0).all()
    rows = a.sum(dim=-1)
    torch.testing.assert_close(rows[visible], torch.ones_like(rows[visible]))
    assert (rows[~visible] == 0).all()
    # masked columns receive no weight
    assert (a.masked_select(~visible.unsqueeze(-2).expand_as(a)) == 0).all()
    # it is the plain softmax of X W_a X^T over the visible nodes
    b, c = 1, 0
    v = visible[b, c]
    xv = x[b, c][v]
    ref = torch.softmax(xv @ graph.w_a @ xv.T, dim=-1)
    torch.testing.assert_close(a[b, c][v][:, v], ref)


def test_rgl_graph_layers_by_hand():
    """H1 = ReLU(A X W1) + X, H2 = ReLU(A H1 W2) + H1 (RGL's skip connection)."""
    torch.manual_seed(1)
    graph = RelationalGraph()
    robot, humans, mask = _inputs((2,))
    mask[:] = True
    x, visible = graph.embed(robot, humans, mask)
    a = graph.adjacency(x, visible)
    h1 = torch.relu(a @ x @ graph.w1) + x
    h2 = torch.relu(a @ h1 @ graph.w2) + h1
    torch.testing.assert_close(graph(robot, humans, mask), h2)
    torch.manual_seed(1)
    plain = RelationalGraph(RGLNetConfig(skip_connection=False))
    h1 = torch.relu(a @ x @ plain.w1)
    torch.testing.assert_close(plain(robot, humans, mask), torch.relu(a @ h1 @ plain.w2))


def test_gat_adjacency_and_layer_by_hand():
    """Pedestrians do not aggregate from the robot; the pair MLP scores [x_i, x_j]."""
    torch.manual_seed(0)
    gat = GraphAttention()
    visible = torch.tensor([[True, True, False, True]])
    allowed = gat.adjacency(visible)[0]
    expected = torch.tensor(
        [
            [1, 1, 0, 1],
            [0, 1, 0, 1],
            [0, 0, 0, 0],
            [0, 1, 0, 1],
        ],
        dtype=torch.bool,
    )
    assert torch.equal(allowed, expected)
    # the factorised pair scoring equals the MLP on explicit concatenated pairs
    x = torch.randn(2, 4, 32)
    m = x.shape[1]
    pairs = torch.cat(
        (x.unsqueeze(2).expand(2, m, m, 32), x.unsqueeze(1).expand(2, m, m, 32)), dim=-1
    )
    layer = gat.gat0
    torch.testing.assert_close(layer.scores(x), layer.score(pairs).squeeze(-1))
    # the layer output for the full graph by hand
    full = GraphAttention.adjacency(torch.ones(2, m, dtype=torch.bool))
    e = torch.nn.functional.leaky_relu(layer.score(pairs).squeeze(-1), 0.04)
    e = e.masked_fill(~full, float("-inf"))
    torch.testing.assert_close(layer(x, full), torch.softmax(e, dim=-1) @ x)


def test_gat_output_is_h1_plus_h2_plus_x():
    torch.manual_seed(0)
    gat = GraphAttention()
    robot, humans, mask = _inputs((3,))
    mask[:] = True
    x = torch.cat((gat.w_r(robot).unsqueeze(-2), gat.w_h(humans)), dim=-2)
    allowed = gat.adjacency(torch.ones(3, N + 1, dtype=torch.bool))
    h1 = gat.gat0(x, allowed)
    h2 = gat.gat1(h1, allowed)
    torch.testing.assert_close(gat(robot, humans, mask), h1 + h2 + x)


@pytest.mark.parametrize("lead", LEADS)
def test_dueling_identity(lead):
    torch.manual_seed(0)
    net = DuelingQNet()
    robot, humans, mask = _inputs(lead)
    q = net(robot, humans, mask)
    v, a = net.streams(robot, humans, mask)
    assert v.shape == lead and a.shape == (*lead, 126)
    torch.testing.assert_close((q - v.unsqueeze(-1)).mean(-1), torch.zeros(lead), atol=1e-5, rtol=0)
    torch.testing.assert_close(
        q - q.mean(-1, keepdim=True), a - a.mean(-1, keepdim=True), atol=1e-5, rtol=1e-5
    )
    # each sample's Q is independent of the rest of its batch
    flat_r, flat_h, flat_m = (t.reshape(-1, *t.shape[len(lead) :]) for t in (robot, humans, mask))
    q_flat = net(flat_r, flat_h, flat_m)
    q_one = net(flat_r[:1], flat_h[:1], flat_m[:1])
    torch.testing.assert_close(q_one[0], q_flat[0], rtol=1e-5, atol=1e-6)


def test_n_actions_from_config():
    net = DuelingQNet(SGD3QNNetConfig(n_actions=81))
    robot, humans, mask = _inputs((2,))
    assert net(robot, humans, mask).shape == (2, 81)


@pytest.mark.parametrize("lead", LEADS)
def test_map_features_fusion(lead):
    robot, humans, mask = _inputs(lead)
    mf = torch.randn(*lead, 7)
    for name, net in _value_nets(map_features=7).items():
        out = net(robot, humans, mask, mf)
        assert out.shape == _expected_shape(name, lead), name
        assert not torch.equal(out, net(robot, humans, mask, mf + 1.0)), name
        with pytest.raises(ValueError, match="map_feat"):
            net(robot, humans, mask)
        with pytest.raises(ValueError, match="map_feat"):
            net(robot, humans, mask, mf[..., :5])
        with pytest.raises(ValueError, match="map_feat"):
            net(robot, humans, mask, torch.randn(9, 7))
    for net in _value_nets().values():
        with pytest.raises(ValueError, match="map_features=0"):
            net(robot, humans, mask, mf)


def test_bad_inputs_raise():
    net = RGLValueNet()
    robot, humans, mask = _inputs((2,))
    with pytest.raises(ValueError, match="robot"):
        net(robot[..., :8], humans, mask)
    with pytest.raises(ValueError, match="humans"):
        net(robot, humans[..., :4], mask)
    with pytest.raises(ValueError, match="bool"):
        net(robot, humans, mask.float())
    with pytest.raises(ValueError, match="mask"):
        net(robot, humans, mask[..., :3])
    with pytest.raises(ValueError, match="broadcast"):
        net(robot, humans[:1].expand(3, N, 5), mask[:1].expand(3, N))
    with pytest.raises(ConfigError):
        RGLNetConfig(x_dim=0)
    with pytest.raises(ConfigError):
        RGLNetConfig(value_hidden=(32, 0))


def test_rgl_value_head_sizes():
    net = RGLValueNet(map_features=3)
    linears = [m for m in net.value if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [
        (35, 32),
        (32, 100),
        (100, 100),
        (100, 1),
    ]
    sp = RGLStatePredictor()
    linears = [m for m in sp.motion if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(32, 64), (64, 5)]
    # the predictor's graph is its own
    assert sp.graph is not net.graph


def test_gradients_reach_every_trainable_parameter():
    robot, humans, mask = _inputs((4,))
    for name, net in _all_nets().items():
        net.zero_grad()
        net(robot, humans, mask).square().sum().backward()
        for pname, p in net.named_parameters():
            assert p.grad is not None and torch.isfinite(p.grad).all(), (name, pname)


def test_random_encoder_is_frozen_and_seeded():
    a, b, c = RandomEncoder(seed=3), RandomEncoder(seed=3), RandomEncoder(seed=4)
    assert sum(p.numel() for p in a.parameters()) > 0
    assert not any(p.requires_grad for p in a.parameters())
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)
    # the global RNG is untouched by the seeded construction
    torch.manual_seed(11)
    expected = torch.rand(3)
    torch.manual_seed(11)
    RandomEncoder(seed=5)
    assert torch.equal(torch.rand(3), expected)
    robot, humans, mask = _inputs((5,))
    torch.testing.assert_close(a(robot, humans, mask), b(robot, humans, mask), rtol=0, atol=0)
    assert not a(robot, humans, mask).requires_grad


def test_re3_matches_hand_computation():
    # points on a line: 0, 1, 3, 7, 15 (1-d embeddings padded to 2-d)
    xs = [0.0, 1.0, 3.0, 7.0, 15.0]
    e = torch.tensor([[x, 0.0] for x in xs])
    for k in (1, 2, 3):
        expected = []
        for i, xi in enumerate(xs):
            d = sorted(abs(xi - xj) for j, xj in enumerate(xs) if j != i)
            expected.append(0.1 * math.log(1.0 + d[k - 1]))
        torch.testing.assert_close(re3_intrinsic_reward(e, k=k), torch.tensor(expected))
    # k = 3 by hand: 0 -> {1, 3, 7}: 7; 1 -> {1, 2, 6}: 6; 3 -> {2, 3, 4}: 4;
    # 7 -> {4, 6, 7}: 7; 15 -> {8, 12, 14}: 14
    hand = 0.1 * torch.log1p(torch.tensor([7.0, 6.0, 4.0, 7.0, 14.0]))
    torch.testing.assert_close(re3_intrinsic_reward(e), hand)
    # beta scales it
    torch.testing.assert_close(re3_intrinsic_reward(e, beta=0.5), 5 * hand)
    # 2-d: a 3-4-5 triangle plus a far point, k = 1
    t = torch.tensor([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0], [30.0, 40.0]])
    d_far = math.hypot(30.0, 36.0)
    expected = torch.log1p(torch.tensor([3.0, 3.0, 4.0, d_far]))
    torch.testing.assert_close(re3_intrinsic_reward(t, k=1, beta=1.0), expected)


def test_re3_self_excluded_duplicates_counted():
    e = torch.tensor([[0.0], [0.0], [5.0]])
    r = re3_intrinsic_reward(e, k=1, beta=1.0)
    torch.testing.assert_close(r, torch.log1p(torch.tensor([0.0, 0.0, 5.0])))


def test_re3_bad_inputs():
    with pytest.raises(ValueError, match="nearest neighbour"):
        re3_intrinsic_reward(torch.randn(3, 4), k=3)
    with pytest.raises(ValueError, match="B, D"):
        re3_intrinsic_reward(torch.randn(3, 4, 2))
    with pytest.raises(ValueError, match="k"):
        re3_intrinsic_reward(torch.randn(5, 4), k=0)


def test_re3_on_random_encoder_batch():
    enc = RandomEncoder(seed=0)
    robot, humans, mask = _inputs((16,))
    r = re3_intrinsic_reward(enc(robot, humans, mask))
    assert r.shape == (16,) and (r > 0).all()
