"""Where a method's pose comes from in the evaluator (paper Table I and the robustness
table): ground truth, ground truth with U(0, a) position noise (in a random direction, or on
each axis), KISS-ICP LiDAR odometry
on the simulated scan anchored at the known start pose (the same core/ code the
odometry_node and localization_node run), odometry that drifts like the paper's VO, or either
odometry corrected by the floor-plan localizer against the plan's walls (`<odometry>+floorplan`,
the localization_node's mode floorplan)."""
from __future__ import annotations

import math

import numpy as np

from glocdiff_ros.core.geometry import compose, inverse
from glocdiff_ros.core.localization import LocalizationConfig, Localizer


def _finite_nonnegative(value: float, what: str, unit: str) -> float:
    """A pose source's size, refused with its value when it is negative or not finite."""
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{what} >= 0 ({unit}), got {value}")
    return float(value)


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
    """KISS-ICP on every scan (one per control period), composed with the start pose; with
    wheel_prior, each registration starts from the wheel odometry's increment since the last
    scan (the simulator's, with its noise: what it publishes on /wheel/odom), as odometry_node
    does with motion_prior "wheel"."""

    def __init__(self, config=None, wheel_prior: bool = False):
        self.config, self.wheel_prior = config, wheel_prior
        self.name = "LiDAR odometry" + (" (wheel prior)" if wheel_prior else "")

    def reset(self, sim, start, rng):
        from glocdiff_ros.core.odometry import ScanOdometry, WheelPrior

        self.icp = ScanOdometry(self.config)
        self.start = tuple(float(v) for v in start)
        self.angles = np.asarray(sim.lidar_angles, dtype=float)
        self.wheel = WheelPrior() if self.wheel_prior else None
        self.update(sim)

    def update(self, sim):
        r = sim.scan().astype(np.float64)
        ok = np.isfinite(r)
        pts = np.stack([r[ok] * np.cos(self.angles[ok]), r[ok] * np.sin(self.angles[ok]), np.zeros(int(ok.sum()))], 1)
        prior = None
        if self.wheel is not None:             # scan and wheel pose of one instant
            if not self.wheel.wheel(0.0, sim.odom):
                raise ValueError(f"the simulator's wheel odometry is not finite: {sim.odom}")
            prior, _ = self.wheel.at_scan(0.0)
        return compose(self.start, self.icp.register(pts, prior))


class DriftingOdometryPose:
    """Odometry whose error persists and grows as the robot moves, like the paper's VO (its
    table: 1.53 m and 13 degrees mean error), where U(0, a) draws a new error at every reading:
    each control period's true motion, integrated from the known start pose, with its heading
    increment off by N(0, s^2 (d + |dyaw|)) (d metres driven, dyaw radians turned), so the
    heading error is a random walk, s rad per sqrt(m), and the position error follows from it."""

    def __init__(self, s: float):
        self.s = _finite_nonnegative(s, "drift must be a finite s", "rad per sqrt(m)")
        self.name = f"drift {self.s:g} rad/sqrt(m)"

    def reset(self, sim, start, rng):
        self.rng = rng
        self.true = tuple(float(v) for v in sim.pose)
        self.estimate = tuple(float(v) for v in start)

    def update(self, sim):
        now = tuple(float(v) for v in sim.pose)
        dx, dy, dyaw = compose(inverse(self.true), now)
        spread = self.s * math.sqrt(math.hypot(dx, dy) + abs(dyaw))
        self.estimate = compose(self.estimate, (dx, dy, dyaw + float(self.rng.normal(0.0, spread))))
        self.true = now
        return self.estimate


class AxisNoisePose:
    """The other reading of the paper's "noise u ~ U(0, a) to the GT localization": a fresh
    U(0, a) m added to x and to y (map frame) at every reading. Positive draws, so the error
    has a part that persists: a/2 on each axis, 0.71 a m, plus jitter (yaw exact)."""

    def __init__(self, a: float):
        self.a = _finite_nonnegative(a, "axis noise must be a finite a", "m")
        self.name = f"GT+U(0,{self.a:g}) per axis"

    def reset(self, sim, start, rng):
        self.rng = rng

    def update(self, sim):
        x, y, yaw = (float(v) for v in sim.pose)
        dx, dy = self.rng.uniform(0.0, self.a, 2)
        return (x + float(dx), y + float(dy), yaw)


class FloorPlanLocalizedPose:
    """An odometry source (drift:<s>, lidar) corrected at every reading by matching the
    simulated scan to the floor plan's walls (core.floorplan_localizer, as localization_node
    runs it in mode floorplan), from the known start pose. The scan sees the furniture the plan
    lacks; those returns are its outliers."""

    def __init__(self, odometry, config=None):
        self.odometry, self.config = odometry, config
        self.name = f"{odometry.name} + floor-plan localizer"

    def reset(self, sim, start, rng):
        from glocdiff_ros.core.floorplan_localizer import FloorPlanLocalizer

        self.odometry.reset(sim, start, rng)
        self.loc = FloorPlanLocalizer(sim.world.floorplan, self.config)
        self.loc.set_pose(start, odom=self.odometry.update(sim))

    def update(self, sim):
        from glocdiff_ros.core.floorplan_localizer import scan_points

        self.loc.predict(self.odometry.update(sim))
        self.loc.correct(scan_points(sim.scan().astype(np.float64)))
        return self.loc.pose


def pose_source(name: str):
    """'gt', 'noise:<a>', 'axis:<a>', 'lidar', 'lidar_wheel' (KISS-ICP started from the wheels'
    increment), 'drift:<s>', and '<lidar, lidar_wheel or drift:<s>>+floorplan'."""
    if name.endswith("+floorplan"):
        odometry = name[:-len("+floorplan")]
        if odometry not in ("lidar", "lidar_wheel") and not odometry.startswith("drift:"):
            raise ValueError(f"pose source {name!r}: the floor-plan localizer corrects odometry "
                             "(lidar+floorplan, lidar_wheel+floorplan, drift:<s>+floorplan)")
        return FloorPlanLocalizedPose(pose_source(odometry))
    if name == "gt":
        return GroundTruthPose()
    if name == "lidar":
        return LidarOdometryPose()
    if name == "lidar_wheel":
        return LidarOdometryPose(wheel_prior=True)
    if name.startswith("noise:"):
        return NoisyPose(float(name.split(":", 1)[1]))
    if name.startswith("axis:"):
        return AxisNoisePose(float(name.split(":", 1)[1]))
    if name.startswith("drift:"):
        return DriftingOdometryPose(float(name.split(":", 1)[1]))
    raise ValueError(f"unknown pose source {name!r} (gt, lidar, noise:<metres>, axis:<metres>, "
                     "lidar_wheel, drift:<rad per sqrt(m)>, lidar+floorplan, drift:<s>+floorplan)")
