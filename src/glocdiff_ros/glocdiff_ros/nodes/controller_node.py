"""controller_node (PD): tracks the newest waypoint set, re-expressed in the current base
frame with the odometry since its stamp, and publishes /cmd_vel (Twist, or TwistStamped by
parameter, as Nav2 Jazzy). Publishes zero and warns when the waypoints are older than
`waypoint_timeout` or odometry is lost, and at once when the plans' publisher stops showing it
is alive (`policy_lease`: a killed or frozen policy_node; the same for localization, with a
timeout on its messages as a backstop); stops when the navigator is not
navigating; turns in place while the navigator recovers from a collision."""
from __future__ import annotations

import math
import threading

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks

from glocdiff_msgs.msg import NavStatus, WaypointPlan
from glocdiff_ros.core.controller import ControllerConfig, PDController
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.liveness import PublisherLiveness
from glocdiff_ros.core.loop import Recovery, RecoveryConfig, plan_in_base_frame
from glocdiff_ros.core.settings import ControllerNodeConfig
from glocdiff_ros.core.timeline import PoseHistory
from glocdiff_ros.ros.conversions import msg_to_points, pose_msg_xyyaw, stamp_to_sec
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node
from glocdiff_ros.ros.qos import check_lease, plans_watched, publisher_ids, watched


class ControllerNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("controller_node", **node_args)

    def configure(self):
        self.node_config = nc = declare_config(self, ControllerNodeConfig)
        self.rate = float(nc.controller_frequency)
        if not self.rate > 0:
            raise GlocDiffError(f"controller_node: controller_frequency must be > 0 Hz, got {self.rate}")
        self.waypoint_timeout, self.odom_timeout = float(nc.waypoint_timeout), float(nc.odom_timeout)
        self.use_twist_stamped, self.require_navigating = bool(nc.use_twist_stamped), bool(nc.require_navigating)
        self.recovery = RecoveryConfig(angular_speed=float(nc.recovery_angular_speed),
                                       backup_speed=float(nc.recovery_backup_speed))
        if not self.recovery.backup_speed > 0:
            raise GlocDiffError(f"controller_node: recovery_backup_speed must be > 0 m/s, got {self.recovery.backup_speed}")
        odom_topic = str(nc.odom_topic)
        self.config = declare_config(self, ControllerConfig)
        self.pd = PDController(self.config)
        self._lock = threading.Lock()
        self.history = PoseHistory(horizon=5.0)
        self.plan = None                 # (stamp seconds, (T, 2) waypoints)
        self.state = NavStatus.IDLE if self.require_navigating else NavStatus.NAVIGATING
        self.recovery_direction = 1.0    # the navigator's (core.controller.RecoveryTurns)
        self.recovery_backing = False    # the navigator's recovery backs out (core.loop.Recovery)
        self.last_time = None
        self.cmd_pub = self.create_publisher(TwistStamped if self.use_twist_stamped else Twist, "/cmd_vel", 10)
        self.diag = Diagnostics(self)
        # inputs whose publisher showed it was alive and then stopped: the robot stops at once.
        # One never seen alive is not missed (a controller driven by a test or a bag)
        self.lost = {}                   # name -> topic, while lost
        self.watches = []                # a poll each, for a lost input's return (core.liveness)
        self.localization_timeout = float(nc.localization_timeout)
        if not self.localization_timeout >= 0:
            raise GlocDiffError(f"controller_node: localization_timeout must be >= 0 s (0: not watched), "
                                f"got {self.localization_timeout}")
        self.heard_pose = None           # node-clock seconds of the newest /localization/pose
        self.pose_silent = False
        for name in ("policy_lease", "localization_lease", "navigator_lease"):
            check_lease("controller_node", name, getattr(nc, name))
        self._watch("policy", WaypointPlan, "/glocdiff/waypoints", self._on_plan, plans_watched(nc.policy_lease),
                    nc.policy_lease)
        self._watch("localization", PoseWithCovarianceStamped, "/localization/pose", self._on_pose,
                    watched(nc.localization_lease), nc.localization_lease)
        self._watch("navigator", NavStatus, "/glocdiff/status", self._on_status, watched(nc.navigator_lease),
                    nc.navigator_lease)
        self.create_subscription(Odometry, odom_topic, self._on_odom, 50)
        self.create_timer(1.0 / self.rate, self._tick)

    def deactivate(self):
        """Taken down by the lifecycle manager (another node died): the robot stops now."""
        with self._lock:
            self.plan = None
            self.heard_pose, self.pose_silent = None, False   # active again: silence counts from the next pose
        self.pd.reset()
        self._publish(0.0, 0.0)
        self.diag.set(Diagnostics.WARN, "inactive")

    def _watch(self, name, msg_type, topic, callback, qos, lease):
        watch = PublisherLiveness(publisher_ids(self, topic))

        def change(what):
            if what is None:
                return
            with self._lock:
                if what == "back":
                    self.lost.pop(name, None)
                else:
                    self.lost[name] = topic
                    if name == "policy":
                        self.plan = None     # its last plan is not followed on
            if what == "lost":
                self.get_logger().error(f"{name} lost: {topic}'s publisher not alive for {lease} s; stopping")
                self._tick()
            else:
                self.get_logger().info(f"{name} back" + (": following its next plan" if name == "policy" else ""))

        def on_liveliness(info):
            change(watch.liveliness(info.alive_count, info.alive_count_change, self._clock_now()))

        def on_message(msg):
            change(watch.message(stamp_to_sec(msg.header.stamp)))
            return callback(msg)

        if lease > 0:
            self.watches.append(lambda: change(watch.poll()))
        events = SubscriptionEventCallbacks(liveliness=on_liveliness) if lease > 0 else None
        self.create_subscription(msg_type, topic, on_message, qos, event_callbacks=events)

    def _clock_now(self) -> float:
        return stamp_to_sec(self.get_clock().now().to_msg())

    def _on_plan(self, msg: WaypointPlan):
        with self._lock:
            self.plan = (stamp_to_sec(msg.header.stamp), msg_to_points(msg.waypoints))
        self._tick()  # act on new waypoints now, not at the next timer tick

    def _on_pose(self, _msg):
        now = stamp_to_sec(self.get_clock().now().to_msg())
        if now > 0.0:              # under sim time, not before the first /clock
            with self._lock:
                self.heard_pose = now

    def _on_odom(self, msg: Odometry):
        pose = pose_msg_xyyaw(msg)
        if not all(math.isfinite(v) for v in pose):   # kept, it would turn every plan near its stamp to NaN
            self.warn_limited("odometry", f"ignoring a non-finite pose {pose}")
            return
        with self._lock:
            self.history.add(stamp_to_sec(msg.header.stamp), pose)

    def _on_status(self, msg: NavStatus):
        with self._lock:
            if msg.state != self.state:
                self.pd.reset()
                if msg.state == NavStatus.NAVIGATING:
                    self.plan = None     # only plans made after a recovery or a new goal
            self.state = msg.state
            self.recovery_direction = -1.0 if msg.recovery_direction < 0 else 1.0
            self.recovery_backing = bool(msg.recovery_backing)

    def _publish(self, v, w):
        twist = Twist()
        twist.linear.x, twist.angular.z = float(v), float(w)
        if self.use_twist_stamped:
            msg = TwistStamped()
            msg.header.stamp, msg.header.frame_id = self.get_clock().now().to_msg(), "base_link"
            msg.twist = twist
            self.cmd_pub.publish(msg)
        else:
            self.cmd_pub.publish(twist)

    def _tick(self):
        now = self._clock_now()
        if self.lost:
            for poll in self.watches:
                poll()
        dt = 1.0 / self.rate if self.last_time is None else max(0.0, now - self.last_time)
        self.last_time = now
        with self._lock:
            plan, state, turn, backing = self.plan, self.state, self.recovery_direction, self.recovery_backing
            lost = next(iter(self.lost), None)
            if self.heard_pose is not None and now < self.heard_pose:
                self.heard_pose = now          # the clock went back (a simulator reset)
            silent = (self.localization_timeout > 0 and self.heard_pose is not None
                      and now - self.heard_pose > self.localization_timeout)
            t_odom = self.history.latest[0]
            wp, why = plan_in_base_frame(plan[1], plan[0], now, self.history, self.waypoint_timeout) if plan else (None, "")
            age = now - plan[0] if plan else 0.0
        if silent != self.pose_silent:
            self.pose_silent = silent
            if silent:
                self.get_logger().error(f"localization lost: no /localization/pose for "
                                        f"{self.localization_timeout} s; stopping")
            else:
                self.get_logger().info("localization back")
        if lost or silent:         # a killed or frozen input: zero, whatever the state
            self._stop(dt, f"{lost or 'localization'} lost")
            return
        if state == NavStatus.RECOVERING:
            self._publish(*self.pd.limit(*Recovery.command(turn, self.recovery, backing), dt))
            return
        if state != NavStatus.NAVIGATING:
            self._stop(dt, None)
            return
        if t_odom is None or now - t_odom > self.odom_timeout:
            self._stop(dt, "odometry lost" if t_odom is not None else "no odometry yet")
            return
        if wp is None:             # no plan yet (none made since the last recovery), or a stale one
            self._stop(dt, why or None)
            return
        v, w = self.pd.command(wp, dt)
        self._publish(v, w)
        self.diag.set(Diagnostics.OK, "tracking", v=f"{v:.2f}", w=f"{w:.2f}", plan_age=f"{age:.2f}")

    def _stop(self, dt, warning):
        self.pd.reset()
        self._publish(0.0, 0.0)
        if warning:
            self.get_logger().warn(f"stopping: {warning}", throttle_duration_sec=2.0)
            self.diag.set(Diagnostics.WARN, f"stopped: {warning}")
        else:
            self.diag.set(Diagnostics.OK, "idle")


def main(args=None):
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
