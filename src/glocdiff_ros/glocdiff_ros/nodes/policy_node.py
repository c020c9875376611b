"""policy_node: the GlocDiff policy on the camera frames, pose and path guidance.

Live (the default), nothing is waited for: frames enter the context by image stamp
(core.loop.ContextSchedule: the model card's spacing; a new goal starts a fresh context, a
recovery turn keeps it and puts no frame in it); the policy predicts on the newest context
frame with the newest pose and guidance it has (the guidance re-expressed from the pose it was
made at), while the navigator says NAVIGATING; the sampler is seeded from `seed` and the
image stamp. Every plan records what it was made from: its context frames' stamps, the pose's
and the guidance's stamps, and the goal.

Replay (`replay_plans_topic` set, e.g. a bag's /glocdiff/waypoints remapped there): each
recorded plan is remade from the inputs its stamps name (core.replay.remake_plan), as soon as
they have all arrived, whatever their order: the live run's waypoints, to the bit.

Inference runs in a worker thread (the executor only stores messages) and publishes
/glocdiff/waypoints with the image's stamp, and, while someone subscribes, /glocdiff/markers
(visualization_msgs/MarkerArray, map frame: the K samples, the chosen one, the guidance).
With `map_clearance`, the choice among the samples also keeps off the walls and marks near the
robot that planner_node publishes with each guidance on /glocdiff/obstacles (its
`obstacle_radius`), what is beside the camera's view; a replay takes the recorded windows."""
from __future__ import annotations

import collections
import threading
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from glocdiff_msgs.msg import NavStatus, PathGuidance, WaypointPlan
from glocdiff_ros.core.errors import FloorPlanError, GlocDiffError
from glocdiff_ros.core.loop import STAMP_TOLERANCE, ContextSchedule
from glocdiff_ros.core.planner import obstacle_points
from glocdiff_ros.core.policy import Policy, PolicyConfig, stamp_seed
from glocdiff_ros.core.replay import InputStore, PlanRecord, remake_plan, resolve, stamp_sec
from glocdiff_ros.core.settings import PolicyNodeConfig
from glocdiff_ros.core.timeline import PoseHistory, StatusTimeline, newest_inputs
from glocdiff_ros.ros.conversions import (image_to_msg, msg_to_floorplan, msg_to_image, msg_to_points,
                                          points_to_msg, pose_msg_xyyaw, sec_to_stamp, stamp_to_sec)
from glocdiff_ros.ros.markers import plan_markers
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node
from glocdiff_ros.ros.qos import LATCHED, PLANS_OFFERED

# a recorded plan whose inputs have not all come by the time an image this much newer has is dropped
REPLAY_PATIENCE = 2.0


def _key(stamp) -> tuple:
    return (int(stamp.sec), int(stamp.nanosec))


def _time(key) -> Time:
    return Time(sec=int(key[0]), nanosec=int(key[1]))


class PolicyNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("policy_node", **node_args)

    def configure(self):
        self.config = declare_config(self, PolicyConfig)
        self.node_config = nc = declare_config(self, PolicyNodeConfig)
        self.replay = bool(nc.replay_plans_topic)
        self.policy = Policy.load(self.config)
        self.schedule = ContextSchedule(self.config.frame_spacing)
        self._cv = threading.Condition()
        self.images = collections.deque(maxlen=max(1, int(nc.image_queue)))
        self.poses = PoseHistory(horizon=5.0)
        self.guidances = collections.deque(maxlen=250)    # (stamp, points in the agent frame then): 5 s at 50 Hz
        self.status = StatusTimeline(always_navigating=not nc.require_navigating)
        self.store = InputStore() if self.replay else None
        self.recorded = collections.deque(maxlen=2000)
        self.goal = self.floorplan = None
        self.pub = self.create_publisher(WaypointPlan, "/glocdiff/waypoints", PLANS_OFFERED)
        self.markers = self.create_publisher(MarkerArray, "/glocdiff/markers", 2)   # RViz / Foxglove
        self.depth_pub = (self.create_publisher(Image, "/glocdiff/depth", 2)      # planner_node seen_marks
                          if self.node_config.publish_depth else None)
        self.diag = Diagnostics(self)
        self.create_subscription(OccupancyGrid, "/floorplan", self._on_floorplan, LATCHED, frames=(nc.map_frame,))
        # deep queues: a busy executor (2 cores, inference beside it) must not lose a frame or
        # a pose that a plan depends on
        # an RGB-D model (its depth network reads depth) takes camera_node's aligned depth instead
        self.image_topic = "/glocdiff/image_depth" if self.policy.reads_depth else "/glocdiff/image"
        self.create_subscription(Image, self.image_topic, self._on_image, 100)
        self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 200,
                                 frames=(nc.map_frame,))
        self.create_subscription(PathGuidance, "/glocdiff/path_guidance", self._on_guidance, 200)
        # map_clearance: the walls and marks near the robot, one window per guidance (planner_node obstacle_radius)
        self.obstacles = collections.deque(maxlen=250)    # (stamp s, (N, 2) map-frame points)
        if self.config.map_clearance:
            self.create_subscription(OccupancyGrid, "/glocdiff/obstacles", self._on_obstacles, 200,
                                     frames=(nc.map_frame,))
        self.create_subscription(PoseStamped, "/glocdiff/goal", self._on_goal, LATCHED,
                                 frames=(nc.map_frame, ""))   # "": no goal
        self.create_subscription(NavStatus, "/glocdiff/status", self._on_status, 100, frames=(nc.map_frame,))
        if self.replay:
            self.create_subscription(WaypointPlan, nc.replay_plans_topic, self._on_recorded, 500)
        self._running = True
        self._worker = threading.Thread(target=self._replay_work if self.replay else self._work, name="policy",
                                        daemon=True)
        self._worker.start()
        mode = f"replaying the plans on {nc.replay_plans_topic}" if self.replay else "live"
        self.get_logger().info(f"policy {self.config.model_path} on {self.image_topic}: K={self.config.num_samples}, "
                               f"selection {self.config.selection}, frame spacing {self.config.frame_spacing} s, {mode}, "
                               f"backend {self.policy.backend}")
        if self.policy.backend_note:
            self.get_logger().warn(f"backend auto runs torch: {self.policy.backend_note}")

    # -- inputs: store only --------------------------------------------------------------------
    def _on_floorplan(self, msg):
        with self._cv:
            self.floorplan = msg_to_floorplan(msg)
            self._cv.notify_all()

    def _on_image(self, msg):
        with self._cv:
            if self.replay:
                self.store.add_image(_key(msg.header.stamp), msg_to_image(msg, self.policy.input_encoding))
            else:
                if len(self.images) == self.images.maxlen:
                    self.get_logger().warn("image queue full: dropping the oldest frame", throttle_duration_sec=2.0)
                self.images.append(msg)
            self._cv.notify_all()

    def _on_pose(self, msg):
        with self._cv:
            if self.replay:
                self.store.add_pose(_key(msg.header.stamp), pose_msg_xyyaw(msg))
            else:
                self.poses.add(stamp_to_sec(msg.header.stamp), pose_msg_xyyaw(msg))
            self._cv.notify_all()

    def _on_guidance(self, msg):
        with self._cv:
            points = msg_to_points(msg.points)
            if self.replay:
                self.store.add_guidance(_key(msg.header.stamp), points)
            else:
                _append_stamped(self.guidances, stamp_to_sec(msg.header.stamp), points)
            self._cv.notify_all()

    def _on_obstacles(self, msg):
        try:
            points = obstacle_points(msg_to_floorplan(msg))
        except (FloorPlanError, ValueError) as e:
            self.get_logger().warn(f"ignoring /glocdiff/obstacles: {e}", throttle_duration_sec=2.0)
            return
        with self._cv:
            if self.replay:
                self.store.add_obstacles(_key(msg.header.stamp), points)
            else:
                _append_stamped(self.obstacles, stamp_to_sec(msg.header.stamp), points)

    def _obstacles_for(self, guidance_stamp: float):
        """The window published with the guidance stamped guidance_stamp, or the newest before it
        within guidance_timeout (it follows its guidance by a moment); None: none came, and the
        choice is made on the depth alone (said so)."""
        if not self.config.map_clearance:
            return None
        oldest = guidance_stamp - self.node_config.guidance_timeout
        with self._cv:
            points = next((p for t, p in reversed(self.obstacles)
                           if oldest <= t <= guidance_stamp + STAMP_TOLERANCE), None)
        if points is None:
            self.get_logger().warn("map_clearance: no /glocdiff/obstacles with the guidance used (planner_node "
                                   "obstacle_radius 0?); choosing on the depth alone", throttle_duration_sec=5.0)
        return points

    def _on_goal(self, msg):
        with self._cv:
            self.goal = None if msg.header.frame_id == "" else (msg.pose.position.x, msg.pose.position.y)

    def _on_status(self, msg):
        with self._cv:
            goal = (msg.goal.pose.position.x, msg.goal.pose.position.y) if msg.goal.header.frame_id else None
            self.status.add(stamp_to_sec(msg.header.stamp), msg.state == NavStatus.NAVIGATING, goal,
                            recovering=msg.state == NavStatus.RECOVERING)

    def _on_recorded(self, msg: WaypointPlan):
        record = PlanRecord(_key(msg.header.stamp), tuple(_key(s) for s in msg.context_stamps),
                            _key(msg.pose_stamp), _key(msg.guidance_stamp), (float(msg.goal.x), float(msg.goal.y)))
        with self._cv:
            if not record.context:
                self.get_logger().warn("a recorded plan without context_stamps cannot be remade; skipped",
                                       throttle_duration_sec=5.0)
                return
            self.recorded.append(record)
            self._cv.notify_all()

    # -- live ------------------------------------------------------------------------------
    def _work(self):
        fp_key = None
        while self._running:
            with self._cv:
                if not self._cv.wait_for(lambda: self.images or not self._running, timeout=0.2) or not self._running:
                    continue
                batch = list(self.images)
                self.images.clear()
                self.diag.values["frames_waiting"] = str(len(batch))   # bounded by image_queue
                latest = self.status.latest_stamp
                drive = self.status.drive_at(latest)
                goal = self.goal if self.status.always else (self.status.goal_at(latest) or self.goal)
                floorplan = self.floorplan
            for n, image in enumerate(batch):
                t_img = stamp_to_sec(image.header.stamp)
                if drive is None:                        # not navigating (or turning): no frame enters
                    self.diag.set(Diagnostics.OK, "holding: not navigating")
                    continue
                if self.schedule.begin(drive):           # a new goal: a fresh context
                    self.policy.reset()
                if not self.schedule.admit(t_img):
                    continue                             # between context frames
                try:
                    # every context frame enters the context, whatever else is missing
                    self.policy.push_image(msg_to_image(image, self.policy.input_encoding), stamp=image.header.stamp)
                    if not self.schedule.predict_on(stamp_to_sec(m.header.stamp) for m in batch[n + 1:]):
                        continue                         # behind: predict on the newest context frame only
                    fp_key = self._predict(image, t_img, goal, floorplan, fp_key)
                except (GlocDiffError, ValueError) as e:
                    self.diag.set(Diagnostics.ERROR, str(e))
                    self.get_logger().error(str(e), throttle_duration_sec=2.0)
                except Exception as e:  # noqa: BLE001 - the worker must outlive a bad message
                    self.diag.set(Diagnostics.ERROR, f"policy step failed: {e!r}")
                    self.get_logger().error(f"policy step failed: {e!r}", throttle_duration_sec=2.0)

    def _predict(self, image, t_img, goal, floorplan, fp_key):
        with self._cv:
            pose, guidance, why, used = newest_inputs(t_img, self.poses, self.guidances, self.node_config.pose_timeout,
                                                      self.node_config.guidance_timeout)
        now = stamp_to_sec(self.get_clock().now().to_msg())
        why = ("no /floorplan" if floorplan is None else "no goal" if goal is None
               else f"image {now - t_img:.2f} s old" if now - t_img > self.node_config.image_timeout else why)
        if why:              # logged too: a drive that stops here must say why in the graph's log
            self.diag.set(Diagnostics.WARN, f"holding: {why}")
            self.get_logger().warn(f"holding (no plan): {why}", throttle_duration_sec=5.0)
            return fp_key
        if fp_key != id(floorplan):
            self.policy.set_floorplan(floorplan, key=id(floorplan))
            fp_key = id(floorplan)
        t0 = time.perf_counter()
        out = self.policy.step(pose, goal, guidance, seed=stamp_seed(self.config.seed, *_key(image.header.stamp)),
                               map_obstacles=self._obstacles_for(used[1]))
        if self.node_config.slowdown > 1.0:              # a slower computer, on purpose
            time.sleep((self.node_config.slowdown - 1.0) * (time.perf_counter() - t0))
        plan = self._plan_msg(image.header.stamp, out, time.perf_counter() - t0, now - t_img)
        plan.context_stamps = list(self.policy.context_stamps)
        plan.pose_stamp, plan.guidance_stamp = sec_to_stamp(used[0]), sec_to_stamp(used[1])
        plan.goal.x, plan.goal.y = float(goal[0]), float(goal[1])
        self.pub.publish(plan)
        if self.depth_pub is not None and self.policy.last_depth is not None:
            self.depth_pub.publish(image_to_msg(np.asarray(self.policy.last_depth, np.float32), "32FC1",
                                                image.header.stamp, "camera_link"))
        self._show(out, guidance, pose, image.header.stamp)
        self.diag.set(Diagnostics.OK, "predicting", latency_ms=f"{1e3 * plan.inference_latency:.1f}")
        return fp_key

    def _show(self, out, guidance, pose, stamp):
        """The plan as markers in the map frame, built only while someone subscribes."""
        if self.markers.get_subscription_count():
            self.markers.publish(plan_markers(out.samples, out.index, guidance, pose, stamp))

    def _plan_msg(self, stamp, out, latency, input_age):
        plan = WaypointPlan()
        plan.header.stamp, plan.header.frame_id = stamp, "base_link"
        plan.waypoints = points_to_msg(out.chosen)
        plan.samples = points_to_msg(out.samples.reshape(-1, 2))
        plan.num_samples, plan.horizon = out.samples.shape[0], out.samples.shape[1]
        plan.chosen_index = out.index
        plan.clearance = [float(c) if np.isfinite(c) else 1e9 for c in out.clearance]
        plan.inference_latency = float(latency)
        plan.input_age = float(input_age)
        return plan

    # -- replay ----------------------------------------------------------------------------
    def _replay_work(self):
        fp_key = None
        while self._running:
            with self._cv:
                record, inputs, floorplan = self._next_recorded()
                if record is None:
                    self._cv.wait(timeout=0.2)
                    continue
            try:
                if fp_key != id(floorplan):
                    self.policy.set_floorplan(floorplan, key=id(floorplan))
                    fp_key = id(floorplan)
                t0 = time.perf_counter()
                with self._cv:
                    near = self.store.obstacles.get(record.guidance_stamp) if self.config.map_clearance else None
                out = remake_plan(self.policy, record, inputs, self.config.seed, map_obstacles=near)
                plan = self._plan_msg(_time(record.stamp), out, time.perf_counter() - t0, 0.0)
                plan.context_stamps = [_time(s) for s in record.context]
                plan.pose_stamp, plan.guidance_stamp = _time(record.pose_stamp), _time(record.guidance_stamp)
                plan.goal.x, plan.goal.y = record.goal
                self.pub.publish(plan)
                self._show(out, inputs[2], inputs[1], plan.header.stamp)
                self.diag.set(Diagnostics.OK, "replaying", latency_ms=f"{1e3 * plan.inference_latency:.1f}")
            except Exception as e:  # noqa: BLE001 - one bad record must not end the replay
                self.diag.set(Diagnostics.ERROR, f"replay step failed: {e!r}")
                self.get_logger().error(f"replay step failed: {e!r}", throttle_duration_sec=2.0)

    def _next_recorded(self):
        """(record, its inputs, floor plan) of the oldest recorded plan whose inputs have all
        come (under the lock), else (None, None, None); one that waited past REPLAY_PATIENCE is
        dropped with a warning naming what it lacked."""
        while self.recorded and self.floorplan is not None:
            record = self.recorded[0]
            missing = self.store.missing(record)
            if not missing:
                self.recorded.popleft()
                return record, resolve(record, self.store), self.floorplan
            if self.store.newest <= stamp_sec(record.stamp) + REPLAY_PATIENCE:
                break
            self.recorded.popleft()
            self.get_logger().warn(f"recorded plan {stamp_sec(record.stamp):.3f} s not remade: the replay lacks "
                                   f"{', '.join(missing)}", throttle_duration_sec=2.0)
        return None, None, None

    def cleanup(self):
        self._running = False
        with self._cv:
            self._cv.notify_all()
        self._worker.join(timeout=2.0)


def _append_stamped(queue, t: float, item):
    """(t, item) onto a stamp-ordered queue; a stamp before the newest means time went back (a
    simulator reset, a bag looped): the queue starts over."""
    if queue and t < queue[-1][0]:
        queue.clear()
    queue.append((t, item))


def main(args=None):
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
