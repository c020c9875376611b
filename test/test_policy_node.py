"""policy_node at the topic level: live, it predicts on the newest inputs without waiting and
records what each plan was made from; in replay mode it remakes every recorded plan from those
inputs to the bit, whatever order they arrive in."""
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from glocdiff_msgs.msg import PathGuidance, WaypointPlan
from glocdiff_ros.core.geometry import agent_to_world, world_to_agent
from glocdiff_ros.ros.conversions import floorplan_to_msg, image_to_msg, msg_to_points, points_to_msg, sec_to_stamp, stamp_to_sec, xyyaw_to_pose
from worlds import three_rooms

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
T0 = 100.0


def _stream(frames=12, seed=3):
    """A synthetic drive: poses at 50 Hz, guidance at every pose, images at 10 Hz."""
    rng = np.random.default_rng(seed)
    poses, guidance, images = [], [], []
    for k in range(frames * 5):
        t = T0 + 0.02 * k
        pose = (0.5 + 0.4 * (t - T0), 0.0, 0.05 * (t - T0))
        path = np.stack([np.linspace(pose[0], 4.5, 60), np.linspace(pose[1], -0.5, 60)], axis=1)
        msg = PoseWithCovarianceStamped()
        msg.header.stamp, msg.header.frame_id = sec_to_stamp(t), "map"
        msg.pose.pose = xyyaw_to_pose(*pose)
        poses.append(msg)
        g = PathGuidance()
        g.header.stamp, g.header.frame_id = msg.header.stamp, "base_link"
        g.points = points_to_msg(world_to_agent(path[:32], pose))
        guidance.append(g)
        if k % 5 == 0:
            rgb = rng.integers(0, 255, (96, 96, 3), dtype=np.uint8)
            images.append(image_to_msg(rgb, "rgb8", msg.header.stamp, "camera_link"))
    return poses, guidance, images


PARAMS = {"model_path": str(ROOT / "models" / "glocdiff.safetensors"),
          "depth_path": str(ROOT / "models" / "depth_rgb.safetensors"),
          "image_timeout": 1e12, "pose_timeout": 1e12, "seed": 5}
GOAL = (4.5, -0.5)


def _publishers(ros_graph, status=False):
    from glocdiff_msgs.msg import NavStatus

    node = ros_graph.node
    pubs = {"pose": node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 100),
            "guidance": node.create_publisher(PathGuidance, "/glocdiff/path_guidance", 100),
            "image": node.create_publisher(Image, "/glocdiff/image", 100)}
    if status:
        pubs["status"] = node.create_publisher(NavStatus, "/glocdiff/status", 100)
    node.create_publisher(OccupancyGrid, "/floorplan", LATCHED).publish(floorplan_to_msg(three_rooms(), sec_to_stamp(T0)))
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = GOAL
    node.create_publisher(PoseStamped, "/glocdiff/goal", LATCHED).publish(goal)
    return pubs


def _wait_subscribed(pubs):
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
        time.sleep(0.05)
    time.sleep(0.5)                      # the latched floor plan and goal reach the node


def _drive(pubs, plans, status=(), frames=None, windows=None):
    """As a robot produces them: status, pose, guidance, then the frame (frames: others in the
    stream's images' place); each context frame's step is let finish (a robot whose policy keeps up).
    windows: {guidance stamp (s, 3 decimals): /glocdiff/obstacles message} sent after that guidance."""
    poses, guidance, images = _stream()
    images = images if frames is None else frames(images)
    status = list(status)
    for k, (p, g) in enumerate(zip(poses, guidance)):
        t = stamp_to_sec(p.header.stamp)
        while status and stamp_to_sec(status[0].header.stamp) <= t + 1e-9:
            pubs["status"].publish(status.pop(0))
        pubs["pose"].publish(p)
        pubs["guidance"].publish(g)
        if windows and round(t, 3) in windows:
            pubs["obstacles"].publish(windows[round(t, 3)])
        if k % 5 == 0:
            time.sleep(0.02)             # the pose and guidance are the newest when the frame comes
            pubs["image"].publish(images[k // 5])
            deadline = time.monotonic() + 5
            n = len(plans)
            while time.monotonic() < deadline and len(plans) == n and k % 10 == 0:
                time.sleep(0.01)
            time.sleep(0.05)
    time.sleep(1.0)
    return poses, guidance, images


def _live(ros_graph, name, status=(), shown=None, depths=None, windows=None, **extra):
    """The node live on _stream(): its plans by stamp, the inputs; shown (a dict) gets the
    markers it published, by stamp, and depths (a dict) its /glocdiff/depth images; windows
    (see _drive) are sent on /glocdiff/obstacles."""
    from sensor_msgs.msg import Image

    ros_graph.start(name, executable="policy_node", timeout=60,
                    parameters={**PARAMS, "require_navigating": bool(status), **extra})
    pubs = _publishers(ros_graph, status=bool(status))
    if windows is not None:
        pubs["obstacles"] = ros_graph.node.create_publisher(OccupancyGrid, "/glocdiff/obstacles", 100)
    plans = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    markers = ros_graph.collect(MarkerArray, "/glocdiff/markers", qos=50)
    depth = ros_graph.collect(Image, "/glocdiff/depth", qos=50) if depths is not None else []
    _wait_subscribed(pubs)
    inputs = _drive(pubs, plans, status, windows=windows)
    ros_graph.stop(name)
    if shown is not None:
        shown.update({round(stamp_to_sec(m.markers[0].header.stamp), 3): m for m in markers if m.markers})
    if depths is not None:
        depths.update({round(stamp_to_sec(m.header.stamp), 3): m for m in depth})
    return {round(stamp_to_sec(p.header.stamp), 3): p for p in plans}, inputs


def _stamps(times):
    return [round(stamp_to_sec(s), 3) for s in times]


def test_live_plans_use_the_newest_inputs_and_say_which(ros_graph):
    markers = {}
    live, _ = _live(ros_graph, "policy_live", shown=markers)
    frames = [round(T0 + 0.1 * k, 3) for k in range(12)]
    assert sorted(live) == frames[::2]            # one plan per context frame (spacing 0.2 s)
    for t, plan in live.items():
        # its context: the frames 0.2 s apart up to this one, the first repeated while fewer than 5
        context = _stamps(plan.context_stamps)
        expected = [max(T0, round(t - 0.2 * k, 3)) for k in range(4, -1, -1)]
        assert context == expected, (t, context)
        assert round(stamp_to_sec(plan.pose_stamp), 3) == t      # the newest pose: the one at the frame
        assert round(stamp_to_sec(plan.guidance_stamp), 3) == t
        assert (plan.goal.x, plan.goal.y) == GOAL
    a, b = (msg_to_points(live[t].waypoints) for t in sorted(live)[-2:])
    assert not np.array_equal(a, b)               # the plans differ between frames
    # what RViz shows: per plan, K sample strips, the chosen one and the guidance, in the map frame
    assert sorted(markers) == sorted(live)
    for t, plan in live.items():
        strips = {(m.ns, m.id): m for m in markers[t].markers}
        assert sorted(strips) == sorted([("samples", k) for k in range(plan.num_samples)]
                                        + [("chosen", 0), ("guidance", 0)])
        assert all(m.header.frame_id == "map" for m in strips.values())
        pose = (0.5 + 0.4 * (t - T0), 0.0, 0.05 * (t - T0))           # _stream's pose at the frame
        chosen = np.array([(p.x, p.y) for p in strips[("chosen", 0)].points])
        assert np.allclose(chosen[0], pose[:2])                         # the strip starts at the robot
        assert np.allclose(chosen[1:], agent_to_world(msg_to_points(plan.waypoints), pose), atol=1e-6)


def test_each_step_s_depth_goes_to_the_planner_when_asked(ros_graph):
    from glocdiff_ros.ros.conversions import msg_to_image

    depths = {}
    live, _ = _live(ros_graph, "policy_depth", depths=depths, publish_depth=True)
    assert sorted(depths) == sorted(live)         # one depth image per plan, at its image's stamp
    for msg in depths.values():
        depth = msg_to_image(msg, "32FC1")
        assert depth.shape == (96, 96) and np.isfinite(depth).all() and (depth > 0).all()


def test_a_replay_remakes_every_recorded_plan_to_the_bit_whatever_order_its_inputs_come_in(ros_graph):
    live, (poses, guidance, images) = _live(ros_graph, "policy_live")
    ros_graph.start("policy_replay", executable="policy_node", timeout=60,
                    parameters={**PARAMS, "require_navigating": False, "replay_plans_topic": "/recorded/waypoints"})
    pubs = _publishers(ros_graph)
    pubs["recorded"] = ros_graph.node.create_publisher(WaypointPlan, "/recorded/waypoints", 100)
    replayed = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    _wait_subscribed(pubs)
    # the recorded plans first, then the frames, then the poses and guidance newest first
    for t in sorted(live):
        pubs["recorded"].publish(live[t])
    for im in images:
        pubs["image"].publish(im)
    time.sleep(0.3)
    for p, g in zip(reversed(poses), reversed(guidance)):
        pubs["guidance"].publish(g)
        pubs["pose"].publish(p)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(replayed) < len(live):
        time.sleep(0.05)
    ros_graph.stop("policy_replay")
    again = {round(stamp_to_sec(p.header.stamp), 3): p for p in replayed}
    assert sorted(again) == sorted(live)
    for t, plan in again.items():
        assert np.array_equal(msg_to_points(plan.samples), msg_to_points(live[t].samples)), t
        assert plan.chosen_index == live[t].chosen_index
        assert _stamps(plan.context_stamps) == _stamps(live[t].context_stamps)


def _status_stream(pause):
    """The navigator's 20 Hz status: navigating, `pause` at T0+0.5..0.7, navigating."""
    from glocdiff_msgs.msg import NavStatus

    out = []
    for k in range(26):
        t = T0 + 0.05 * k
        s = NavStatus(state=pause if T0 + 0.5 - 1e-9 <= t < T0 + 0.7 - 1e-9 else NavStatus.NAVIGATING)
        s.header.stamp, s.header.frame_id = sec_to_stamp(t), "map"
        s.goal.header.frame_id = "map"
        s.goal.pose.position.x, s.goal.pose.position.y = GOAL
        out.append(s)
    return out


def test_a_recovery_turn_keeps_the_context_and_a_new_goal_starts_a_fresh_one(ros_graph):
    from glocdiff_msgs.msg import NavStatus

    turned, _ = _live(ros_graph, "policy_recovery", status=_status_stream(NavStatus.RECOVERING))
    # context frames 0.2 s apart; the turn (0.5-0.7 s) puts none in the context, the first after it is 0.7
    expected = [round(T0 + dt, 3) for dt in (0.0, 0.2, 0.4, 0.7, 0.9, 1.1)]
    assert sorted(turned) == expected
    assert _stamps(turned[expected[3]].context_stamps) == [T0, T0, round(T0 + 0.2, 3), round(T0 + 0.4, 3),
                                                           round(T0 + 0.7, 3)]
    restarted, _ = _live(ros_graph, "policy_restarted", status=_status_stream(NavStatus.IDLE))
    assert sorted(restarted) == expected
    assert _stamps(restarted[expected[3]].context_stamps) == [round(T0 + 0.7, 3)] * 5   # the goal was sent again
    for t in expected[:3]:
        assert np.array_equal(msg_to_points(restarted[t].samples), msg_to_points(turned[t].samples))


def test_an_rgbd_model_plans_on_the_aligned_depth_topic(ros_graph, tmp_path):
    """Weights whose depth network reads depth: the node takes /glocdiff/image_depth (32FC1,
    holes NaN) as its frames, one plan per context frame, and no RGB frame is needed."""
    import torch

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.weights import save_module

    torch.manual_seed(0)     # untrained weights: what is checked is the wiring, not the skill
    save_module(DepthNet(in_channels=1), tmp_path / "depth.safetensors", None, {"in_channels": 1, "feature_dim": 256})
    save_module(GlocDiffNet(ModelConfig()), tmp_path / "policy.safetensors", ModelConfig(), {"depth_input": "depth"})
    ros_graph.start("policy_rgbd", executable="policy_node", timeout=60,
                    parameters={**PARAMS, "require_navigating": False, "model_path": str(tmp_path / "policy.safetensors"),
                                "depth_path": str(tmp_path / "depth.safetensors")})
    pubs = _publishers(ros_graph)
    pubs["image"] = ros_graph.node.create_publisher(Image, "/glocdiff/image_depth", 100)
    plans = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    _wait_subscribed(pubs)
    rng = np.random.default_rng(0)

    def depth_frames(images):
        out = []
        for im in images:
            depth = rng.uniform(0.3, 5.0, (96, 96)).astype(np.float32)
            depth[rng.random((96, 96)) < 0.05] = np.nan
            out.append(image_to_msg(depth, "32FC1", im.header.stamp, "camera_link"))
        return out

    _drive(pubs, plans, frames=depth_frames)
    out = ros_graph.output("policy_rgbd")
    ros_graph.stop("policy_rgbd")
    assert "/glocdiff/image_depth" in out
    got = sorted(round(stamp_to_sec(p.header.stamp), 3) for p in plans)
    assert got == [round(T0 + 0.1 * k, 3) for k in range(12)][::2], got
    assert all(np.isfinite(msg_to_points(p.waypoints)).all() for p in plans)


def test_map_clearance_keeps_the_choice_off_the_obstacles_planner_node_sends(ros_graph):
    """The same drive twice: the samples are the same (seeded by the image stamps); with a
    window that puts an obstacle on the sample chosen the first time, the node chooses among
    the samples that keep off it (with selection clearance: the first of them clear of the depth,
    as Policy.choose)."""
    from glocdiff_ros.core.floorplan import FloorPlan
    from glocdiff_ros.core.planner import obstacle_points

    first, _ = _live(ros_graph, "policy_plain", selection="clearance", map_clearance=False)
    need = 0.18 + 0.05                                # robot_radius + safety_margin (params/policy.yaml)
    windows, expected = {}, {}
    for t, plan in first.items():
        k, horizon = plan.num_samples, plan.horizon
        samples = msg_to_points(plan.samples).reshape(k, horizon, 2)
        pose = (0.5 + 0.4 * (t - T0), 0.0, 0.05 * (t - T0))           # _stream's pose at the frame
        chosen = samples[plan.chosen_index]
        # an obstacle 0.1 m beside the chosen sample's last waypoint, in the map frame, in a 5 cm cell
        tip = chosen[-1] + 0.1 * np.array([-(chosen[-1] - chosen[-2])[1], (chosen[-1] - chosen[-2])[0]]) / max(
            1e-9, np.linalg.norm(chosen[-1] - chosen[-2]))
        xy = agent_to_world(tip[None], pose)[0]
        cell = FloorPlan(np.full((1, 1), 100, np.int8), 0.05, (float(xy[0]) - 0.025, float(xy[1]) - 0.025, 0.0))
        windows[t] = floorplan_to_msg(cell, sec_to_stamp(t))
        obstacle = world_to_agent(obstacle_points(cell), pose)[0]
        d = np.linalg.norm(samples - obstacle, axis=-1).min(axis=1)
        robot = float(np.linalg.norm(obstacle))
        on_map = d >= min(need, robot - 0.02)
        assert not on_map[plan.chosen_index]
        clearance = np.array(plan.clearance)          # from the depth, the same in both drives
        allowed = np.nonzero(on_map)[0] if on_map.any() else np.arange(k)
        safe = allowed[clearance[allowed] >= need]
        expected[t] = int(safe[0]) if len(safe) else int(allowed[np.argmax(clearance[allowed])])
    kept, _ = _live(ros_graph, "policy_map_clearance", windows=windows, map_clearance=True, selection="clearance")
    assert sorted(kept) == sorted(first)
    for t, plan in kept.items():
        assert np.array_equal(msg_to_points(plan.samples), msg_to_points(first[t].samples)), t
        assert plan.chosen_index == expected[t], (t, plan.chosen_index, expected[t])
    assert any(kept[t].chosen_index != first[t].chosen_index for t in kept)
