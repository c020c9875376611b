"""GlocDiffNavigator on a node another thread spins (the demo's, the benchmark's, the tests' way)."""
import time

import pytest

pytest.importorskip("rclpy")


@pytest.mark.timeout(120)
def test_goals_sent_while_another_thread_spins_are_all_answered(ros_graph):
    import rclpy
    from rclpy.action import ActionServer

    from glocdiff_msgs.action import NavigateToGoal
    from glocdiff_ros.navigator_client import GlocDiffNavigator

    server_node = rclpy.create_node("fake_navigator", context=ros_graph.context)
    goals = []

    def execute(handle):
        goals.append(handle.request.pose.pose.position.x)
        handle.succeed()
        return NavigateToGoal.Result(error_code=0, final_distance=0.0)

    server = ActionServer(server_node, NavigateToGoal, "navigate_to_goal", execute_callback=execute)
    ros_graph.executor.add_node(server_node)
    try:
        nav = GlocDiffNavigator(node=ros_graph.node)
        assert nav.wait_for_server(30)

        class SlowPending(dict):
            """Widens the window rclpy leaves between registering a goal's future and hooking it
            up: a goal sent from a thread other than the spinning one is answered inside it."""

            def __setitem__(self, key, value):
                super().__setitem__(key, value)
                time.sleep(0.2)

        nav.client._pending_goal_requests = SlowPending()
        for i in range(5):
            assert nav.go_to_pose(float(i), 0.0), f"goal {i} not accepted"
            assert nav.is_task_complete(10.0), f"goal {i}: no result"
            assert nav.get_result().error_code == 0
        assert goals == [float(i) for i in range(5)]
        nav.destroy()
    finally:
        ros_graph.executor.remove_node(server_node)
        server.destroy()
        server_node.destroy_node()
