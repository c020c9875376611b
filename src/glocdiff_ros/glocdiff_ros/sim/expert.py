"""Training data from the simulator: an expert that knows the true map drives the AGV, and
every recorded frame becomes a sample (5 context frames, pose, goal, floor-plan guidance,
the next 32 expert waypoints). Recovery data: random off-path excursions, after which the
expert brings the robot back (the labels are always the expert's plan from where the robot is).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.controller import ControllerConfig, PDController
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.geometry import world_to_agent
from glocdiff_ros.core.guidance import GuidanceConfig, guidance_points, resample_path, smooth_path
from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import World


@dataclasses.dataclass
class ExpertConfig:
    horizon: int = 32
    spacing: float = 0.045
    frame_period: float = 0.2        # s between recorded frames = context frame spacing
    control_period: float = 0.1      # s, expert control rate 10 Hz
    max_time: float = 150.0          # s per episode
    max_collisions: int = 15         # an expert this stuck ends the episode
    goal_tolerance: float = 0.15
    recovery_prob: float = 0.6       # share of episodes with off-path excursions
    excursion_rate: float = 0.12     # per second, while driving
    excursion_time: tuple = (0.6, 1.8)
    expert_radius: float = 0.24      # the expert keeps a margin beyond the robot's 0.18 m ...
    expert_wall_cost: float = 1.0
    expert_wall_distance: float = 0.3
    expert_lookahead: float = 0.25
    expert_kp_linear: float = 1.2    # the shipped data's (the deployed controller drives 1.6)
    label_smoothing: int = 5         # cells of moving average on the expert path


def expert_waypoints(planners, pose, goal, horizon: int, spacing: float, smoothing: int = 5):
    """(horizon, 2) world-frame expert waypoints from pose (excluding the pose itself).
    planners: tried in order (the margin planner first, the bare-radius one if it finds no way)."""
    for i, planner in enumerate(planners):
        try:
            path = planner.plan(pose[:2], goal).path
            break
        except PlanningError:
            if i == len(planners) - 1:
                raise
    pts = resample_path(smooth_path(path, smoothing), spacing, horizon + 1)[1:]
    if len(pts) < horizon:
        pts = np.concatenate([pts, np.repeat((pts[-1:] if len(pts) else path[-1:]), horizon - len(pts), 0)])
    return pts


def record_episode(sim: AgvSim, world: World, episode, rng, cfg: ExpertConfig, fp_planner: FloorPlanPlanner,
                   true_planner: list, guidance_cfg: GuidanceConfig):
    """Drive one episode; returns dict of per-frame arrays (rgb, depth, pose, guidance_w, waypoints_w)."""
    sim.reset(episode.start)
    goal = np.asarray(episode.goal, dtype=float)
    controller = PDController(ControllerConfig(lookahead=cfg.expert_lookahead, kp_linear=cfg.expert_kp_linear))
    frames = {k: [] for k in ("rgb", "depth", "pose", "guidance_w", "waypoints_w", "excursion")}
    recovery = rng.random() < cfg.recovery_prob
    excursion_left, excursion_cmd = 0.0, (0.0, 0.0)
    backoff_left = 0.0
    steps_per_control = max(1, round(cfg.control_period / sim.config.dt))
    controls_per_frame = max(1, round(cfg.frame_period / cfg.control_period))
    t, k = 0.0, 0
    while t < cfg.max_time and sim.collisions <= cfg.max_collisions:
        pose = sim.pose
        if math.dist(pose[:2], goal) < cfg.goal_tolerance:
            break
        try:
            wp_w = expert_waypoints(true_planner, pose, goal, cfg.horizon, cfg.spacing, cfg.label_smoothing)
        except PlanningError:
            break
        if k % controls_per_frame == 0:
            try:
                fp_path = fp_planner.plan(pose[:2], goal).path
            except PlanningError:
                break
            rgb, depth = sim.render()
            frames["rgb"].append(rgb)
            frames["depth"].append(np.minimum(depth, 20.0).astype(np.float16))
            frames["pose"].append(pose)
            frames["guidance_w"].append(guidance_points(fp_path, guidance_cfg))
            frames["waypoints_w"].append(wp_w)
            frames["excursion"].append(excursion_left > 0)
        if recovery and excursion_left <= 0 and rng.random() < cfg.excursion_rate * cfg.control_period:
            excursion_left = float(rng.uniform(*cfg.excursion_time))
            excursion_cmd = (float(rng.uniform(0.0, 0.4)), float(rng.uniform(-1.2, 1.2)))
        if backoff_left > 0:           # after a collision: reverse a little, then replan
            v, w = -0.15, 0.0
            backoff_left -= cfg.control_period
        elif excursion_left > 0:
            v, w = excursion_cmd
            excursion_left -= cfg.control_period
        else:
            v, w = controller.command(world_to_agent(wp_w, pose), cfg.control_period)
        for _ in range(steps_per_control):
            if sim.step(v, w).collided:
                excursion_left = 0.0
                backoff_left = 0.4 if v > 0 else 0.0
                controller.reset()
                break
        t += cfg.control_period
        k += 1
    return {k: np.asarray(v) for k, v in frames.items()}, math.dist(sim.pose[:2], goal) < cfg.goal_tolerance + 0.1


def expert_planner_for(world: World, cfg: ExpertConfig) -> list:
    """Planners on the true map (walls and furniture): with the expert's margin, then bare."""
    truth = world.true_map()
    margin = FloorPlanPlanner(truth, PlannerConfig(robot_radius=cfg.expert_radius, wall_cost=cfg.expert_wall_cost,
                                                   wall_cost_distance=cfg.expert_wall_distance, snap_distance=0.3))
    bare = FloorPlanPlanner(truth, PlannerConfig(wall_cost=cfg.expert_wall_cost, wall_cost_distance=0.3,
                                                 snap_distance=0.6))
    return [margin, bare]
