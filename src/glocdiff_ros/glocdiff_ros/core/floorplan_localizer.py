"""The pose on the floor plan, kept from drifting by matching the 2-D scan to the plan's walls.

Odometry predicts (its motion since the last scan, with its noise added to the covariance);
each scan corrects: the pose that puts the scan's points closest to the plan's walls, found by
Gauss-Newton on a likelihood field (the distance from every cell to the nearest wall, as AMCL's
likelihood_field model uses), with the prediction as a prior. Returns from furniture, which the
plan lacks, lie away from every wall: a Cauchy kernel gives them little weight. The covariance
is the inverse of the fused information: where the walls in view cannot pin a direction (a
long corridor) the scan adds nothing along it and the covariance stays long there, bounded by
odometry.

Also here: `raycast`, a floor-plan LiDAR, for tests and for checking a match.
"""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.geometry import compose, inverse, wrap_angle


@dataclasses.dataclass
class FloorPlanLocalizerConfig:
    sigma: float = 0.05               # m: how close a wall's return lies to the plan's wall
    outlier_scale: float = 0.03       # m: Cauchy kernel scale; a return this far from any wall counts half (0.05-0.15 let furniture near walls pull the match: measured)
    max_iterations: int = 10
    max_range: float = 8.0            # m; farther returns are not matched
    max_points: int = 180             # returns matched per scan (evenly subsampled)
    # neighbouring returns share their errors (the wall's drawing, the scanner's bias): the
    # scan counts as this many independent returns, so that the covariance is not overconfident
    independent_returns: int = 30
    inlier_distance: float = 0.15     # m; a return this close to a wall is an inlier
    min_inlier_share: float = 0.3     # below: the match is poor (localization is lost after lost_after)
    lost_after: int = 10              # poor matches in a row
    # m, rad: once lost, the covariance is at least this wide (the pose is not known, and the
    # navigator holds the goal on a pose this uncertain); the next good match narrows it again
    lost_sigma: tuple = (1.0, 1.0, 0.5)
    odom_noise: tuple = (0.05, 0.05, 0.05)   # odometry's noise per metre (x, y) and per radian (yaw) moved
    odom_noise_floor: tuple = (0.005, 0.005, 0.005)   # m, m, rad per scan, however little it moved


@dataclasses.dataclass
class MatchResult:
    pose: tuple                       # (x, y, yaw) map frame
    covariance: np.ndarray            # (3, 3) x, y, yaw
    inlier_share: float
    iterations: int


class LikelihoodField:
    """Distance (m) from every point of the plan to the nearest occupied cell, and its gradient,
    bilinearly interpolated."""

    def __init__(self, floorplan, max_distance: float = 1.0):
        occupied = floorplan.obstacle_mask(unknown_is_obstacle=False)
        if not occupied.any():
            raise GlocDiffError("floor-plan localizer: the plan has no wall to match against")
        free = np.where(occupied, 0, 255).astype(np.uint8)
        d = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64) * floorplan.resolution
        # to the wall's surface, not its cell's centre: a return lies on the surface
        self.distance = np.clip(d - 0.5 * floorplan.resolution, 0.0, max_distance)
        gy, gx = np.gradient(self.distance, floorplan.resolution)
        self.gx, self.gy = gx, gy
        self.resolution = float(floorplan.resolution)
        self.origin = np.array(floorplan.origin[:2], float)
        self.max_distance = max_distance

    def lookup(self, xy: np.ndarray):
        """(N, 2) map points -> distance (N,), gradient (N, 2); off the plan: max_distance, 0."""
        c = (xy - self.origin) / self.resolution - 0.5       # cell centres at integer coordinates
        h, w = self.distance.shape
        inside = (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < w - 1) & (c[:, 1] < h - 1)
        d = np.full(len(xy), self.max_distance)
        g = np.zeros((len(xy), 2))
        if inside.any():
            ci = c[inside]
            x0, y0 = np.floor(ci[:, 0]).astype(int), np.floor(ci[:, 1]).astype(int)
            fx, fy = ci[:, 0] - x0, ci[:, 1] - y0
            w00, w10, w01, w11 = (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy
            for arr, out in ((self.distance, None), (self.gx, 0), (self.gy, 1)):
                v = (w00 * arr[y0, x0] + w10 * arr[y0, x0 + 1] + w01 * arr[y0 + 1, x0] + w11 * arr[y0 + 1, x0 + 1])
                if out is None:
                    d[inside] = v
                else:
                    g[inside, out] = v
        return d, g


class FloorPlanLocalizer:
    def __init__(self, floorplan, config: FloorPlanLocalizerConfig | None = None):
        self.config = config or FloorPlanLocalizerConfig()
        self.field = LikelihoodField(floorplan)
        self.pose = None
        self.covariance = None
        self.poor = 0                 # poor matches in a row
        self.last = None              # the last MatchResult
        self._odom = None

    def set_pose(self, pose, covariance=None, odom=None):
        """An initial pose (e.g. RViz's /initialpose) and its covariance; odom: the odometry
        reading at that moment."""
        pose = tuple(float(v) for v in pose)
        if not all(math.isfinite(v) for v in pose):
            raise GlocDiffError(f"floor-plan localizer: the initial pose must be finite, got {pose}")
        self.pose = pose
        self.covariance = np.diag([0.25 ** 2, 0.25 ** 2, 0.1 ** 2]) if covariance is None else np.asarray(covariance, float)
        self._odom = None if odom is None else tuple(odom)
        self.poor = 0

    @property
    def lost(self) -> bool:
        return self.poor >= self.config.lost_after

    def predict(self, odom):
        """Move by the odometry since the last reading; the covariance grows with the motion."""
        if self.pose is None:
            raise GlocDiffError("floor-plan localizer: no initial pose yet")
        odom = tuple(float(v) for v in odom)
        if not all(math.isfinite(v) for v in odom):
            raise GlocDiffError(f"floor-plan localizer: odometry must be finite, got {odom}")
        if self._odom is not None:
            delta = compose(inverse(self._odom), odom)
            self.pose = compose(self.pose, delta)
            c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
            n, floor = self.config.odom_noise, self.config.odom_noise_floor
            dist, turn = math.hypot(delta[0], delta[1]), abs(delta[2])
            sx = max(floor[0], n[0] * dist)
            sy = max(floor[1], n[1] * dist)
            syaw = max(floor[2], n[2] * turn + 0.5 * n[2] * dist)
            r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            self.covariance = self.covariance + r @ np.diag([sx * sx, sy * sy, syaw * syaw]) @ r.T
        self._odom = odom
        return self.pose

    def correct(self, points_base: np.ndarray) -> MatchResult:
        """Match the scan's points (N, 2, base frame, metres) to the walls from the predicted pose."""
        if self.pose is None:
            raise GlocDiffError("floor-plan localizer: no initial pose yet")
        result = match_scan(self.field, points_base, self.pose, np.linalg.inv(self.covariance), self.config)
        good = result.inlier_share >= self.config.min_inlier_share
        self.poor = 0 if good else self.poor + 1
        if good:
            self.pose, self.covariance = result.pose, result.covariance
        elif self.lost:
            floor = np.square(np.asarray(self.config.lost_sigma, float))
            self.covariance = self.covariance + np.diag(np.maximum(floor - np.diag(self.covariance), 0.0))
        self.last = result
        return result


def match_scan(field: LikelihoodField, points_base: np.ndarray, prior_pose, prior_information=None,
               config: FloorPlanLocalizerConfig | None = None) -> MatchResult:
    """Gauss-Newton from prior_pose on sum(cauchy(d(R p + t)) / sigma^2) + the prior's
    quadratic; returns the pose, the posterior covariance and the share of inlier returns."""
    cfg = config or FloorPlanLocalizerConfig()
    pts = np.asarray(points_base, float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= cfg.max_range]
    if len(pts) > cfg.max_points:
        pts = pts[np.linspace(0, len(pts) - 1, cfg.max_points).astype(int)]
    prior = np.array(prior_pose, float)
    info_prior = np.zeros((3, 3)) if prior_information is None else np.asarray(prior_information, float)
    if len(pts) < 3:
        cov = np.linalg.inv(info_prior) if np.linalg.det(info_prior) > 0 else np.diag([1e6] * 3)
        return MatchResult(tuple(prior), cov, 0.0, 0)
    x = prior.copy()
    inv_s2 = min(1.0, cfg.independent_returns / len(pts)) / cfg.sigma ** 2
    c2 = cfg.outlier_scale ** 2
    h = info_prior
    for it in range(1, cfg.max_iterations + 1):
        c, s = math.cos(x[2]), math.sin(x[2])
        world = pts @ np.array([[c, s], [-s, c]]) + x[:2]
        d, g = field.lookup(world)
        w = 1.0 / (1.0 + d * d / c2)                         # Cauchy: furniture returns count little
        dxt = -s * pts[:, 0] - c * pts[:, 1]
        dyt = c * pts[:, 0] - s * pts[:, 1]
        j = np.stack([g[:, 0], g[:, 1], g[:, 0] * dxt + g[:, 1] * dyt], axis=1)   # (N, 3)
        jw = j * (w * inv_s2)[:, None]
        e = x - prior
        e[2] = wrap_angle(e[2])
        h = jw.T @ j + info_prior
        b = jw.T @ d + info_prior @ e
        try:
            step = -np.linalg.solve(h + 1e-9 * np.eye(3), b)
        except np.linalg.LinAlgError:
            break
        x = x + step
        x[2] = wrap_angle(x[2])
        if abs(step[0]) < 1e-4 and abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
            break
    c, s = math.cos(x[2]), math.sin(x[2])
    d, _ = field.lookup(pts @ np.array([[c, s], [-s, c]]) + x[:2])
    inliers = float(np.mean(d <= cfg.inlier_distance))
    try:
        cov = np.linalg.inv(h)
    except np.linalg.LinAlgError:
        cov = np.diag([1e6] * 3)
    return MatchResult((float(x[0]), float(x[1]), float(x[2])), 0.5 * (cov + cov.T), inliers, it)


def raycast(floorplan, pose, beams: int = 360, max_range: float = 8.0, step: float = None) -> np.ndarray:
    """Ranges (beams,) of a 2-D LiDAR at pose (x, y, yaw) against the plan's occupied cells,
    beam k at angle yaw + 2 pi k / beams; inf where nothing is within max_range."""
    step = step or floorplan.resolution / 2
    occupied = floorplan.obstacle_mask(unknown_is_obstacle=False)
    angles = pose[2] + 2 * np.pi * np.arange(beams) / beams
    r = np.arange(step, max_range + step, step)
    xs = pose[0] + np.cos(angles)[:, None] * r[None]
    ys = pose[1] + np.sin(angles)[:, None] * r[None]
    col = np.floor((xs - floorplan.origin[0]) / floorplan.resolution).astype(int)
    row = np.floor((ys - floorplan.origin[1]) / floorplan.resolution).astype(int)
    inside = (col >= 0) & (row >= 0) & (col < floorplan.width) & (row < floorplan.height)
    hit = np.zeros_like(inside)
    hit[inside] = occupied[row[inside], col[inside]]
    first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    return np.where(first >= 0, r[np.maximum(first, 0)], np.inf)


def scan_points(ranges: np.ndarray, angle_min: float = 0.0, angle_increment: float | None = None) -> np.ndarray:
    """Finite ranges -> (N, 2) points in the scanner's frame."""
    ranges = np.asarray(ranges, float)
    inc = 2 * np.pi / len(ranges) if angle_increment is None else angle_increment
    a = angle_min + inc * np.arange(len(ranges))
    ok = np.isfinite(ranges)
    return np.stack([ranges[ok] * np.cos(a[ok]), ranges[ok] * np.sin(a[ok])], axis=1)
