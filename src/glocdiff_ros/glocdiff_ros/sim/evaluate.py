"""The fast evaluator: episodes driven by the same core/ and sim/ code the nodes run, without
DDS, as fast as the CPU goes. The paper's protocol (DESIGN section 6): success within tau_d
of the goal and the time limit; on a collision the robot turns 45 degrees and re-predicts."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.controller import (ControllerConfig, PDController, RecoveryTurns, guided_turn_direction,
                                          recovery_turn_direction)
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.geometry import agent_to_world, world_to_agent, wrap_angle
from glocdiff_ros.core.guidance import GuidanceConfig, guidance_points, path_guidance
from glocdiff_ros.core.planner import FloorPlanPlanner, MarkedPlanner
from glocdiff_ros.sim.agv import AgvSim


RECOVERY_DIRECTIONS = ("escape", "away", "clockwise", "random", "guided")


@dataclasses.dataclass
class EvalConfig:
    goal_tolerance: float = 0.25      # tau_d, m
    max_time: float = 120.0           # s of sim time per episode
    control_period: float = 0.1       # s (10 Hz controller)
    frame_period: float = 0.2         # s between policy context frames
    replan_period: float = 0.4        # s between policy predictions
    recovery_turn: float = math.pi / 4    # rad, turned on the spot after a collision
    recovery_speed: float = 1.0           # rad/s commanded (controller_node's recovery_angular_speed)
    recovery_timeout: float = 3.0         # s, the turn ends here even if short (navigator_node's)
    # "escape": away from the side that touched, the same way again while wedged (core.controller.RecoveryTurns,
    # as navigator_node turns) | "away": always away (session 4) | "random" (sessions 1-3) |
    # "guided": toward the marked plan (core.controller.guided_turn_direction; the evaluator only, not the nodes yet)
    recovery_direction: str = "escape"
    recovery_stuck_distance: float = 0.1   # m (escape): a collision this near the last one turns the same way
    max_collisions: int | None = None  # stop an episode past this many (None: never; SR@inf counts them all)
    # a plan refused from the pose told (a noisy reading in a wall): as the nodes do, the policy
    # goes on with the last guidance while it is this young (policy_node's guidance_timeout),
    # else the robot holds still for the control period; the episode goes on either way
    guidance_timeout: float = 1.0


@dataclasses.dataclass
class EpisodeResult:
    success: bool
    path_length: float
    collisions: int
    time: float
    geodesic: float
    final_distance: float
    blocked: bool
    latency_ms: float = 0.0
    trace: np.ndarray = None
    pose_error: float = 0.0     # m, mean distance of the pose told from the true one (per control period)

    def success_at(self, tau_c) -> bool:
        return self.success and self.collisions < tau_c

    def spl_at(self, tau_c) -> float:
        if not self.success_at(tau_c):
            return 0.0
        return self.geodesic / max(self.path_length, self.geodesic)


class LocAStar:
    """Follow the floor-plan path with the PD controller (ground-truth pose)."""

    name = "Loc-A*"

    def __init__(self, world, guidance: GuidanceConfig | None = None):
        self.planner = FloorPlanPlanner(world.floorplan)
        self.guidance = guidance or GuidanceConfig()

    def reset(self, sim, goal):
        self.goal = goal

    def waypoints(self, sim, pose, t):
        return path_guidance(self.planner.plan(pose[:2], self.goal).path, pose, self.guidance)

    def on_collision(self, pose, bearing: float):
        pass


class GlocDiffMethod:
    """The policy: frames at the context spacing, predictions every replan_period, the
    controller tracking the newest waypoints re-expressed with the pose since they were made."""

    name = "GlocDiff"

    def __init__(self, world, policy, cfg: EvalConfig, guidance: GuidanceConfig | None = None, use_path=True,
                 contacts: bool = False, contact_map: bool = False, oracle_depth: bool = False,
                 contact_depth: float = 0.0):
        self.policy = policy
        self.oracle_depth = oracle_depth   # a diagnostic: choose by the simulator's true depth (RGB-D style)
        self.contacts = contacts   # tell the policy where the robot touched (Policy.mark_contact)
        self.cfg = cfg
        self.contact_map = contact_map   # the floor-plan planner also avoids where the robot touched
        self.planner = MarkedPlanner(world.floorplan, contact_depth=contact_depth)   # without marks: the floor plan's paths
        self.guidance = guidance or GuidanceConfig()
        self.use_path = use_path
        policy.set_floorplan(world.floorplan, key=world.name)
        self.latencies = []

    def reset(self, sim, goal):
        self.goal = goal
        self.policy.reset()
        self.planner.reset()
        self.plan_pose, self.plan = None, None
        self.last_frame = self.last_plan = -1e9
        self.guidance_map, self.guidance_t = None, -1e9   # the last guidance made, map frame

    def waypoints(self, sim, pose, t):
        """pose: the pose source's estimate (what the policy is given); the plan is carried
        forward by the true motion since it was made (the controller's wheel odometry)."""
        if t - self.last_frame >= self.cfg.frame_period - 1e-9:
            rgb, depth = sim.render()
            self.policy.push_frame(rgb, depth if self.oracle_depth else None, pose=pose)
            self.last_frame = t
        if self.plan is None or t - self.last_plan >= self.cfg.replan_period - 1e-9:
            try:
                path = self.planner.plan(pose[:2], self.goal).path
                self.guidance_map = guidance_points(path, self.guidance)
                self.guidance_t = t
            except PlanningError:   # planner_node publishes nothing; policy_node uses the last one
                if self.guidance_map is None or t - self.guidance_t > self.cfg.guidance_timeout + 1e-9:
                    raise
            guidance = world_to_agent(self.guidance_map, pose)
            if not self.use_path:
                guidance = np.zeros_like(guidance)
            out = self.policy.step(pose, self.goal, guidance)
            self.latencies.append(out.latency)
            self.plan, self.plan_pose, self.last_plan = out.chosen, sim.pose, t
        return world_to_agent(agent_to_world(self.plan, self.plan_pose), sim.pose)

    def path_bearing(self, pose) -> float:
        """Bearing (rad, base frame at pose) of the plan's point 0.5 m on; NaN without a plan."""
        try:
            path = self.planner.plan(pose[:2], self.goal).path
        except PlanningError:
            return math.nan
        target = PDController.lookahead_point(world_to_agent(path, pose)[1:], 0.5)
        return math.atan2(target[1], target[0]) if np.hypot(*target) > 1e-3 else math.nan

    def on_collision(self, pose, bearing: float):
        """Before the recovery turn; pose: the method's pose when it touched, bearing: where
        (base frame, rad)."""
        self.plan = None  # re-predict
        if self.contacts:
            self.policy.mark_contact(pose, bearing)
        if self.contact_map:
            self.planner.mark_contact(pose, bearing)

    def reseed(self, seed: int):
        """The sampler's seed for the next episode: results then depend on the episode, not
        on which episodes a worker process happened to run before."""
        self.policy.generator.manual_seed(int(seed))


def run_episode(world, episode, method, sim: AgvSim, cfg: EvalConfig | None = None,
                controller: ControllerConfig | None = None, rng=None, pose_source=None) -> EpisodeResult:
    """pose_source (sim.pose_sources): what the method is told the pose is; success,
    path length and collisions are measured on the true pose."""
    from glocdiff_ros.sim.pose_sources import GroundTruthPose

    cfg = cfg or EvalConfig()
    if cfg.recovery_direction not in RECOVERY_DIRECTIONS:
        raise ValueError(f"recovery_direction must be one of {', '.join(RECOVERY_DIRECTIONS)}, "
                         f"got {cfg.recovery_direction!r}")
    rng = rng or np.random.default_rng(0)
    pose_source = pose_source or GroundTruthPose()
    sim.reset(episode.start)
    goal = np.asarray(episode.goal, dtype=float)
    pose_source.reset(sim, episode.start, np.random.default_rng(rng.integers(0, 2 ** 31)))
    method.reset(sim, goal)
    pd = PDController(controller or ControllerConfig())
    turns = RecoveryTurns(cfg.recovery_stuck_distance)
    steps = max(1, round(cfg.control_period / sim.config.dt))
    trace = [sim.pose[:2]]
    t = 0.0
    success = False
    errors = []
    estimate = pose_source.update(sim) if not isinstance(pose_source, GroundTruthPose) else None
    while t < cfg.max_time and (cfg.max_collisions is None or sim.collisions <= cfg.max_collisions):
        pose = sim.pose
        if math.dist(pose[:2], goal) <= cfg.goal_tolerance:
            success = True
            break
        if estimate is not None:
            errors.append(math.dist(estimate[:2], pose[:2]))
            pose = estimate
        try:
            wp = method.waypoints(sim, pose, t)
            v, w = pd.command(wp, cfg.control_period)
        except PlanningError:   # no plan from here: hold (policy_node holds, controller_node stops)
            v, w = 0.0, 0.0
            pd.reset()
        collided, bearing = False, math.nan
        for _ in range(steps):
            res = sim.step(v, w)
            if res.new_collision:
                collided, bearing = True, res.bearing
                break
        t += cfg.control_period
        if estimate is not None:
            estimate = pose_source.update(sim)
        if collided:  # the paper's recovery: turn 45 degrees, then re-predict
            touched_at = sim.pose if estimate is None else estimate   # the method's pose where it touched
            method.on_collision(touched_at, bearing)
            direction = 1.0 if rng.random() < 0.5 else -1.0
            if cfg.recovery_direction == "escape":   # as navigator_node does
                direction = turns.direction(bearing, touched_at[:2])
            elif cfg.recovery_direction == "clockwise":   # the paper's words
                direction = -1.0
            elif cfg.recovery_direction == "away":
                direction = recovery_turn_direction(bearing)
            elif cfg.recovery_direction == "guided":
                hint = getattr(method, "path_bearing", None)
                direction = guided_turn_direction(hint(touched_at) if hint else math.nan, bearing)
            # turn until the yaw has changed by recovery_turn (as navigator_node does), checked each
            # physics step, a pose source updated each control period (it sees every scan of the turn)
            start_yaw, elapsed, k = sim.pose[2], 0.0, 0
            while (abs(float(wrap_angle(sim.pose[2] - start_yaw))) < cfg.recovery_turn
                   and elapsed < cfg.recovery_timeout):
                sim.step(0.0, direction * cfg.recovery_speed)
                elapsed += sim.config.dt
                k += 1
                if estimate is not None and k % steps == 0:
                    estimate = pose_source.update(sim)
            if estimate is not None and k % steps:
                estimate = pose_source.update(sim)
            t += elapsed
            pd.reset()
        trace.append(sim.pose[:2])
    if not success and math.dist(sim.pose[:2], goal) <= cfg.goal_tolerance:
        success = True
    lat = getattr(method, "latencies", [])
    return EpisodeResult(success, sim.distance, sim.collisions, t, episode.geodesic,
                         math.dist(sim.pose[:2], goal), episode.blocked,
                         float(np.mean(lat) * 1e3) if lat else 0.0, np.array(trace),
                         float(np.mean(errors)) if errors else 0.0)


def tau_name(tau_c) -> str:
    """How the table names a collision threshold: '10', ..., 'inf'."""
    return "inf" if math.isinf(tau_c) else str(int(tau_c))


def summarise(results, taus=(10, 30, 50, math.inf)) -> dict:
    out = {"episodes": len(results), "blocked_share": float(np.mean([r.blocked for r in results]))}
    for tau in taus:
        name = tau_name(tau)
        out[f"SR@{name}"] = 100.0 * float(np.mean([r.success_at(tau) for r in results]))
        out[f"SPL@{name}"] = 100.0 * float(np.mean([r.spl_at(tau) for r in results]))
    out["collisions"] = float(np.mean([r.collisions for r in results]))
    out["path_length"] = float(np.mean([r.path_length for r in results]))
    out["latency_ms"] = float(np.mean([r.latency_ms for r in results]))
    return out


def paired_comparison(a: dict, b: dict, taus=(10, 30, 50, math.inf), resamples=2000, seed=0) -> list[dict]:
    """Method a minus method b on the episodes both ran ({(scene, episode): EpisodeResult}):
    SR and SPL differences in points with a 95% interval from resampling whole scenes (a
    scene's episodes share a world, so they are not independent), and the episodes one
    reached within tau_c and the other did not. Tells a 6-point gap on 50 episodes from noise."""
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("paired_comparison: the two methods share no (scene, episode)")
    scenes = sorted({k[0] for k in keys})
    index = {s: n for n, s in enumerate(scenes)}
    scene_of = np.array([index[k[0]] for k in keys])
    counts = np.bincount(scene_of, minlength=len(scenes)).astype(float)
    draws = np.random.default_rng(seed).integers(0, len(scenes), size=(resamples, len(scenes)))
    out = []
    for tau in taus:
        row = {"tau_c": tau_name(tau), "episodes": len(keys), "scenes": len(scenes),
               "a_only": sum(a[k].success_at(tau) and not b[k].success_at(tau) for k in keys),
               "b_only": sum(b[k].success_at(tau) and not a[k].success_at(tau) for k in keys)}
        for metric, value in (("SR", lambda r: float(r.success_at(tau))), ("SPL", lambda r: r.spl_at(tau))):
            d = np.array([value(a[k]) - value(b[k]) for k in keys])
            sums = np.bincount(scene_of, weights=d, minlength=len(scenes))
            boot = sums[draws].sum(axis=1) / counts[draws].sum(axis=1)
            row[metric] = 100.0 * float(d.mean())
            row[f"{metric}_low"], row[f"{metric}_high"] = (100.0 * float(v) for v in np.percentile(boot, [2.5, 97.5]))
        out.append(row)
    return out
