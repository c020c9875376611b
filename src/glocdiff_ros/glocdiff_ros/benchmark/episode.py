"""One episode in the fast evaluator: the loop the node graph runs, without DDS, as fast as
the CPU goes. The simulator steps at its physics step; on that clock the camera delivers
frames at sim_agv_node's camera_rate, the policy takes context frames and predicts as
policy_node does (core.loop.ContextSchedule), the PD controller acts at controller_node's
controller_frequency on the newest plan re-expressed by the odometry since its stamp, and a
collision starts the navigator's recovery (core.loop.Recovery). Rates and limits
come from params/ (EvalConfig.from_params); the protocol (paper section 6): success within
tau_d of the goal and the time limit, collisions counted on the true pose.

What differs from the graph, by design: a prediction takes no sim time here (the graph's
takes its compute time: `glocdiff eval --graph` measures that), and the controller's
odometry is the true motion."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.controller import (ControllerConfig, PDController, guided_turn_direction,
                                          recovery_turn_direction)
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.loop import REACHED, Recovery, RecoveryConfig, episode_end
from glocdiff_ros.core.timeline import PoseHistory
from glocdiff_ros.sim.agv import AgvSim

RECOVERY_DIRECTIONS = ("escape", "away", "clockwise", "random", "guided")


@dataclasses.dataclass
class EvalConfig:
    # the protocol
    max_time: float = 120.0           # s of sim time per episode
    # > 0: an episode gets max(max_time, time_per_metre x its shortest path) (benchmark/splits.py)
    time_per_metre: float = 0.0
    max_collisions: int = 0           # end an episode at this many (0: never; SR@inf counts them all)
    # "escape": away from the side that touched, the same way again while wedged (as
    # navigator_node turns) | "away" | "clockwise" (the paper's words) | "random" |
    # "guided": toward the marked plan (the evaluator only, to measure it)
    recovery_direction: str = "escape"
    # the graph's rates and limits (from_params reads them from params/)
    goal_tolerance: float = 0.25      # m, tau_d (navigator_node)
    controller_frequency: float = 20.0    # Hz (controller_node)
    waypoint_timeout: float = 1.5     # s; an older plan is not followed (controller_node)
    camera_rate: float = 10.0         # Hz (sim_agv_node)
    scan_rate: float = 10.0           # Hz (sim_agv_node): a pose source (LiDAR odometry) updates at it
    frame_spacing: float = 0.2        # s between context frames (policy_node)
    guidance_timeout: float = 1.0     # s the last guidance is used when no plan can be made (policy_node)
    # s of sim time a prediction takes before its plan reaches the controller (0: none, the
    # record's protocol; the graph's policy step on this CPU: ~0.25 s). Frames that come while a
    # prediction is under way enter the context without one of their own.
    policy_latency: float = 0.0
    recovery: RecoveryConfig = dataclasses.field(default_factory=RecoveryConfig)

    def time_limit(self, geodesic: float) -> float:
        """s of sim time for an episode whose shortest path is geodesic metres."""
        return max(self.max_time, self.time_per_metre * float(geodesic)) if self.time_per_metre > 0 else self.max_time

    @classmethod
    def from_params(cls, params_dir=None, **overrides) -> "EvalConfig":
        """The graph's settings from params/*.yaml (the files the nodes read), then overrides."""
        from glocdiff_ros.core.settings import (ControllerNodeConfig, NavigatorConfig, PolicyNodeConfig,
                                                SimNodeConfig, node_config, read_params)

        nav = node_config("navigator_node", NavigatorConfig, params_dir)
        ctl = node_config("controller_node", ControllerNodeConfig, params_dir)
        sim = node_config("sim_agv_node", SimNodeConfig, params_dir)
        pol = node_config("policy_node", PolicyNodeConfig, params_dir)
        spacing = float(read_params("policy_node", params_dir).get("frame_spacing", cls.frame_spacing))
        values = dict(goal_tolerance=nav.goal_tolerance, controller_frequency=ctl.controller_frequency,
                      waypoint_timeout=ctl.waypoint_timeout, camera_rate=sim.camera_rate, scan_rate=sim.scan_rate,
                      frame_spacing=spacing, guidance_timeout=pol.guidance_timeout,
                      recovery=RecoveryConfig(angle=nav.recovery_angle, timeout=nav.recovery_timeout,
                                              angular_speed=ctl.recovery_angular_speed,
                                              stuck_distance=nav.recovery_stuck_distance,
                                              backup_distance=nav.recovery_backup_distance,
                                              backup_speed=ctl.recovery_backup_speed))
        values.update(overrides)
        return cls(**values)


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
    pose_error: float = 0.0     # m, mean distance of the pose told from the true one (per pose update)
    outcome: str = ""           # how the navigator ended the goal (the graph's episodes: NONE, TIMEOUT, ...)

    def success_at(self, tau_c) -> bool:
        return self.success and self.collisions < tau_c

    def spl_at(self, tau_c) -> float:
        if not self.success_at(tau_c):
            return 0.0
        return self.geodesic / max(self.path_length, self.geodesic)


class _Ticker:
    """Events at `rate` Hz on the simulator's clock (the first at t = 0)."""

    def __init__(self, rate: float, dt: float):
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rates must be > 0 Hz, got {rate}")
        self.period, self.dt, self.next = 1.0 / rate, dt, 0.0

    def due(self, t: float) -> bool:
        if t + 0.5 * self.dt < self.next:
            return False
        self.next += self.period
        return True


def _turn_direction(cfg: EvalConfig, recovery: Recovery, method, bearing, pose, rng) -> float:
    """The recovery's direction under --recovery (escape: the navigator's own, Recovery)."""
    if cfg.recovery_direction == "escape":
        return recovery.direction
    if cfg.recovery_direction == "clockwise":
        return -1.0
    if cfg.recovery_direction == "away":
        return recovery_turn_direction(bearing)
    if cfg.recovery_direction == "guided":
        hint = getattr(method, "path_bearing", None)
        return guided_turn_direction(hint(pose) if hint else math.nan, bearing)
    return 1.0 if rng.random() < 0.5 else -1.0


def run_episode(world, episode, method, sim: AgvSim, cfg: EvalConfig | None = None,
                controller: ControllerConfig | None = None, rng=None, pose_source=None) -> EpisodeResult:
    """pose_source (sim.pose_sources): what the method is told the pose is (as
    /localization/pose); success, path length and collisions are measured on the true pose.

    method: reset(sim, goal); on_frame(sim, pose, t) for each camera frame while navigating;
    plan(t) -> (stamp, points in the base frame then) or None; on_collision(pose, bearing)."""
    from glocdiff_ros.sim.pose_sources import GroundTruthPose

    cfg = cfg or EvalConfig()
    if cfg.recovery_direction not in RECOVERY_DIRECTIONS:
        raise ValueError(f"recovery_direction must be one of {', '.join(RECOVERY_DIRECTIONS)}, "
                         f"got {cfg.recovery_direction!r}")
    from glocdiff_ros.core.loop import plan_in_base_frame

    rng = rng or np.random.default_rng(0)
    pose_source = pose_source or GroundTruthPose()
    sim.reset(episode.start)
    goal = np.asarray(episode.goal, dtype=float)
    time_limit = cfg.time_limit(episode.geodesic)
    pose_source.reset(sim, episode.start, np.random.default_rng(rng.integers(0, 2 ** 31)))
    method.reset(sim, goal)
    pd = PDController(controller or ControllerConfig())
    recovery = Recovery(cfg.recovery)
    dt = sim.config.dt
    camera, control, scan = (_Ticker(r, dt) for r in (cfg.camera_rate, cfg.controller_frequency, cfg.scan_rate))
    control_dt = 1.0 / cfg.controller_frequency
    odom = PoseHistory(horizon=2.0)           # the controller's odometry (here: the true motion)
    gt = isinstance(pose_source, GroundTruthPose)
    told = sim.pose if gt else pose_source.update(sim)
    errors = []
    trace, k = [sim.pose[:2]], 0
    v = w = 0.0
    t = 0.0
    end = None
    while True:
        t = k * dt
        truth = sim.pose
        if not gt and scan.due(t):
            told = pose_source.update(sim)
            errors.append(math.dist(told[:2], truth[:2]))
        elif gt:
            told = truth
        odom.add(t, truth)
        end = episode_end(math.dist(truth[:2], goal), t, sim.collisions, cfg.goal_tolerance, time_limit,
                          cfg.max_collisions)
        if end is not None:
            break
        if recovery.active and not recovery.update(told, t):
            pd.reset()                        # NAVIGATING again: only plans made after the turn
            method.on_recovered()
        if camera.due(t) and not recovery.active:
            try:
                method.on_frame(sim, told, t)
            except PlanningError:             # no guidance from here, none young enough: no new plan
                pass
        if control.due(t):
            if recovery.active:
                v, w = pd.limit(*Recovery.command(recovery.direction, cfg.recovery, recovery.backing), control_dt)
            else:
                try:
                    plan = method.plan(told, t)
                except PlanningError:         # no path from the pose told: stop (controller_node's stale plan)
                    plan = None
                wp = None
                if plan is not None:
                    wp, _ = plan_in_base_frame(plan[1], plan[0], t, odom, cfg.waypoint_timeout)
                if wp is None:                # no plan, or a stale one: stop (controller_node)
                    pd.reset()
                    v, w = pd.limit(0.0, 0.0, 0.0)
                else:
                    v, w = pd.command(wp, control_dt)
        res = sim.step(v, w)
        k += 1
        if k % 5 == 0:
            trace.append(sim.pose[:2])
        if res.new_collision and not recovery.active:   # the paper's recovery: turn 45 degrees, then re-predict
            touched_at = told                 # the method's pose where it touched
            method.on_collision(touched_at, res.bearing)
            recovery.start(res.bearing, touched_at, t)
            recovery.direction = _turn_direction(cfg, recovery, method, res.bearing, touched_at, rng)
            pd.reset()
    trace.append(sim.pose[:2])
    lat = getattr(method, "latencies", [])
    return EpisodeResult(end == REACHED, sim.distance, sim.collisions, t, episode.geodesic,
                         math.dist(sim.pose[:2], goal), episode.blocked,
                         float(np.mean(lat) * 1e3) if lat else 0.0, np.array(trace),
                         float(np.mean(errors)) if errors else 0.0)
