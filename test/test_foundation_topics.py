"""The foundation's promise: our interfaces cross process boundaries on a private domain."""
import threading

import pytest
from geometry_msgs.msg import Point
from rclpy.action import ActionClient

from glocdiff_msgs.action import NavigateToGoal
from glocdiff_msgs.msg import PathGuidance

pytestmark = pytest.mark.ros


def test_path_guidance_message_crosses_between_processes(ros_graph, helper):
    ros_graph.start("action_echo", command=helper("action_echo.py"))
    pub = ros_graph.node.create_publisher(PathGuidance, "/test/guidance_in", 10)
    msg = PathGuidance(spacing=0.045, points=[Point(x=0.1 * i, y=0.0, z=0.0) for i in range(32)])
    msg.header.frame_id = "base_link"
    received = []
    done = threading.Event()

    def on_out(m):
        received.append(m)
        done.set()

    ros_graph.node.create_subscription(PathGuidance, "/test/guidance_out", on_out, 10)
    for _ in range(100):  # publish until the peer has matched and answered
        pub.publish(msg)
        if done.wait(0.1):
            break
    assert received, "no echo from the peer process"
    echo = received[0]
    assert echo.spacing == pytest.approx(0.09)
    assert echo.path_length == 32.0
    assert echo.points[31].x == pytest.approx(3.1)
    assert echo.header.frame_id == "base_link"


def test_navigate_to_goal_action_goal_feedback_and_result(ros_graph, helper):
    ros_graph.start("action_echo", command=helper("action_echo.py"))
    client = ActionClient(ros_graph.node, NavigateToGoal, "navigate_to_goal")
    assert client.wait_for_server(timeout_sec=10.0)
    goal = NavigateToGoal.Goal()
    goal.pose.header.frame_id = "map"
    goal.pose.pose.position.x = 7.0
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback))
    handle = _wait(sent)
    assert handle.accepted
    result = _wait(handle.get_result_async()).result
    assert result.error_code == NavigateToGoal.Result.NONE
    assert result.path_length == pytest.approx(7.0)
    assert result.collisions == 2
    assert [f.distance_remaining for f in feedback] == [7.0, 6.0, 5.0]


def _wait(future, timeout=10.0):
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), "future did not complete"
    return future.result()


def test_the_probe_keeps_hearing_while_one_shot_subscriptions_come_and_go(ros_graph):
    """wait_for_message destroys its subscription from the test's thread while the probe's
    executor spins in another: the probe must hear on (a dead spinner fails later tests
    with silence that looks like a robot's fault)."""
    from std_msgs.msg import Int32

    pub = ros_graph.node.create_publisher(Int32, "/test/counter", 10)
    heard = ros_graph.collect(Int32, "/test/counter")
    stop = threading.Event()

    def publish():
        i = 0
        while not stop.is_set():
            pub.publish(Int32(data=i))
            i += 1
            stop.wait(0.002)

    t = threading.Thread(target=publish, daemon=True)
    t.start()
    try:
        for _ in range(600):
            ros_graph.wait_for_message(Int32, "/test/counter", timeout=5.0)
        n = len(heard)
        deadline = __import__("time").monotonic() + 5.0
        while len(heard) == n and __import__("time").monotonic() < deadline:
            stop.wait(0.01)
        assert len(heard) > n, "the probe's executor stopped delivering"
        assert ros_graph._spinner._thread.is_alive()
    finally:
        stop.set()
        t.join(1.0)
