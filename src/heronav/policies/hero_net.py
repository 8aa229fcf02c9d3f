"""The HERO dual-channel value network (paper section 5.2, Eq. 7, 9, 10).

* Socially aware channel (Eq. 7): the robot's features and the STGCN-predicted pedestrian
  states, embedded to a common width, through a two-layer GCN with ReLU over the graph of the
  robot and the visible pedestrians (adjacency ``D^-1/2 (A + I) D^-1/2`` of inverse distances,
  the predictor's Eq. 5 normalisation, :mod:`heronav.predict.graph`), then an MLP.
* Map channel (Eq. 9): a UNet over the map concatenated with the target embedding
  ``phi(O)`` (a learned 1 x 1 lift of the goal-vector field to ``C`` channels); the features of
  every decoder level, sampled on a grid around the (candidate) pose, concatenated into an MLP.
  The UNet runs once per env and decision over a window that covers every pose one action can
  reach; each action only samples it (DESIGN.md "Cost"; docs/decisions.md "Map channel").
* Fusion (Eq. 10): ``V = GRU(ReLU(W [F_sa, F_mg] + b))``, the GRU's hidden state carried along
  the episode (docs/decisions.md "GRU"), then a linear value head.

Every forward takes a candidate axis ``A`` (126 actions at decision time, 1 in training).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from numba import njit
from torch import nn

from heronav.common.config import ConfigBase, bounded
from heronav.policies.unet import UNet
from heronav.predict.graph import edge_weights, normalize_adjacency

MIN_EDGE_DISTANCE_M: float = 0.1
"""Lower clamp of the distances in the social graph's inverse-distance weights."""

ROBOT_FEATURES: int = 8
"""Robot node inputs: goal distance, goal-frame velocity (2), v_p, radius, elapsed fraction,
goal-frame heading (cos, sin)."""


@dataclass(frozen=True)
class HeroNetConfig(ConfigBase):
    """Sizes of the value network (section 5.2)."""

    horizon: int = bounded(4, 1)
    """Predicted future positions per pedestrian in its node (steps of the env)."""
    social_width: int = bounded(64, 4)
    """Width of the node embeddings and both GCN layers."""
    map_channel: bool = True
    """Use the map channel (Eq. 9); False leaves only the social channel (an ablation)."""
    map_embed: int = bounded(8, 1)
    """The map and the target embedding are mixed to this many channels (1 x 1 convolution,
    a learned category embedding) before the UNet."""
    map_widths: tuple[int, ...] = (8, 16, 16)
    """UNet channels per level, finest first."""
    map_reduce: int = bounded(8, 1)
    """Each decoder level is reduced to this many channels (1 x 1 convolution) before sampling."""
    sample_points: int = bounded(5, 1)
    """Map features are sampled on this many points per side around the pose."""
    feature_width: int = bounded(64, 4)
    """Width of F_sa, F_mg, the fused features and the GRU."""
    recurrent: bool = True
    """Carry the GRU state along the episode (False: a fresh zero state at every step)."""

    @property
    def human_features(self) -> int:
        """Pedestrian node inputs: positions now and ``horizon`` ahead, surface gap, radius."""
        return 2 * (self.horizon + 1) + 2


def _mlp(*sizes: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class SocialChannel(nn.Module):
    """Eq. 7: ``F_sa = MLP(ReLU(GCN^(2)(ReLU(GCN^(1)([f_r, f_h])))))``."""

    def __init__(self, cfg: HeroNetConfig) -> None:
        super().__init__()
        w = cfg.social_width
        self.embed_robot = _mlp(ROBOT_FEATURES, w, w)
        self.embed_human = _mlp(cfg.human_features, w, w)
        self.gcn = nn.ModuleList([nn.Linear(w, w), nn.Linear(w, w)])
        self.out = _mlp(2 * w, cfg.feature_width, cfg.feature_width)

    @staticmethod
    def adjacency(node_pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Normalised adjacency ``[..., N+1, N+1]`` over the robot (node 0) and the pedestrians.

        Edge weights ``1 / max(d_ij, 0.1 m)`` between visible nodes (:func:`edge_weights`), then
        ``D^-1/2 (A + I) D^-1/2`` (:func:`normalize_adjacency`, Eq. 5)."""
        robot = torch.ones_like(mask[..., :1])
        nodes = torch.cat((robot, mask), dim=-1)
        w = edge_weights(node_pos, mask=nodes, min_distance_m=MIN_EDGE_DISTANCE_M)
        return normalize_adjacency(w)

    def forward(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        node_pos: torch.Tensor,
        mask: torch.Tensor,
        adj: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``robot [..., 8]``, ``humans [..., N, F_h]``, ``node_pos [..., N+1, 2]``,
        ``mask [..., N]`` bool -> ``F_sa [..., feature_width]``; ``adj``: :meth:`adjacency`
        of the same nodes when already known (the lookahead computes it with the inputs)."""
        return self.out[2](self.mlp_hidden(robot, humans, node_pos, mask, adj))

    def mlp_hidden(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        node_pos: torch.Tensor,
        mask: torch.Tensor,
        adj: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """:meth:`forward` without the output MLP's last (linear) layer: its hidden layer
        ``[..., feature_width]``, which :class:`HeroValueNet` folds into the fusion layer."""
        a = self.adjacency(node_pos, mask) if adj is None else adj
        # A hidden pedestrian's node has no edges, only its self loop (a_jj = 1). Dropping that
        # loop too (zeroing its row) leaves every visible node's output as it was (no visible
        # row reads a hidden column) and makes the hidden nodes' outputs exactly 0 after each
        # ReLU. Since the outputs are >= 0, the max over all pedestrian nodes is then the max
        # over the visible ones, and 0 where none is visible: the masked max pooling without
        # a masked copy of the node features (the adjacency has N + 1 entries per node, the
        # features 64).
        vis = torch.cat((torch.ones_like(mask[..., :1]), mask), dim=-1).to(a.dtype)
        a = a * vis.unsqueeze(-1)
        # The embeddings' last layers and the first GCN layer's weight compose to one linear
        # map (no activation between them): W1 (A2 x + c2) + b1 = (W1 A2) x + (W1 c2 + b1).
        # Exactly the same function, one matrix product per node fewer.
        lin1 = self.gcn[0]
        z_r, z_h = (
            F.linear(
                emb[0](x).relu_(),
                lin1.weight @ emb[2].weight,
                lin1.weight @ emb[2].bias + lin1.bias,
            )
            for emb, x in ((self.embed_robot, robot), (self.embed_human, humans))
        )
        # A [z_r; z_h] as A[:, 1:] z_h + A[:, 0] z_r: the robot's column added to the product
        # in place instead of a concatenated copy of every node. In-place ReLUs: the products'
        # outputs are not needed for their gradients.
        h = torch.matmul(a[..., 1:], z_h).addcmul_(a[..., :1], z_r.unsqueeze(-2)).relu_()
        h = torch.matmul(a, self.gcn[1](h)).relu_()
        pooled = h[..., 1:, :].amax(dim=-2)
        # out[0] of [h_robot, pooled] as two products by the halves of its weight: no
        # concatenated copy (h_robot is a strided view of h).
        w = h.shape[-1]
        lin = self.out[0]
        flat = h.view(-1, h.shape[-2] * w)
        y = torch.addmm(lin.bias, flat[:, :w], lin.weight[:, :w].t())
        y = y.addmm_(pooled.view(-1, w), lin.weight[:, w:].t()).relu_()
        return y.view(*h.shape[:-2], -1)


class MapChannel(nn.Module):
    """Eq. 9: ``F_mg = MLP(cat(UNet([m_t, phi(O)])))``, sampled per candidate pose.

    Args:
        cfg: network sizes.
        in_ch: map channels ``C`` (16 categories for -l; 16 + explored + visited for -g).
        window_m: side of the map window given to :meth:`encode` (metres).
        sample_m: side of the square, centred on the pose and turned to the goal, on which the
            decoder features are sampled.
    """

    def __init__(self, cfg: HeroNetConfig, in_ch: int, *, window_m: float, sample_m: float) -> None:
        super().__init__()
        self.window_m = float(window_m)
        self.sample_m = float(sample_m)
        self.goal_embed = nn.Conv2d(3, in_ch, 1)
        self.embed = nn.Sequential(nn.Conv2d(2 * in_ch, cfg.map_embed, 1), nn.ReLU(inplace=True))
        self.unet = UNet(cfg.map_embed, widths=cfg.map_widths)
        g = cfg.sample_points
        u = (torch.arange(g, dtype=torch.float32) + 0.5) / g - 0.5
        self.register_buffer("grid_uv", torch.stack(torch.meshgrid(u, u, indexing="xy"), -1))
        self.reduce = nn.ModuleList(
            nn.Conv2d(w, cfg.map_reduce, 1) for w in self.unet.decoder_widths
        )
        n_in = g * g * cfg.map_reduce * len(self.unet.decoder_widths)
        self.mlp = _mlp(n_in, cfg.feature_width, cfg.feature_width)

    def goal_field(self, goal_rel: torch.Tensor, size: int) -> torch.Tensor:
        """``[B, 3, S, S]``: the vector from each cell centre to the goal (world axes, per
        window side) and its length, the input of the target embedding ``phi``."""
        s = self.window_m
        c = (torch.arange(size, dtype=goal_rel.dtype, device=goal_rel.device) + 0.5) / size - 0.5
        b = goal_rel.shape[0]
        dx = (goal_rel[:, 0, None, None] / s - c[None, None, :]).expand(b, size, size)
        dy = (goal_rel[:, 1, None, None] / s - c[None, :, None]).expand(b, size, size)
        return torch.stack((dx, dy, torch.sqrt(dx * dx + dy * dy)), dim=1)

    def encode(self, maps: torch.Tensor, goal_rel: torch.Tensor) -> list[torch.Tensor]:
        """UNet decoder features of ``maps [B, C, S, S]`` (rows: +y, columns: +x, centred on the
        robot) with the goal ``goal_rel [B, 2]`` (metres from the window centre).

        The first layer is ``ReLU(W [m, phi(O)] + b)`` with the 1 x 1 lift
        ``phi(O) = W_g O + b_g``. Both are linear with nothing between them, so they run as one
        1 x 1 convolution of ``[m, O]`` by ``[W_m, W_phi W_g]`` with bias ``W_phi b_g + b``: the
        same function (to float rounding) and parameters, without the ``C``-channel ``phi``
        tensor, and its input needs no gradient. The UNet runs channels-last (CPU convolution
        and pooling kernels are several times faster in that layout at these sizes). Each decoder
        level is then reduced (1 x 1) and averaged over the 3 x 3 cells inside the window."""
        x = maps.float()
        bsz, c, size = x.shape[0], x.shape[1], x.shape[-1]
        # ``embed`` keeps its (conv, ReLU) layout for the checkpoints' parameter names; only
        # its convolution's parameters are read here.
        w_e, b_e = self.embed[0].weight[:, :, 0, 0], self.embed[0].bias
        w_m, w_phi = w_e[:, :c], w_e[:, c:]
        w = torch.cat((w_m, w_phi @ self.goal_embed.weight[:, :, 0, 0]), dim=1)
        b = torch.addmv(b_e, w_phi, self.goal_embed.bias)
        inp = torch.cat((x, self.goal_field(goal_rel.to(x.dtype), size)), dim=1)
        # The 1 x 1 convolution as one product over the cells, [B, S*S, C+3] @ [C+3, E]: its
        # [B, S*S, E] result is the channels-last layout of [B, E, S, S], with no copy.
        z = torch.relu(torch.matmul(inp.view(bsz, c + 3, -1).transpose(1, 2), w.t()) + b)
        feats = self.unet(z.view(bsz, size, size, -1).permute(0, 3, 1, 2))
        return [
            F.avg_pool2d(red(f), 3, stride=1, padding=1, count_include_pad=False)
            for red, f in zip(self.reduce, feats, strict=True)
        ]

    def sample(
        self, feats: list[torch.Tensor], offset: torch.Tensor, angle: torch.Tensor
    ) -> torch.Tensor:
        """``F_mg [B, A, feature_width]`` at candidate poses ``offset [B, A, 2]`` (metres from the
        window centre) with the goal frames' angles ``angle [B, A]``: every decoder level
        sampled bilinearly (border padding; ``F.grid_sample`` with ``align_corners=False``) on
        the ``G x G`` grid, then the MLP."""
        return self.mlp[2](self.mlp_hidden(feats, offset, angle))

    def mlp_hidden(
        self, feats: list[torch.Tensor], offset: torch.Tensor, angle: torch.Tensor
    ) -> torch.Tensor:
        """:meth:`sample` without the MLP's last (linear) layer: its hidden layer
        ``[B, A, feature_width]``, which :class:`HeroValueNet` folds into the fusion layer."""
        b, a = angle.shape
        cos, sin = torch.cos(angle), torch.sin(angle)
        u, v = self.grid_uv[..., 0] * self.sample_m, self.grid_uv[..., 1] * self.sample_m
        x = offset[..., 0, None, None] + cos[..., None, None] * u - sin[..., None, None] * v
        y = offset[..., 1, None, None] + sin[..., None, None] * u + cos[..., None, None] * v
        n_lvl, ch, p = len(feats), feats[0].shape[1], self.grid_uv.shape[0] ** 2
        scale = 2.0 / self.window_m
        gx, gy = (x * scale).reshape(b, a, p), (y * scale).reshape(b, a, p)
        if gx.device.type == "cpu":
            # Every level in one channels-last table [B, sum H W, C] (a few kB), sampled by
            # one kernel: the per-point coordinate work is done once per level and env, the
            # result is already in the MLP's row layout (no per-level outputs, permutes and
            # concatenation): several times faster than grid_sample on a CPU core.
            table = torch.cat([f.flatten(2) for f in feats], dim=2).transpose(1, 2).contiguous()
            samples = _BilinearSample.apply(table, gx, gy, tuple(f.shape[-2:] for f in feats))
        else:  # the kernel is CPU code; a GPU (training) samples with grid_sample
            samples = _grid_sample_levels(feats, gx, gy)
        # The samples are ordered (level, point, channel); the MLP's first layer reads
        # (level, channel, point) (grid_sample's layout): its weight's columns are permuted to
        # match, the same parameters and the same function.
        lin = self.mlp[0]
        w0 = lin.weight.view(-1, n_lvl, ch, p).transpose(2, 3).reshape(lin.weight.shape[0], -1)
        out = torch.addmm(lin.bias, samples.reshape(b * a, -1), w0.t()).relu_()
        return out.view(b, a, -1)


def _grid_sample_levels(
    feats: list[torch.Tensor], gx: torch.Tensor, gy: torch.Tensor
) -> torch.Tensor:
    """:class:`_BilinearSample` by ``F.grid_sample``: every level of ``feats [B, C, H, W]``
    at the points ``gx, gy [B, A, P]`` -> ``[B, A, L, P, C]``."""
    grid = torch.stack((gx, gy), dim=-1)  # [B, A, P, 2]: A rows of P points
    return torch.stack(
        [
            F.grid_sample(f, grid, mode="bilinear", padding_mode="border", align_corners=False)
            for f in feats
        ],
        dim=2,
    ).permute(0, 3, 2, 4, 1)  # [B, C, L, A, P] -> [B, A, L, P, C]


@njit(cache=True, error_model="numpy")
def _bilinear_corners(gx, gy, hgt, wid, start, r0, r1, dx, wx, wy):
    """Border-padded bilinear taps of the points ``gx, gy [Q]`` (normalised to [-1, 1]) on a
    level of ``hgt x wid`` cells whose rows start at ``start`` of the table: the top-left and
    bottom-left rows ``r0, r1``, the column step ``dx`` (0 on the last column) and the
    fractions ``wx, wy``, as ``F.grid_sample`` (``align_corners=False``) forms them:
    ``ix = (g + 1) W/2 - 1/2`` clamped to ``[0, W - 1]``, weights ``1 - f`` and ``f``."""
    one, half, zero = np.float32(1.0), np.float32(0.5), np.float32(0.0)
    hf, wf = np.float32(hgt), np.float32(wid)
    for q in range(gx.shape[0]):
        ix = min(max((gx[q] + one) * (wf * half) - half, zero), wf - one)
        iy = min(max((gy[q] + one) * (hf * half) - half, zero), hf - one)
        x0, y0 = np.floor(ix), np.floor(iy)
        wx[q], wy[q] = ix - x0, iy - y0
        # A NaN point (no such input in the network) samples NaN from cell 0, never outside
        # the table.
        x0 = x0 if x0 >= zero else zero
        y0 = y0 if y0 >= zero else zero
        xi, yi = np.int64(x0), np.int64(y0)
        r0[q] = start + yi * wid + xi
        r1[q] = start + min(yi + 1, hgt - 1) * wid + xi
        dx[q] = min(xi + 1, wid - 1) - xi


@njit(cache=True, error_model="numpy")
def _bilinear_kernel(table, gx, gy, hgt, wid, start, out, grad):
    """``out [B, A, L, P, C]`` = the bilinear samples of ``table [B, R, C]`` at the points
    ``gx, gy [B, A, P]`` on each level (``grad=False``); with ``grad=True`` the adjoint:
    ``out`` is the gradient of the samples, and ``table`` (zeroed by the caller) receives
    the gradient of the table. One pass of coordinates per env and level, then the taps
    (nw, ne, sw, se, summed in grid_sample's order)."""
    n_env, n_cand, n_pt = gx.shape
    n_ch, nq = table.shape[2], n_cand * n_pt
    r0, r1, dx = np.empty(nq, np.int64), np.empty(nq, np.int64), np.empty(nq, np.int64)
    wx, wy = np.empty(nq, gx.dtype), np.empty(nq, gx.dtype)
    one = np.float32(1.0)
    for b in range(n_env):
        tb, ob = table[b], out[b]
        for lvl in range(start.shape[0]):
            _bilinear_corners(
                gx[b].reshape(-1), gy[b].reshape(-1), hgt[lvl], wid[lvl], start[lvl],
                r0, r1, dx, wx, wy,
            )  # fmt: skip
            for a in range(n_cand):
                for p in range(n_pt):
                    q = a * n_pt + p
                    fx, fy = wx[q], wy[q]
                    nw, ne, sw, se = (
                        (one - fy) * (one - fx),
                        (one - fy) * fx,
                        fy * (one - fx),
                        fy * fx,
                    )
                    i0, i1, d = r0[q], r1[q], dx[q]
                    o = ob[a, lvl, p]
                    if grad:
                        for c in range(n_ch):
                            tb[i0, c] += nw * o[c]
                            tb[i0 + d, c] += ne * o[c]
                            tb[i1, c] += sw * o[c]
                            tb[i1 + d, c] += se * o[c]
                    else:
                        for c in range(n_ch):
                            o[c] = (
                                tb[i0, c] * nw
                                + tb[i0 + d, c] * ne
                                + tb[i1, c] * sw
                                + tb[i1 + d, c] * se
                            )


class _BilinearSample(torch.autograd.Function):
    """``F.grid_sample`` (bilinear, border padding, ``align_corners=False``) of every level of
    a channels-last table ``[B, R, C]`` (the levels' ``H x W`` cells one after the other) at
    the points ``gx, gy [B, A, P]`` -> ``[B, A, L, P, C]``, differentiable in the table (the
    points are inputs of the network, no gradient flows to them)."""

    @staticmethod
    def forward(ctx, table, gx, gy, dims):
        hgt = np.array([d[0] for d in dims], dtype=np.int64)
        wid = np.array([d[1] for d in dims], dtype=np.int64)
        start = np.concatenate(([0], np.cumsum(hgt * wid)[:-1])).astype(np.int64)
        if int((hgt * wid).sum()) != table.shape[1]:
            raise ValueError(f"table: {table.shape[1]} rows for levels of {dims}")
        gx, gy = gx.detach().contiguous(), gy.detach().contiguous()
        b, a, p = gx.shape
        out = table.new_empty(b, a, len(dims), p, table.shape[2])
        _bilinear_kernel(
            table.detach().contiguous().numpy(), gx.numpy(), gy.numpy(), hgt, wid, start,
            out.numpy(), False,
        )  # fmt: skip
        ctx.save_for_backward(gx, gy)
        ctx.geometry = (hgt, wid, start, table.shape)
        return out

    @staticmethod
    def backward(ctx, grad_out):
        gx, gy = ctx.saved_tensors
        hgt, wid, start, shape = ctx.geometry
        grad = grad_out.new_zeros(shape)
        _bilinear_kernel(
            grad.numpy(), gx.numpy(), gy.numpy(), hgt, wid, start,
            grad_out.detach().contiguous().numpy(), True,
        )  # fmt: skip
        return grad, None, None, None


@dataclass
class Candidates:
    """Network inputs of ``A`` candidate states per env (raw features, no learned part).

    Attributes:
        robot: ``[B, A, 8]`` robot node inputs (:data:`ROBOT_FEATURES`).
        humans: ``[B, A, N, F_h]`` pedestrian node inputs.
        node_pos: ``[B, A, N+1, 2]`` node positions relative to the robot (adjacency).
        mask: ``[B, N]`` bool, visible pedestrians.
        offset: ``[B, A, 2]`` candidate pose relative to the map window centre (metres).
        angle: ``[B, A]`` goal-frame angle at the candidate pose.
        goal_rel: ``[B, 2]`` goal relative to the map window centre (metres).
        maps: ``[B, C, S, S]`` the map window (0/1 floats or uint8), or None.
        adj: ``[B, A, N+1, N+1]`` the social graph's :meth:`SocialChannel.adjacency`, or None
            (then computed from ``node_pos`` and ``mask``).
    """

    robot: torch.Tensor
    humans: torch.Tensor
    node_pos: torch.Tensor
    mask: torch.Tensor
    offset: torch.Tensor
    angle: torch.Tensor
    goal_rel: torch.Tensor
    maps: torch.Tensor | None
    adj: torch.Tensor | None = None


CHUNK_STATES: int = 1024
""":class:`HeroValueNet` runs over groups of envs of about this many candidate states (a
speed setting: the values do not depend on it)."""


def _env_groups(mask: torch.Tensor, n_states: int) -> list[tuple[torch.Tensor | None, int]]:
    """Groups of envs of about :data:`CHUNK_STATES` states (``n_states`` per env), each with
    the pedestrian slots that one of its envs uses (``mask [B, N]``: up to its last visible
    one, at least one slot): ``(env indices, or None for all in order; slots)``.

    A hidden pedestrian changes no value (:meth:`SocialChannel.mlp_hidden`), so a group drops
    the slots after its envs' last visible ones; the envs are sorted by that count, so that
    few groups need every slot. The groups also keep every temporary small (2.5 MB at most
    at 1024 states): each stays in the CPU's caches and is reused by the next group's
    instead of being returned to the OS and faulted in again on every call."""
    b, n = mask.shape
    if n == 0:
        return [(None, 0)]
    slot = torch.arange(1, n + 1, device=mask.device)
    used = torch.where(mask, slot, 0).amax(-1).clamp_min(1)
    groups = max(1, min(b, round(b * n_states / CHUNK_STATES)))
    if groups == 1:
        return [(None, int(used.max()))]
    order = torch.argsort(used, stable=True)
    return [(idx, int(used[idx].max())) for idx in order.tensor_split(groups)]


def _take(t: torch.Tensor | None, envs: torch.Tensor | None) -> torch.Tensor | None:
    return t if t is None or envs is None else t.index_select(0, envs)


def _slots(c: Candidates, envs: torch.Tensor | None, k: int) -> Candidates:
    """``c`` of the envs ``envs`` (all: None) with only the first ``k`` pedestrian slots (the
    map window is left out: the map features are given instead)."""
    return Candidates(
        robot=_take(c.robot, envs),
        humans=_take(c.humans, envs)[:, :, :k],
        node_pos=_take(c.node_pos, envs)[:, :, : k + 1],
        mask=_take(c.mask, envs)[:, :k],
        offset=_take(c.offset, envs),
        angle=_take(c.angle, envs),
        goal_rel=_take(c.goal_rel, envs),
        maps=None,
        adj=None if c.adj is None else _take(c.adj, envs)[:, :, : k + 1, : k + 1],
    )


def _merge(
    outs: list[tuple[torch.Tensor, ...]], groups: list[tuple[torch.Tensor | None, int]]
) -> tuple[torch.Tensor, ...]:
    """The per-group outputs (env axis first) back in the envs' order."""
    if len(outs) == 1:
        return outs[0]
    envs = torch.cat([idx for idx, _ in groups if idx is not None])
    inv = torch.argsort(envs)
    return tuple(torch.cat(parts).index_select(0, inv) for parts in zip(*outs, strict=True))


class HeroValueNet(nn.Module):
    """``V(S') `` for candidate states (Eq. 10), with the recurrent state of the episode.

    Args:
        cfg: sizes.
        map_ch: map channels (0: no map channel).
        window_m: side of the map window (metres).
        sample_m: side of the sampling square of the map features (metres).
    """

    def __init__(
        self, cfg: HeroNetConfig, *, map_ch: int = 16, window_m: float = 7.2, sample_m: float = 6.4
    ) -> None:
        super().__init__()
        self.cfg = cfg
        self.social = SocialChannel(cfg)
        use_map = cfg.map_channel and map_ch > 0
        self.map = (
            MapChannel(cfg, map_ch, window_m=window_m, sample_m=sample_m) if use_map else None
        )
        w = cfg.feature_width
        self.fuse = nn.Linear(2 * w if use_map else w, w)
        self.gru = nn.GRUCell(w, w)
        self.head = nn.Linear(w, 1)

    @property
    def hidden_size(self) -> int:
        """Size of the GRU state."""
        return self.cfg.feature_width

    def encode(self, c: Candidates) -> list[torch.Tensor] | None:
        """The map channel's UNet features of ``c.maps`` (once per env; None without a map)."""
        if self.map is None:
            return None
        if c.maps is None:
            raise ValueError("Candidates.maps: the map channel needs a map window")
        return self.map.encode(c.maps, c.goal_rel)

    def forward(
        self, c: Candidates, h: torch.Tensor, feats: list[torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Values ``[B, A]`` and GRU states ``[B, A, H]`` of the candidates, from the episode's
        state ``h [B, H]`` (zeros at the start, or always with ``recurrent=False``); ``feats``:
        :meth:`encode` of the same window (computed here when omitted)."""
        if self.map is not None and feats is None:
            feats = self.encode(c)
        groups = _env_groups(c.mask, c.angle.shape[1])
        outs = []
        for envs, k in groups:
            sub = [_take(f, envs) for f in feats] if feats is not None else None
            hh = self._gru(self._gates_in(self._fused(_slots(c, envs, k), sub)), _take(h, envs))
            outs.append((self.head(hh).squeeze(-1), hh))
        v, hh = _merge(outs, groups)
        return v, hh

    def lookahead(
        self,
        cur: Candidates,
        cand: Candidates,
        h: torch.Tensor,
        feats: list[torch.Tensor] | None,
        *,
        states: bool = False,
    ) -> tuple[torch.Tensor, ...]:
        """One decision of Eq. 1: the GRU state after the observed state ``cur`` (``A = 1``)
        ``[B, H]``, and the values ``[B, A]`` of the candidates ``cand`` entered from it; with
        ``states``, also the candidates' GRU states ``[B, A, H]`` (a search's next level
        enters from them).

        Equal to ``forward(cur, h)`` then ``forward(cand, h_now)``, but the channels, the
        fusion and the GRU's input products run once over the ``1 + A`` states (the GRU steps
        stay in order)."""
        both = Candidates(
            robot=torch.cat((cur.robot, cand.robot), 1),
            humans=torch.cat((cur.humans, cand.humans), 1),
            node_pos=torch.cat((cur.node_pos, cand.node_pos), 1),
            mask=cand.mask,
            offset=torch.cat((cur.offset, cand.offset), 1),
            angle=torch.cat((cur.angle, cand.angle), 1),
            goal_rel=cand.goal_rel,
            maps=cand.maps,
            adj=None if cur.adj is None or cand.adj is None else torch.cat((cur.adj, cand.adj), 1),
        )
        if self.map is not None and feats is None:
            feats = self.encode(both)
        groups = _env_groups(both.mask, both.angle.shape[1])
        outs = []
        for envs, k in groups:
            sub = [_take(f, envs) for f in feats] if feats is not None else None
            gi = self._gates_in(self._fused(_slots(both, envs, k), sub))
            h_now = self._gru(gi[:, :1], _take(h, envs))[:, 0]
            hh = self._gru(gi[:, 1:], h_now)
            outs.append((h_now, self.head(hh).squeeze(-1), *((hh,) if states else ())))
        return _merge(outs, groups)

    def _fused(self, c: Candidates, feats: list[torch.Tensor] | None) -> torch.Tensor:
        """``ReLU(W [F_sa, F_mg] + b)`` ``[B, A, W]`` (Eq. 10 before the GRU); ``feats``: the
        map features of the same envs (None without the map channel).

        ``F_sa`` and ``F_mg`` both end in a linear layer (their MLPs' last), and ``W`` is
        linear in them: ``W_s (L_s y_s + c_s) + W_m (L_m y_m + c_m) + b`` is computed as
        ``(W_s L_s) y_s + (W_m L_m) y_m + (W_s c_s + W_m c_m + b)`` from the MLPs' hidden layers
        ``y_s``, ``y_m``: the same function and parameters, two products per state fewer and no
        concatenated copy."""
        b, a = c.angle.shape
        mask = c.mask.unsqueeze(1).expand(b, a, c.mask.shape[-1])
        w = self.cfg.feature_width
        wf, bias = self.fuse.weight, self.fuse.bias
        last = self.social.out[2]
        y = self.social.mlp_hidden(c.robot, c.humans, c.node_pos, mask, c.adj).view(b * a, -1)
        bias = torch.addmv(bias, wf[:, :w], last.bias)
        parts = [(y, wf[:, :w] @ last.weight)]
        if self.map is not None:
            assert feats is not None
            last = self.map.mlp[2]
            y = self.map.mlp_hidden(feats, c.offset, c.angle).view(b * a, -1)
            bias = torch.addmv(bias, wf[:, w:], last.bias)
            parts.append((y, wf[:, w:] @ last.weight))
        x = torch.addmm(bias, parts[0][0], parts[0][1].t())
        for y, wt in parts[1:]:
            x = x.addmm_(y, wt.t())
        return x.relu_().view(b, a, -1)

    def _gates_in(self, x: torch.Tensor) -> torch.Tensor:
        """The GRU's input products ``W_i x + b_i`` ``[B, A, 3H]`` (r, z, n) of ``x [B, A, W]``."""
        return F.linear(x, self.gru.weight_ih, self.gru.bias_ih)

    def _gru(self, gi: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """GRU step (``nn.GRUCell``'s equations and parameters) of every candidate ``[B, A, H]``
        from its input products ``gi [B, A, 3H]`` and the env's state ``h [B, H]``.

        Every candidate of an env enters from the same ``h``, so its products
        ``W_h h + b_h`` are computed once per env and broadcast over the candidates (GRUCell
        would repeat them ``A`` times). PyTorch's convention and evaluation order:
        ``r = s(i_r + h_r)``, ``z = s(i_z + h_z)``, ``n = tanh(i_n + r h_n)``,
        ``h' = (h - n) z + n``."""
        if not self.cfg.recurrent:
            h = torch.zeros_like(h)
        hs = self.hidden_size
        gh = F.linear(h, self.gru.weight_hh, self.gru.bias_hh).unsqueeze(1)  # [B, 1, 3H]
        rz = (gi[..., : 2 * hs] + gh[..., : 2 * hs]).sigmoid_()
        r, z = rz[..., :hs], rz[..., hs:]
        n = (r * gh[..., 2 * hs :]).add_(gi[..., 2 * hs :]).tanh_()
        return (h.unsqueeze(1) - n).mul_(z).add_(n)


__all__ = [
    "CHUNK_STATES",
    "MIN_EDGE_DISTANCE_M",
    "ROBOT_FEATURES",
    "Candidates",
    "HeroNetConfig",
    "HeroValueNet",
    "MapChannel",
    "SocialChannel",
]
