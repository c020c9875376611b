"""sim_agv_node at the topic level: every topic at its rate in sim time, cmd_vel obeyed,
stops when commands stop, collision events, episode reset."""
import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, LaserScan

from glocdiff_msgs.msg import CollisionEvent
from glocdiff_msgs.srv import LoadEpisode
from glocdiff_ros.ros.conversions import msg_to_image, pose_msg_xyyaw, stamp_to_sec
from glocdiff_ros.sim.world import WorldConfig, generate_world

pytestmark = pytest.mark.ros


@pytest.fixture
def sim(ros_graph, tmp_path):
    world = generate_world(2, WorldConfig(size=(8.0, 10.0)))
    folder = world.save(tmp_path / "world")
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 2.0, "episode": 0})
    ros_graph.world = world
    return ros_graph


def _period(msgs):
    """The median step between stamps: the publishing rate in sim time, which a loaded test
    process that misses a message now and then (a full subscriber queue) does not change."""
    stamps = [stamp_to_sec(m.header.stamp) for m in msgs]
    return float(np.median(np.diff(stamps))), len(stamps)


def test_every_topic_is_published_at_its_rate_in_sim_time(sim):
    topics = {"/camera/image_raw": (Image, 10.0), "/camera/depth/image_raw": (Image, 10.0),
              "/scan": (LaserScan, 10.0), "/wheel/odom": (Odometry, 50.0), "/sim/ground_truth": (Odometry, 50.0)}
    got = {t: sim.collect(typ, t) for t, (typ, _) in topics.items()}
    clocks = sim.collect(Clock, "/clock")
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and min(len(v) for v in got.values()) < 25:
        time.sleep(0.05)
    for topic, (_, rate) in topics.items():
        period, n = _period(got[topic])
        assert n >= 25, topic
        assert 1.0 / period == pytest.approx(rate, rel=0.05), topic
    assert len(clocks) > 10
    rgb = msg_to_image(got["/camera/image_raw"][-1], "rgb8")
    depth = msg_to_image(got["/camera/depth/image_raw"][-1], "32FC1")
    assert rgb.shape == (96, 96, 3) and depth.shape == (96, 96)
    scan = got["/scan"][-1]
    assert len(scan.ranges) == 360 and scan.header.frame_id == "laser"


def test_cmd_vel_is_obeyed_and_the_robot_stops_when_commands_stop(sim):
    pub = sim.node.create_publisher(Twist, "/cmd_vel", 10)
    truth = sim.collect(Odometry, "/sim/ground_truth")
    while not truth:
        time.sleep(0.05)
    start = pose_msg_xyyaw(truth[-1])
    cmd = Twist()
    cmd.angular.z = 1.0    # turn in place: safe anywhere
    t_end = time.monotonic() + 1.5
    while time.monotonic() < t_end:
        pub.publish(cmd)
        time.sleep(0.02)
    turning = truth[-1]
    assert turning.twist.twist.angular.z == pytest.approx(1.0, abs=0.05)
    yaw_change = math.remainder(pose_msg_xyyaw(turning)[2] - start[2], 2 * math.pi)
    assert abs(yaw_change) > 0.5
    assert math.dist(pose_msg_xyyaw(turning)[:2], start[:2]) < 1e-6
    time.sleep(1.0)  # 2 s of sim time without commands: past cmd_timeout (0.3 s)
    assert truth[-1].twist.twist.angular.z == 0.0
    yaw_a = pose_msg_xyyaw(truth[-1])[2]
    time.sleep(0.3)
    assert pose_msg_xyyaw(truth[-1])[2] == pytest.approx(yaw_a)


def test_load_episode_resets_pose_and_driving_into_a_wall_publishes_a_collision(sim):
    client = sim.node.create_client(LoadEpisode, "/sim/load_episode")
    assert client.wait_for_service(timeout_sec=10)
    import threading
    from glocdiff_ros.ros.conversions import xyyaw_to_pose
    # a start facing a wall of the outer frame, 0.6 m away (inner face at x = 0.1)
    req = LoadEpisode.Request(episode=-1)
    y = sim.world.episodes[0].start[1]
    req.start = xyyaw_to_pose(0.7, y, math.pi)
    fut = client.call_async(req)
    done = threading.Event()
    fut.add_done_callback(lambda _: done.set())
    assert done.wait(10)
    resp = fut.result()
    assert resp.success, resp.message
    assert resp.floorplan_yaml.endswith("floorplan.yaml")
    events = sim.collect(CollisionEvent, "/sim/collision")
    pub = sim.node.create_publisher(Twist, "/cmd_vel", 10)
    cmd = Twist()
    cmd.linear.x = 0.4
    deadline = time.monotonic() + 10
    while not events and time.monotonic() < deadline:
        pub.publish(cmd)
        time.sleep(0.02)
    assert events and events[0].count == 1
    assert pose_msg_xyyaw(events[0].pose)[0] >= 0.1 + 0.18 - 1e-6


def test_a_refused_load_leaves_the_robot_and_the_clock_where_they_were(sim):
    import threading

    from glocdiff_ros.ros.conversions import xyyaw_to_pose
    client = sim.node.create_client(LoadEpisode, "/sim/load_episode")
    assert client.wait_for_service(timeout_sec=10)
    clocks = sim.collect(Clock, "/clock")
    truth = sim.collect(Odometry, "/sim/ground_truth")
    deadline = time.monotonic() + 10
    while (not clocks or stamp_to_sec(clocks[-1].clock) < 3.0 or not truth) and time.monotonic() < deadline:
        time.sleep(0.05)
    before, n0 = pose_msg_xyyaw(truth[-1]), len(clocks)
    for req in (LoadEpisode.Request(episode=-1), LoadEpisode.Request(episode=99)):
        req.start = xyyaw_to_pose(-1e9, 428.0, 0.0)             # outside the world (episode -1)
        fut = client.call_async(req)
        done = threading.Event()
        fut.add_done_callback(lambda _: done.set())
        assert done.wait(10)
        resp = fut.result()
        assert not resp.success and ("outside the world" in resp.message or "does not exist" in resp.message)
    time.sleep(0.5)
    ticks = [stamp_to_sec(c.clock) for c in clocks[n0 - 1:]]
    # no jump (refused, the clock once leapt by the whole sim time so far, here > 3 s); a
    # starved simulator may publish its clock in steps of a few tenths
    assert max(b - a for a, b in zip(ticks, ticks[1:])) < 1.5
    assert math.dist(pose_msg_xyyaw(truth[-1])[:2], before[:2]) < 0.05


def test_bad_world_dir_exits_with_a_clear_error(ros_graph, tmp_path):
    code, out = ros_graph.run_to_exit("sim_agv_node", timeout=60, executable="sim_agv_node",
                                      parameters={"world_dir": str(tmp_path)})
    assert code == 2 and "not a world folder" in out and "Traceback" not in out


def test_the_looks_and_the_depth_cameras_faults_reach_the_topics(ros_graph, tmp_path):
    import numpy as np

    world = generate_world(2, WorldConfig(size=(8.0, 10.0)))
    folder = world.save(tmp_path / "world")
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 2.0, "look": "held_out",
                                "depth_faults": True, "depth.hole_share": 0.1})
    rgb = ros_graph.collect(Image, "/camera/image_raw")
    depth = ros_graph.collect(Image, "/camera/depth/image_raw")
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (len(rgb) < 2 or len(depth) < 2):
        time.sleep(0.05)
    frame = msg_to_image(rgb[-1], "rgb8")
    d = msg_to_image(depth[-1], "32FC1")
    assert frame.shape == (96, 96, 3) and d.shape == (96, 96)
    assert frame[..., 0].mean() > frame[..., 2].mean()      # the held-out look's warm light
    assert np.isnan(d).mean() > 0.02                        # holes where the sensor has no return


def test_a_paced_clock_waits_for_a_lagging_pose_and_runs_free_once_localization_is_gone(ros_graph, tmp_path):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from glocdiff_ros.ros.conversions import sec_to_stamp

    world = generate_world(2, WorldConfig(size=(8.0, 10.0)))
    folder = world.save(tmp_path / "world")
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 2.0, "pace_pose_lag": 0.3})
    clocks = ros_graph.collect(Clock, "/clock")
    poses = ros_graph.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not (clocks and poses.get_subscription_count() > 0):
        time.sleep(0.05)
    now = stamp_to_sec(clocks[-1].clock)
    stuck = PoseWithCovarianceStamped()
    stuck.header.frame_id = "map"
    stuck.header.stamp = sec_to_stamp(now)           # a localization stuck at this instant
    timer = ros_graph.node.create_timer(0.05, lambda: poses.publish(stuck))
    time.sleep(1.0)                                  # 2 s of sim time, were the clock not waiting
    held = stamp_to_sec(clocks[-1].clock)
    time.sleep(1.0)
    assert stamp_to_sec(clocks[-1].clock) - held < 0.05, "the clock ran on past a lagging pose"
    assert now <= held <= now + 1.0, (now, held)
    ros_graph.node.destroy_timer(timer)              # localization gone: after 2 s the clock runs on
    time.sleep(3.5)
    assert stamp_to_sec(clocks[-1].clock) > held + 1.0


def test_a_negative_pace_bound_is_refused_by_name(ros_graph, tmp_path):
    world = generate_world(2, WorldConfig(size=(8.0, 10.0)))
    folder = world.save(tmp_path / "world")
    code, out = ros_graph.run_to_exit("sim_agv_node", executable="sim_agv_node",
                                      parameters={"world_dir": str(folder), "pace_pose_lag": -1.0})
    assert code == 2 and "pace_pose_lag" in out and "Traceback" not in out
