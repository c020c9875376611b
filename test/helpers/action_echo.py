"""Test peer: answers NavigateToGoal goals and echoes PathGuidance, in its own process."""
import time

from rclpy.action import ActionServer
from rclpy.node import Node

from glocdiff_msgs.action import NavigateToGoal
from glocdiff_msgs.msg import PathGuidance
from glocdiff_ros.ros.node import run_node


class ActionEcho(Node):
    def __init__(self):
        super().__init__("action_echo")
        self.pub = self.create_publisher(PathGuidance, "/test/guidance_out", 10)
        self.create_subscription(PathGuidance, "/test/guidance_in", self.on_guidance, 10)
        self.server = ActionServer(self, NavigateToGoal, "navigate_to_goal", self.execute)

    def on_guidance(self, msg):
        msg.spacing = msg.spacing * 2.0
        msg.path_length = float(len(msg.points))
        self.pub.publish(msg)

    def execute(self, handle):
        x = handle.request.pose.pose.position.x
        for k in range(3):
            fb = NavigateToGoal.Feedback()
            fb.distance_remaining = float(x - k)
            fb.collisions = k
            handle.publish_feedback(fb)
            time.sleep(0.05)
        handle.succeed()
        result = NavigateToGoal.Result()
        result.error_code = NavigateToGoal.Result.NONE
        result.path_length = float(x)
        result.collisions = 2
        return result


if __name__ == "__main__":
    raise SystemExit(run_node(ActionEcho))
