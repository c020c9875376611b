"""The GlocDiff network: depth features + floor plan + pose/goal -> C_l; C_l and the path
guidance C_g condition the U-Net that denoises m future waypoints (as normalised deltas)."""
from __future__ import annotations

import dataclasses

import torch
from torch import nn

from glocdiff_ros.core.model.context import FloorPlanEncoder, GeometryGuidance
from glocdiff_ros.core.model.diffusion import DDPMScheduler
from glocdiff_ros.core.model.unet1d import ConditionalUnet1D

# Waypoint deltas in units of the waypoint spacing, normalised to [-1, 1] (the authors' range).
DELTA_MIN = (-2.5, -4.0)
DELTA_MAX = (5.0, 4.0)


@dataclasses.dataclass
class ModelConfig:
    horizon: int = 32
    context: int = 5
    spacing: float = 0.045
    depth_dim: int = 256
    embed_dim: int = 128
    heads: int = 4
    layers: int = 4
    floorplan_dim: int = 128
    floorplan_size: int = 128
    cond_dim: int = 256
    down_dims: tuple = (32, 64, 128)
    diffusion_steps: int = 10
    guidance_scale: float = 1.5   # m; guidance and goal are divided by this before the network
    pose_dim: int = 9


class GlocDiffNet(nn.Module):
    def __init__(self, config: ModelConfig | None = None):
        super().__init__()
        self.config = cfg = config or ModelConfig()
        self.floorplan = FloorPlanEncoder(cfg.floorplan_dim)
        self.guidance = GeometryGuidance(cfg.depth_dim, cfg.embed_dim, cfg.heads, cfg.layers, cfg.context,
                                         cfg.floorplan_dim, cfg.pose_dim, cfg.cond_dim)
        self.unet = ConditionalUnet1D(2, cfg.cond_dim, 2, cfg.down_dims)
        self.scheduler = DDPMScheduler(cfg.diffusion_steps)
        self.register_buffer("delta_min", torch.tensor(DELTA_MIN))
        self.register_buffer("delta_max", torch.tensor(DELTA_MAX))

    # -- action normalisation -------------------------------------------------------------
    def waypoints_to_actions(self, waypoints):
        """(B, T, 2) metres, agent frame -> (B, T, 2) normalised deltas in [-1, 1]."""
        prev = torch.cat([torch.zeros_like(waypoints[:, :1]), waypoints[:, :-1]], dim=1)
        delta = (waypoints - prev) / self.config.spacing
        return (2 * (delta - self.delta_min) / (self.delta_max - self.delta_min) - 1).clamp(-1, 1)

    def actions_to_waypoints(self, actions):
        delta = (actions.clamp(-1, 1) + 1) / 2 * (self.delta_max - self.delta_min) + self.delta_min
        return torch.cumsum(delta * self.config.spacing, dim=1)

    # -- conditions -------------------------------------------------------------------------
    def geometry_guidance(self, depth_features, floorplan_feature, pose_goal):
        return self.guidance(depth_features, floorplan_feature, pose_goal)

    def local_condition(self, guidance_xy):
        return guidance_xy / self.config.guidance_scale

    # -- training ---------------------------------------------------------------------------
    def loss(self, depth_features, floorplan_image, pose_goal, guidance_xy, waypoints, fp_index=None,
             generator=None):
        """MSE(eps, eps') for a batch; waypoints are the expert's, agent frame (B, T, 2).
        floorplan_image: (B, 1, S, S), or (M, 1, S, S) distinct maps with fp_index (B,) into them."""
        fp_feat = self.floorplan(floorplan_image)
        if fp_index is not None:
            fp_feat = fp_feat[fp_index]
        c_l = self.guidance(depth_features, fp_feat, pose_goal)
        x0 = self.waypoints_to_actions(waypoints)
        noise = torch.randn(x0.shape, generator=generator)
        k = torch.randint(0, self.scheduler.num_steps, (x0.shape[0],), generator=generator)
        eps = self.unet(self.scheduler.add_noise(x0, noise, k), k, c_l, self.local_condition(guidance_xy))
        return torch.mean((eps - noise) ** 2)

    def forward(self, depth_features, floorplan_image, pose_goal, guidance_xy, waypoints, fp_index=None):
        """The training loss (so DistributedDataParallel wraps it)."""
        return self.loss(depth_features, floorplan_image, pose_goal, guidance_xy, waypoints, fp_index)

    # -- inference --------------------------------------------------------------------------
    @torch.no_grad()
    def sample(self, c_l, guidance_xy, num_samples: int, generator=None, ddim: bool = False):
        """c_l (1, G), guidance (1, T, 2) -> K waypoint sets (K, T, 2) metres, agent frame."""
        cfg = self.config
        c = c_l.expand(num_samples, -1)
        loc = self.local_condition(guidance_xy).expand(num_samples, -1, -1)
        x = torch.randn((num_samples, cfg.horizon, 2), generator=generator)
        for k in reversed(range(self.scheduler.num_steps)):
            kk = torch.full((num_samples,), k, dtype=torch.long)
            eps = self.unet(x, kk, c, loc)
            x = self.scheduler.ddim_step(eps, k, x) if ddim else self.scheduler.step(eps, k, x, generator)
        return self.actions_to_waypoints(x)
