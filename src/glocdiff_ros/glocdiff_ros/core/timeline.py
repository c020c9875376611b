"""Stamped histories: poses (to re-express data made at one time in the frame of another) and the
navigator's status epochs (which frames a plan may use), looked up by stamp, never by arrival."""
from __future__ import annotations

import bisect
import collections

import numpy as np

from glocdiff_ros.core.geometry import reexpress, wrap_angle


class PoseHistory:
    def __init__(self, horizon: float = 5.0):
        self.horizon = horizon
        self.times: collections.deque = collections.deque()
        self.poses: collections.deque = collections.deque()

    def add(self, t: float, pose):
        if self.times and t < self.times[-1]:  # time went backwards (a sim reset): start over
            self.times.clear()
            self.poses.clear()
        self.times.append(float(t))
        self.poses.append(tuple(float(v) for v in pose))
        while self.times and self.times[0] < t - self.horizon:
            self.times.popleft()
            self.poses.popleft()

    @property
    def latest(self):
        return (self.times[-1], self.poses[-1]) if self.times else (None, None)

    def at(self, t: float):
        """Pose at time t, linearly interpolated; None if t is outside the history."""
        if not self.times or t < self.times[0] - 1e-6 or t > self.times[-1] + 1e-6:
            return None
        times = list(self.times)
        i = bisect.bisect_left(times, t)
        if i < len(times) and abs(times[i] - t) <= 1e-9:   # a sample at t: itself, bit for bit
            return self.poses[i]
        if i == 0:
            return self.poses[0]
        if i >= len(times):
            return self.poses[-1]
        t0, t1 = times[i - 1], times[i]
        a = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        p0, p1 = self.poses[i - 1], self.poses[i]
        yaw = p0[2] + a * float(wrap_angle(p1[2] - p0[2]))
        return (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), float(wrap_angle(yaw)))


class StatusTimeline:
    """The navigator's NAVIGATING epochs by stamp: which epoch (or none) a time falls in, and
    its goal (the one its status carried: /glocdiff/goal is cleared when a goal ends, which a
    lagging replay must not see early). A drive is the epochs of one goal joined across
    recovery turns: the policy keeps its context through a recovery turn, as the evaluator
    does, and starts afresh for a new goal."""

    def __init__(self, always_navigating: bool):
        self.always = always_navigating
        self.times, self.navigating, self.goals, self.recovering = [], [], [], []
        self.latest_stamp = -1e18
        self.generation = 0

    def add(self, t: float, navigating: bool, goal=None, recovering: bool = False):
        """recovering: a non-navigating status that is a recovery turn (NavStatus.RECOVERING)."""
        if self.times and t < self.times[-1]:       # time went backwards (a sim reset): start over
            self.times, self.navigating, self.goals, self.recovering = [], [], [], []
            self.generation += 1
            self.latest_stamp = -1e18
        self.latest_stamp = max(self.latest_stamp, t)
        if not self.navigating or self.navigating[-1] != navigating:
            self.times.append(t)
            self.navigating.append(navigating)
            self.goals.append(goal)
            self.recovering.append(bool(recovering) and not navigating)
        elif not navigating and not recovering:
            self.recovering[-1] = False             # the pause was more than a recovery turn

    def epoch_at(self, t: float):
        """The index of the NAVIGATING transition in force at t, or None when not navigating."""
        if self.always:
            return 0
        i = bisect.bisect_right(self.times, t) - 1
        return (self.generation, i) if i >= 0 and self.navigating[i] else None

    def drive_at(self, t: float):
        """The epoch that began the drive in force at t (its first epoch: earlier epochs of the
        same goal that only a recovery turn separates count as one drive), or None."""
        epoch = self.epoch_at(t)
        if epoch is None or self.always:
            return epoch
        i = epoch[1]
        while i >= 2 and self.recovering[i - 1] and self.navigating[i - 2] and self.goals[i - 2] == self.goals[i]:
            i -= 2
        return (self.generation, i)

    def goal_at(self, t: float):
        i = bisect.bisect_right(self.times, t) - 1
        return self.goals[i] if i >= 0 and self.navigating[i] else None


def newest_inputs(t: float, poses: PoseHistory, guidances, pose_timeout: float, guidance_timeout: float):
    """The pose and path guidance a live policy step on an image stamped t uses: the newest of
    each it has (no waiting), the guidance re-expressed from the pose it was made at (planner_node
    stamps it with that pose) into the frame of the pose used. guidances: (stamp, (m, 2)
    agent-frame points) in stamp order. -> (pose or None, guidance or None, reason to hold
    ("" if none), (pose stamp, guidance stamp) used or None)."""
    pose_t, pose = poses.latest
    if pose_t is None:
        return None, None, "no /localization/pose yet", None
    if abs(pose_t - t) > pose_timeout:
        return None, None, f"/localization/pose is {t - pose_t:.2f} s away from the image's stamp", None
    # the newest guidance whose pose is known here (its pose may still be on its way)
    usable = [g for g in guidances if g[0] <= pose_t + 1e-9]
    if not usable:
        return None, None, "no path guidance yet" if not guidances else "no pose at the guidance's stamp yet", None
    tg, points = usable[-1]
    used = (pose_t, tg)
    if t - tg > guidance_timeout:
        return None, None, f"path guidance {t - tg:.2f} s older than the image", used
    guidance = guidance_in(points, tg, pose, pose_t, poses)
    if guidance is None:
        return None, None, "no pose at the guidance's stamp", used
    return np.asarray(pose, dtype=float), guidance, "", used


def guidance_in(points, tg: float, pose, pose_t: float, poses: PoseHistory):
    """Guidance made at the pose stamped tg, in the frame of `pose` (stamped pose_t); None
    when the history has no pose at tg."""
    if abs(tg - pose_t) <= 1e-9:
        return np.asarray(points, dtype=float)
    made_at = poses.at(tg)
    return None if made_at is None else reexpress(points, made_at, pose)
