"""policy_node: the GlocDiff policy on the camera frames, pose and path guidance.

Every plan is a function of message contents and stamps only, never of arrival timing, so
that a bag replayed into this node gives the live run's waypoints exactly:
  - context frames are chosen by image stamp (the model card's spacing) and all of them enter
    the context, in order; when inference falls behind, only the newest frame is predicted on
    (unless predict_every_context_frame);
  - the pose is the one at the image's stamp (waiting, up to sync_timeout, for it to arrive);
  - the guidance is the newest one stamped at or before the image, re-expressed in the frame of
    that pose (planner_node stamps guidance with the pose it was made from);
  - navigating or not, and the goal, are the navigator's status as of the image's stamp; a
    new goal starts a fresh context, a recovery turn keeps it (as the evaluator does) and
    puts no frame in it;
  - the sampler is reseeded per plan from `seed` and the image stamp.
Inference runs in a worker thread (the executor only stores messages) and publishes
/glocdiff/waypoints with the image's stamp; it holds (publishes nothing) while an input is
stale or the navigator is not navigating."""
from __future__ import annotations

import collections
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import Image

from glocdiff_msgs.msg import NavStatus, PathGuidance, WaypointPlan
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.policy import Policy, PolicyConfig
from glocdiff_ros.core.timeline import PoseHistory, StatusTimeline, policy_inputs_at
from glocdiff_ros.ros.conversions import msg_to_floorplan, msg_to_image, msg_to_points, points_to_msg, pose_msg_xyyaw, sec_to_stamp, stamp_to_sec
from glocdiff_ros.ros.qos import LATCHED
from glocdiff_ros.ros.node import Diagnostics, declare_config, run_node



def stamp_seed(seed: int, stamp) -> int:
    """The sampler seed of the plan made on the image with this stamp."""
    return (int(seed) * 1_000_003 + int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)) % (2 ** 63)


class PolicyNode(Node):
    def __init__(self):
        super().__init__("policy_node")
        p = self.declare_parameter
        self.config = declare_config(self, PolicyConfig)
        self.image_timeout = float(p("image_timeout", 0.5).value)
        self.pose_timeout = float(p("pose_timeout", 0.5).value)
        self.guidance_timeout = float(p("guidance_timeout", 1.0).value)
        self.sync_timeout = float(p("sync_timeout", 0.25).value)
        self.require_status = bool(p("require_navigating", True).value)
        # false (real time): when behind, predict on the newest context frame only; true: on
        # every context frame, however late, and never hold for an old image (offline replay)
        self.every_frame = bool(p("predict_every_context_frame", False).value)
        self.policy = Policy.load(self.config)
        self._cv = threading.Condition()
        self.images = collections.deque(maxlen=int(p("image_queue", 100).value))
        self.poses = PoseHistory(horizon=30.0)       # an offline replay may lag its input by seconds
        self.guidances = collections.deque(maxlen=1500)    # (stamp, points in the agent frame then): 30 s at 50 Hz
        self.status = StatusTimeline(always_navigating=not self.require_status)
        self.goal = self.floorplan = None
        self.drive = None            # the drive (StatusTimeline.drive_at) the context belongs to
        self.last_pushed = -1e9
        self._degraded = False
        self._status_degraded = False
        self.used = (0.0, 0.0)
        self.pub = self.create_publisher(WaypointPlan, "/glocdiff/waypoints", 5)
        self.diag = Diagnostics(self)
        self.create_subscription(OccupancyGrid, "/floorplan", self._on_floorplan, LATCHED)
        # deep queues: a busy executor (2 cores, inference beside it) must not lose a frame or
        # a pose that a plan depends on
        self.create_subscription(Image, "/glocdiff/image", self._on_image, 100)
        self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 200)
        self.create_subscription(PathGuidance, "/glocdiff/path_guidance", self._on_guidance, 200)
        self.create_subscription(PoseStamped, "/glocdiff/goal", self._on_goal, LATCHED)
        self.create_subscription(NavStatus, "/glocdiff/status", self._on_status, 100)
        self._running = True
        self._worker = threading.Thread(target=self._work, name="policy", daemon=True)
        self._worker.start()
        self.get_logger().info(f"policy {self.config.model_path}: K={self.config.num_samples}, "
                               f"selection {self.config.selection}, frame spacing {self.config.frame_spacing} s")

    # -- inputs: store only --------------------------------------------------------------------
    def _on_floorplan(self, msg):
        with self._cv:
            self.floorplan = msg_to_floorplan(msg)

    def _on_image(self, msg):
        with self._cv:
            if len(self.images) == self.images.maxlen:
                self.get_logger().warn("image queue full: dropping the oldest frame", throttle_duration_sec=2.0)
            self.images.append(msg)
            self._cv.notify_all()

    def _on_pose(self, msg):
        with self._cv:
            self.poses.add(stamp_to_sec(msg.header.stamp), pose_msg_xyyaw(msg))
            self._cv.notify_all()

    def _on_guidance(self, msg):
        with self._cv:
            t = stamp_to_sec(msg.header.stamp)
            if self.guidances and t < self.guidances[-1][0]:
                self.guidances.clear()
            self.guidances.append((t, msg_to_points(msg.points)))
            self._cv.notify_all()

    def _on_goal(self, msg):
        with self._cv:
            self.goal = None if msg.header.frame_id == "" else (msg.pose.position.x, msg.pose.position.y)

    def _on_status(self, msg):
        with self._cv:
            goal = (msg.goal.pose.position.x, msg.goal.pose.position.y) if msg.goal.header.frame_id else None
            self.status.add(stamp_to_sec(msg.header.stamp), msg.state == NavStatus.NAVIGATING, goal,
                            recovering=msg.state == NavStatus.RECOVERING)
            self._cv.notify_all()

    # -- the worker ------------------------------------------------------------------------
    def _next_image(self):
        """The oldest queued image, once what decides its plan has arrived (or sync_timeout)."""
        with self._cv:
            if not self._cv.wait_for(lambda: self.images or not self._running, timeout=0.2) or not self._running:
                return None
            image = self.images[0]
            t = stamp_to_sec(image.header.stamp)

            def known():
                # the navigator's status as of t is known once one stamped at or after t came
                # (it beats at 20 Hz): a live run and its replay then see the same epochs, and so
                # the same context frames (a new drive restarts the frame chain)
                return not self._running or self.status.always or self.status.latest_stamp >= t - 1e-9

            def ready():
                if not self._running or self.status.epoch_at(t) is None:   # not navigating: nothing more
                    return True
                pose_t = self.poses.latest[0]
                return (pose_t is not None and pose_t >= t - 1e-9
                        and bool(self.guidances) and self.guidances[-1][0] >= t - 1e-9)
            # the status is waited for on its own (it decides which frames enter the context).
            # While an input is missing altogether (no navigator; no pose or guidance), do not
            # wait for it on every frame (the queue would grow): one wait, then none until it comes
            self._status_degraded = not self._cv.wait_for(
                known, timeout=0.0 if self._status_degraded else self.sync_timeout)
            if self._status_degraded:
                self.get_logger().warn("no /glocdiff/status at or after the image's stamp: deciding on the "
                                       "last one (a replay may differ here)", throttle_duration_sec=5.0)
            self._degraded = not self._cv.wait_for(ready, timeout=0.0 if self._degraded else self.sync_timeout)
            return self.images.popleft()

    def _inputs_at(self, t):
        """core.timeline.policy_inputs_at on this node's histories; the stamps used go to self.used."""
        pose, guidance, why, used = policy_inputs_at(t, self.poses, self.guidances, self.pose_timeout,
                                                     self.guidance_timeout)
        if used is not None:
            self.used = used
        return pose, guidance, why

    def _work(self):
        fp_key = None
        while self._running:
            image = self._next_image()
            if image is None:
                continue
            t_img = stamp_to_sec(image.header.stamp)
            with self._cv:
                epoch, drive, floorplan = self.status.epoch_at(t_img), self.status.drive_at(t_img), self.floorplan
                goal = self.goal if self.status.always else (self.status.goal_at(t_img) or self.goal)
                newest = self.images[-1] if self.images else None
                pose, guidance, why = self._inputs_at(t_img) if epoch is not None else (None, None, "")
                used = self.used
            now = stamp_to_sec(self.get_clock().now().to_msg())
            if epoch is None:
                self.diag.set(Diagnostics.OK, "holding: not navigating")
                continue
            try:
                if drive != self.drive:            # a new goal: a fresh context (a recovery turn keeps it)
                    self.policy.reset()
                    self.drive, self.last_pushed = drive, -1e9
                if not self._is_context_frame(t_img):
                    continue                       # between context frames
                # every context frame enters the context, whatever else is missing (a replay
                # must build the same context even where the live run held)
                self.policy.push_frame(msg_to_image(image, "rgb8"), pose=pose)   # pose: None when missing
                self.last_pushed = t_img
                why = ("no /floorplan" if floorplan is None else "no goal" if goal is None
                       else f"image {now - t_img:.2f} s old"
                       if now - t_img > self.image_timeout and not self.every_frame else why)
                if why:
                    self.diag.set(Diagnostics.WARN, f"holding: {why}")
                    continue
                if (not self.every_frame and newest is not None
                        and self._is_context_frame(stamp_to_sec(newest.header.stamp))):
                    continue                       # behind: predict on the newest context frame only
                if fp_key != id(floorplan):
                    self.policy.set_floorplan(floorplan, key=id(floorplan))
                    fp_key = id(floorplan)
                t0 = time.perf_counter()
                out = self.policy.step(pose, goal, guidance, seed=stamp_seed(self.config.seed, image.header.stamp))
            except (GlocDiffError, ValueError) as e:
                self.diag.set(Diagnostics.ERROR, str(e))
                self.get_logger().error(str(e), throttle_duration_sec=2.0)
                continue
            except Exception as e:  # noqa: BLE001 - the worker must outlive a bad message
                self.diag.set(Diagnostics.ERROR, f"policy step failed: {e!r}")
                self.get_logger().error(f"policy step failed: {e!r}", throttle_duration_sec=2.0)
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
            plan.pose_stamp, plan.guidance_stamp = sec_to_stamp(used[0]), sec_to_stamp(used[1])
            self.pub.publish(plan)
            self.diag.set(Diagnostics.OK, "predicting", latency_ms=f"{1e3 * plan.inference_latency:.1f}")

    def _is_context_frame(self, t):
        return t - self.last_pushed >= self.config.frame_spacing - 1e-3

    def destroy_node(self):
        self._running = False
        with self._cv:
            self._cv.notify_all()
        self._worker.join(timeout=2.0)
        return super().destroy_node()


def main(args=None):
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
