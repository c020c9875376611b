"""Where a method's pose comes from in the evaluator (paper Table I and the robustness
table): ground truth, ground truth with U(0, a) position noise, or KISS-ICP LiDAR odometry
on the simulated scan anchored at the known start pose. The same core/ code the
odometry_node and localization_node run."""
from __future__ import annotations

import numpy as np

from glocdiff_ros.core.geometry import compose
from glocdiff_ros.core.localization import LocalizationConfig, Localizer


class GroundTruthPose:
    name = "GT"

    def reset(self, sim, start, rng):
        pass

    def update(self, sim):
        return sim.pose


class NoisyPose:
    """Every reading off by a distance ~ U(0, a) m in a random direction (yaw exact)."""

    def __init__(self, a: float):
        self.a = float(a)
        self.name = f"GT+U(0,{self.a:g})"

    def reset(self, sim, start, rng):
        self.loc = Localizer(LocalizationConfig(mode="ground_truth", noise=self.a,
                                                seed=int(rng.integers(0, 2 ** 31))))

    def update(self, sim):
        return self.loc.pose(sim.pose)


class LidarOdometryPose:
    """KISS-ICP on every scan (one per control period), composed with the start pose."""

    name = "LiDAR odometry"

    def __init__(self, config=None):
        self.config = config

    def reset(self, sim, start, rng):
        from glocdiff_ros.core.odometry import ScanOdometry

        self.icp = ScanOdometry(self.config)
        self.start = tuple(float(v) for v in start)
        self.angles = np.asarray(sim.lidar_angles, dtype=float)
        self.update(sim)

    def update(self, sim):
        r = sim.scan().astype(np.float64)
        ok = np.isfinite(r)
        pts = np.stack([r[ok] * np.cos(self.angles[ok]), r[ok] * np.sin(self.angles[ok]), np.zeros(int(ok.sum()))], 1)
        return compose(self.start, self.icp.register(pts))


def pose_source(name: str):
    """'gt', 'noise:<a>', 'lidar'."""
    if name == "gt":
        return GroundTruthPose()
    if name == "lidar":
        return LidarOdometryPose()
    if name.startswith("noise:"):
        return NoisyPose(float(name.split(":", 1)[1]))
    raise ValueError(f"unknown pose source {name!r} (gt, lidar, noise:<metres>)")
