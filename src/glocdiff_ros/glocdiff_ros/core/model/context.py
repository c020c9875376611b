"""Geometry guidance C_l: depth context (attention over the context frames' depth features,
then the mean), a floor-plan feature, pose and goal, through an MLP (paper, Depth Cue Module)."""
from __future__ import annotations

import torch
from torch import nn


class FloorPlanEncoder(nn.Module):
    """(B, 1, 128, 128) floor-plan image (1 = wall) -> (B, out_dim). A light CNN instead of the
    paper's EfficientNet-B0 (no torchvision here, and CPU training): its output is cached per
    map at inference, so its cost is paid once per map."""

    def __init__(self, out_dim: int = 128, width: int = 16):
        super().__init__()
        w = width
        layers, cin = [], 1
        for cout in (w, 2 * w, 4 * w, 4 * w, 8 * w):               # 128 -> 4
            layers += [nn.Conv2d(cin, cout, 3, stride=2, padding=1), nn.GroupNorm(4, cout), nn.SiLU()]
            cin = cout
        self.net = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(8 * w * 16, out_dim), nn.SiLU(), nn.Linear(out_dim, out_dim))

    def forward(self, image):
        return self.head(self.net(image))


class GeometryGuidance(nn.Module):
    """depth features (B, N, D), floor-plan feature (B, F), pose_goal (B, P) -> C_l (B, cond_dim)."""

    def __init__(self, depth_dim: int = 256, embed_dim: int = 128, heads: int = 4, layers: int = 4,
                 context: int = 5, floorplan_dim: int = 128, pose_dim: int = 9, cond_dim: int = 256):
        super().__init__()
        self.proj = nn.Linear(depth_dim, embed_dim)
        self.pos = nn.Parameter(torch.zeros(1, context, embed_dim))
        layer = nn.TransformerEncoderLayer(embed_dim, heads, dim_feedforward=2 * embed_dim, dropout=0.0,
                                           batch_first=True, norm_first=True)
        self.attention = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.mlp = nn.Sequential(nn.Linear(embed_dim + floorplan_dim + pose_dim, cond_dim), nn.Mish(),
                                 nn.Linear(cond_dim, cond_dim))

    def depth_context(self, depth_features):
        """(B, N, D) -> (B, E): multi-head attention over the frames, then the mean."""
        return self.attention(self.proj(depth_features) + self.pos[:, : depth_features.shape[1]]).mean(dim=1)

    def forward(self, depth_features, floorplan_feature, pose_goal):
        return self.mlp(torch.cat([self.depth_context(depth_features), floorplan_feature, pose_goal], dim=-1))
