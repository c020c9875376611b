"""Malformed messages: the generator makes what it promises, a guarded node outlives them, and
a short `glocdiff fuzz` against the running sim graph kills no node and leaves it able to
reach a goal."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image, LaserScan

from glocdiff_msgs.msg import WaypointPlan
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.ros.conversions import msg_to_floorplan
from glocdiff_ros.ros.fuzz import FRAMES, MessageFuzzer, twist_key


def _floats(msg):
    return [msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.orientation.z,
            msg.twist.twist.linear.x, *msg.pose.covariance]


def test_the_same_seed_makes_the_same_messages_and_every_one_goes_on_the_wire():
    a, b = MessageFuzzer(3), MessageFuzzer(3)
    for msg_type in (Odometry, Image, LaserScan, OccupancyGrid, Twist, WaypointPlan, PoseWithCovarianceStamped):
        for _ in range(10):
            x, y = a.message(msg_type), b.message(msg_type)
            assert repr(x) == repr(y)                      # repr: NaN equals NaN
            assert len(serialize_message(x)) > 0


def test_floats_stamps_frames_and_images_are_hostile():
    f = MessageFuzzer(0)
    odoms = [f.message(Odometry) for _ in range(200)]
    values = np.array([v for m in odoms for v in _floats(m)])
    assert np.isnan(values).any() and np.isposinf(values).any() and np.isneginf(values).any()
    assert (np.abs(values[np.isfinite(values)]) > 1e300).any()
    assert all(m.header.frame_id in FRAMES for m in odoms)              # no real frame unless asked
    assert any(m.header.stamp.sec == 2 ** 31 - 1 for m in odoms) and any(m.header.stamp.nanosec >= 10 ** 9 for m in odoms)
    images = [f.message(Image) for _ in range(100)]
    assert sum(len(m.data) != m.height * m.step for m in images) > 80   # data that is not its size
    assert {m.encoding for m in images} - {"rgb8"}
    assert any(len(f.message(LaserScan).ranges) == f.huge for _ in range(300))   # a huge array now and then
    real = MessageFuzzer(0, real_frames=("map",), real_frame_share=0.5)
    assert 60 < sum(real.message(Odometry).header.frame_id == "map" for _ in range(200)) < 140


def test_a_malformed_grid_is_refused_by_name():
    f = MessageFuzzer(1)
    refused = 0
    for _ in range(100):
        msg = f.message(OccupancyGrid)
        try:
            plan = msg_to_floorplan(msg)
        except GlocDiffError as e:
            refused += 1
            assert "occupancy grid" in str(e) or "floor plan" in str(e).lower()
        else:
            assert plan.grid.size == msg.info.width * msg.info.height and math.isfinite(plan.resolution)
    assert refused > 90


def test_a_guarded_node_refuses_other_frames_and_outlives_a_callback_that_raises():
    from glocdiff_ros.ros.node import GuardedNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    try:
        node = GuardedNode("guarded_probe", context=context)
        got = []

        def callback(msg):
            if not math.isfinite(msg.pose.pose.position.x):
                raise ValueError("not finite")
            got.append(msg)

        sub = node.create_subscription(PoseWithCovarianceStamped, "/probe_pose", callback, 10, frames=("map",))
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "odom"
        sub.callback(msg)                          # refused: another frame
        sub.callback(msg)                          # again: counted, not logged
        msg.header.frame_id = "map"
        msg.pose.pose.position.x = math.nan
        sub.callback(msg)                          # raised inside: dropped, the node lives on
        msg.pose.pose.position.x = 1.0
        sub.callback(msg)
        assert len(got) == 1 and got[0].pose.pose.position.x == 1.0
        assert node._refused["/probe_pose (frame)"][0] == 1     # the first warned, the second counted
        assert "/probe_pose (error)" in node._refused            # the raise warned on its own
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_twist_keys_tell_nans_and_signs_apart():
    a, b = Twist(), Twist()
    a.linear.x, b.linear.x = math.nan, -0.0
    assert twist_key(a) != twist_key(b) != twist_key(Twist()) and twist_key(a) == twist_key(a)


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_a_short_fuzz_of_the_running_graph_kills_nothing_and_the_goal_is_still_reached(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # up to 3 tries of 60 s (sim) each at a goal 5 m away: a missed try is the policy's, three are the fuzz's
    # 1200 malformed messages (at 500/s about 2.5 s; a loaded 2-core machine sends a few hundred a second)
    proc = subprocess.run([sys.executable, "-m", "glocdiff_ros", "fuzz", "--messages", "1200", "--seconds", "30",
                           "--goal-timeout", "60",
                           "--attempts", "3", "--log", str(tmp_path / "graph.log")],
                          capture_output=True, text=True, timeout=540, env=env)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    assert last.startswith("{"), proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(last)
    assert out["node_deaths"] == 0 and out["tracebacks"] == 0, (out, (tmp_path / "graph.log").read_text()[-4000:])
    assert out["topics"] >= 12 and out["messages"] == 1200, out
    assert out["speeds_inside_limits"] and out["max_linear"] <= 0.5 and out["max_angular"] <= 1.5
    assert out["restarted"] and out["goal_reached_after"], proc.stdout[-2000:] + (tmp_path / "graph.log").read_text()[-3000:]
    assert proc.returncode == 0


def test_the_soak_reads_a_process_memory_threads_and_descriptors():
    from glocdiff_ros.tools.soak import _proc_stats
    rss, threads, fds = _proc_stats(os.getpid())
    assert rss > 10 and threads >= 1 and fds >= 3
    assert _proc_stats(2 ** 22 + 12345) is None                # no such process


def test_a_message_that_cannot_be_taken_is_dropped_and_the_subscription_hears_the_next():
    import threading
    import time

    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from glocdiff_ros.ros.node import GuardedNode, _spin

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    node = GuardedNode("take_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    got, calls = [], [0]
    node.create_subscription(String, "/take_probe", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(String, "/take_probe", 10)
    take = executor._take_subscription

    def _take_subscription(sub):                  # the first take fails as rclpy's conversion can
        calls[0] += 1
        if calls[0] == 1:
            raise RuntimeError("Unable to convert call argument '0' to Python object")
        return take(sub)

    executor._take_subscription = _take_subscription
    spinner = threading.Thread(target=_spin, args=(executor, [node]), daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 10
        k = 0
        while len(got) < 3 and time.monotonic() < deadline:
            pub.publish(String(data=str(k)))
            k += 1
            time.sleep(0.05)
        assert calls[0] >= 4 and len(got) >= 3        # the failed one dropped, the rest heard
    finally:
        rclpy.try_shutdown(context=context)
        spinner.join(timeout=5)
        node.destroy_node()
