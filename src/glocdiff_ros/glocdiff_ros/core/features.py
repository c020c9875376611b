"""Policy inputs built the same way for training data and for the deployed policy: the
floor-plan image and the pose/goal vector (so train and deploy cannot drift apart)."""
from __future__ import annotations

import math

import cv2
import numpy as np

from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.geometry import world_to_agent


class FloorPlanImage:
    """The whole floor plan (walls = 1) scaled into size x size, aspect kept, zero padded;
    and the map of world coordinates into that image's [0, 1] square."""

    def __init__(self, floorplan: FloorPlan, size: int = 128):
        self.floorplan, self.size = floorplan, size
        h, w = floorplan.grid.shape
        self.scale = size / max(h, w)                          # image px per cell
        walls = floorplan.obstacle_mask().astype(np.float32)
        nh, nw = max(1, round(h * self.scale)), max(1, round(w * self.scale))
        small = cv2.resize(walls, (nw, nh), interpolation=cv2.INTER_AREA)
        img = np.zeros((size, size), np.float32)
        img[:nh, :nw] = np.clip(small * 2.0, 0.0, 1.0)         # thin walls stay visible
        self.image = img                                      # row 0 at the map origin (y up)

    def normalise(self, xy) -> np.ndarray:
        px = (np.asarray(xy, dtype=float) - np.asarray(self.floorplan.origin[:2])) / self.floorplan.resolution
        return px * self.scale / self.size


def pose_goal_vector(fp_image: FloorPlanImage, pose, goal_xy, goal_scale: float = 10.0) -> np.ndarray:
    """(9,) float32: pose in the floor-plan image square, heading, goal in the agent frame and
    in the image square."""
    p = fp_image.normalise(pose[:2])
    g = fp_image.normalise(goal_xy)
    ga = world_to_agent(goal_xy, pose)
    dist = float(np.hypot(*ga))
    return np.array([p[0], p[1], math.cos(pose[2]), math.sin(pose[2]), ga[0] / goal_scale, ga[1] / goal_scale,
                     dist / goal_scale, g[0], g[1]], dtype=np.float32)
