"""Path guidance C_g: the floor-plan path resampled, in the agent frame, first m points.

Also the paper's training perturbations: uniform noise on the path with a bound that grows
with the epoch, B_i = alpha * sin(i / N * pi / 2), and Gaussian noise on the pose; and the
test-time localization error (a position offset U(0, a) m in a random direction) for
training on the error the policy meets.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.geometry import world_to_agent


@dataclasses.dataclass
class GuidanceConfig:
    horizon: int = 32        # m, points of guidance (32 x 0.045 m = 1.4 m, as the paper's 1.2-1.4 m)
    spacing: float = 0.045   # m between points, the expert waypoint spacing
    smooth_window: int = 5   # cells of moving-average smoothing of the grid path (1 = none)


def smooth_path(path_xy: np.ndarray, window: int) -> np.ndarray:
    """Moving average that keeps both end points; removes the 8-connected staircase."""
    path_xy = np.asarray(path_xy, dtype=float)
    if window <= 1 or len(path_xy) < 3:
        return path_xy
    half = window // 2
    padded = np.concatenate([np.repeat(path_xy[:1], half, 0), path_xy, np.repeat(path_xy[-1:], half, 0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    out = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)], axis=1)
    out[0], out[-1] = path_xy[0], path_xy[-1]
    return out


def resample_path(path_xy: np.ndarray, spacing: float, max_points: int | None = None) -> np.ndarray:
    """Points every `spacing` metres of arc length from the first point; the last point is
    the path's end. Stops after max_points when given."""
    path_xy = np.asarray(path_xy, dtype=float)
    if spacing <= 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    if len(path_xy) == 0:
        raise ValueError("empty path")
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = int(math.floor(total / spacing)) + 1
    if max_points is not None:
        n = min(n, max_points)
    targets = np.arange(n) * spacing
    if max_points is None or n < max_points:
        if total - targets[-1] > 1e-9:
            targets = np.append(targets, total)
    keep = np.concatenate([[True], seg > 1e-12])
    s_k, p_k = s[keep], path_xy[keep]
    if len(s_k) == 1:
        return np.repeat(p_k, len(targets), axis=0)
    return np.stack([np.interp(targets, s_k, p_k[:, k]) for k in range(2)], axis=1)


def guidance_points(path_xy: np.ndarray, config: GuidanceConfig | None = None) -> np.ndarray:
    """(horizon, 2) map-frame guidance points of a path starting at the robot (what training
    data and the evaluator keep: it stays valid as the robot moves).

    Pads with the last point (the goal) when the path is shorter than the horizon.
    """
    cfg = config or GuidanceConfig()
    pts = resample_path(smooth_path(path_xy, cfg.smooth_window), cfg.spacing, cfg.horizon)
    if len(pts) < cfg.horizon:
        pts = np.concatenate([pts, np.repeat(pts[-1:], cfg.horizon - len(pts), axis=0)])
    return pts


def path_guidance(path_xy: np.ndarray, pose, config: GuidanceConfig | None = None) -> np.ndarray:
    """(horizon, 2) agent-frame guidance from a map-frame path starting at the robot."""
    return world_to_agent(guidance_points(path_xy, config), pose)


def perturbation_bound(epoch: int, epochs: int, alpha: float = 0.1) -> float:
    """B_i = alpha * sin(i / N * pi / 2): the path-noise bound of epoch i of N."""
    if epochs <= 0:
        raise ValueError("epochs must be > 0")
    return alpha * math.sin(min(max(epoch, 0), epochs) / epochs * math.pi / 2.0)


def perturb_path(points: np.ndarray, bound: float, rng: np.random.Generator) -> np.ndarray:
    """T_n = T_s + u, u ~ U(0, B) per coordinate, as the paper writes it."""
    if bound <= 0:
        return np.asarray(points, dtype=float).copy()
    return np.asarray(points, dtype=float) + rng.uniform(0.0, bound, size=np.shape(points))


def perturb_pose(pose, rng: np.random.Generator, sigma_xy: float = 0.1, sigma_yaw: float = math.pi / 36):
    """Pose + N(0, sigma_xy) in x, y and N(0, sigma_yaw) in yaw (standard deviations)."""
    x, y, yaw = pose
    dx, dy = rng.normal(0.0, sigma_xy, size=2)
    return (float(x + dx), float(y + dy), float(yaw + rng.normal(0.0, sigma_yaw)))


def localization_offsets(rng: np.random.Generator, bound: float, size: int) -> np.ndarray:
    """(size, 2) position errors as core.localization adds them: |e| ~ U(0, bound), direction
    uniform. Training on these teaches the policy the error it meets at test time."""
    if bound <= 0:
        return np.zeros((size, 2))
    r = rng.uniform(0.0, bound, size)
    a = rng.uniform(-math.pi, math.pi, size)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
