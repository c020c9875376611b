"""PD waypoint tracker: the last stage of the paper's pipeline, waypoints -> cmd_vel.

Track a look-ahead point on the waypoint set (agent frame): the angular command is PD on its
bearing, the linear command is P on its distance, slowed by the bearing so the robot turns
before it drives, and both are limited in velocity and acceleration.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class ControllerConfig:
    lookahead: float = 0.35          # m along the waypoints
    kp_linear: float = 1.6           # 1/s on the look-ahead distance: 0.5 m/s reachable at 0.35 m (1.2 tops at 0.42)
    kp_angular: float = 2.5          # 1/s on the bearing
    kd_angular: float = 0.15         # s, damping on the bearing rate
    max_linear: float = 0.5          # m/s
    max_angular: float = 1.5         # rad/s
    max_linear_accel: float = 1.0    # m/s^2
    max_angular_accel: float = 4.0   # rad/s^2
    rotate_in_place_angle: float = 1.0  # rad; beyond this bearing only turn
    goal_tolerance: float = 0.1      # m; waypoints ending closer than this: stop


def recovery_turn_direction(bearing: float) -> float:
    """The paper's recovery turns 45 degrees clockwise after a collision, whatever touched;
    a robot that knows where it touched can do better: turn away from that side (bearing,
    rad in the base frame, +left), so that it faces away from the obstacle; head-on or
    unknown (NaN): counter-clockwise."""
    if not math.isfinite(bearing) or abs(math.sin(bearing)) <= 0.1:
        return 1.0
    return -math.copysign(1.0, math.sin(bearing))


def guided_turn_direction(path_bearing: float, bearing: float, ahead: float = 0.2) -> float:
    """Turn toward where the plan leads (path_bearing: rad in the base frame of the path
    ~0.5 m on, planned with the contact marked), so that the re-prediction starts facing the
    way around; with the path ahead (within `ahead` rad) or unknown (NaN), away from the
    touched side as recovery_turn_direction."""
    if math.isfinite(path_bearing) and abs(path_bearing) > ahead:
        return math.copysign(1.0, path_bearing)
    return recovery_turn_direction(bearing)


class RecoveryTurns:
    """Which way each recovery turn goes, over one drive: away from the side that touched
    (`recovery_turn_direction`), except when the robot touches again before it has moved
    `stuck_distance` from where the last turn began. Wedged between two obstacles (a table
    and a wall, a door frame), the touched side alternates, and turning away from it rocks
    the robot +-45 degrees on the spot until the time runs out; turning the same way again
    adds the turns up until it faces a way out."""

    def __init__(self, stuck_distance: float = 0.1):
        self.stuck_distance = stuck_distance
        self.reset()

    def reset(self):
        self._last_xy, self._last_direction = None, 0.0
        self.stuck = False        # the last direction() was asked while wedged

    def direction(self, bearing: float, xy) -> float:
        """+1 (counter-clockwise) or -1 for a turn starting at xy (map frame, m); bearing as
        in recovery_turn_direction. A non-finite xy (no pose) never counts as stuck."""
        x, y = float(xy[0]), float(xy[1])
        here = (x, y) if math.isfinite(x) and math.isfinite(y) else None
        stuck = (here is not None and self._last_xy is not None
                 and math.dist(here, self._last_xy) < self.stuck_distance)
        self.stuck = stuck
        d = self._last_direction if stuck else recovery_turn_direction(bearing)
        self._last_xy = here
        self._last_direction = d
        return d


class PDController:
    def __init__(self, config: ControllerConfig | None = None):
        self.config = config or ControllerConfig()
        self.reset()

    def reset(self):
        self.v = self.w = 0.0
        self._last_bearing = None

    @staticmethod
    def lookahead_point(waypoints: np.ndarray, distance: float) -> np.ndarray:
        """The point `distance` metres along the polyline origin -> waypoints (or its end)."""
        pts = np.vstack([[0.0, 0.0], np.asarray(waypoints, dtype=float).reshape(-1, 2)])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if s[-1] <= distance:
            return pts[-1]
        k = int(np.searchsorted(s, distance)) - 1
        t = (distance - s[k]) / max(seg[k], 1e-12)
        return pts[k] + t * (pts[k + 1] - pts[k])

    def command(self, waypoints: np.ndarray, dt: float) -> tuple[float, float]:
        """(v, w) towards waypoints given in the current base frame."""
        cfg = self.config
        wp = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        if len(wp) == 0 or not np.isfinite(wp).all():
            return self.limit(0.0, 0.0, dt)
        # track what is ahead: drop the waypoints before the one nearest to the robot
        nearest = int(np.argmin(np.einsum("ij,ij->i", wp, wp)))
        wp = wp[nearest:]
        target = self.lookahead_point(wp, cfg.lookahead)
        dist = float(np.hypot(*target))
        if float(np.hypot(*wp[-1])) < cfg.goal_tolerance or dist < 1e-3:
            self._last_bearing = None
            return self.limit(0.0, 0.0, dt)
        bearing = math.atan2(target[1], target[0])
        rate = 0.0 if self._last_bearing is None or dt <= 0 else (bearing - self._last_bearing) / dt
        self._last_bearing = bearing
        w = cfg.kp_angular * bearing + cfg.kd_angular * rate
        if abs(bearing) > cfg.rotate_in_place_angle:
            v = 0.0
        else:
            v = cfg.kp_linear * dist * max(0.0, math.cos(bearing)) ** 2
        return self.limit(v, w, dt)

    def limit(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """(v, w) within the velocity limits, and within the acceleration limits of the last
        command over dt (dt 0: at once); the result is the new last command."""
        cfg = self.config
        v = float(np.clip(v, -cfg.max_linear, cfg.max_linear))
        w = float(np.clip(w, -cfg.max_angular, cfg.max_angular))
        if dt > 0:
            dv, dw = cfg.max_linear_accel * dt, cfg.max_angular_accel * dt
            v = self.v + float(np.clip(v - self.v, -dv, dv))
            w = self.w + float(np.clip(w - self.w, -dw, dw))
        self.v, self.w = v, w
        return v, w
