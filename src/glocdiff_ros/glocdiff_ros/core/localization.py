"""Pose on the floor plan = a calibrated initial pose composed with odometry (paper,
Localization Module), with the paper's robustness test: uniform position noise U(0, a)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.geometry import compose, inverse


@dataclasses.dataclass
class LocalizationConfig:
    mode: str = "odom"              # "odom" | "ground_truth" | "floorplan" (odometry + scan matched to the plan's walls)
    initial_pose: tuple = (0.0, 0.0, 0.0)   # map frame pose of the odometry origin's robot pose
    noise: float = 0.0              # a: position error magnitude ~ U(0, a) m, random direction
    seed: int = 0


class Localizer:
    """map <- odom <- base_link. set_initial(pose_map, odom_now) anchors the odometry so that
    the current robot is at pose_map; pose(odom) is the map pose of an odometry reading."""

    def __init__(self, config: LocalizationConfig | None = None):
        self.config = config or LocalizationConfig()
        if self.config.mode not in ("odom", "ground_truth", "floorplan"):
            raise ValueError(f"localization mode must be 'odom', 'ground_truth' or 'floorplan', got {self.config.mode!r}")
        self.rng = np.random.default_rng(self.config.seed)
        self.map_from_odom = tuple(self.config.initial_pose)
        self._anchored = False

    def set_initial(self, pose_map, odom_now=(0.0, 0.0, 0.0)):
        """The robot is at pose_map now, while odometry reads odom_now."""
        self.map_from_odom = compose(tuple(pose_map), inverse(tuple(odom_now)))
        self._anchored = True

    def pose(self, reading) -> tuple:
        """Map pose from an odometry (or, in ground_truth mode, a map) reading, with noise."""
        if not all(math.isfinite(v) for v in reading):
            raise ValueError(f"non-finite pose reading {tuple(reading)}")
        p = tuple(reading) if self.config.mode == "ground_truth" else compose(self.map_from_odom, tuple(reading))
        if self.config.noise > 0:
            r = self.rng.uniform(0.0, self.config.noise)
            a = self.rng.uniform(-math.pi, math.pi)
            p = (p[0] + r * math.cos(a), p[1] + r * math.sin(a), p[2])
        return p


def map_to_odom(pose_map, pose_odom):
    """The map -> odom transform (x, y, yaw) that REP-105 asks of a localizer: the robot's pose
    on the map composed with the inverse of its odometry pose at the same time."""
    return compose(tuple(pose_map), inverse(tuple(pose_odom)))


def position_sigma(covariance) -> float:
    """The larger standard deviation of a pose's position (m), from its (x, y, yaw) covariance;
    inf when the covariance is not finite."""
    c = [[float(v) for v in row[:2]] for row in list(covariance)[:2]]
    if not all(math.isfinite(v) for row in c for v in row):
        return math.inf
    # the larger eigenvalue of the 2 x 2 position block
    mean, half = 0.5 * (c[0][0] + c[1][1]), 0.5 * (c[0][0] - c[1][1])
    return math.sqrt(max(0.0, mean + math.hypot(half, 0.5 * (c[0][1] + c[1][0]))))
