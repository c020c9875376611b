"""odometry_node: KISS-ICP on /scan -> /odom, or wheel odometry passed through when `source` is
"wheel". With motion_prior "wheel", each scan's registration starts from /wheel/odom's increment
since the last scan instead of KISS-ICP's constant-velocity guess. On /tf odom -> base_link
(REP-105), on /tf_static the camera's and the laser's place on the base. ICP health on
/diagnostics."""
from __future__ import annotations

from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan

from glocdiff_ros.core.odometry import ScanOdometry, ScanOdometryConfig, WheelPrior, scan_geometry_error, scan_to_points
from glocdiff_ros.core.settings import OdometryNodeConfig
from glocdiff_ros.ros.conversions import pose_msg_xyyaw, xyyaw_to_pose
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node

from glocdiff_ros.ros.tf import StaticTfBroadcaster, TfBroadcaster, transform


class OdometryNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("odometry_node", **node_args)

    def configure(self):
        nc = declare_config(self, OdometryNodeConfig)
        self.source, self.odom_frame, self.base_frame = str(nc.source), str(nc.odom_frame), str(nc.base_frame)
        self.config = declare_config(self, ScanOdometryConfig)
        if self.source not in ("scan", "wheel"):
            from glocdiff_ros.core.errors import GlocDiffError

            raise GlocDiffError(f"odometry_node: source must be 'scan' or 'wheel', got {self.source!r}")
        if nc.motion_prior not in ("constant_velocity", "wheel"):
            from glocdiff_ros.core.errors import GlocDiffError

            raise GlocDiffError("odometry_node: motion_prior must be 'constant_velocity' or 'wheel', got "
                                f"{nc.motion_prior!r}")
        self.wheel_prior, self._told_no_wheels = None, False
        if self.source == "scan" and nc.motion_prior == "wheel":
            self.wheel_prior = WheelPrior(nc.laser_xyz[:2], float(nc.wheel_timeout))
        self.pub = self.create_publisher(Odometry, "/odom", 10)
        self.diag = Diagnostics(self)
        self.tf = TfBroadcaster(self) if nc.publish_tf else None
        if nc.publish_tf:
            self.tf_static = StaticTfBroadcaster(self)
            now = self.get_clock().now().to_msg()
            self.tf_static.send(*(transform(now, self.base_frame, frame, xyz[0], xyz[1], 0.0, xyz[2])
                                  for frame, xyz in ((nc.camera_frame, nc.camera_xyz), (nc.laser_frame, nc.laser_xyz))))
        if self.source == "scan":
            self.icp = ScanOdometry(self.config)
            self.create_subscription(LaserScan, "/scan", self._on_scan, 10)
            if self.wheel_prior is not None:
                self.create_subscription(Odometry, "/wheel/odom", self._on_wheel_prior, 10)
        else:
            self.create_subscription(Odometry, "/wheel/odom", self._on_wheel, 10)

    def _on_scan(self, scan: LaserScan):
        why = scan_geometry_error(len(scan.ranges), scan.angle_min, scan.angle_increment, scan.range_min,
                                  scan.range_max)
        if why:
            self.warn_limited("/scan", f"ignoring a scan: {why}")
            self.diag.set(Diagnostics.WARN, f"scan ignored: {why}", scans=self.icp.scans)
            return
        pts = scan_to_points(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max)
        prior, note = self._prior(scan.header.stamp.sec + 1e-9 * scan.header.stamp.nanosec)
        pose = self.icp.register(pts, prior)
        self._publish(scan.header.stamp, pose)
        level = Diagnostics.OK if self.icp.healthy and not note else Diagnostics.WARN
        if self.wheel_prior is not None and not self.wheel_prior.heard:
            note += "; no /wheel/odom heard (constant-velocity guess)"
        self.diag.set(level, f"KISS-ICP: {self.icp.message}{note}", scans=self.icp.scans, points=len(pts))

    def _on_wheel_prior(self, msg: Odometry):
        pose = pose_msg_xyyaw(msg)
        if not self.wheel_prior.wheel(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, pose):
            self.warn_limited("/wheel/odom", f"ignoring a non-finite /wheel/odom pose {pose}")

    def _prior(self, scan_time: float):
        """The laser's increment since the last scan from /wheel/odom (None: KISS-ICP's own
        guess), and a WARN note for the diagnostics. A robot without wheel odometry (none ever
        heard) runs on KISS-ICP's guess with one INFO; wheels heard and then silent are a fault."""
        if self.wheel_prior is None:
            return None, ""
        prior, silent = self.wheel_prior.at_scan(scan_time)
        if silent and not self.wheel_prior.heard:
            if not self._told_no_wheels:
                self.get_logger().info("no /wheel/odom heard: KISS-ICP's constant-velocity guess until it comes "
                                       "(motion_prior: constant_velocity says so without this line)")
                self._told_no_wheels = True
            return None, ""
        if silent:
            self.warn_limited("/wheel/odom", f"no /wheel/odom within {self.wheel_prior.timeout} s of the scan: "
                                             "KISS-ICP's constant-velocity guess")
            return None, "; no /wheel/odom for the guess"
        return prior, ""

    def _on_wheel(self, msg: Odometry):
        self._publish(msg.header.stamp, pose_msg_xyyaw(msg), msg.twist)
        self.diag.set(Diagnostics.OK, "wheel odometry")

    def _publish(self, stamp, pose, twist=None):
        od = Odometry()
        od.header.stamp, od.header.frame_id, od.child_frame_id = stamp, self.odom_frame, self.base_frame
        od.pose.pose = xyyaw_to_pose(*pose)
        if twist is not None:
            od.twist = twist
        self.pub.publish(od)
        if self.tf is not None:
            self.tf.send(transform(stamp, self.odom_frame, self.base_frame, *pose))


def main(args=None):
    return run_node(OdometryNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
