"""localization_node: pose on the floor plan = calibrated initial pose (parameter or
/initialpose from RViz) composed with /odom; or ground truth in simulation; with optional
uniform noise U(0, a) as in the paper's robustness table. Publishes /localization/pose and,
on /tf, map -> odom (REP-105: the pose composed with the inverse of /odom at its stamp)."""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from glocdiff_ros.core.localization import LocalizationConfig, Localizer, map_to_odom
from glocdiff_ros.core.settings import LocalizationNodeConfig
from glocdiff_ros.ros.conversions import pose_msg_xyyaw, xyyaw_to_pose
from glocdiff_ros.ros.node import Diagnostics, declare_config, run_node
from glocdiff_ros.ros.tf import TfBroadcaster, transform


class LocalizationNode(Node):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("localization_node", **node_args)
        self.config = declare_config(self, LocalizationConfig)
        nc = declare_config(self, LocalizationNodeConfig)
        self.frame_id, self.odom_frame = str(nc.frame_id), str(nc.odom_frame)
        self.localizer = Localizer(self.config)
        self.last_odom = None
        self.odom_now = None          # the newest /odom reading, for map -> odom
        self.pub = self.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
        self.tf = TfBroadcaster(self) if nc.publish_tf else None
        self.diag = Diagnostics(self)
        topic = "/sim/ground_truth" if self.config.mode == "ground_truth" else "/odom"
        self.create_subscription(Odometry, topic, self._on_odom, 20)
        if self.tf is not None and topic != "/odom":   # ground truth gives the map pose; /odom the rest
            self.create_subscription(Odometry, "/odom", self._on_odom_for_tf, 20)
        self.create_subscription(PoseWithCovarianceStamped, "/initialpose", self._on_initial, 10)
        self.diag.set(Diagnostics.OK, f"mode {self.config.mode}, waiting for {topic}")

    def _on_initial(self, msg):
        pose = pose_msg_xyyaw(msg)
        if not all(math.isfinite(v) for v in pose):
            self.get_logger().error(f"ignoring non-finite /initialpose {pose}")
            return
        self.localizer.set_initial(pose, self.last_odom or (0.0, 0.0, 0.0))
        self.get_logger().info(f"initial pose set to ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f})")

    def _on_odom_for_tf(self, msg: Odometry):
        reading = pose_msg_xyyaw(msg)
        if all(math.isfinite(v) for v in reading):
            self.odom_now = reading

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
        odom = reading if self.config.mode != "ground_truth" else self.odom_now
        if self.tf is not None and odom is not None:
            self.tf.send(transform(msg.header.stamp, self.frame_id, self.odom_frame, *map_to_odom(pose, odom)))
        self.diag.set(Diagnostics.OK, f"mode {self.config.mode}")


def main(args=None):
    return run_node(LocalizationNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
