"""A simulator clock that waits for localization: a test bench's answer to a slow machine.

A fixed real_time_factor lets /localization/pose fall behind sim time when the CPU is short;
the policy then holds (its pose is older than the image) and the robot stops where a fast
machine would have driven on. With a bound set, the simulator does not step while the newest
pose lags sim time by more than it. A robot's clock cannot wait, so this is for benches only;
and a localization that stops answering (killed, respawning) gets `gone_after` wall seconds,
after which the clock runs free until a pose is heard again.
"""
from __future__ import annotations

import math

from glocdiff_ros.core.errors import GlocDiffError


class PoseLagPacer:
    def __init__(self, max_lag: float, gone_after: float = 2.0):
        if not (math.isfinite(max_lag) and max_lag >= 0):
            raise GlocDiffError(f"pace_pose_lag must be a finite number >= 0 (0: off), got {max_lag!r}")
        self.max_lag, self.gone_after = float(max_lag), float(gone_after)
        self.stamp = -math.inf     # sim time of the newest pose heard
        self.heard = -math.inf     # wall time it was heard

    def on_pose(self, stamp: float, wall: float):
        if math.isfinite(stamp):
            self.stamp = max(self.stamp, stamp)
            self.heard = wall

    def holds(self, sim_time: float, wall: float) -> bool:
        """True while the simulator should not step: on, a pose heard lately, and it lags."""
        return (self.max_lag > 0 and wall - self.heard < self.gone_after
                and sim_time - self.stamp > self.max_lag)
