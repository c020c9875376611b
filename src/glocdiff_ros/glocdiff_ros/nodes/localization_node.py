"""localization_node: pose on the floor plan = calibrated initial pose (parameter or
/initialpose from RViz) composed with /odom; or ground truth in simulation; with optional
uniform noise U(0, a) as in the paper's robustness table. Publishes /localization/pose."""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from glocdiff_ros.core.localization import LocalizationConfig, Localizer
from glocdiff_ros.core.settings import LocalizationNodeConfig
from glocdiff_ros.ros.conversions import pose_msg_xyyaw, xyyaw_to_pose
from glocdiff_ros.ros.node import Diagnostics, declare_config, run_node


class LocalizationNode(Node):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("localization_node", **node_args)
        self.config = declare_config(self, LocalizationConfig)
        self.frame_id = str(declare_config(self, LocalizationNodeConfig).frame_id)
        self.localizer = Localizer(self.config)
        self.last_odom = None
        self.pub = self.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
        self.diag = Diagnostics(self)
        topic = "/sim/ground_truth" if self.config.mode == "ground_truth" else "/odom"
        self.create_subscription(Odometry, topic, self._on_odom, 20)
        self.create_subscription(PoseWithCovarianceStamped, "/initialpose", self._on_initial, 10)
        self.diag.set(Diagnostics.OK, f"mode {self.config.mode}, waiting for {topic}")

    def _on_initial(self, msg):
        pose = pose_msg_xyyaw(msg)
        if not all(math.isfinite(v) for v in pose):
            self.get_logger().error(f"ignoring non-finite /initialpose {pose}")
            return
        self.localizer.set_initial(pose, self.last_odom or (0.0, 0.0, 0.0))
        self.get_logger().info(f"initial pose set to ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f})")

    def _on_odom(self, msg: Odometry):
        reading = pose_msg_xyyaw(msg)
        try:
            pose = self.localizer.pose(reading)
        except ValueError as e:
            self.diag.set(Diagnostics.ERROR, str(e))
            self.get_logger().warn(str(e), throttle_duration_sec=2.0)
            return
        self.last_odom = reading
        out = PoseWithCovarianceStamped()
        out.header.stamp, out.header.frame_id = msg.header.stamp, self.frame_id
        out.pose.pose = xyyaw_to_pose(*pose)
        var = max(self.config.noise, 0.01) ** 2
        out.pose.covariance[0] = out.pose.covariance[7] = var
        out.pose.covariance[35] = 0.01
        self.pub.publish(out)
        self.diag.set(Diagnostics.OK, f"mode {self.config.mode}")


def main(args=None):
    return run_node(LocalizationNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
