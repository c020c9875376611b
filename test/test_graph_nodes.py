"""Nodes of the graph at the topic level: separate processes, sim time."""
import math
import os
import time

import cv2
import numpy as np
import pytest
from geometry_msgs.msg import Point, Twist, Vector3
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image

from glocdiff_msgs.action import NavigateToGoal
from glocdiff_msgs.msg import WaypointPlan
from glocdiff_ros.ros.conversions import msg_to_image, pose_msg_xyyaw, stamp_to_sec
from glocdiff_ros.ros.qos import ALIVE_OFFERED, PLANS_OFFERED
from glocdiff_ros.sim.world import WorldConfig, generate_world

pytestmark = pytest.mark.ros


def _navigator(ros_graph):
    """A client that sends from the spinning thread (rclpy's ActionClient is not thread-safe:
    a goal sent from the test's thread can lose its answer)."""
    from glocdiff_ros.navigator_client import GlocDiffNavigator

    nav = GlocDiffNavigator(node=ros_graph.node)
    assert nav.wait_for_server(20)
    return nav


def _result(nav, timeout):
    deadline = time.monotonic() + timeout
    while not nav.is_task_complete(0.1) and time.monotonic() < deadline:
        pass
    assert nav.get_result() is not None, f"no result within {timeout} s"
    return nav.get_result()


def test_camera_node_reads_a_generated_video_file(ros_graph, tmp_path):
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120))
    for k in range(20):
        frame = np.zeros((120, 160, 3), np.uint8)
        frame[:, :80] = (0, 0, 255)        # BGR red on the left half
        frame[:, 80:] = (255, 0, 0)        # blue on the right
        writer.write(frame)
    writer.release()
    ros_graph.start("camera_node", executable="camera_node", parameters={"video_path": path, "fps": 20.0, "loop": True})
    # looped: the one-second clip keeps playing until the test's subscriber is discovered
    msg = ros_graph.wait_for_message(Image, "/glocdiff/image", timeout=30)
    img = msg_to_image(msg, "rgb8")
    assert img.shape == (96, 96, 3)
    assert img[48, 10, 0] > 200 and img[48, 10, 2] < 50     # left: red (RGB order)
    assert img[48, 85, 2] > 200 and img[48, 85, 0] < 50     # right: blue; the 4:3 frame was centre-cropped


def test_missing_camera_device_is_a_clear_error(ros_graph, tmp_path):
    code, out = ros_graph.run_to_exit("camera_node", timeout=60, executable="camera_node",
                                      parameters={"video_path": str(tmp_path / "none.avi")})
    assert code == 2 and "cannot open video file" in out and "Traceback" not in out


@pytest.fixture
def world_dir(tmp_path):
    world = generate_world(21, WorldConfig(size=(8.0, 9.0)))
    return world, world.save(tmp_path / "world")


def test_pd_controller_tracks_synthetic_waypoints(ros_graph, world_dir):
    world, folder = world_dir
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 2.0, "use_sim_time": False})
    ros_graph.start("controller_node", executable="controller_node", use_sim_time=True,
                    parameters={"odom_topic": "/sim/ground_truth", "require_navigating": False})
    clock = ros_graph.collect(Clock, "/clock")
    truth = ros_graph.collect(Odometry, "/sim/ground_truth")
    cmds = ros_graph.collect(Twist, "/cmd_vel")
    pub = ros_graph.node.create_publisher(WaypointPlan, "/glocdiff/waypoints", PLANS_OFFERED)
    while not (clock and truth):
        time.sleep(0.05)
    start = pose_msg_xyyaw(truth[-1])
    # a gentle arc to the left, 0.6 m long (short enough to stay in the start room)
    s = np.arange(1, 15) * 0.045
    wp = np.stack([np.sin(s / 1.0), 1.0 - np.cos(s / 1.0)], axis=1)
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not any(c.linear.x > 0.05 for c in cmds):
        plan = WaypointPlan(horizon=len(wp), num_samples=1)          # stamped now (sim time)
        plan.header.stamp, plan.header.frame_id = clock[-1].clock, "base_link"
        plan.waypoints = [Point(x=float(x), y=float(y)) for x, y in wp]
        pub.publish(plan)
        time.sleep(0.1)
    assert any(c.linear.x > 0.05 for c in cmds)
    assert any(c.angular.z > 0.05 for c in cmds)                 # it turns left, towards the arc
    time.sleep(1.0)                                              # no more plans: stale after 0.5 s sim
    assert cmds[-1].linear.x == 0.0 and cmds[-1].angular.z == 0.0
    end = pose_msg_xyyaw(truth[-1])
    moved = math.hypot(end[0] - start[0], end[1] - start[1])
    assert moved > 0.02


def test_goal_in_wall_and_off_map_are_rejected_with_error_codes(ros_graph, world_dir):
    world, folder = world_dir
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 2.0, "use_sim_time": False})
    ros_graph.start("planner_node", executable="planner_node", use_sim_time=True,
                    parameters={"yaml_filename": str(folder / "floorplan.yaml"), "snap_distance": 0.05})
    ros_graph.start("localization_node", executable="localization_node", use_sim_time=True,
                    parameters={"mode": "ground_truth"})
    ros_graph.start("navigator_node", executable="navigator_node", use_sim_time=True)
    nav = _navigator(ros_graph)
    statuses = ros_graph.collect(__import__("glocdiff_msgs.msg", fromlist=["NavStatus"]).NavStatus, "/glocdiff/status")
    from geometry_msgs.msg import PoseWithCovarianceStamped   # a cold start can take longer than first_pose_timeout
    ros_graph.wait_for_message(PoseWithCovarianceStamped, "/localization/pose", timeout=30)

    def send(x, y):
        assert nav.go_to_pose(x, y)
        return _result(nav, 30)

    r = send(100.0, 100.0)
    assert r.error_code == NavigateToGoal.Result.GOAL_OUTSIDE_MAP and "outside the map" in r.error_msg, \
        (r.error_code, r.error_msg)
    x0, y0, x1, y1 = max(world.walls[4:], key=lambda w: max(w[2] - w[0], w[3] - w[1]))  # a long inner wall
    r = send((x0 + x1) / 2, (y0 + y1) / 2)
    assert r.error_code == NavigateToGoal.Result.GOAL_IN_OBSTACLE and "in an obstacle" in r.error_msg, \
        (r.error_code, r.error_msg)
    time.sleep(0.5)
    states = [(s.state, s.message) for s in statuses]
    assert statuses and statuses[-1].state == statuses[-1].FAILED and not any(
        s.state == s.NAVIGATING for s in statuses), states[-10:]


def test_controller_turns_the_recovery_the_way_the_navigator_says(ros_graph):
    from glocdiff_msgs.msg import NavStatus

    ros_graph.start("controller_node", executable="controller_node")
    cmds = ros_graph.collect(Twist, "/cmd_vel")
    pub = ros_graph.node.create_publisher(NavStatus, "/glocdiff/status", ALIVE_OFFERED)   # as navigator_node
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    for direction in (-1.0, 1.0):                     # touched on the left: clockwise; then the other way
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not (cmds and cmds[-1].angular.z * direction > 0.1):
            pub.publish(NavStatus(state=NavStatus.RECOVERING, recovery_direction=direction))
            time.sleep(0.05)
        assert cmds and cmds[-1].angular.z * direction > 0.1 and cmds[-1].linear.x == 0.0


def test_tf_holds_map_odom_base_link_camera_consistent_with_the_pose(ros_graph, world_dir):
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from tf2_msgs.msg import TFMessage

    from glocdiff_ros.core.geometry import compose, yaw_from_quaternion

    world, folder = world_dir
    start = [float(v) for v in world.episodes[0].start]
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "start": start, "use_sim_time": False})
    ros_graph.start("odometry_node", executable="odometry_node", use_sim_time=True)
    ros_graph.start("localization_node", executable="localization_node", use_sim_time=True,
                    parameters={"mode": "odom", "initial_pose": start})
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    static = ros_graph.wait_for_message(TFMessage, "/tf_static", timeout=30, qos=latched)
    tf = ros_graph.collect(TFMessage, "/tf", qos=100)
    poses = ros_graph.collect(PoseWithCovarianceStamped, "/localization/pose", qos=100)
    cmd = ros_graph.node.create_publisher(Twist, "/cmd_vel", 10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and len(poses) < 40:     # turn on the spot: odometry moves
        cmd.publish(Twist(angular=Vector3(z=0.5)))
        time.sleep(0.05)
    sensors = {t.child_frame_id: t for t in static.transforms}
    assert sensors["camera_link"].header.frame_id == "base_link"
    assert (sensors["camera_link"].transform.translation.x, sensors["camera_link"].transform.translation.z) == (0.108, 0.45)
    assert sensors["laser"].header.frame_id == "base_link"

    def xyyaw(t):
        q = t.transform.rotation
        return (t.transform.translation.x, t.transform.translation.y, yaw_from_quaternion(q.x, q.y, q.z, q.w))

    edges = {}
    for msg in list(tf):
        for t in msg.transforms:
            edges[(t.header.frame_id, t.child_frame_id, stamp_to_sec(t.header.stamp))] = xyyaw(t)
    checked = 0
    for p in list(poses)[5:]:
        s = stamp_to_sec(p.header.stamp)
        if ("map", "odom", s) in edges and ("odom", "base_link", s) in edges:
            chain = compose(edges[("map", "odom", s)], edges[("odom", "base_link", s)])
            pose = pose_msg_xyyaw(p)
            assert math.hypot(chain[0] - pose[0], chain[1] - pose[1]) < 1e-6
            assert abs(math.remainder(chain[2] - pose[2], 2 * math.pi)) < 1e-6
            checked += 1
    assert checked >= 10
    turned = [v[2] for (a, b, _), v in edges.items() if (a, b) == ("odom", "base_link")]
    assert max(turned) - min(turned) > 0.1                        # the robot turned, and /tf followed


def test_camera_node_crops_to_the_models_view_from_camera_info_and_refuses_a_narrow_camera(ros_graph):
    from sensor_msgs.msg import CameraInfo

    from glocdiff_ros.ros.conversions import image_to_msg, sec_to_stamp

    ros_graph.start("camera_node", executable="camera_node",
                    parameters={"input_topic": "/raw", "camera_info_topic": "/raw_info", "fps": 100.0})
    images = ros_graph.node.create_publisher(Image, "/raw", 10)
    infos = ros_graph.node.create_publisher(CameraInfo, "/raw_info", 10)
    out = ros_graph.collect(Image, "/glocdiff/image")
    frame = np.zeros((480, 640, 3), np.uint8)
    frame[40:440, 120:520] = (0, 200, 0)            # what a 90 degree view of this camera holds

    def send(fx, n=30):
        info = CameraInfo(width=640, height=480)
        info.k = [fx, 0.0, 320.0, 0.0, fx, 240.0, 0.0, 0.0, 1.0]
        for k in range(n):
            infos.publish(info)
            images.publish(image_to_msg(frame, "rgb8", sec_to_stamp(1000.0 + len(out) + k), "camera"))
            time.sleep(0.05)

    while images.get_subscription_count() == 0 or infos.get_subscription_count() == 0:
        time.sleep(0.05)
    send(320.0)                                     # 90 x 73.7 degrees: refused, nothing out
    assert not out
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and not out:
        send(200.0, n=5)                            # 116 x 100 degrees: cropped to 90
    assert out
    img = msg_to_image(out[-1], "rgb8")
    assert img.shape == (96, 96, 3) and img[..., 1].min() > 150 and img[..., 0].max() < 50
    log = "\n".join(ros_graph.graph.lines["camera_node"])
    assert "refusing this camera's frames: the camera sees 90.0 x 73.7 degrees" in log


def test_camera_node_passes_an_aligned_depth_image_through_cropped_as_the_frames(ros_graph):
    from glocdiff_ros.ros.conversions import image_to_msg, sec_to_stamp

    ros_graph.start("camera_node", executable="camera_node",
                    parameters={"input_topic": "/raw", "depth_topic": "/raw_depth", "fps": 100.0})
    depths = ros_graph.node.create_publisher(Image, "/raw_depth", 10)
    out = ros_graph.collect(Image, "/glocdiff/image_depth")
    mm = np.full((480, 640), 2000, np.uint16)       # 16UC1 millimetres: 2 m ...
    mm[:, :80] = 500                                # ... a near strip the square crop cuts off
    mm[200:280, 300:340] = 0                        # no return
    while depths.get_subscription_count() == 0:
        time.sleep(0.05)
    deadline = time.monotonic() + 15
    k = 0
    while time.monotonic() < deadline and not out:
        depths.publish(image_to_msg(mm, "16UC1", sec_to_stamp(50.0 + k), "camera_depth"))
        k += 1
        time.sleep(0.05)
    assert out
    d = msg_to_image(out[-1], "32FC1")
    assert out[-1].header.stamp.sec >= 50 and d.shape == (96, 96)
    assert np.nanmin(d) == pytest.approx(2.0) and np.nanmax(d) == pytest.approx(2.0)   # metres, centre-cropped
    assert np.isnan(d[48, 48])                      # no return stays no return (never averaged)


def test_floorplan_localization_corrects_a_wrong_initial_pose_against_the_walls(ros_graph, world_dir):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    world, folder = world_dir
    start = [float(v) for v in world.episodes[0].start]
    wrong = [start[0] + 0.15, start[1] - 0.10, start[2] + 0.05]
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "start": start, "use_sim_time": False})
    ros_graph.start("odometry_node", executable="odometry_node", use_sim_time=True)
    ros_graph.start("planner_node", executable="planner_node", use_sim_time=True,
                    parameters={"yaml_filename": str(folder / "floorplan.yaml")})
    ros_graph.start("localization_node", executable="localization_node", use_sim_time=True,
                    parameters={"mode": "floorplan", "initial_pose": wrong})
    truth = ros_graph.collect(Odometry, "/sim/ground_truth", qos=100)
    poses = ros_graph.collect(PoseWithCovarianceStamped, "/localization/pose", qos=100)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and len(poses) < 150:
        time.sleep(0.1)
    assert len(poses) >= 150
    last, gt = pose_msg_xyyaw(poses[-1]), pose_msg_xyyaw(truth[-1])   # the robot stands still
    assert math.hypot(wrong[0] - gt[0], wrong[1] - gt[1]) > 0.17      # it was told 0.18 m off ...
    assert math.hypot(last[0] - gt[0], last[1] - gt[1]) < 0.05       # ... and the walls pulled it to the truth
    assert abs(math.remainder(last[2] - gt[2], 2 * math.pi)) < math.radians(2)
    cov = poses[-1].pose.covariance
    assert 0 < cov[0] < 0.01 and 0 < cov[7] < 0.01 and 0 < cov[35]   # and it says how sure it is


@pytest.mark.parametrize("fault", ["kill", "freeze"])
@pytest.mark.parametrize("lost", ["policy", "localization"])
def test_a_killed_or_frozen_input_stops_the_robot_before_its_last_plan_goes_stale(ros_graph, world_dir, helper,
                                                                                 lost, fault):
    import signal

    world, folder = world_dir
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "use_sim_time": False})
    # a plan stays good for 60 s here: only the input's liveliness can stop the robot in time
    ros_graph.start("controller_node", executable="controller_node", use_sim_time=True,
                    parameters={"odom_topic": "/sim/ground_truth", "require_navigating": False,
                                "waypoint_timeout": 60.0})
    cmds = []
    ros_graph.node.create_subscription(Twist, "/cmd_vel", lambda m: cmds.append((time.monotonic(), m)), 100)
    ros_graph.start("plans", command=helper("plan_publisher.py"), node_name="plan_publisher", use_sim_time=True)
    ros_graph.start("localization_node", executable="localization_node", use_sim_time=True,
                    parameters={"mode": "ground_truth"})
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not any(m.linear.x > 0.05 for _, m in cmds):
        time.sleep(0.05)
    assert any(m.linear.x > 0.05 for _, m in cmds), "the controller never tracked the plan"
    from geometry_msgs.msg import PoseWithCovarianceStamped
    ros_graph.wait_for_message(PoseWithCovarianceStamped, "/localization/pose", timeout=30)
    time.sleep(1.0)                                   # the controller has seen both alive
    proc = ros_graph.graph.procs["plans" if lost == "policy" else "localization_node"]
    t_fault = time.monotonic()
    os.killpg(proc.pid, signal.SIGKILL if fault == "kill" else signal.SIGSTOP)
    try:
        # the lease is 0.3 s; up to 15 s is allowed for a loaded machine (the plan is good for 60 s,
        # so any stop here is the liveliness' doing); stopped means: zero since the last command
        # that moved (a loaded machine can lapse odometry for a moment and resume before that)
        deadline = time.monotonic() + 15.0
        while True:
            time.sleep(0.1)
            after = [(t, m) for t, m in cmds if t > t_fault]
            moved = [t for t, m in after if m.linear.x != 0.0 or m.angular.z != 0.0]
            stopped = [t for t, m in after if t > (moved[-1] if moved else t_fault)]
            if (stopped and time.monotonic() - stopped[0] > 0.5) or time.monotonic() > deadline:
                break
        time.sleep(0.5)                                   # and watch it stay stopped
        after = [(t, m) for t, m in cmds if t > t_fault]
        assert stopped, (f"the robot did not stop ({len(after)} cmd_vel since the fault); controller_node said:\n"
                         + ros_graph.output("controller_node")[-2000:])
        assert all(m.linear.x == 0.0 for t, m in after if t > stopped[0])      # and stayed stopped
        log = ros_graph.output("controller_node")
        assert f"{lost} lost" in log
        print(f"{lost} {fault}: cmd_vel zero {1e3 * (stopped[0] - t_fault):.0f} ms after the fault")
    finally:
        if fault == "freeze":
            os.killpg(proc.pid, signal.SIGCONT)
    if fault == "freeze":                                                     # thawed: it drives again
        n = len(cmds)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not any(m.linear.x > 0.05 for _, m in cmds[n:]):
            time.sleep(0.05)
        assert any(m.linear.x > 0.05 for _, m in cmds[n:]) and f"{lost} back" in ros_graph.output("controller_node")


def test_localization_poses_that_stop_coming_stop_the_robot_without_a_lease(ros_graph, world_dir, helper):
    """The backstop to the lease: a pose stream heard and then silent for localization_timeout."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    world, folder = world_dir
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "use_sim_time": False})
    ros_graph.start("controller_node", executable="controller_node", use_sim_time=True,
                    parameters={"odom_topic": "/sim/ground_truth", "require_navigating": False,
                                "waypoint_timeout": 30.0, "localization_lease": 0.0,
                                "localization_timeout": 1.0})
    cmds = []
    ros_graph.node.create_subscription(Twist, "/cmd_vel", lambda m: cmds.append((time.monotonic(), m)), 100)
    pub = ros_graph.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    ros_graph.start("plans", command=helper("plan_publisher.py"), node_name="plan_publisher", use_sim_time=True)

    def poses_until_it_drives(since, timeout):
        """Poses at 20 Hz until the controller drives (a cold start can take seconds), then 1 s more."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and not any(m.linear.x > 0.05 for _, m in cmds[since:]):
            pub.publish(PoseWithCovarianceStamped())
            time.sleep(0.05)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            pub.publish(PoseWithCovarianceStamped())
            time.sleep(0.05)

    poses_until_it_drives(0, 30.0)
    assert any(m.linear.x > 0.05 for _, m in cmds), "the controller never tracked the plan"
    t_silent = time.monotonic()
    deadline = t_silent + 5.0
    while time.monotonic() < deadline and "localization lost" not in ros_graph.output("controller_node"):
        time.sleep(0.1)
    t_said = time.monotonic()
    time.sleep(0.6)
    after = [m for t, m in cmds if t > t_said + 0.1]              # once it said so, only zeros
    assert after and all(m.linear.x == 0.0 and m.angular.z == 0.0 for m in after)
    assert "no /localization/pose for 1.0 s" in ros_graph.output("controller_node")
    n = len(cmds)
    poses_until_it_drives(n, 10.0)                                   # poses again: it drives again
    assert any(m.linear.x > 0.05 for _, m in cmds[n:]) and "localization back" in ros_graph.output("controller_node")


def _goal_graph(ros_graph, folder, ep, helper, stand_in_policy=True, **navigator_parameters):
    """Simulator at ep's start, planner, GT localization, navigator and a stand-in policy; -> a
    navigator client, once a pose has been heard (a cold start can take seconds)."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "use_sim_time": False,
                                "start": [float(v) for v in ep.start]})
    ros_graph.start("planner_node", executable="planner_node", use_sim_time=True,
                    parameters={"yaml_filename": str(folder / "floorplan.yaml")})
    ros_graph.start("localization_node", executable="localization_node", use_sim_time=True,
                    parameters={"mode": "ground_truth"})
    ros_graph.start("navigator_node", executable="navigator_node", use_sim_time=True,
                    parameters=navigator_parameters)
    if stand_in_policy:
        ros_graph.start("plans", command=helper("plan_publisher.py"), node_name="plan_publisher", use_sim_time=True)
    nav = _navigator(ros_graph)
    ros_graph.wait_for_message(PoseWithCovarianceStamped, "/localization/pose", timeout=30)
    return nav


def test_a_goal_ends_with_pipeline_not_ready_when_the_policy_dies(ros_graph, world_dir, helper):
    import signal

    world, folder = world_dir
    ep = world.episodes[0]
    nav = _goal_graph(ros_graph, folder, ep, helper)
    # the stand-in policy's process can take seconds to start on a loaded machine: a publisher the
    # navigator never saw alive is not counted as lost, so the navigator must have heard it (its
    # log says so; this test process hearing it is not enough) before the kill
    ros_graph.wait_for_message(WaypointPlan, "/glocdiff/waypoints", timeout=30)
    deadline = time.monotonic() + 30
    while "policy_node heard" not in ros_graph.output("navigator_node") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert "policy_node heard" in ros_graph.output("navigator_node"), "the navigator never heard the stand-in policy"
    assert nav.go_to_pose(*ep.goal)
    time.sleep(1.0)
    assert not nav.is_task_complete(0.0)                  # navigating while the policy lives
    os.killpg(ros_graph.graph.procs["plans"].pid, signal.SIGKILL)
    r = _result(nav, 30)
    assert r.error_code == NavigateToGoal.Result.PIPELINE_NOT_READY and "policy_node lost" in r.error_msg


def test_a_goal_with_no_plans_ends_after_plan_timeout_and_one_with_plans_drives_on(ros_graph, world_dir, helper):
    """A pipeline that does not plan (a policy fed no camera frames) ends the goal with
    PIPELINE_NOT_READY after plan_timeout, not at the goal's own timeout; plans keep it going."""
    world, folder = world_dir
    ep = world.episodes[0]
    nav = _goal_graph(ros_graph, folder, ep, helper, stand_in_policy=False, policy_lease=0.0, plan_timeout=2.0)
    assert nav.go_to_pose(*ep.goal)
    r = _result(nav, 30)
    assert r.error_code == NavigateToGoal.Result.PIPELINE_NOT_READY and "no plan on /glocdiff/waypoints" in r.error_msg, \
        r.error_msg
    assert r.elapsed >= 2.0
    ros_graph.start("plans", command=helper("plan_publisher.py"), node_name="plan_publisher", use_sim_time=True)
    ros_graph.wait_for_message(WaypointPlan, "/glocdiff/waypoints", timeout=30)
    assert nav.go_to_pose(*ep.goal)
    time.sleep(5.0)                                       # over twice plan_timeout
    assert not nav.is_task_complete(0.0), f"the goal ended with plans coming: {nav.get_result()}"
    nav.cancel_task()
    assert _result(nav, 30).error_code == NavigateToGoal.Result.CANCELED


def test_a_goal_sent_while_the_policy_is_lost_waits_for_it_to_come_back(ros_graph, world_dir, helper):
    """A policy lost before the goal (killed, its respawn not yet seen alive) is waited for, up to
    first_pose_timeout; the loss is not counted from before the goal."""
    import signal

    world, folder = world_dir
    ep = world.episodes[0]
    nav = _goal_graph(ros_graph, folder, ep, helper, first_pose_timeout=30.0)
    ros_graph.wait_for_message(WaypointPlan, "/glocdiff/waypoints", timeout=30)
    time.sleep(1.0)                                       # the navigator has seen the policy alive
    os.killpg(ros_graph.graph.procs["plans"].pid, signal.SIGKILL)
    time.sleep(2.0)                                       # lost for longer than policy_lost_timeout
    assert nav.go_to_pose(*ep.goal)
    time.sleep(1.5)
    assert not nav.is_task_complete(0.0), f"the goal ended at once: {nav.get_result()}"
    ros_graph.start("plans2", command=helper("plan_publisher.py"), node_name="plan_publisher", use_sim_time=True)
    time.sleep(3.0)
    assert not nav.is_task_complete(0.0), f"the goal ended with the policy back: {nav.get_result()}"
    nav.cancel_task()
    r = _result(nav, 30)
    assert r.error_code == NavigateToGoal.Result.CANCELED, r.error_msg


def test_a_planner_that_never_answers_ends_the_goal_and_the_next_goal_is_taken(ros_graph, world_dir, helper):
    """A frozen planner_node: the goal ends with PIPELINE_NOT_READY after planner_timeout, not
    never, and the navigator takes the next goal once the planner answers again."""
    import signal

    world, folder = world_dir
    ep = world.episodes[0]
    nav = _goal_graph(ros_graph, folder, ep, helper, planner_timeout=2.0)
    ros_graph.wait_for_message(WaypointPlan, "/glocdiff/waypoints", timeout=30)
    from geometry_msgs.msg import PoseStamped

    from glocdiff_ros.ros.qos import LATCHED
    # a first goal the planner answers (the navigator publishes the goal it planned to) proves the
    # navigator has found the service: frozen after that, the planner is silent, not absent
    planned = ros_graph.collect(PoseStamped, "/glocdiff/goal", qos=LATCHED)
    assert nav.go_to_pose(*ep.goal)
    deadline = time.monotonic() + 30.0
    while not planned and time.monotonic() < deadline and not nav.is_task_complete(0.0):
        time.sleep(0.05)
    assert planned, f"the first goal was never planned: {nav.get_result() if nav.is_task_complete(0.0) else 'no answer'}"
    nav.cancel_task()
    assert _result(nav, 30).error_code == NavigateToGoal.Result.CANCELED
    planner = ros_graph.graph.procs["planner_node"]
    os.killpg(planner.pid, signal.SIGSTOP)
    try:
        assert nav.go_to_pose(*ep.goal)
        r = _result(nav, 30)
        assert r.error_code == NavigateToGoal.Result.PIPELINE_NOT_READY and "did not answer" in r.error_msg, r.error_msg
    finally:
        os.killpg(planner.pid, signal.SIGCONT)
    assert nav.go_to_pose(*ep.goal), "the navigator refused the goal after the planner came back"
    time.sleep(1.5)
    assert not nav.is_task_complete(0.0), f"the goal ended at once: {nav.get_result()}"
    nav.cancel_task()
    assert _result(nav, 30).error_code == NavigateToGoal.Result.CANCELED


def test_the_navigator_holds_the_goal_while_localization_is_lost(ros_graph, world_dir):
    """A pose whose covariance is wider than max_pose_sigma holds the goal (HOLDING, the
    robot stopped); a good pose drives on; held longer than lost_hold_timeout, the goal
    ends with LOCALIZATION_LOST."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from glocdiff_msgs.msg import NavStatus
    from glocdiff_ros.ros.conversions import covariance_to_msg, xyyaw_to_pose

    world, folder = world_dir
    ep = world.episodes[0]
    ros_graph.start("planner_node", executable="planner_node",
                    parameters={"yaml_filename": str(folder / "floorplan.yaml")})
    ros_graph.start("navigator_node", executable="navigator_node",
                    parameters={"policy_lease": 0.0, "lost_hold_timeout": 2.0, "max_pose_sigma": 0.5})
    poses = ros_graph.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    sigma = [0.05]

    def publish():
        msg = PoseWithCovarianceStamped()
        msg.header.stamp, msg.header.frame_id = ros_graph.node.get_clock().now().to_msg(), "map"
        msg.pose.pose = xyyaw_to_pose(*ep.start)
        msg.pose.covariance = covariance_to_msg([[sigma[0] ** 2, 0, 0], [0, sigma[0] ** 2, 0], [0, 0, 0.01]])
        poses.publish(msg)

    ros_graph.node.create_timer(0.05, publish)
    statuses = ros_graph.collect(NavStatus, "/glocdiff/status")
    nav = _navigator(ros_graph)
    assert nav.go_to_pose(*ep.goal, timeout=60.0)

    def wait_state(state, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if statuses and statuses[-1].state == state:
                return statuses[-1]
            time.sleep(0.05)
        raise AssertionError(f"no status {state} within {timeout} s (last {statuses[-1].state if statuses else None})")

    wait_state(NavStatus.NAVIGATING)
    sigma[0] = 1.5                                         # lost
    held = wait_state(NavStatus.HOLDING)
    assert "localization lost" in held.message and "1.50 m" in held.message
    time.sleep(1.0)
    assert not nav.is_task_complete(0.0)                        # held, not ended
    sigma[0] = 0.05                                        # found again
    wait_state(NavStatus.NAVIGATING)
    time.sleep(2.5)                                        # longer than lost_hold_timeout, but not lost
    assert not nav.is_task_complete(0.0)
    sigma[0] = 2.0
    r = _result(nav, 15)
    assert r.error_code == NavigateToGoal.Result.LOCALIZATION_LOST and "localization lost for" in r.error_msg


def _odometry_node(ros_graph, **parameters):
    """odometry_node started, with publishers of /scan and /wheel/odom it hears and /odom collected."""
    from sensor_msgs.msg import LaserScan

    ros_graph.start("odometry_node", executable="odometry_node", parameters=parameters)
    scans = ros_graph.node.create_publisher(LaserScan, "/scan", 10)
    wheels = ros_graph.node.create_publisher(Odometry, "/wheel/odom", 10)
    odom = ros_graph.collect(Odometry, "/odom")
    deadline = time.monotonic() + 20
    while (scans.get_subscription_count() == 0 or wheels.get_subscription_count() == 0) and time.monotonic() < deadline:
        time.sleep(0.05)
    return scans, wheels, odom


def _room_scan(stamp, pose):
    """A 360-beam scan of the test room from `pose`."""
    from sensor_msgs.msg import LaserScan

    from worlds import room_ranges

    s = LaserScan(angle_min=0.0, angle_increment=2 * math.pi / 360, range_min=0.1, range_max=12.0)
    s.header.stamp, s.header.frame_id = stamp, "laser"
    s.angle_max = s.angle_increment * 359
    s.ranges = [float(r) for r in room_ranges(pose)]
    return s


def test_odometry_started_from_the_wheels_keeps_a_sudden_turn(ros_graph):
    from glocdiff_ros.ros.conversions import xyyaw_to_pose

    scans, wheels, odom = _odometry_node(ros_graph, motion_prior="wheel")

    def send(pose, n):
        """The wheels' pose, then the scan from there; waits for the n-th /odom."""
        stamp = ros_graph.node.get_clock().now().to_msg()
        w = Odometry()
        w.header.stamp, w.header.frame_id = stamp, "odom"
        w.pose.pose = xyyaw_to_pose(*pose)
        wheels.publish(w)
        time.sleep(0.2)
        scans.publish(_room_scan(stamp, pose))
        deadline = time.monotonic() + 10
        while len(odom) < n and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(odom) >= n, f"no /odom for scan {n}"

    for i in range(5):
        send((0.0, 0.0, 0.0), i + 1)
    send((0.3, 0.1, 0.8), 6)
    x, y, yaw = pose_msg_xyyaw(odom[5])
    assert abs(yaw - 0.8) < 0.02 and math.hypot(x - 0.3, y - 0.1) < 0.02   # KISS-ICP alone: 0.8 rad short


def test_odometry_without_wheels_runs_on_the_scans_and_wheels_that_fall_silent_warn(ros_graph):
    """The wheel prior is the default: a robot without /wheel/odom is told once and stays OK;
    wheels heard and then silent are a fault on /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from glocdiff_ros.ros.conversions import xyyaw_to_pose

    scans, wheels, odom = _odometry_node(ros_graph)

    def scan(pose):
        scans.publish(_room_scan(ros_graph.node.get_clock().now().to_msg(), pose))
        time.sleep(0.1)

    def status(text, timeout=10.0):
        return ros_graph.wait_for_message(
            DiagnosticArray, "/diagnostics", timeout,
            predicate=lambda m: m.status and m.status[0].name.endswith("odometry_node") and text in m.status[0].message
        ).status[0]

    for i in range(10):
        scan((0.02 * i, 0.0, 0.0))
    assert len(odom) >= 5, "no /odom from scans alone"
    x, _, _ = pose_msg_xyyaw(odom[-1])
    assert abs(x - 0.18) < 0.05
    assert status("no /wheel/odom heard").level == DiagnosticStatus.OK
    assert "no /wheel/odom heard" in ros_graph.output("odometry_node")
    w = Odometry()
    w.header.stamp, w.header.frame_id = ros_graph.node.get_clock().now().to_msg(), "odom"
    w.pose.pose = xyyaw_to_pose(0.0, 0.0, 0.0)
    wheels.publish(w)
    time.sleep(1.0)                                        # past wheel_timeout (0.5 s): silent since
    n = len(odom)
    for i in range(5):
        scan((0.18, 0.0, 0.0))
    assert len(odom) > n                                   # still odometry, on KISS-ICP's own guess
    assert status("no /wheel/odom for the guess").level == DiagnosticStatus.WARN
