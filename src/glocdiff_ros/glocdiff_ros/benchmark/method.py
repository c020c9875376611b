"""What the episode runner drives: a method sees camera frames (as policy_node does), offers
its newest plan to the controller, and hears of collisions (as planner_node does)."""
from __future__ import annotations

import math

import numpy as np

from glocdiff_ros.core.controller import PDController
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.geometry import world_to_agent
from glocdiff_ros.core.guidance import GuidanceConfig, guidance_points, path_guidance
from glocdiff_ros.core.loop import ContextSchedule
from glocdiff_ros.core.planner import FloorPlanPlanner, MarkedPlanner, PlannerConfig
from glocdiff_ros.core.settings import node_config
from glocdiff_ros.sim.depth_camera import DepthCameraConfig, depth_camera


class Method:
    name = "method"

    def reset(self, sim, goal):
        self.goal = goal

    def on_frame(self, sim, pose, t):
        """A camera frame at sim time t, pose: the pose told (map frame)."""

    def plan(self, pose, t):
        """The newest plan -> (stamp, (m, 2) points in the base frame at that stamp) or None."""
        raise NotImplementedError

    def on_collision(self, pose, bearing: float):
        """Before the recovery turn; pose: the method's pose when it touched, bearing: where
        (base frame, rad)."""

    def on_recovered(self):
        """The recovery turn is over (the navigator is NAVIGATING again)."""


class LocAStar(Method):
    """Follow the floor-plan path with the PD controller."""

    name = "Loc-A*"

    def __init__(self, world, guidance: GuidanceConfig | None = None, planner: PlannerConfig | None = None):
        self.planner = FloorPlanPlanner(world.floorplan, planner or PlannerConfig())
        self.guidance = guidance or GuidanceConfig()

    def plan(self, pose, t):
        return t, path_guidance(self.planner.plan(pose[:2], self.goal).path, pose, self.guidance)


class GlocDiffMethod(Method):
    """The policy as policy_node runs it: context frames by the schedule, a prediction on each
    (the guidance planned from the pose told, as planner_node does for every pose), the plan
    dropped at a collision and followed again only once a new one is made after the turn."""

    name = "GlocDiff"

    def __init__(self, world, policy, cfg, guidance: GuidanceConfig | None = None,
                 planner: PlannerConfig | None = None, use_path=True, contacts: bool = False,
                 contact_map: bool = False, oracle_depth: bool = False, contact_depth: float = 0.5,
                 seen=None, obstacle_radius: float = 0.0, obstacles_seen: bool = True, params_dir=None):
        self.policy = policy
        # > 0 with the policy's map_clearance: the walls and marks this near, as planner_node publishes them
        self.obstacle_radius, self.obstacles_seen = float(obstacle_radius), bool(obstacles_seen)
        self.oracle_depth = oracle_depth   # a diagnostic: choose by the simulator's true depth (RGB-D style)
        self.contacts = contacts           # tell the policy where the robot touched (Policy.mark_contact)
        self.cfg = cfg
        self.contact_map = contact_map     # the floor-plan planner also avoids where the robot touched
        # seen: a SeenObstacleConfig: the depth of each step marked on the plan (planner_node seen_marks)
        self.planner = MarkedPlanner(world.floorplan, planner or PlannerConfig(), contact_depth=contact_depth, seen=seen)
        self.guidance = guidance or GuidanceConfig()
        self.use_path = use_path
        self.schedule = ContextSchedule(cfg.frame_spacing)
        policy.set_floorplan(world.floorplan, key=world.name)
        self.latencies = []
        # an RGB-D model reads the depth camera's image, as sim_agv_node depth_faults gives it
        self.depth_camera = None
        if policy.reads_depth:
            self.depth_camera = node_config("sim_agv_node", DepthCameraConfig, params_dir, prefix="depth.")

    def reset(self, sim, goal):
        self.goal = goal
        self.policy.reset()
        self.planner.reset()
        self.schedule.reset()
        self._plan = self._pending = None
        self.guidance_map, self.guidance_t = None, -math.inf   # the last guidance made, map frame
        self.depth_rng = np.random.default_rng(0)               # the depth camera's faults, per episode

    def on_frame(self, sim, pose, t):
        if not self.schedule.admit(t):
            return
        rgb, depth = sim.render()
        if self.depth_camera is not None:
            self.policy.push_frame(None, depth_camera(depth, self.depth_rng, self.depth_camera), pose=pose)
        else:
            self.policy.push_frame(rgb, depth if self.oracle_depth else None, pose=pose)
        if self._pending is not None and t < self._pending[2] - 1e-9:
            return                            # a prediction is under way (EvalConfig.policy_latency)
        try:
            path = self.planner.plan(pose[:2], self.goal).path
            self.guidance_map, self.guidance_t = guidance_points(path, self.guidance), t
        except PlanningError:   # planner_node publishes nothing; policy_node uses the last one while young
            if self.guidance_map is None or t - self.guidance_t > self.cfg.guidance_timeout + 1e-9:
                raise
        guidance = world_to_agent(self.guidance_map, pose)
        if not self.use_path:
            guidance = np.zeros_like(guidance)
        near = (self.planner.obstacles_near(pose[:2], self.obstacle_radius, self.obstacles_seen)
                if self.policy.config.map_clearance and self.obstacle_radius > 0 else None)
        out = self.policy.step(pose, self.goal, guidance, map_obstacles=near)
        self.latencies.append(out.latency)
        if self.planner.seen is not None and self.policy.last_depth is not None:
            self.planner.mark_seen(self.policy.last_depth, pose)      # planner_node: policy_node's /glocdiff/depth
        self._pending = (t, out.chosen, t + self.cfg.policy_latency)

    def plan(self, pose, t):
        if self._pending is not None and t >= self._pending[2] - 1e-9:   # the prediction has come
            self._plan, self._pending = self._pending[:2], None
        return self._plan

    def path_bearing(self, pose) -> float:
        """Bearing (rad, base frame at pose) of the plan's point 0.5 m on; NaN without a plan."""
        try:
            path = self.planner.plan(pose[:2], self.goal).path
        except PlanningError:
            return math.nan
        target = PDController.lookahead_point(world_to_agent(path, pose)[1:], 0.5)
        return math.atan2(target[1], target[0]) if np.hypot(*target) > 1e-3 else math.nan

    def on_collision(self, pose, bearing: float):
        self._plan = self._pending = None
        if self.contacts:
            self.policy.mark_contact(pose, bearing)
        if self.contact_map:
            self.planner.mark_contact(pose, bearing)

    def on_recovered(self):
        self._plan = self._pending = None

    def reseed(self, seed: int):
        """The sampler's seed for the next episode: results then depend on the episode, not
        on which episodes a worker process happened to run before."""
        self.policy.generator.manual_seed(int(seed))
