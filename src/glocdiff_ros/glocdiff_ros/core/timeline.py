"""Stamped histories: poses (to re-express data made at one time in the frame of another) and the
navigator's status epochs (which frames a plan may use), looked up by stamp, never by arrival."""
from __future__ import annotations

import bisect
import collections
import math

from glocdiff_ros.core.geometry import wrap_angle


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
    lagging replay must not see early)."""

    def __init__(self, always_navigating: bool):
        self.always = always_navigating
        self.times, self.navigating, self.goals = [], [], []
        self.latest_stamp = -1e18
        self.generation = 0

    def add(self, t: float, navigating: bool, goal=None):
        if self.times and t < self.times[-1]:       # time went backwards (a sim reset): start over
            self.times, self.navigating, self.goals = [], [], []
            self.generation += 1
            self.latest_stamp = -1e18
        self.latest_stamp = max(self.latest_stamp, t)
        if not self.navigating or self.navigating[-1] != navigating:
            self.times.append(t)
            self.navigating.append(navigating)
            self.goals.append(goal)

    def epoch_at(self, t: float):
        """The index of the NAVIGATING transition in force at t, or None when not navigating."""
        if self.always:
            return 0
        i = bisect.bisect_right(self.times, t) - 1
        return (self.generation, i) if i >= 0 and self.navigating[i] else None

    def goal_at(self, t: float):
        i = bisect.bisect_right(self.times, t) - 1
        return self.goals[i] if i >= 0 and self.navigating[i] else None
