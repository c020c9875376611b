"""planner_node at the topic level: latched floor plan, goal validation, path and guidance."""
import math

import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.qos import DurabilityPolicy, QoSProfile

from glocdiff_msgs.msg import PathGuidance
from glocdiff_msgs.srv import SetGoal
from glocdiff_ros.core.floorplan import save_floorplan
from glocdiff_ros.ros.conversions import xyyaw_to_pose
from worlds import three_rooms

pytestmark = pytest.mark.ros
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def planner(ros_graph, tmp_path):
    yaml_path = save_floorplan(three_rooms(), tmp_path / "rooms.yaml")
    ros_graph.start("planner_node", executable="planner_node",
                    parameters={"yaml_filename": str(yaml_path), "robot_radius": 0.1, "publish_rate": 20.0})
    return ros_graph


def _call(g, req, timeout=10.0):
    client = g.node.create_client(SetGoal, "/planner/set_goal")
    assert client.wait_for_service(timeout_sec=timeout)
    fut = client.call_async(req)
    import threading
    done = threading.Event()
    fut.add_done_callback(lambda _: done.set())
    assert done.wait(timeout)
    return fut.result()


def _goal(x, y):
    req = SetGoal.Request()
    req.goal.header.frame_id = "map"
    req.goal.pose.position.x, req.goal.pose.position.y = x, y
    return req


def test_floorplan_is_latched_for_late_subscribers(planner):
    grid = planner.wait_for_message(OccupancyGrid, "/floorplan", timeout=30, qos=LATCHED)
    assert (grid.info.width, grid.info.height) == (60, 40)
    assert grid.info.resolution == pytest.approx(0.1)
    assert grid.info.origin.position.x == pytest.approx(-1.0)


def test_goal_in_wall_beyond_snap_and_off_map_are_refused_with_codes(planner):
    resp = _call(planner, _goal(50.0, 0.0))
    assert not resp.accepted and resp.error_code == SetGoal.Response.GOAL_OUTSIDE_MAP
    assert "outside the map" in resp.message
    resp = _call(planner, _goal(4.0, 1.2))   # the middle of the solid block
    assert not resp.accepted and resp.error_code == SetGoal.Response.GOAL_IN_OBSTACLE
    assert "in an obstacle" in resp.message
    resp = _call(planner, _goal(-0.95, -1.95))  # the outer wall's corner: 0.2 m from free space
    assert resp.accepted and "moved" in resp.message


def test_pose_and_goal_give_plan_and_guidance_ahead(planner):
    pose_pub = planner.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    resp = _call(planner, _goal(4.5, 0.0))
    assert resp.accepted, resp.message
    guidance = []
    planner.node.create_subscription(PathGuidance, "/glocdiff/path_guidance", guidance.append, 10)
    plans = []
    planner.node.create_subscription(Path, "/plan", plans.append, 10)
    import time
    deadline = time.monotonic() + 15
    while not (guidance and plans) and time.monotonic() < deadline:
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.header.stamp = planner.node.get_clock().now().to_msg()
        msg.pose.pose = xyyaw_to_pose(0.0, 0.0, 0.0)
        pose_pub.publish(msg)
        time.sleep(0.05)
    assert guidance and plans
    g = guidance[-1]
    assert len(g.points) == 32 and g.spacing == pytest.approx(0.045)
    assert g.header.frame_id == "base_link"
    assert g.points[0].x == pytest.approx(0.0, abs=1e-6)
    assert g.points[-1].x > 1.0            # the door is ahead (+x), so guidance runs forward
    assert g.path_length > 4.5
    assert math.hypot(g.goal.x - 4.5, g.goal.y) < 1e-6
    p = plans[-1]
    assert p.header.frame_id == "map"
    assert p.poses[-1].pose.position.x == pytest.approx(4.5)


def _guidance_while_at_origin(g, before_each=lambda: None, timeout=15.0):
    """Publish the pose (0, 0, 0) in the map frame until guidance comes: the guidance seen."""
    import time
    pose_pub = g.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    got = []
    g.node.create_subscription(PathGuidance, "/glocdiff/path_guidance", got.append, 10)
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        before_each()
        msg = PoseWithCovarianceStamped()
        msg.header.stamp, msg.header.frame_id = g.node.get_clock().now().to_msg(), "map"
        msg.pose.pose = xyyaw_to_pose(0.0, 0.0, 0.0)
        pose_pub.publish(msg)
        time.sleep(0.1)
    return got


def test_goal_pose_topic_sets_the_goal_too(planner):
    pub = planner.node.create_publisher(PoseStamped, "/goal_pose", 10)
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose = xyyaw_to_pose(2.0, 1.0, 0.0)
    got = _guidance_while_at_origin(planner, lambda: pub.publish(goal))
    assert got and got[-1].path_length > 2.0


def test_a_restarted_planner_takes_the_running_goal_from_the_latched_goal_topic(planner):
    """navigator_node latches the goal in use on /glocdiff/goal: a planner started after it
    (a respawn) plans to it without a /planner/set_goal call."""
    goal_pub = planner.node.create_publisher(PoseStamped, "/glocdiff/goal", LATCHED)
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose = xyyaw_to_pose(4.5, 0.0, 0.0)
    goal_pub.publish(goal)
    got = _guidance_while_at_origin(planner)
    assert got and got[-1].path_length > 4.0
    assert "goal from /glocdiff/goal" in planner.output("planner_node")


def test_missing_or_bad_map_exits_with_a_clear_error(ros_graph, tmp_path):
    code, out = ros_graph.run_to_exit("planner_node", timeout=60, executable="planner_node",
                                      parameters={"yaml_filename": str(tmp_path / "absent.yaml")})
    assert code == 2 and "map YAML not found" in out and "Traceback" not in out


def _doors(ros_graph, tmp_path, **parameters):
    """planner_node on a wall at x = 2 m with a near and a far door -> (pose(x, y), its /plan)."""
    import numpy as np

    from glocdiff_ros.core.floorplan import FloorPlan

    occ = np.zeros((30, 40), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 20] = True
    occ[4:9, 20] = False
    occ[20:26, 20] = False
    yaml_path = save_floorplan(FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (0.0, 0.0, 0.0)),
                               tmp_path / "doors.yaml")
    ros_graph.start("planner_node", executable="planner_node",
                    parameters={"yaml_filename": str(yaml_path), "robot_radius": 0.15, "wall_cost": 0.0,
                                "publish_rate": 20.0, **parameters})
    pose_pub = ros_graph.node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    plans = []
    ros_graph.node.create_subscription(Path, "/plan", plans.append, 10)

    def pose(x, y):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.header.stamp = ros_graph.node.get_clock().now().to_msg()
        msg.pose.pose = xyyaw_to_pose(x, y, 0.0)
        pose_pub.publish(msg)
    return pose, plans


def test_collisions_are_marked_and_the_plan_goes_around_them(ros_graph, tmp_path):
    import time

    from glocdiff_msgs.msg import CollisionEvent

    pose, plans = _doors(ros_graph, tmp_path, contact_marks=True)
    bump_pub = ros_graph.node.create_publisher(CollisionEvent, "/sim/collision", 10)

    def widest_y(after):
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            pose(1.0, 0.6)
            time.sleep(0.1)
            if len(plans) > after:
                return max(p.pose.position.y for p in plans[-1].poses)
        raise AssertionError("no /plan")

    assert _call(ros_graph, _goal(3.0, 0.6)).accepted
    assert widest_y(0) < 1.0                          # through the near door
    while bump_pub.get_subscription_count() == 0:
        time.sleep(0.05)
    for y in (0.45, 0.65, 0.85):                      # bumps in the near door
        pose(1.8, y)
        time.sleep(0.2)
        bump_pub.publish(CollisionEvent(count=1, bearing=0.0))
        time.sleep(0.2)
    n = len(plans)
    assert widest_y(n) > 2.0                          # around them, through the far door
    assert _call(ros_graph, _goal(3.0, 0.6)).accepted # a new goal: the bumps are forgotten
    time.sleep(0.3)
    assert widest_y(len(plans)) < 1.0


def test_what_the_depth_shows_is_marked_and_cleared_when_seen_free(ros_graph, tmp_path):
    import time

    from sensor_msgs.msg import Image

    from glocdiff_ros.ros.conversions import image_to_msg
    from worlds import depth_view

    pose, plans = _doors(ros_graph, tmp_path, seen_marks=True)
    depth_pub = ros_graph.node.create_publisher(Image, "/glocdiff/depth", 10)

    def widest_y(after, depth=None):
        for _ in range(15):                           # 1.5 s of poses (and depth images) at 10 Hz
            pose(1.0, 0.6)                            # facing the near door, 1 m off
            time.sleep(0.1)
            if depth is not None:
                depth_pub.publish(image_to_msg(depth, "32FC1", ros_graph.node.get_clock().now().to_msg(),
                                               "camera_link"))
        deadline = time.monotonic() + 10
        while len(plans) <= after + 3 and time.monotonic() < deadline:
            pose(1.0, 0.6)
            time.sleep(0.1)
        assert len(plans) > after + 3, "no /plan"
        return max(p.pose.position.y for p in plans[-1].poses)

    assert _call(ros_graph, _goal(3.0, 0.6)).accepted
    assert widest_y(0) < 1.0                          # through the near door
    while depth_pub.get_subscription_count() == 0:
        time.sleep(0.05)
    assert widest_y(len(plans), depth_view(0.85, cols=(12, 52))) > 2.0   # something in it: the far door
    assert widest_y(len(plans), depth_view(None)) < 1.0                  # seen free again: the near one


def test_the_walls_and_marks_near_the_robot_come_with_each_guidance(ros_graph, tmp_path):
    import time

    import numpy as np

    from glocdiff_msgs.msg import CollisionEvent
    from glocdiff_ros.core.planner import obstacle_points
    from glocdiff_ros.ros.conversions import msg_to_floorplan

    pose, _ = _doors(ros_graph, tmp_path, contact_marks=True, obstacle_radius=0.5)
    windows, guidances = [], []
    ros_graph.node.create_subscription(OccupancyGrid, "/glocdiff/obstacles", windows.append, 50)
    ros_graph.node.create_subscription(PathGuidance, "/glocdiff/path_guidance", guidances.append, 50)
    bump_pub = ros_graph.node.create_publisher(CollisionEvent, "/sim/collision", 10)
    assert _call(ros_graph, _goal(3.0, 0.6)).accepted

    def near():
        n = len(windows)
        deadline = time.monotonic() + 10
        while len(windows) < n + 3 and time.monotonic() < deadline:
            pose(1.7, 1.5)                            # 0.3 m from the wall at x = 2 m, between its doors
            time.sleep(0.1)
        assert len(windows) >= n + 3, "no /glocdiff/obstacles"
        return obstacle_points(msg_to_floorplan(windows[-1]), (1.7, 1.5), 0.5)

    walls = near()
    assert len(walls) > 0 and np.allclose(walls[:, 0], 2.05)   # the wall's cells, nothing else
    stamps = {(g.header.stamp.sec, g.header.stamp.nanosec) for g in guidances}
    assert (windows[-1].header.stamp.sec, windows[-1].header.stamp.nanosec) in stamps
    assert windows[-1].header.frame_id == "map"
    while bump_pub.get_subscription_count() == 0:
        time.sleep(0.05)
    bump_pub.publish(CollisionEvent(count=1, bearing=math.pi))  # touched behind: furniture the plan lacks
    time.sleep(0.3)
    marked = near()
    assert np.any(marked[:, 0] < 1.6) and len(marked) > len(walls)
