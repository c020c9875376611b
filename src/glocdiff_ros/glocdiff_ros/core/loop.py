"""The navigation loop's decisions, each written once. policy_node, navigator_node,
controller_node, the benchmark's episode runner and `bag eval` all call these, so what the
benchmark measures is what the robot runs:

    ContextSchedule      which camera frame enters the policy's context, when to predict,
                         when the context starts afresh
    Recovery             the paper's recovery after a collision (turn 45 degrees, then
                         re-predict; wedged, back out first) as one behaviour with start /
                         update, like Nav2's Spin and BackUp
    plan_in_base_frame   a plan re-expressed in the current base frame by the odometry since
                         its stamp; none once it is older than the waypoint timeout
    episode_end          goal reached / timeout / too many collisions
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.controller import RecoveryTurns
from glocdiff_ros.core.geometry import reexpress, wrap_angle

# stamps closer than this are the same instant (a camera's 10 Hz stamps jitter by far less)
STAMP_TOLERANCE = 1e-3


class ContextSchedule:
    """The policy's context frames, chosen by image stamp: the first frame of a drive, then
    every frame at least `frame_spacing` after the last one taken (the model card's spacing).
    A drive is one goal; a recovery turn keeps the context (no frame enters during the turn)."""

    def __init__(self, frame_spacing: float):
        if not (math.isfinite(frame_spacing) and frame_spacing >= 0):
            raise ValueError(f"frame_spacing must be finite and >= 0 s, got {frame_spacing}")
        self.frame_spacing = float(frame_spacing)
        self.drive = None
        self.reset()

    def reset(self):
        self.last = -math.inf

    def begin(self, drive) -> bool:
        """The drive an image belongs to (any key naming one goal's drive; a recovery turn
        does not end it). True when it is a new drive: the caller clears the policy's context
        before the next frame."""
        if drive == self.drive:
            return False
        self.drive = drive
        self.reset()
        return True

    def is_context_frame(self, t: float) -> bool:
        return t - self.last >= self.frame_spacing - STAMP_TOLERANCE

    def admit(self, t: float) -> bool:
        """Whether the image stamped t enters the context (and, if so, it is taken). A frame
        stamped more than a spacing (and a second) before the last one taken means time went
        back (a simulator reset, or one bad stamp far in the future taken before): the schedule
        starts over from it rather than wait for time to catch up."""
        if t < self.last - max(self.frame_spacing, 1.0):
            self.reset()
        if not self.is_context_frame(t):
            return False
        self.last = float(t)
        return True

    def predict_on(self, newer_stamps=()) -> bool:
        """After a frame was admitted: predict on it, unless a newer frame already waiting is
        a context frame too (inference fell behind: only the newest is worth predicting on)."""
        return not any(self.is_context_frame(t) for t in newer_stamps)


@dataclasses.dataclass
class RecoveryConfig:
    angle: float = 0.785398           # rad (45 degrees) turned on the spot after a collision (navigator_node recovery_angle)
    timeout: float = 3.0              # s; each phase (backing out, turning) ends here even if short (recovery_timeout)
    angular_speed: float = 1.0        # rad/s commanded (controller_node recovery_angular_speed)
    stuck_distance: float = 0.1       # m; a collision this near the last recovery's start: wedged
    backup_distance: float = 0.0      # m backed straight out before the turn when wedged; 0: never (recovery_backup_distance)
    backup_speed: float = 0.15        # m/s backwards while backing out (controller_node recovery_backup_speed)


class Recovery:
    """The paper's recovery: on a collision, turn `angle` on the spot, then re-predict. Which
    way: away from the side that touched, the same way again while wedged (RecoveryTurns).
    Wedged (touching again within stuck_distance of where the last recovery began: turning
    alone did not free it), it first backs straight out `backup_distance`, as Nav2 backs up
    after its Spin: a robot pressed into a table corner cannot turn free on the spot.
    One drive's recoveries share that memory; reset() for a new goal."""

    TURN, BACK_UP = "turn", "back_up"

    def __init__(self, config: RecoveryConfig | None = None):
        self.config = config or RecoveryConfig()
        if not (self.config.backup_distance >= 0.0 and self.config.backup_speed > 0.0):
            raise ValueError(f"recovery backup_distance must be >= 0 m and backup_speed > 0 m/s, got "
                             f"{self.config.backup_distance} and {self.config.backup_speed}")
        self.turns = RecoveryTurns(self.config.stuck_distance)
        self.reset()

    def reset(self):
        self.turns.reset()
        self.active = False
        self.phase = self.TURN
        self.direction = 1.0
        self.backups = 0                  # backing-out phases since the reset
        self._since = self._yaw = 0.0
        self._xy = (math.nan, math.nan)

    @property
    def backing(self) -> bool:
        """True while the recovery backs out (then it turns)."""
        return self.active and self.phase == self.BACK_UP

    def start(self, bearing: float, pose, t: float) -> float:
        """A collision at pose (x, y, yaw, map frame) touching at bearing (rad, base frame)
        at time t -> the turn's direction (+1 counter-clockwise)."""
        self.direction = self.turns.direction(bearing, pose[:2])
        wedged = self.turns.stuck and self.config.backup_distance > 0.0
        self.phase = self.BACK_UP if wedged else self.TURN
        self.backups += int(wedged)
        self.active, self._since = True, float(t)
        self._xy, self._yaw = (float(pose[0]), float(pose[1])), float(pose[2])
        return self.direction

    def update(self, pose, t: float) -> bool:
        """The robot's pose (x, y, yaw) at time t -> True while the recovery goes on: backing
        out until `backup_distance` from where it touched, then turning until `angle` (each
        at most `timeout`; a non-finite pose ends a phase at its timeout only)."""
        if not self.active:
            return False
        cfg = self.config
        if self.phase == self.BACK_UP:
            moved = math.dist((float(pose[0]), float(pose[1])), self._xy)
            if moved >= cfg.backup_distance or t - self._since > cfg.timeout:
                self.phase, self._since, self._yaw = self.TURN, float(t), float(pose[2])
            return True
        turned = abs(float(wrap_angle(float(pose[2]) - self._yaw)))
        if turned >= cfg.angle or t - self._since > cfg.timeout:
            self.active = False
        return self.active

    @staticmethod
    def command(direction: float, config: RecoveryConfig, backing: bool = False) -> tuple[float, float]:
        """(v, w) the controller drives while recovering, before its acceleration limits."""
        if backing:
            return -config.backup_speed, 0.0
        return 0.0, (-1.0 if direction < 0 else 1.0) * config.angular_speed


def plan_in_base_frame(points, stamp: float, now: float, odom, waypoint_timeout: float):
    """A plan made in the base frame at `stamp` -> (points in the base frame now, or None,
    and why not). odom: a core.timeline.PoseHistory of the odometry; a plan older than the
    history (or newer than it) is taken as made here (best effort)."""
    age = now - stamp
    if age > waypoint_timeout:
        return None, f"waypoints are {age:.2f} s old (timeout {waypoint_timeout} s)"
    t_odom, pose_now = odom.latest
    if t_odom is None:
        return None, "no odometry yet"
    pose_then = odom.at(stamp)
    if pose_then is None:
        pose_then = pose_now
    return reexpress(np.asarray(points, float), pose_then, pose_now), ""


REACHED, TIMEOUT, TOO_MANY_COLLISIONS = "reached", "timeout", "too_many_collisions"


def episode_end(distance: float, elapsed: float, collisions: int, goal_tolerance: float, timeout: float,
                max_collisions: int = 0):
    """How a drive ends now, or None while it goes on: REACHED within goal_tolerance (m),
    TIMEOUT past `timeout` s, TOO_MANY_COLLISIONS at max_collisions (0: no limit)."""
    if distance <= goal_tolerance:
        return REACHED
    if elapsed > timeout:
        return TIMEOUT
    if max_collisions and collisions >= max_collisions:
        return TOO_MANY_COLLISIONS
    return None
