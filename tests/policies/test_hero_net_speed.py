"""The value network's fast paths against a plain reference of Eq. 7, 9, 10 (paper section 5.2).

The reference is written here with the modules' parameters and no tricks: the embeddings and
GCN layers one after the other with a masked max pooling, ``F.grid_sample`` of every decoder
level, the fusion layer on the concatenated channels and ``nn.GRUCell`` with the env's state
repeated for every candidate. The network (folded linear maps, hidden pedestrians dropped,
bilinear kernel, GRU's hidden products once per env, groups of envs) must match it in values,
GRU states and gradients.
"""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from heronav.policies import hero_net
from heronav.policies.hero_net import Candidates, HeroNetConfig, HeroValueNet, SocialChannel

ATOL = 1e-5


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One intra-op thread (as the lookahead runs): the nets are small, the machine shared."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _ref_social(s: SocialChannel, robot, humans, node_pos, mask, adj=None):
    a = s.adjacency(node_pos, mask) if adj is None else adj
    h = torch.cat((s.embed_robot(robot).unsqueeze(-2), s.embed_human(humans)), dim=-2)
    for lin in s.gcn:
        h = torch.relu(a @ lin(h))
    hum = h[..., 1:, :].masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(dim=-2)
    pooled = torch.where(mask.any(-1, keepdim=True), hum, torch.zeros_like(hum))
    return s.out(torch.cat((h[..., 0, :], pooled), dim=-1))


def _ref_map(m, feats, offset, angle):
    b, a = angle.shape
    cos, sin = torch.cos(angle), torch.sin(angle)
    u, v = m.grid_uv[..., 0] * m.sample_m, m.grid_uv[..., 1] * m.sample_m
    x = offset[..., 0, None, None] + cos[..., None, None] * u - sin[..., None, None] * v
    y = offset[..., 1, None, None] + sin[..., None, None] * u + cos[..., None, None] * v
    grid = torch.stack((x, y), dim=-1) * (2.0 / m.window_m)
    g = grid.shape[2]
    grid = grid.reshape(b, a * g, g, 2)
    parts = [
        F.grid_sample(f, grid, mode="bilinear", padding_mode="border", align_corners=False)
        .reshape(b, f.shape[1], a, g * g)
        .permute(0, 2, 1, 3)
        .reshape(b, a, -1)
        for f in feats
    ]
    return m.mlp(torch.cat(parts, dim=-1))


def _ref_forward(net: HeroValueNet, c: Candidates, h, feats):
    b, a = c.angle.shape
    mask = c.mask.unsqueeze(1).expand(b, a, c.mask.shape[-1])
    parts = [_ref_social(net.social, c.robot, c.humans, c.node_pos, mask, c.adj)]
    if net.map is not None:
        parts.append(_ref_map(net.map, feats, c.offset, c.angle))
    x = torch.relu(net.fuse(torch.cat(parts, dim=-1)))
    if not net.cfg.recurrent:
        h = torch.zeros_like(h)
    h0 = h.unsqueeze(1).expand(b, a, h.shape[-1]).reshape(b * a, -1)
    hh = net.gru(x.reshape(b * a, -1), h0).view(b, a, -1)
    return net.head(hh).squeeze(-1), hh


def _states(g, cfg, b, a, mask, maps, goal_rel, with_adj):
    n = mask.shape[1]
    node_pos = torch.randn(b, a, n + 1, 2, generator=g) * 2.0
    node_pos[..., 0, :] = 0.0
    c = Candidates(
        robot=torch.randn(b, a, 8, generator=g),
        humans=torch.randn(b, a, n, cfg.human_features, generator=g),
        node_pos=node_pos,
        mask=mask,
        # Some poses near and beyond the window's edge (border padding of the samples).
        offset=torch.randn(b, a, 2, generator=g) * 1.5,
        angle=torch.randn(b, a, generator=g) * 3.0,
        goal_rel=goal_rel,
        maps=maps,
    )
    if with_adj:
        c.adj = SocialChannel.adjacency(node_pos, mask.unsqueeze(1).expand(b, a, n))
    return c


def _setup(map_ch, recurrent, b, n, seed=0):
    torch.manual_seed(seed)
    g = torch.Generator().manual_seed(seed + 1)
    cfg = HeroNetConfig(recurrent=recurrent)
    net = HeroValueNet(cfg, map_ch=map_ch, window_m=7.2, sample_m=6.4)
    mask = torch.rand(b, n, generator=g) < 0.5
    mask[0] = False  # no visible pedestrian
    mask[1] = True  # all visible
    mask[2, : n // 2] = True  # visible first, the rest hidden (the policy's order)
    mask[2, n // 2 :] = False
    maps = (torch.rand(b, 16, 36, 36, generator=g) < 0.2).to(torch.uint8) if map_ch else None
    goal_rel = torch.randn(b, 2, generator=g) * 3.0
    return cfg, net, g, mask, maps, goal_rel


@pytest.mark.parametrize("map_ch", [16, 0])
@pytest.mark.parametrize("recurrent", [True, False])
@pytest.mark.parametrize("with_adj", [True, False])
def test_lookahead_and_forward_equal_the_reference(map_ch, recurrent, with_adj):
    b, n, a = 16, 7, 126  # 16 x 127 states: more than one group of envs
    cfg, net, g, mask, maps, goal_rel = _setup(map_ch, recurrent, b, n)
    cur = _states(g, cfg, b, 1, mask, maps, goal_rel, with_adj)
    cand = _states(g, cfg, b, a, mask, maps, goal_rel, with_adj)
    h = torch.randn(b, net.hidden_size, generator=g)
    with torch.inference_mode():
        feats = net.encode(cur)
        h_now, v = net.lookahead(cur, cand, h, feats)
        _, h_ref = _ref_forward(net, cur, h, feats)
        v_ref, hh_ref = _ref_forward(net, cand, h_ref[:, 0], feats)
        assert torch.allclose(h_now, h_ref[:, 0], atol=ATOL), (h_now - h_ref[:, 0]).abs().max()
        assert torch.allclose(v, v_ref, atol=ATOL), (v - v_ref).abs().max()
        v1, hh = net(cand, h_ref[:, 0], feats)
        assert torch.allclose(v1, v_ref, atol=ATOL) and torch.allclose(hh, hh_ref, atol=ATOL)
        v0, _ = net(cur, h)  # A = 1, the map features computed inside
        assert torch.allclose(v0, _ref_forward(net, cur, h, feats)[0], atol=ATOL)


@pytest.mark.parametrize("chunk", [1, 50, 10**6])
def test_groups_of_envs_and_dropped_slots_do_not_change_the_values(monkeypatch, chunk):
    """One env per group, a few, or all in one; every slot hidden in some groups."""
    b, n, a = 6, 5, 9
    cfg, net, g, mask, maps, goal_rel = _setup(16, True, b, n, seed=3)
    mask[3] = torch.tensor([False, False, False, False, True])  # a visible last slot
    cand = _states(g, cfg, b, a, mask, maps, goal_rel, True)
    h = torch.randn(b, net.hidden_size, generator=g)
    monkeypatch.setattr(hero_net, "CHUNK_STATES", chunk)
    with torch.no_grad():
        feats = net.encode(cand)
        v, hh = net(cand, h, feats)
        v_ref, hh_ref = _ref_forward(net, cand, h, feats)
    assert torch.allclose(v, v_ref, atol=ATOL) and torch.allclose(hh, hh_ref, atol=ATOL)


@pytest.mark.parametrize("map_ch", [16, 0])
@pytest.mark.parametrize("chunk", [None, 3])
def test_gradients_equal_the_reference(monkeypatch, map_ch, chunk):
    """The training step's forward (A = 1): every parameter's gradient as the reference's,
    in one group of envs or several."""
    if chunk is not None:
        monkeypatch.setattr(hero_net, "CHUNK_STATES", chunk)
    b, n = 8, 4
    cfg, net, g, mask, maps, goal_rel = _setup(map_ch, True, b, n, seed=5)
    c = _states(g, cfg, b, 1, mask, maps, goal_rel, False)
    h = torch.randn(b, net.hidden_size, generator=g)
    grads = []
    for fwd in (lambda: net(c, h), lambda: _ref_forward(net, c, h, net.encode(c))):
        net.zero_grad()
        v, hh = fwd()
        (v.square().sum() + hh.sin().sum()).backward()
        grads.append({k: p.grad.clone() for k, p in net.named_parameters() if p.grad is not None})
    assert grads[0].keys() == grads[1].keys() and len(grads[0]) > 0
    for k in grads[0]:
        assert torch.allclose(grads[0][k], grads[1][k], rtol=1e-4, atol=1e-5), k


def test_bilinear_kernel_equals_grid_sample_with_border_padding():
    """Values and input gradients, points inside, on the edges and outside of non-square
    levels."""
    g = torch.Generator().manual_seed(7)
    b, a, p, ch = 3, 4, 6, 5
    dims = ((2, 3), (4, 4), (7, 5))
    feats = [torch.randn(b, ch, hh, ww, generator=g, requires_grad=True) for hh, ww in dims]
    gx = torch.rand(b, a, p, generator=g) * 3.0 - 1.5
    gy = torch.rand(b, a, p, generator=g) * 3.0 - 1.5
    gx[0, 0, :3] = torch.tensor([-1.0, 1.0, 0.0])
    gy[0, 0, :3] = torch.tensor([1.0, -1.0, 0.0])
    table = torch.cat([f.flatten(2) for f in feats], dim=2).transpose(1, 2).contiguous()
    got = hero_net._BilinearSample.apply(table, gx, gy, dims)  # [B, A, L, P, C]
    grid = torch.stack((gx, gy), dim=-1)  # [B, A, P, 2]: rows A, columns P
    want = torch.stack(
        [
            F.grid_sample(f, grid, mode="bilinear", padding_mode="border", align_corners=False)
            for f in feats
        ],
        dim=2,
    ).permute(0, 3, 2, 4, 1)  # [B, C, L, A, P] -> [B, A, L, P, C]
    assert got.shape == want.shape
    assert torch.allclose(got, want, atol=1e-5), (got - want).abs().max()
    # The same by grid_sample (where the tensors are not on the CPU).
    assert torch.allclose(hero_net._grid_sample_levels(feats, gx, gy), want, atol=1e-6)
    w = torch.randn(want.shape, generator=g)
    grads = [torch.autograd.grad((out * w).sum(), feats) for out in (got, want)]
    for g0, g1 in zip(*grads, strict=True):
        assert torch.allclose(g0, g1, atol=1e-5), (g0 - g1).abs().max()
