"""Remaking a recorded plan from the inputs its stamps name. A live plan
(/glocdiff/waypoints) records the stamps of its context frames, of the pose and of the path
guidance it used, and its goal; with those messages from a bag, the same policy gives the same
waypoints (the sampler is seeded from the image stamp), with no waiting and whatever order the
messages come in. policy_node's replay mode and `glocdiff bag eval` both call resolve and remake_plan."""
from __future__ import annotations

import dataclasses

import numpy as np

from glocdiff_ros.core.geometry import reexpress
from glocdiff_ros.core.policy import stamp_seed

Stamp = tuple   # (sec, nanosec)


def stamp_sec(stamp: Stamp) -> float:
    return stamp[0] + stamp[1] * 1e-9


@dataclasses.dataclass(frozen=True)
class PlanRecord:
    stamp: Stamp                     # the image predicted on (the plan's header stamp)
    context: tuple                   # the context frames' stamps, oldest first (the first repeated while few)
    pose_stamp: Stamp
    guidance_stamp: Stamp
    goal: tuple                      # (x, y) map frame


class InputStore:
    """The messages a replay may need, by exact stamp: images, poses, path guidance."""

    def __init__(self, max_images: int = 600, max_poses: int = 20000):
        self.images: dict = {}           # stamp -> (H, W, 3) uint8
        self.poses: dict = {}            # stamp -> (x, y, yaw)
        self.guidances: dict = {}        # stamp -> (m, 2)
        self.obstacles: dict = {}        # stamp (the guidance's) -> (N, 2) map-frame points (map_clearance)
        self.max_images, self.max_poses = max_images, max_poses
        self.newest = -np.inf            # the newest image stamp seen (s)

    def add_image(self, stamp: Stamp, rgb):
        self.images[stamp] = rgb
        self.newest = max(self.newest, stamp_sec(stamp))
        while len(self.images) > self.max_images:
            self.images.pop(min(self.images))

    def add_pose(self, stamp: Stamp, pose):
        self.poses[stamp] = tuple(float(v) for v in pose)
        while len(self.poses) > self.max_poses:
            self.poses.pop(min(self.poses))

    def add_guidance(self, stamp: Stamp, points):
        self.guidances[stamp] = np.asarray(points, dtype=float)
        while len(self.guidances) > self.max_poses:
            self.guidances.pop(min(self.guidances))

    def add_obstacles(self, stamp: Stamp, points):
        """planner_node's /glocdiff/obstacles window, as points, stamped as its guidance; a replay
        without them chooses on the depth alone."""
        self.obstacles[stamp] = np.asarray(points, dtype=float).reshape(-1, 2)
        while len(self.obstacles) > self.max_poses:
            self.obstacles.pop(min(self.obstacles))

    def missing(self, record: PlanRecord) -> list[str]:
        """What the store still lacks to remake the plan (empty: everything is here)."""
        out = [f"image {stamp_sec(s):.3f}" for s in dict.fromkeys(record.context) if s not in self.images]
        if record.pose_stamp not in self.poses:
            out.append(f"pose {stamp_sec(record.pose_stamp):.3f}")
        if record.guidance_stamp not in self.guidances:
            out.append(f"guidance {stamp_sec(record.guidance_stamp):.3f}")
        elif record.guidance_stamp != record.pose_stamp and record.guidance_stamp not in self.poses:
            out.append(f"pose {stamp_sec(record.guidance_stamp):.3f} (the guidance's)")
        return out


def resolve(record: PlanRecord, store: InputStore):
    """The recorded plan's inputs from the store -> (frames, pose, guidance in the pose's
    frame). Raises KeyError naming what the store lacks."""
    missing = store.missing(record)
    if missing:
        raise KeyError(", ".join(missing))
    pose = store.poses[record.pose_stamp]
    guidance = store.guidances[record.guidance_stamp]
    if record.guidance_stamp != record.pose_stamp:       # as core.timeline.guidance_in re-expresses it live
        guidance = reexpress(guidance, store.poses[record.guidance_stamp], pose)
    return [store.images[s] for s in record.context], np.asarray(pose, dtype=float), guidance


def remake_plan(policy, record: PlanRecord, inputs, seed: int, map_obstacles=None):
    """The policy's step on a recorded plan's inputs (resolve()) -> PolicyOutput. The context
    is rebuilt from the recorded frames (the policy's own is replaced). map_obstacles: the
    store's obstacles for the record's guidance stamp (map_clearance), if any."""
    frames, pose, guidance = inputs
    policy.reset()
    for s, frame in zip(record.context, frames):
        policy.push_image(frame, stamp=s)
    return policy.step(pose, record.goal, guidance, seed=stamp_seed(seed, *record.stamp), map_obstacles=map_obstacles)
