"""The classical baselines of the benchmark, on the same PD controller as GlocDiff:

  Map-A*       the floor plan plus obstacles from the depth module's predicted depth
               (bird's-eye occupancy), A* replanned as they appear (the paper's Map-A*);
               with the simulator's true depth instead: what a depth camera would give it;
  costmap A*   the floor plan plus obstacles from the 2-D LiDAR, A* replanned: what a user
               would build with Nav2 instead (static layer + obstacle layer, no decay).

Both plan on core.planner.MarkedPlanner: when the marks leave no path (noise closing a door),
they are cleared and the plan falls back to the floor plan, as Nav2's clear-costmap recovery."""
from __future__ import annotations

import numpy as np
import torch

from glocdiff_ros.core.costmap import ObstacleGridConfig, scan_points
from glocdiff_ros.core.guidance import GuidanceConfig, path_guidance
from glocdiff_ros.core.loop import ContextSchedule
from glocdiff_ros.core.planner import MarkedPlanner
from glocdiff_ros.benchmark.method import Method


class ObservedMapAStar(Method):
    def __init__(self, world, sensor: str, cfg, depth_net=None, camera=None, grid: ObstacleGridConfig | None = None,
                 guidance: GuidanceConfig | None = None):
        if sensor not in ("depth", "true_depth", "lidar"):
            raise ValueError(f"sensor must be 'depth', 'true_depth' or 'lidar', got {sensor!r}")
        if sensor == "depth" and (depth_net is None or camera is None):
            raise ValueError("Map-A* needs the depth module and the camera model")
        if sensor == "true_depth" and camera is None:
            raise ValueError("Map-A* on true depth needs the camera model")
        self.name = {"depth": "Map-A*", "true_depth": "Map-A* (true depth)", "lidar": "costmap A*"}[sensor]
        self.world, self.sensor, self.cfg = world, sensor, cfg
        self.depth_net, self.camera = depth_net, camera
        self.planner = MarkedPlanner(world.floorplan,
                                     grid=grid or ObstacleGridConfig(max_range=4.0 if sensor == "lidar" else 2.5))
        self.guidance = guidance or GuidanceConfig()

    def reset(self, sim, goal):
        self.goal = goal
        self.planner.reset()
        self.schedule = ContextSchedule(self.cfg.frame_spacing)   # observes at the policy's frame spacing

    def _observe(self, sim, pose):
        if self.sensor == "lidar":
            pts = scan_points(sim.scan(), self.planner.grid.config.max_range)
        elif self.sensor == "true_depth":
            pts = self.camera(sim.render()[1])
        else:
            rgb, _ = sim.render()
            x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float().div(255)
            with torch.no_grad():
                depth = self.depth_net.predict_depth(x)[0, 0].numpy()
            pts = self.camera(depth)
        self.planner.mark_points(pts, pose)

    def on_frame(self, sim, pose, t):
        if self.schedule.admit(t):
            self._observe(sim, pose)

    def plan(self, pose, t):
        return t, path_guidance(self.planner.plan(pose[:2], self.goal).path, pose, self.guidance)
