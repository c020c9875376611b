"""Depth module: a small encoder-decoder pre-trained on simulator RGB -> depth.

It stands in for Marigold (whose weights cannot be fetched here). The encoder's latent is
the per-frame depth feature d_t of the paper; the decoder exists to make that latent carry
depth (it is trained to reconstruct the depth image from the latent alone) and to give the
policy a depth estimate for choosing among samples by clearance. Frozen during policy
training. in_channels=1 makes the same network a denoising depth autoencoder, the RGB-D
model's depth cue: it reads a depth camera's image (metres; NaN where there is no return,
-inf too near, +inf too far, as REP 118 has it) and is taught to give the true depth back.

Stronger depth models plug in through the same interface (see MODEL_CARD.md):
    feature_dim: int
    encode(rgb (B, 3, H, W) float in [0, 1]) -> (B, feature_dim)
    predict_depth(rgb) -> (B, 1, H, W) metres
    depth_from_latent(z) -> (B, 1, H, W) metres     optional: saves a second encoder pass
"""
from __future__ import annotations

import torch
from torch import nn

MIN_DEPTH, MAX_DEPTH = 0.1, 10.0


def _block(cin, cout):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride=2, padding=1), nn.GroupNorm(8, cout), nn.SiLU(),
                         nn.Conv2d(cout, cout, 3, padding=1), nn.GroupNorm(8, cout), nn.SiLU())


def _up(cin, cout):
    return nn.Sequential(nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False),
                         nn.Conv2d(cin, cout, 3, padding=1), nn.GroupNorm(8, cout), nn.SiLU())


class DepthNet(nn.Module):
    """(B, C, 96, 96) -> latent (B, feature_dim) -> depth (B, 1, 96, 96) metres."""

    def __init__(self, in_channels: int = 3, feature_dim: int = 256, width: int = 32, image_size: int = 96):
        super().__init__()
        self.in_channels, self.feature_dim, self.image_size = in_channels, feature_dim, image_size
        w = width
        # a depth input enters as two planes: log depth (0 in a hole) and the hole mask
        self.encoder = nn.Sequential(_block(2 if in_channels == 1 else in_channels, w), _block(w, 2 * w), _block(2 * w, 3 * w),
                                     _block(3 * w, 4 * w))           # 96 -> 48 -> 24 -> 12 -> 6
        self.grid = image_size // 16
        self.to_latent = nn.Linear(4 * w * self.grid * self.grid, feature_dim)
        self.from_latent = nn.Linear(feature_dim, 4 * w * self.grid * self.grid)
        self.decoder = nn.Sequential(_up(4 * w, 3 * w), _up(3 * w, 2 * w), _up(2 * w, w),
                                     nn.Conv2d(w, 1, 3, padding=1),
                                     nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False))  # 6 -> 96
        self.width = w

    def _prep(self, x):
        if self.in_channels == 1:  # depth (metres) -> normalised log depth and where it has holes
            hole = torch.isnan(x)
            d = torch.where(hole, torch.ones_like(x), x).clamp(MIN_DEPTH, MAX_DEPTH)   # -inf near, +inf far
            logd = torch.where(hole, torch.zeros_like(x), torch.log(d) - 0.5)
            return torch.cat([logd, hole.to(x.dtype)], dim=1)
        return x * 2.0 - 1.0

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """x: (B, C, H, W); RGB in [0, 1] or depth in metres. -> (B, feature_dim)."""
        h = self.encoder(self._prep(x))
        return torch.tanh(self.to_latent(h.flatten(1)))

    def decode_log_depth(self, z: torch.Tensor) -> torch.Tensor:
        """(B, feature_dim) -> (B, 1, H, W) log depth."""
        h = self.from_latent(z).view(-1, 4 * self.width, self.grid, self.grid)
        return self.decoder(h)

    def depth_from_latent(self, z: torch.Tensor) -> torch.Tensor:
        """(B, feature_dim) from encode -> (B, 1, H, W) metres: the policy decodes the latent
        it already has instead of encoding the frame twice."""
        return torch.exp(self.decode_log_depth(z)).clamp(MIN_DEPTH, MAX_DEPTH)

    def predict_depth(self, x: torch.Tensor) -> torch.Tensor:
        return self.depth_from_latent(self.encode(x))

    @classmethod
    def load(cls, path) -> "DepthNet":
        """The network a weights file holds, built from its metadata (in_channels,
        feature_dim), in eval mode."""
        from glocdiff_ros.core.weights import load_module, read_metadata

        meta = read_metadata(path)
        net = cls(in_channels=int(meta.get("in_channels", 3)), feature_dim=int(meta.get("feature_dim", 256)))
        return load_module(net, path).eval()

    def loss(self, x: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """L1 on log depth over valid pixels. depth: (B, 1, H, W) metres (inf = too far)."""
        target = torch.log(torch.nan_to_num(depth, posinf=MAX_DEPTH).clamp(MIN_DEPTH, MAX_DEPTH))
        return (self.decode_log_depth(self.encode(x)) - target).abs().mean()
