"""LiDAR odometry: KISS-ICP on 2-D scans (points with z = 0), with a health check.

KISS-ICP starts each registration from its last increment (a constant-velocity guess). A robot
that reverses its turn between two scans, as a wedged one rocking on the spot does, starts ICP
a whole turn-rate off, and in a cluttered corner ICP can settle there: the yaw is lost for
good. Given the wheels' increment since the last scan (`register(points, prior=...)`), ICP
starts from what the wheels saw instead."""
from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class ScanOdometryConfig:
    """KISS-ICP's own parameter names (data.*, mapping.*, adaptive_threshold.*)."""

    max_range: float = 12.0
    min_range: float = 0.1
    deskew: bool = False
    voxel_size: float = 0.1          # measured: 0.05 under-reads rotation on 360-beam 2-D scans
    max_points_per_voxel: int = 20
    initial_threshold: float = 0.5
    min_motion_th: float = 0.02
    max_num_iterations: int = 100
    max_jump: float = 0.5            # m per scan beyond which a registration is called unhealthy


def scan_geometry_error(n: int, angle_min: float, angle_increment: float, range_min: float,
                        range_max: float) -> str:
    """Why a LaserScan's geometry cannot be a real sensor's ("" when it can): its beams' angles
    and its range window must be finite, the beams distinct and within one turn, the window
    ordered. A scan that fails is dropped whole: registered, its points would stay in the local
    map and pull every later scan off."""
    values = {"angle_min": angle_min, "angle_increment": angle_increment, "range_min": range_min,
              "range_max": range_max}
    bad = [f"{k} {v}" for k, v in values.items() if not math.isfinite(v)]
    if bad:
        return "non-finite " + ", ".join(bad)
    if n > 1 and angle_increment == 0.0:
        return f"angle_increment 0 for {n} beams"
    if abs(angle_increment) * max(n - 1, 0) > 2.0 * math.pi + 1e-3 or abs(angle_min) > 4.0 * math.pi:
        return (f"beams beyond one turn: angle_min {angle_min:.4g}, angle_increment {angle_increment:.4g} "
                f"x {n} beams")
    if not 0.0 <= range_min < range_max:
        return f"range window [{range_min:.4g}, {range_max:.4g}] m is not 0 <= range_min < range_max"
    return ""


def scan_to_points(ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float):
    """LaserScan ranges -> (N, 3) float64 points in the scan frame, z = 0 (finite points only)."""
    r = np.asarray(ranges, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        a = angle_min + angle_increment * np.arange(len(r))
        ok = np.isfinite(r) & np.isfinite(a) & (r >= range_min) & (r <= range_max)
        return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok]), np.zeros(int(ok.sum()))], axis=1)


class ScanOdometry:
    def __init__(self, config: ScanOdometryConfig | None = None):
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP

        self.config = cfg = config or ScanOdometryConfig()
        kc = KISSConfig()
        kc.data.max_range, kc.data.min_range, kc.data.deskew = cfg.max_range, cfg.min_range, cfg.deskew
        kc.mapping.voxel_size, kc.mapping.max_points_per_voxel = cfg.voxel_size, cfg.max_points_per_voxel
        kc.adaptive_threshold.initial_threshold = cfg.initial_threshold
        kc.adaptive_threshold.min_motion_th = cfg.min_motion_th
        kc.registration.max_num_iterations = cfg.max_num_iterations
        self.icp = KissICP(kc)
        self.scans = 0
        self.healthy = True
        self.message = "no scan yet"

    def register(self, points: np.ndarray, prior=None) -> tuple:
        """Register one scan; returns the (x, y, yaw) pose of the sensor in the odom frame.
        prior: the sensor's (dx, dy, dyaw) since the last registered scan, in its frame then
        (the wheel odometry's, `sensor_increment`), as ICP's initial guess; None: KISS-ICP's
        constant-velocity guess."""
        if len(points) < 10:
            self.healthy, self.message = False, f"only {len(points)} valid points"
            return self.pose
        if prior is not None:
            dx, dy, dyaw = (float(v) for v in prior)
            if not all(math.isfinite(v) for v in (dx, dy, dyaw)):
                raise ValueError(f"odometry prior must be finite, got ({dx}, {dy}, {dyaw})")
            self.icp.last_delta = _se3(dx, dy, dyaw)
        before = self.icp.last_pose.copy()
        self.icp.register_frame(points, np.zeros(len(points)))
        jump = float(np.linalg.norm(self.icp.last_pose[:2, 3] - before[:2, 3]))
        self.scans += 1
        self.healthy = jump <= self.config.max_jump
        self.message = "ok" if self.healthy else f"jump of {jump:.2f} m in one scan"
        return self.pose

    @property
    def pose(self) -> tuple:
        T = self.icp.last_pose
        return float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0])


def _se3(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3], T[1, 3] = x, y
    return T


def sensor_increment(base_then, base_now, sensor_xy=(0.0, 0.0)) -> tuple:
    """Two base poses of the wheel odometry (x, y, yaw) -> the sensor's (dx, dy, dyaw) between
    them in its own frame then (the sensor at sensor_xy on the base, facing forward)."""
    from glocdiff_ros.core.geometry import compose, inverse

    mount = (float(sensor_xy[0]), float(sensor_xy[1]), 0.0)
    delta = compose(inverse(base_then), base_now)
    return compose(compose(inverse(mount), delta), mount)


class WheelPrior:
    """Pairs each scan with the wheel odometry's latest pose: the sensor's increment since the
    last scan is the guess ICP starts from. Wheel poses older than `timeout` seconds at a scan
    give no guess (ICP's own), and the pairing starts again from the next one."""

    def __init__(self, sensor_xy=(0.0, 0.0), timeout: float = math.inf):
        self.sensor_xy, self.timeout = (float(sensor_xy[0]), float(sensor_xy[1])), float(timeout)
        self.now = self.at_last_scan = None          # (stamp s, base pose)

    def wheel(self, stamp: float, pose) -> bool:
        """Take a wheel pose; False (and ignored) when it is not finite."""
        pose = tuple(float(v) for v in pose)
        if not all(math.isfinite(v) for v in pose):
            return False
        self.now = (float(stamp), pose)
        return True

    @property
    def heard(self) -> bool:
        """Whether any finite wheel pose has come (a robot without wheel odometry never has one)."""
        return self.now is not None

    def at_scan(self, stamp: float):
        """(the guess for a scan at `stamp`, None for ICP's own; whether the wheels were silent:
        none within `timeout`)."""
        then, now = self.at_last_scan, self.now
        if now is None or abs(float(stamp) - now[0]) > self.timeout:
            self.at_last_scan = None
            return None, True
        self.at_last_scan = now
        return (None if then is None else sensor_increment(then[1], now[1], self.sensor_xy)), False
