"""policy_node at the topic level: its plans depend on message contents and stamps, not on
when the messages arrive (what makes a replayed bag reproduce a live run)."""
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import Image

from glocdiff_msgs.msg import PathGuidance, WaypointPlan
from glocdiff_ros.core.geometry import world_to_agent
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


def _run(ros_graph, name, order):
    ros_graph.start(name, executable="policy_node", timeout=60, parameters={
        "model_path": str(ROOT / "models" / "glocdiff.safetensors"),
        "depth_path": str(ROOT / "models" / "depth_rgb.safetensors"),
        "require_navigating": False, "image_timeout": 1e12, "pose_timeout": 1e12, "sync_timeout": 10.0,
        "seed": 5})
    node = ros_graph.node
    pubs = {"pose": node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 100),
            "guidance": node.create_publisher(PathGuidance, "/glocdiff/path_guidance", 100),
            "image": node.create_publisher(Image, "/glocdiff/image", 100)}
    node.create_publisher(OccupancyGrid, "/floorplan", LATCHED).publish(floorplan_to_msg(three_rooms(), sec_to_stamp(T0)))
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = 4.5, -0.5
    node.create_publisher(PoseStamped, "/glocdiff/goal", LATCHED).publish(goal)
    plans = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        time.sleep(0.05)
    time.sleep(0.5)                      # the latched floor plan and goal reach the node
    poses, guidance, images = _stream()
    if order == "live":                  # as a robot produces them: pose, guidance, then the frame
        for k, (p, g) in enumerate(zip(poses, guidance)):
            pubs["pose"].publish(p)
            pubs["guidance"].publish(g)
            if k % 5 == 0:
                pubs["image"].publish(images[k // 5])
                if k % 10 == 0:          # a context frame: let its step finish (a robot that keeps up)
                    deadline = time.monotonic() + 10
                    while time.monotonic() < deadline and not any(m.header.stamp == p.header.stamp for m in plans):
                        time.sleep(0.01)
    else:                                # every frame first, then what they need, in a rush
        for im in images:
            pubs["image"].publish(im)
        time.sleep(0.3)
        for p, g in zip(poses, guidance):
            pubs["pose"].publish(p)
            pubs["guidance"].publish(g)
    deadline = time.monotonic() + 20
    last = images[-2].header.stamp       # the last context frame
    while time.monotonic() < deadline and not any(p.header.stamp == last for p in plans):
        time.sleep(0.05)
    ros_graph.stop(name)
    return {stamp_to_sec(p.header.stamp): p for p in plans}


def test_plans_depend_on_stamps_and_contents_not_on_arrival_order(ros_graph):
    live = _run(ros_graph, "policy_live", "live")
    rushed = _run(ros_graph, "policy_rushed", "rushed")
    frames = [T0 + 0.1 * k for k in range(12)]
    # live: one plan per context frame (spacing 0.2 s), stamped with its image
    assert sorted(round(t, 3) for t in live) == [round(t, 3) for t in frames[::2]]
    # rushed: behind from the start, it predicts on the newest context frame only, but every
    # frame went into the context: that plan is the live one, to the bit
    assert rushed and set(rushed) <= set(live)
    for t, plan in rushed.items():
        assert np.array_equal(msg_to_points(plan.samples), msg_to_points(live[t].samples))
        assert plan.chosen_index == live[t].chosen_index
    # and the plans do differ between frames (the samples are not one constant)
    a, b = (msg_to_points(live[t].waypoints) for t in sorted(live)[-2:])
    assert not np.array_equal(a, b)


def _status_stream(pause=None):
    """The navigator's 20 Hz status: navigating, a recovery turn (or `pause`) at T0+0.5..0.7, navigating."""
    from glocdiff_msgs.msg import NavStatus

    pause = NavStatus.RECOVERING if pause is None else pause
    out = []
    for k in range(26):
        t = T0 + 0.05 * k
        s = NavStatus(state=pause if T0 + 0.5 - 1e-9 <= t < T0 + 0.7 - 1e-9 else NavStatus.NAVIGATING)
        s.header.stamp, s.header.frame_id = sec_to_stamp(t), "map"
        s.goal.header.frame_id = "map"
        s.goal.pose.position.x, s.goal.pose.position.y = 4.5, -0.5
        out.append(s)
    return out


def _run_with_status(ros_graph, name, order, pause=None):
    from glocdiff_msgs.msg import NavStatus

    ros_graph.start(name, executable="policy_node", timeout=60, parameters={
        "model_path": str(ROOT / "models" / "glocdiff.safetensors"),
        "depth_path": str(ROOT / "models" / "depth_rgb.safetensors"),
        "require_navigating": True, "image_timeout": 1e12, "pose_timeout": 1e12, "sync_timeout": 10.0,
        "predict_every_context_frame": True, "seed": 5})
    node = ros_graph.node
    pubs = {"pose": node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 100),
            "guidance": node.create_publisher(PathGuidance, "/glocdiff/path_guidance", 100),
            "image": node.create_publisher(Image, "/glocdiff/image", 100),
            "status": node.create_publisher(NavStatus, "/glocdiff/status", 100)}
    node.create_publisher(OccupancyGrid, "/floorplan", LATCHED).publish(floorplan_to_msg(three_rooms(), sec_to_stamp(T0)))
    plans = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        time.sleep(0.05)
    time.sleep(0.5)
    poses, guidance, images = _stream()
    status = _status_stream(pause)
    if order == "late status":           # each status reaches the node after the next frame does
        sent = 0
        for k, (p, g) in enumerate(zip(poses, guidance)):
            pubs["pose"].publish(p)
            pubs["guidance"].publish(g)
            if k % 5 == 0:
                pubs["image"].publish(images[k // 5])
                time.sleep(0.15)             # the node has the frame, pose and guidance, not the status
                t_img = stamp_to_sec(images[k // 5].header.stamp)
                while sent < len(status) and stamp_to_sec(status[sent].header.stamp) <= t_img + 1e-9:
                    pubs["status"].publish(status[sent])
                    sent += 1
        for s in status[sent:]:
            pubs["status"].publish(s)
    else:                                # status first, then everything else
        for s in status:
            pubs["status"].publish(s)
        time.sleep(0.3)
        for k, (p, g) in enumerate(zip(poses, guidance)):
            pubs["pose"].publish(p)
            pubs["guidance"].publish(g)
            if k % 5 == 0:
                pubs["image"].publish(images[k // 5])
    deadline = time.monotonic() + 30
    last = images[-1].header.stamp
    while time.monotonic() < deadline and not any(p.header.stamp == last for p in plans):
        time.sleep(0.05)
    ros_graph.stop(name)
    return {round(stamp_to_sec(p.header.stamp), 3): p for p in plans}


def test_plans_follow_the_navigators_epochs_by_stamp_even_when_the_status_comes_late(ros_graph):
    late = _run_with_status(ros_graph, "policy_late_status", "late status")
    early = _run_with_status(ros_graph, "policy_early_status", "status first")
    # context frames 0.2 s apart; the recovery turn (0.5-0.7 s) puts none in the context (which
    # it keeps), and the first frame after it is the next one
    expected = [round(T0 + dt, 3) for dt in (0.0, 0.2, 0.4, 0.7, 0.9, 1.1)]
    assert sorted(late) == expected
    assert sorted(early) == expected
    for t in expected:
        assert np.array_equal(msg_to_points(late[t].samples), msg_to_points(early[t].samples))
    # the context outlives the recovery turn: a pause that is not one (the goal ended and
    # was sent again) starts a fresh one, and the plans after it differ
    from glocdiff_msgs.msg import NavStatus

    restarted = _run_with_status(ros_graph, "policy_restarted", "status first", pause=NavStatus.IDLE)
    assert sorted(restarted) == expected
    for t in expected[:3]:
        assert np.array_equal(msg_to_points(restarted[t].samples), msg_to_points(early[t].samples))
    assert not np.array_equal(msg_to_points(restarted[expected[3]].samples), msg_to_points(early[expected[3]].samples))
