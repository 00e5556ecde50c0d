"""A CBAM-attention encoder of the egocentric elevation patch (the TERP-style baseline's perception).

``conv (8 channels, stride 2) -> CBAM (channel, then spatial attention) -> conv (4 channels) -> pool -> flatten``,
after Woo et al., "CBAM: Convolutional Block Attention Module" (ECCV 2018), as TERP (Weerakoon et al., ICRA 2022)
places it between its two convolutions. The last pooling is adaptive, so the feature size does not depend on
the patch size (TERP's 40 x 40 map; our env's ``elevation_patch``, 16 x 16 by default, is 8 x 8 after the
first convolution, whose stride 2 makes a DDPG gradient step about four times cheaper on a CPU).

Example:
    >>> import torch
    >>> encoder = AttentionEncoder(grid=4)
    >>> encoder(torch.zeros(5, 3, 16, 16)).shape, encoder.out_dim
    (torch.Size([5, 3, 64]), 64)
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["ChannelAttention", "SpatialAttention", "AttentionEncoder"]


class ChannelAttention(nn.Module):
    """One weight in (0, 1) per channel: ``sigmoid(MLP(avgpool(x)) + MLP(maxpool(x)))``, the MLP shared."""

    def __init__(self, channels: int, reduction: int = 2):
        super().__init__()
        hidden = max(1, channels // reduction)
        self.mlp = nn.Sequential(nn.Linear(channels, hidden), nn.ReLU(), nn.Linear(hidden, channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The weights (B, C) of ``x`` (B, C, H, W)."""
        return torch.sigmoid(self.mlp(x.mean((-2, -1))) + self.mlp(x.amax((-2, -1))))


class SpatialAttention(nn.Module):
    """One weight in (0, 1) per cell: ``sigmoid(conv([mean over channels, max over channels]))``."""

    def __init__(self, kernel_size: int = 5):
        super().__init__()
        if kernel_size % 2 != 1:
            raise ValueError(f"the spatial attention kernel must be odd (same-size output), got {kernel_size}")
        self.conv = nn.Conv2d(2, 1, kernel_size, padding=kernel_size // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The weights (B, 1, H, W) of ``x`` (B, C, H, W)."""
        return torch.sigmoid(self.conv(torch.cat([x.mean(1, keepdim=True), x.amax(1, keepdim=True)], dim=1)))


class AttentionEncoder(nn.Module):
    """Features (..., ``out_dim``) of elevation patches (..., P, P): conv, CBAM, conv, adaptive pool.

    Args:
        channels: the two convolutions' output channels (TERP: 8 and 4).
        grid: side of the adaptive average pool after the second convolution (``out_dim = channels[1] * grid**2``).
        spatial_kernel: the spatial attention's kernel (CBAM uses 7 on larger maps).
    """

    def __init__(self, channels: tuple[int, int] = (8, 4), grid: int = 8, spatial_kernel: int = 5):
        super().__init__()
        c1, c2 = channels
        self.conv1 = nn.Sequential(nn.Conv2d(1, c1, 3, stride=2, padding=1), nn.ReLU())
        self.channel_attention = ChannelAttention(c1)
        self.spatial_attention = SpatialAttention(spatial_kernel)
        self.conv2 = nn.Sequential(nn.Conv2d(c1, c2, 3, padding=1), nn.ReLU())
        self.pool = nn.AdaptiveAvgPool2d(grid)
        self.grid, self.out_dim = grid, c2 * grid * grid

    def attend(self, patch: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(features (B, out_dim), channel weights (B, C), spatial weights (B, 1, P/2, P/2): after the stride-2 conv)`` of ``patch`` (B, P, P)."""
        x = self.conv1(patch.unsqueeze(1))
        channel = self.channel_attention(x)
        x = x * channel[..., None, None]
        spatial = self.spatial_attention(x)
        x = self.conv2(x * spatial)
        if x.shape[-2:] != (self.grid, self.grid):  # (a 16 x 16 patch is already 8 x 8 here)
            x = self.pool(x)
        return x.flatten(1), channel, spatial

    def forward(self, patch: torch.Tensor) -> torch.Tensor:
        lead = patch.shape[:-2]
        features, _, _ = self.attend(patch.reshape(-1, *patch.shape[-2:]))
        return features.reshape(*lead, self.out_dim)
