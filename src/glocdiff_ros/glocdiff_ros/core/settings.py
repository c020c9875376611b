"""One source of settings: each node's parameters are config dataclasses (the node declares
them, `params/<node>.yaml` mirrors them), and the benchmark reads the same YAML files, so
the evaluator drives at the rates and with the limits the deployed graph uses.

NODE_CONFIGS names, per node, the dataclasses (and their parameter prefix) whose fields are
its parameters; a test checks that every default here is the value in params/."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from glocdiff_ros.core.controller import ControllerConfig
from glocdiff_ros.core.costmap import SeenObstacleConfig
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.guidance import GuidanceConfig
from glocdiff_ros.core.localization import LocalizationConfig
from glocdiff_ros.core.odometry import ScanOdometryConfig
from glocdiff_ros.core.planner import PlannerConfig


@dataclasses.dataclass
class CameraNodeConfig:
    device: str = ""                   # V4L2 device ("0" or "/dev/video0"); empty: video_path / input_topic
    video_path: str = ""
    input_topic: str = "/camera/image_raw"
    fps: float = 10.0
    width: int = 96
    height: int = 96
    loop: bool = False
    frame_id: str = "camera_link"
    # sensor_msgs/CameraInfo of the source: frames are cropped to the model's field of view
    # from its intrinsics (a camera that sees less is refused, naming both); "" = centre crop
    # to the model's aspect, for a camera of about the model's field of view
    camera_info_topic: str = ""
    model_fov_deg: float = 90.0        # horizontal, MODEL_CARD.md
    # a depth image aligned with the colour camera (32FC1 metres, or 16UC1 in depth_scale metres,
    # 0: no return), cropped and resized as the frames are, on /glocdiff/image_depth; "" = none
    depth_topic: str = ""
    depth_scale: float = 0.001


@dataclasses.dataclass
class OdometryNodeConfig:
    source: str = "scan"               # scan (KISS-ICP) | wheel (/wheel/odom passed through)
    motion_prior: str = "wheel"        # source scan: ICP's initial guess, /wheel/odom's increment | constant_velocity
    wheel_timeout: float = 0.5         # s: a /wheel/odom older than this at a scan is not used as the guess
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    publish_tf: bool = True            # odom -> base_link on /tf; the sensors' frames on /tf_static
    # where the sensors sit on the base (x, y, z m; level, facing forward): static transforms
    camera_frame: str = "camera_link"
    camera_xyz: tuple = (0.108, 0.0, 0.45)
    laser_frame: str = "laser"
    laser_xyz: tuple = (0.0, 0.0, 0.3)


@dataclasses.dataclass
class LocalizationNodeConfig:
    frame_id: str = "map"
    odom_frame: str = "odom"
    publish_tf: bool = True            # map -> odom on /tf (REP-105), from the pose and /odom


@dataclasses.dataclass
class PlannerNodeConfig:
    yaml_filename: str = ""            # the floor plan, Nav2 map_server format
    frame_id: str = "map"
    robot_frame: str = "base_link"
    publish_rate: float = 10.0         # Hz (/plan; and guidance when guidance_on_pose is false)
    guidance_on_pose: bool = False     # true: guidance for every /localization/pose (false: at publish_rate)
    pose_timeout: float = 1.0          # s; an older pose is not planned from
    contact_marks: bool = True         # collisions marked on the plan (cleared per goal)
    contact_depth: float = 0.5         # m beyond the touched arc that a collision marks
    collision_topic: str = "/sim/collision"
    seen_marks: bool = True            # what depth_topic shows ahead is marked too (seen free: cleared)
    depth_topic: str = "/glocdiff/depth"   # policy_node's predicted depth, or a depth camera's (32FC1, metres)
    # > 0: with each guidance, the floor plan's walls and the marks within this many metres of the
    # pose on /glocdiff/obstacles (OccupancyGrid, map frame), for policy_node's map_clearance (0: not published)
    obstacle_radius: float = 2.0
    obstacles_seen: bool = True        # that window holds the seen marks too (false: the walls and bumps only)


@dataclasses.dataclass
class PolicyNodeConfig:
    image_timeout: float = 1.0         # s; an older image is not predicted on
    pose_timeout: float = 0.5          # s between the image's stamp and the pose used
    guidance_timeout: float = 1.0      # s; older guidance: hold
    require_navigating: bool = True    # predict only while the navigator says NAVIGATING
    image_queue: int = 100             # frames waiting for the worker; the oldest is dropped beyond
    # a topic of recorded plans (a bag's /glocdiff/waypoints, remapped): instead of predicting
    # live, remake each recorded plan from the inputs its stamps name ("" = live)
    replay_plans_topic: str = ""
    map_frame: str = "map"             # the floor plan's, the pose's and the goal's; messages in others are refused
    # each step takes this many times as long (it sleeps the rest): a slower computer on purpose,
    # for load tests (glocdiff soak --policy-slowdown); 1: as fast as it is
    slowdown: float = 1.0
    # each step's depth (predicted; a depth camera's in RGB-D mode) on /glocdiff/depth (32FC1),
    # for planner_node's seen_marks
    publish_depth: bool = True


@dataclasses.dataclass
class ControllerNodeConfig:
    controller_frequency: float = 20.0
    # s; older waypoints: publish zero and warn. Above the policy step as the graph runs it on
    # the CPU (on 2 cores: p50 ~0.5 s, p95 ~1 s); a plan re-expressed by odometry stays good for
    # most of its 1.4 m horizon
    waypoint_timeout: float = 1.5
    odom_timeout: float = 0.5
    use_twist_stamped: bool = False
    require_navigating: bool = True
    recovery_angular_speed: float = 1.0   # rad/s while the navigator recovers from a collision
    recovery_backup_speed: float = 0.15   # m/s backwards while the navigator's recovery backs out
    odom_topic: str = "/odom"
    # s; the plans' publisher (policy_node) must show it is alive this often, else: zero at once
    # (a killed or frozen policy). 0: ask nothing (plans from a bag player)
    policy_lease: float = 0.3
    localization_lease: float = 0.3    # s; the same for /localization/pose (localization_node)
    # s; no /localization/pose for this long after one was heard: zero, as when its lease
    # ends (a backstop: the lease's DDS event can come late or not at all). 0: not watched
    localization_timeout: float = 1.0
    navigator_lease: float = 0.3       # s; the same for /glocdiff/status (navigator_node)


@dataclasses.dataclass
class NavigatorConfig:
    goal_tolerance: float = 0.25       # tau_d, m
    timeout: float = 180.0             # s
    recovery_angle: float = 0.785398   # rad (45 degrees)
    recovery_timeout: float = 3.0
    recovery_stuck_distance: float = 0.1   # m; a collision this close to the last turn's start turns the same way
    recovery_backup_distance: float = 0.0  # m backed out before the turn when wedged (0: never)
    pose_timeout: float = 2.0          # s without a pose during a goal: the goal ends
    first_pose_timeout: float = 10.0   # s a new goal waits for a first pose, a running clock, a live policy
    planner_timeout: float = 5.0       # s a new goal waits for planner_node's answer to /planner/set_goal
    feedback_rate: float = 2.0
    status_period: float = 0.05        # s between status heartbeats and between the goal's checks
    frame_id: str = "map"
    collision_topic: str = "/sim/collision"
    # s; a goal ends with PIPELINE_NOT_READY when policy_node stops showing it is alive this
    # often (killed or frozen). 0: not watched
    policy_lease: float = 0.3
    # s the policy may stay lost before the goal ends (the controller stops the robot at once;
    # a lapse shorter than this, a starved machine's, does not end the goal)
    policy_lost_timeout: float = 1.0
    # s navigating without a new plan (since the newest, or since navigating began) before the
    # goal ends with PIPELINE_NOT_READY: a live policy_node that does not plan (no camera
    # frames, no guidance) must not hold the goal until its timeout. 0: not watched
    plan_timeout: float = 15.0
    # m; a pose whose position standard deviation (from its covariance) is larger is lost: the
    # robot stops and the goal is held (HOLDING) until the pose is good again. 0: not watched
    max_pose_sigma: float = 0.5
    lost_hold_timeout: float = 30.0    # s held in a row; then the goal ends with LOCALIZATION_LOST


@dataclasses.dataclass
class SimNodeConfig:
    world_dir: str = ""
    map_yaml: str = ""
    furniture_seed: int = -1
    world_seed: int = -1
    world_style: str = "apartment"     # apartment | office | warehouse | depot
    world_out_dir: str = ""
    episode: int = 0
    start: tuple = (float("nan"), float("nan"), 0.0)
    real_time_factor: float = 1.0      # sim seconds per wall second; 0 = as fast as possible
    pace_pose_lag: float = 0.0         # s; > 0: hold the clock while /localization/pose lags it by more (benches only)
    cmd_timeout: float = 0.3          # s without /cmd_vel before the base stops (a killed controller: zero in time)
    use_twist_stamped: bool = False
    camera_rate: float = 10.0          # Hz, sim time
    scan_rate: float = 10.0
    odom_rate: float = 50.0
    clock_rate: float = 50.0
    publish_depth: bool = True
    depth_faults: bool = False         # /camera/depth/image_raw as a real depth camera gives it (depth.* below)


def _policy_config():
    from glocdiff_ros.core.policy import PolicyConfig   # torch: only where a policy is asked for

    return PolicyConfig


def _floorplan_localizer_config():
    from glocdiff_ros.core.floorplan_localizer import FloorPlanLocalizerConfig   # cv2

    return FloorPlanLocalizerConfig


def _sim_config():
    from glocdiff_ros.sim.agv import SimConfig          # mujoco: only where the simulator is asked for

    return SimConfig


def _depth_camera_config():
    from glocdiff_ros.sim.depth_camera import DepthCameraConfig   # cv2

    return DepthCameraConfig


# node -> (params file, [(dataclass or a function returning it, parameter prefix)])
NODE_CONFIGS = {
    "camera_node": ("camera.yaml", [(CameraNodeConfig, "")]),
    "odometry_node": ("odometry.yaml", [(OdometryNodeConfig, ""), (ScanOdometryConfig, "")]),
    "localization_node": ("localization.yaml", [(LocalizationConfig, ""), (LocalizationNodeConfig, ""),
                                                (_floorplan_localizer_config, "floorplan.")]),
    "planner_node": ("planner.yaml", [(PlannerNodeConfig, ""), (PlannerConfig, ""), (GuidanceConfig, "guidance."),
                                      (SeenObstacleConfig, "seen.")]),
    "policy_node": ("policy.yaml", [(_policy_config, ""), (PolicyNodeConfig, "")]),
    "controller_node": ("controller.yaml", [(ControllerNodeConfig, ""), (ControllerConfig, "")]),
    "navigator_node": ("navigator.yaml", [(NavigatorConfig, "")]),
    "sim_agv_node": ("sim_agv.yaml", [(SimNodeConfig, ""), (_sim_config, ""), (_depth_camera_config, "depth.")]),
}


def project_root() -> Path:
    """$GLOCDIFF_ROOT, else the checkout this file lives in (the folder holding params/), else
    the working directory."""
    if os.environ.get("GLOCDIFF_ROOT"):
        return Path(os.environ["GLOCDIFF_ROOT"])
    for parent in Path(__file__).resolve().parents:
        if (parent / "params" / "sim_bringup.yaml").is_file():
            return parent
    return Path.cwd()


def read_params(node: str, params_dir=None) -> dict:
    """The `ros__parameters` of `node` in its params file, as a flat dict."""
    import yaml

    if node not in NODE_CONFIGS:
        raise GlocDiffError(f"settings: unknown node {node!r}; known: {', '.join(NODE_CONFIGS)}")
    path = Path(params_dir or project_root() / "params") / NODE_CONFIGS[node][0]
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except OSError as e:
        raise GlocDiffError(f"settings: cannot read {path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise GlocDiffError(f"settings: {path} is not valid YAML: {e}") from None
    values = ((doc.get(node) or {}).get("ros__parameters")) if isinstance(doc, dict) else None
    if not isinstance(values, dict):
        raise GlocDiffError(f"settings: {path} has no {node}: ros__parameters: mapping")
    return values


def config_from(cls, values: dict, prefix: str = ""):
    """A dataclass from parameter values (its fields under `prefix`); fields not given keep
    their defaults, and keys of other dataclasses are ignored."""
    kwargs = {}
    for f in dataclasses.fields(cls):
        if prefix + f.name in values:
            v = values[prefix + f.name]
            default = f.default if f.default is not dataclasses.MISSING else None
            if isinstance(default, tuple):
                v = tuple(v)
            elif isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            kwargs[f.name] = v
    return cls(**kwargs)


def node_config(node: str, cls, params_dir=None, prefix: str = ""):
    """One of a node's config dataclasses, as its params file sets it."""
    return config_from(cls, read_params(node, params_dir), prefix)


def params_with(overrides: dict, dest, params_dir=None) -> Path:
    """A copy of the params folder in `dest` with `overrides` ({node: {param: value}}, as --set
    gives them) written in, for a process that reads its settings from files, as the fast
    evaluator's workers do. An unknown node or parameter, or a value of another type than the
    file's, is refused by name."""
    import shutil

    import yaml

    src, dest = Path(params_dir or project_root() / "params"), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for f in src.glob("*.yaml"):
        shutil.copy(f, dest / f.name)
    for node, values in overrides.items():
        values = dict(values)
        if node not in NODE_CONFIGS:
            raise GlocDiffError(f"--set: unknown node {node!r}; known: {', '.join(NODE_CONFIGS)}")
        known = read_params(node, src)
        for key, value in values.items():
            if key not in known:
                raise GlocDiffError(f"--set: {node} has no parameter {key!r} (params/{NODE_CONFIGS[node][0]})")
            was = known[key]
            number = (int, float)
            same = (isinstance(value, bool) == isinstance(was, bool)
                    and (isinstance(value, type(was)) or (isinstance(was, float) and isinstance(value, number))))
            if not same:
                raise GlocDiffError(f"--set: {node}.{key} takes a value of the type of {was!r} (its "
                                    f"value in params/{NODE_CONFIGS[node][0]}), got {value!r}")
            if isinstance(was, float):
                values[key] = float(value)       # 1 and 1.0 are one setting (and one digest)
        path = dest / NODE_CONFIGS[node][0]
        doc = yaml.safe_load(path.read_text())
        doc[node]["ros__parameters"].update(values)
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return dest
