"""Small UNets of the HERO map channel (paper section 5.2, Eq. 8-9; Ronneberger et al. 2015).

Kept small on purpose (DESIGN.md "Cost"): the map channel runs once per env and decision, not
once per action, so its width sets the decision time on a CPU core.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _block(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    # One 3 x 3 convolution per level (UNet has two): the map channel's cost on a CPU core.
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1), nn.ReLU(inplace=True))


class UNet(nn.Module):
    """Encoder-decoder with skip connections; returns every decoder level.

    The encoder halves the resolution ``levels`` times (the first block already at stride 2,
    since 0.1 m cells are finer than the robot needs), the decoder upsamples back to the first
    block's resolution, concatenating the encoder features of the same level (UNet's skips).

    Args:
        in_ch: input channels.
        widths: channels per level, finest first (``len(widths) = levels + 1``).
    """

    def __init__(self, in_ch: int, *, widths: tuple[int, ...] = (16, 32, 32)) -> None:
        super().__init__()
        self.widths = tuple(int(w) for w in widths)
        self.down = nn.ModuleList()
        c = in_ch
        for w in self.widths:
            self.down.append(_block(c, w, stride=2))
            c = w
        self.up = nn.ModuleList()
        for lvl in range(len(self.widths) - 2, -1, -1):
            self.up.append(_block(c + self.widths[lvl], self.widths[lvl]))
            c = self.widths[lvl]

    @property
    def decoder_widths(self) -> tuple[int, ...]:
        """Channels of :meth:`forward`'s outputs, coarsest first (the bottleneck included)."""
        return (self.widths[-1], *reversed(self.widths[:-1]))

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        """``[B, in_ch, S, S]`` -> the bottleneck and each decoder level, coarsest first."""
        skips = []
        for blk in self.down:
            x = blk(x)
            skips.append(x)
        outs = [x]
        for blk, skip in zip(self.up, reversed(skips[:-1]), strict=True):
            x = F.interpolate(x, size=skip.shape[-2:], mode="nearest")
            x = blk(torch.cat((x, skip), dim=1))
            outs.append(x)
        return outs


class MapPredictor(nn.Module):
    """The learned next-map predictor of Eq. 8, ``m_{t+1} = Bi(Norm(UNet(Trans(m_t, a_t))))``.

    It runs once per decision and predicts the local map over a window ``pad`` cells larger on
    every side than the observed ``M x M`` map (every pose one action can reach stays inside
    it); ``Trans(m_t, a_t)`` is then a crop of that window at the action's displacement, shared
    by all 126 actions (docs/decisions.md, "Map channel"). Input: the observed map, zero-padded,
    plus an ``unknown`` channel that is 1 on the pad ring. ``Norm`` is a per-channel sigmoid (the
    local map is multi-label: max-pooled categories), ``Bi`` a threshold at 0.5.

    Args:
        n_categories: map channels ``C``.
        pad: cells added on every side.
        widths: UNet widths.
    """

    def __init__(self, n_categories: int, pad: int, *, widths: tuple[int, ...] = (16, 32)) -> None:
        super().__init__()
        self.pad = int(pad)
        self.unet = UNet(n_categories + 1, widths=widths)
        self.head = nn.Conv2d(self.unet.widths[0], n_categories * 4, 1)

    def logits(self, local_map: torch.Tensor) -> torch.Tensor:
        """``[B, C, M, M]`` observed map -> ``[B, C, M + 2 pad, M + 2 pad]`` logits."""
        p = self.pad
        x = F.pad(local_map.float(), (p, p, p, p))
        unknown = torch.ones_like(x[:, :1])
        unknown[..., p:-p, p:-p] = 0.0
        feats = self.unet(torch.cat((x, unknown), dim=1))[-1]  # half resolution
        y = F.pixel_shuffle(self.head(feats), 2)
        return y[..., : x.shape[-2], : x.shape[-1]]

    def forward(self, local_map: torch.Tensor) -> torch.Tensor:
        """The binarised predicted window ``Bi(Norm(.))`` (float 0/1)."""
        return (torch.sigmoid(self.logits(local_map)) > 0.5).float()

    def loss(self, local_map: torch.Tensor, window: torch.Tensor) -> torch.Tensor:
        """Binary cross-entropy against the true extended window ``[B, C, M+2p, M+2p]``."""
        return F.binary_cross_entropy_with_logits(self.logits(local_map), window.float())
