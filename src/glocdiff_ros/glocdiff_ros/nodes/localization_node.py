"""localization_node: the pose on the floor plan, three ways (`mode`):

    odom          calibrated initial pose (parameter or /initialpose from RViz) composed with /odom
    floorplan     the same, corrected at every /scan by matching it to the floor plan's walls
                  (core/floorplan_localizer.py; the plan from /floorplan), with an honest covariance;
                  a poor match is reported on /diagnostics, and "lost" after several in a row
    ground_truth  the simulator's pose

with optional uniform noise U(0, a) as in the paper's robustness table. Publishes
/localization/pose and, on /tf, map -> odom (REP-105: the pose composed with the inverse of
/odom at its stamp)."""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.floorplan_localizer import FloorPlanLocalizer, FloorPlanLocalizerConfig, scan_points

from glocdiff_ros.core.localization import LocalizationConfig, Localizer, map_to_odom
from glocdiff_ros.core.settings import LocalizationNodeConfig
from glocdiff_ros.ros.conversions import (covariance_from_msg, covariance_to_msg, msg_to_floorplan, pose_msg_xyyaw,
                                          xyyaw_to_pose)
from glocdiff_ros.ros.qos import ALIVE_OFFERED, LATCHED
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node
from glocdiff_ros.ros.tf import TfBroadcaster, transform


class LocalizationNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("localization_node", **node_args)

    def configure(self):
        self.config = declare_config(self, LocalizationConfig)
        nc = declare_config(self, LocalizationNodeConfig)
        self.frame_id, self.odom_frame = str(nc.frame_id), str(nc.odom_frame)
        self.localizer = Localizer(self.config)
        self.last_odom = None
        self.odom_now = None          # the newest /odom reading, for map -> odom
        self.pub = self.create_publisher(PoseWithCovarianceStamped, "/localization/pose", ALIVE_OFFERED)
        self.tf = TfBroadcaster(self) if nc.publish_tf else None
        self.diag = Diagnostics(self)
        topic = "/sim/ground_truth" if self.config.mode == "ground_truth" else "/odom"
        self.create_subscription(Odometry, topic, self._on_odom, 20)
        if self.tf is not None and topic != "/odom":   # ground truth gives the map pose; /odom the rest
            self.create_subscription(Odometry, "/odom", self._on_odom_for_tf, 20)
        self.matcher = None                            # FloorPlanLocalizer, once /floorplan came
        self.match_config = declare_config(self, FloorPlanLocalizerConfig, prefix="floorplan.")
        if self.config.mode == "floorplan":
            self.create_subscription(OccupancyGrid, "/floorplan", self._on_floorplan, LATCHED,
                                     frames=(self.frame_id,))
            self.create_subscription(LaserScan, "/scan", self._on_scan, 5)
            self.diag.set(Diagnostics.WARN, "mode floorplan, waiting for /floorplan")
        self.create_subscription(PoseWithCovarianceStamped, "/initialpose", self._on_initial, 10,
                                 frames=(self.frame_id,))
        self.diag.set(Diagnostics.OK, f"mode {self.config.mode}, waiting for {topic}")

    def _on_initial(self, msg):
        pose = pose_msg_xyyaw(msg)
        if not all(math.isfinite(v) for v in pose):
            self.warn_limited("/initialpose", f"ignoring a non-finite pose {pose}", "error")
            return
        self.localizer.set_initial(pose, self.last_odom or (0.0, 0.0, 0.0))
        if self.matcher is not None:
            cov = covariance_from_msg(msg.pose.covariance)
            given = all(cov[i][i] > 0 for i in range(3))
            self.matcher.set_pose(pose, cov if given else None, self.last_odom)
        self.get_logger().info(f"initial pose set to ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f})")

    def _on_odom_for_tf(self, msg: Odometry):
        reading = pose_msg_xyyaw(msg)
        if all(math.isfinite(v) for v in reading):
            self.odom_now = reading

    def _on_floorplan(self, msg: OccupancyGrid):
        try:
            self.matcher = FloorPlanLocalizer(msg_to_floorplan(msg), self.match_config)
        except GlocDiffError as e:
            self.diag.set(Diagnostics.ERROR, str(e))
            self.get_logger().error(str(e))
            return
        start = self.localizer.pose(self.last_odom) if self.last_odom else tuple(self.config.initial_pose)
        self.matcher.set_pose(start, None, self.last_odom)
        self.get_logger().info(f"matching /scan to the floor plan ({msg.info.width}x{msg.info.height} cells) "
                               f"from ({start[0]:.2f}, {start[1]:.2f}, {start[2]:.2f})")

    def _on_scan(self, msg: LaserScan):
        if self.matcher is None or self.matcher.pose is None or self.last_odom is None:
            return
        ranges = [r if msg.range_min <= r <= msg.range_max else float("inf") for r in msg.ranges]
        result = self.matcher.correct(scan_points(ranges, msg.angle_min, msg.angle_increment))
        if self.matcher.lost:
            self.diag.set(Diagnostics.ERROR, "lost: the scan does not match the floor plan",
                          inliers=f"{result.inlier_share:.2f}")
            self.get_logger().warn(f"localization lost: {100 * result.inlier_share:.0f}% of the scan on the "
                                   "plan's walls; set /initialpose", throttle_duration_sec=5.0)
        elif self.matcher.poor:
            self.diag.set(Diagnostics.WARN, "poor scan match", inliers=f"{result.inlier_share:.2f}")
        else:
            self.diag.set(Diagnostics.OK, "mode floorplan", inliers=f"{result.inlier_share:.2f}")

    def _on_odom(self, msg: Odometry):
        reading = pose_msg_xyyaw(msg)
        if self.matcher is not None and self.matcher.pose is not None:
            self._publish_matched(msg, reading)
            return
        try:
            pose = self.localizer.pose(reading)
        except ValueError as e:
            self.diag.set(Diagnostics.ERROR, str(e))
            self.get_logger().warn(str(e), throttle_duration_sec=2.0)
            return
        self.last_odom = reading
        # U(0, a) in a random direction: a^2 / 6 on each axis; at least 1 cm
        var = max(self.config.noise ** 2 / 6.0, 0.01 ** 2)
        self._publish(msg.header.stamp, pose, [[var, 0, 0], [0, var, 0], [0, 0, 0.01]],
                      reading if self.config.mode != "ground_truth" else self.odom_now)
        if self.config.mode != "floorplan":       # floorplan: the scan match reports
            self.diag.set(Diagnostics.OK, f"mode {self.config.mode}")

    def _publish_matched(self, msg: Odometry, reading):
        try:
            pose = self.matcher.predict(reading)
        except GlocDiffError as e:
            self.get_logger().warn(str(e), throttle_duration_sec=2.0)
            return
        self.last_odom = reading
        self._publish(msg.header.stamp, pose, self.matcher.covariance, reading)

    def _publish(self, stamp, pose, covariance, odom):
        """The pose (with its x, y, yaw covariance) and, given the odometry reading at its stamp,
        map -> odom."""
        out = PoseWithCovarianceStamped()
        out.header.stamp, out.header.frame_id = stamp, self.frame_id
        out.pose.pose = xyyaw_to_pose(*pose)
        out.pose.covariance = covariance_to_msg(covariance)
        self.pub.publish(out)
        if self.tf is not None and odom is not None:
            self.tf.send(transform(stamp, self.frame_id, self.odom_frame, *map_to_odom(pose, odom)))


def main(args=None):
    return run_node(LocalizationNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
