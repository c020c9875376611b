"""policy_node: the GlocDiff policy on the newest camera frame, pose and path guidance.

Frames enter the context at the model card's spacing; inference runs in a worker thread of
its own (the executor only stores messages), publishes /glocdiff/waypoints with the source
image's stamp and the latency, and holds (publishes nothing) while an input is stale or the
navigator is not navigating."""
from __future__ import annotations

import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from glocdiff_msgs.msg import NavStatus, PathGuidance, WaypointPlan
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.policy import Policy, PolicyConfig
from glocdiff_ros.nodes.common import (Diagnostics, declare_config, msg_to_floorplan, msg_to_image, msg_to_points,
                                       points_to_msg, pose_msg_xyyaw, run_node, stamp_to_sec)

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


class PolicyNode(Node):
    def __init__(self):
        super().__init__("policy_node")
        p = self.declare_parameter
        self.config = declare_config(self, PolicyConfig)
        self.image_timeout = float(p("image_timeout", 0.5).value)
        self.pose_timeout = float(p("pose_timeout", 0.5).value)
        self.guidance_timeout = float(p("guidance_timeout", 1.0).value)
        self.require_status = bool(p("require_navigating", True).value)
        self.policy = Policy.load(self.config)
        self._lock = threading.Lock()
        self._new_image = threading.Event()
        self.image = self.pose = self.guidance = self.goal = self.floorplan = None
        self.navigating = not self.require_status
        self.last_pushed = -1e9
        self.pub = self.create_publisher(WaypointPlan, "/glocdiff/waypoints", 5)
        self.diag = Diagnostics(self)
        self.create_subscription(OccupancyGrid, "/floorplan", self._on_floorplan, LATCHED)
        self.create_subscription(Image, "/glocdiff/image", self._on_image, 2)
        self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 10)
        self.create_subscription(PathGuidance, "/glocdiff/path_guidance", self._on_guidance, 5)
        self.create_subscription(PoseStamped, "/glocdiff/goal", self._on_goal, LATCHED)
        self.create_subscription(NavStatus, "/glocdiff/status", self._on_status, 10)
        self._running = True
        self._worker = threading.Thread(target=self._work, name="policy", daemon=True)
        self._worker.start()
        self.get_logger().info(f"policy {self.config.model_path}: K={self.config.num_samples}, "
                               f"selection {self.config.selection}, frame spacing {self.config.frame_spacing} s")

    # -- inputs: store only --------------------------------------------------------------------
    def _on_floorplan(self, msg):
        with self._lock:
            self.floorplan = msg_to_floorplan(msg)

    def _on_image(self, msg):
        with self._lock:
            self.image = msg
        self._new_image.set()

    def _on_pose(self, msg):
        with self._lock:
            self.pose = (stamp_to_sec(msg.header.stamp), pose_msg_xyyaw(msg))

    def _on_guidance(self, msg):
        with self._lock:
            self.guidance = (stamp_to_sec(msg.header.stamp), msg_to_points(msg.points))

    def _on_goal(self, msg):
        with self._lock:
            self.goal = None if msg.header.frame_id == "" else (msg.pose.position.x, msg.pose.position.y)

    def _on_status(self, msg):
        navigating = msg.state == NavStatus.NAVIGATING
        with self._lock:
            if navigating and not self.navigating:
                self.policy.reset()       # a new goal or after a recovery turn: fresh context
                self.last_pushed = -1e9
            self.navigating = navigating or not self.require_status

    # -- the worker ------------------------------------------------------------------------
    def _work(self):
        fp_key = None
        while self._running:
            if not self._new_image.wait(0.2):
                continue
            self._new_image.clear()
            with self._lock:
                image, pose, guidance, goal = self.image, self.pose, self.guidance, self.goal
                floorplan, navigating = self.floorplan, self.navigating
            now = stamp_to_sec(self.get_clock().now().to_msg())
            t_img = stamp_to_sec(image.header.stamp)
            why = self._stale(now, t_img, pose, guidance, goal, floorplan, navigating)
            if why:
                self.diag.set(Diagnostics.OK if why.startswith("not navigating") else Diagnostics.WARN, f"holding: {why}")
                continue
            try:
                if fp_key != id(floorplan):
                    self.policy.set_floorplan(floorplan, key=id(floorplan))
                    fp_key = id(floorplan)
                if t_img - self.last_pushed >= self.config.frame_spacing - 1e-3 or not self.policy.context:
                    self.policy.push_frame(msg_to_image(image, "rgb8"))
                    self.last_pushed = t_img
                else:
                    continue  # between context frames: nothing new to predict from
                t0 = time.perf_counter()
                out = self.policy.step(pose[1], goal, guidance[1])
            except (GlocDiffError, ValueError) as e:
                self.diag.set(Diagnostics.ERROR, str(e))
                self.get_logger().error(str(e), throttle_duration_sec=2.0)
                continue
            plan = WaypointPlan()
            plan.header.stamp, plan.header.frame_id = image.header.stamp, "base_link"
            plan.waypoints = points_to_msg(out.chosen)
            plan.samples = points_to_msg(out.samples.reshape(-1, 2))
            plan.num_samples, plan.horizon = out.samples.shape[0], out.samples.shape[1]
            plan.chosen_index = out.index
            plan.clearance = [float(c) if np.isfinite(c) else 1e9 for c in out.clearance]
            plan.inference_latency = float(time.perf_counter() - t0)
            plan.input_age = float(now - t_img)
            self.pub.publish(plan)
            self.diag.set(Diagnostics.OK, "predicting", latency_ms=f"{1e3 * plan.inference_latency:.1f}")

    def _stale(self, now, t_img, pose, guidance, goal, floorplan, navigating):
        if not navigating:
            return "not navigating"
        if floorplan is None:
            return "no /floorplan"
        if goal is None:
            return "no goal"
        if now - t_img > self.image_timeout:
            return f"image {now - t_img:.2f} s old"
        if pose is None or now - pose[0] > self.pose_timeout:
            return "no recent /localization/pose"
        if guidance is None or now - guidance[0] > self.guidance_timeout:
            return "no recent path guidance"
        return ""

    def destroy_node(self):
        self._running = False
        self._new_image.set()
        self._worker.join(timeout=2.0)
        return super().destroy_node()


def main(args=None):
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
