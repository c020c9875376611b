"""A real depth camera's faults on the simulator's exact depth: what a stereo or structured-
light sensor (RealSense-like) delivers instead of the renderer's z-buffer.

- range: nothing nearer than range_min or farther than range_max (REP 118: -Inf too near,
  +Inf too far);
- quantisation: depth comes from disparity in whole sub-pixel steps, so its step grows with
  the square of the range;
- noise: Gaussian, its deviation growing with the square of the range;
- holes: no return (NaN) in random blobs and along depth edges, where stereo matching fails."""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np


@dataclasses.dataclass
class DepthCameraConfig:
    range_min: float = 0.2          # m
    range_max: float = 6.0          # m
    baseline_focal: float = 2.5     # m * px: baseline x focal length; disparity = baseline_focal / z
    disparity_step: float = 0.08    # px, the matcher's sub-pixel resolution
    noise_at_1m: float = 0.004      # m, deviation at 1 m (grows with z^2)
    hole_share: float = 0.03        # share of the image in random blobs without a return
    edge_jump: float = 0.25         # m: a neighbour this much farther makes a pixel an edge ...
    edge_hole_prob: float = 0.5     # ... that has no return with this probability


def depth_camera(depth: np.ndarray, rng, cfg: DepthCameraConfig | None = None) -> np.ndarray:
    """(H, W) float32 metres (inf: nothing hit) -> what the depth camera reports, same shape and dtype."""
    cfg = cfg or DepthCameraConfig()
    z = np.asarray(depth, dtype=np.float32).copy()
    finite = np.isfinite(z) & (z > 0)
    zs = np.where(finite, z, 1.0)
    disparity = cfg.baseline_focal / zs
    disparity = np.round(disparity / cfg.disparity_step) * cfg.disparity_step
    zq = cfg.baseline_focal / np.maximum(disparity, 1e-6)
    zq = zq + cfg.noise_at_1m * zq ** 2 * rng.standard_normal(z.shape).astype(np.float32)
    out = np.where(finite, zq, np.inf).astype(np.float32)
    out[finite & (z < cfg.range_min)] = -np.inf
    out[finite & (z > cfg.range_max)] = np.inf
    h, w = z.shape
    if cfg.hole_share > 0:
        seeds = (rng.random((max(h // 8, 1), max(w // 8, 1))) < cfg.hole_share * 2).astype(np.float32)
        blobs = cv2.resize(seeds, (w, h), interpolation=cv2.INTER_LINEAR) > 0.5
        out[blobs] = np.nan
    if cfg.edge_hole_prob > 0:
        far = np.where(np.isfinite(z), z, 1e3)
        jump = np.zeros_like(z, dtype=bool)
        jump[:, :-1] |= (far[:, 1:] - far[:, :-1]) > cfg.edge_jump
        jump[:, 1:] |= (far[:, :-1] - far[:, 1:]) > cfg.edge_jump
        out[jump & (rng.random(z.shape) < cfg.edge_hole_prob)] = np.nan
    return out
