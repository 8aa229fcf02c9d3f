"""The STGCN trajectory predictor of paper section 5.1.

Per observed step a two-layer residual GCN over the pedestrians of the scene (Eq. 5), then a
causal dilated temporal convolution over the lambda encoded steps of each pedestrian (Eq. 6),
then a per-pedestrian head that outputs a bivariate Gaussian ``(mu_x, mu_y, sigma_x, sigma_y,
rho)`` over the displacement of each of the q future steps.

Nothing mixes pedestrians except the graph products, so permuting pedestrians permutes the
output and changes no pedestrian's prediction.
"""

from __future__ import annotations

import torch
from torch import nn

from heronav.predict.config import STGCNConfig
from heronav.predict.gaussian import RHO_LIMIT
from heronav.predict.graph import edge_weights, normalize_adjacency

LOG_SIGMA_MIN = -6.0
LOG_SIGMA_MAX = 3.0


def observed_displacements(obs: torch.Tensor) -> torch.Tensor:
    """Per-step displacements ``p_t - p_{t-1}`` of ``obs`` ``[..., T, 2]``; zero at ``t = 0``."""
    d = obs[..., 1:, :] - obs[..., :-1, :]
    return torch.cat((torch.zeros_like(obs[..., :1, :]), d), dim=-2)


class GCNLayer(nn.Module):
    """One residual layer of Eq. 5: ``G' = ReLU(A_norm G W) + R(G)``."""

    def __init__(self, in_ch: int, out_ch: int) -> None:
        super().__init__()
        self.weight = nn.Linear(in_ch, out_ch)
        self.res = nn.Identity() if in_ch == out_ch else nn.Linear(in_ch, out_ch, bias=False)

    def forward(self, h: torch.Tensor, a_norm: torch.Tensor) -> torch.Tensor:
        """``h`` ``[B, T, N, C]``, ``a_norm`` ``[B, T, N, N]`` -> ``[B, T, N, C']``."""
        return torch.relu(self.weight(a_norm @ h)) + self.res(h)


class TemporalLayer(nn.Module):
    """One residual causal dilated convolution of Eq. 6 over the time axis.

    ``y_t = ReLU(sum_k eta_k h_{t - (K - 1 - k) d} + b) + h_t``. The weights live in a
    ``Conv1d`` (its initialisation and layout); the product is one matmul over the K shifted
    copies, which is several times faster than ``conv1d`` for the short sequences used here.

    Args:
        ch: channels in and out.
        kernel: kernel size K.
        dilation: dilation d.
    """

    def __init__(self, ch: int, *, kernel: int, dilation: int) -> None:
        super().__init__()
        self.kernel = kernel
        self.dilation = dilation
        self.pad = (kernel - 1) * dilation
        self.conv = nn.Conv1d(ch, ch, kernel, dilation=dilation)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        """``h`` ``[M, T, C]`` -> ``[M, T, C]``; output step t sees steps <= t only."""
        t = h.shape[1]
        padded = nn.functional.pad(h, (0, 0, self.pad, 0))
        taps = [padded[:, k * self.dilation : k * self.dilation + t] for k in range(self.kernel)]
        w = self.conv.weight  # [C_out, C_in, K]
        w = w.permute(0, 2, 1).reshape(w.shape[0], -1)  # [C_out, K * C_in], tap-major
        return torch.relu(nn.functional.linear(torch.cat(taps, dim=-1), w, self.conv.bias)) + h


class STGCN(nn.Module):
    """Spatio-temporal graph network of section 5.1 (Eq. 5 GCN + Eq. 6 TCN + Gaussian head).

    Args:
        config: sizes and adjacency weighting; see :class:`STGCNConfig`.
    """

    def __init__(self, config: STGCNConfig | None = None) -> None:
        super().__init__()
        self.config = config or STGCNConfig()
        c = self.config
        chans = [2] + [c.hidden] * c.gcn_layers
        self.gcn = nn.ModuleList(GCNLayer(chans[i], chans[i + 1]) for i in range(c.gcn_layers))
        self.tcn = nn.ModuleList(
            TemporalLayer(c.hidden, kernel=c.tcn_kernel, dilation=d) for d in c.tcn_dilations
        )
        self.head = nn.Sequential(
            nn.Linear(c.hidden * c.obs_len, c.head_hidden),
            nn.ReLU(),
            nn.Linear(c.head_hidden, c.pred_len * 5),
        )

    def adjacency(self, obs: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """Normalised adjacency ``[B, T, N, N]`` of each observed step (Eq. 5)."""
        c = self.config
        nodes = observed_displacements(obs) if c.adjacency == "velocity" else obs
        nodes = nodes.transpose(1, 2)  # [B, T, N, 2]
        m = None if mask is None else mask.unsqueeze(1)
        a = edge_weights(
            nodes,
            kernel=c.adjacency,
            scale_m=c.adjacency_scale_m,
            min_distance_m=c.min_distance_m,
            mask=m,
        )
        return normalize_adjacency(a)

    def forward(self, obs: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Gaussian parameters of the future displacements.

        Args:
            obs: ``[B, N, T_obs, 2]`` observed positions (metres), ``T_obs = config.obs_len``.
            mask: optional ``[B, N]`` bool, False for padding pedestrians.

        Returns:
            ``[B, N, pred_len, 5]`` ``(mu_x, mu_y, sigma_x, sigma_y, rho)`` per future step,
            over displacements (step t minus step t-1; step 0 is the last observation).
        """
        c = self.config
        b, n, t, _ = obs.shape
        if t != c.obs_len:
            raise ValueError(f"STGCN: got {t} observed steps, expected obs_len={c.obs_len}")
        vel = observed_displacements(obs)
        a_norm = self.adjacency(obs, mask)
        h = vel.transpose(1, 2)  # [B, T, N, 2]
        for layer in self.gcn:
            h = layer(h, a_norm)
        h = h.transpose(1, 2).reshape(b * n, t, c.hidden)  # [B*N, T, C]
        for layer in self.tcn:
            h = layer(h)
        raw = self.head(h.reshape(b * n, t * c.hidden)).view(b, n, c.pred_len, 5)
        mu = raw[..., :2]
        if c.cv_residual:
            mu = mu + vel[:, :, -1:, :]
        sigma = torch.exp(raw[..., 2:4].clamp(LOG_SIGMA_MIN, LOG_SIGMA_MAX))
        rho = RHO_LIMIT * torch.tanh(raw[..., 4:5])
        return torch.cat((mu, sigma, rho), dim=-1)
