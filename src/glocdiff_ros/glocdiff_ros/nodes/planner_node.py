"""planner_node: floor plan in, A* path and path guidance out (paper: directional cue).

Loads the map YAML (`yaml_filename`, as Nav2's map_server), latches /floorplan, takes the
goal from /planner/set_goal (the navigator) or /goal_pose (RViz), the pose from
/localization/pose, and publishes /plan and /glocdiff/path_guidance at `publish_rate` (the
guidance stamped with the pose it was planned from), or the guidance for every pose
(`guidance_on_pose`). With
`contact_marks` (default on), every collision (/sim/collision, or a bumper driver's) is marked
on the plan at the current pose, `contact_depth` deep beyond the touched arc
(core.planner.MarkedPlanner; cleared for each new goal), so that the guidance goes around what
the robot bumped into: the camera does not see furniture it touches (too low and too near for
its view) and the floor plan does not have it. With `obstacle_radius` > 0, each guidance comes
with /glocdiff/obstacles: the walls and marks that near the pose (OccupancyGrid, map frame,
stamped as the guidance), which policy_node's map_clearance keeps its choice off.
"""
from __future__ import annotations

import threading

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Path
from sensor_msgs.msg import Image

from glocdiff_msgs.msg import CollisionEvent, PathGuidance
from glocdiff_msgs.srv import SetGoal
from glocdiff_ros.core.costmap import SeenObstacleConfig
from glocdiff_ros.core.errors import FloorPlanError, PlanningError
from glocdiff_ros.core.floorplan import load_floorplan
from glocdiff_ros.core.geometry import world_to_agent
from glocdiff_ros.core.guidance import GuidanceConfig, path_guidance
from glocdiff_ros.core.planner import MarkedPlanner, PlannerConfig
from glocdiff_ros.core.settings import PlannerNodeConfig
from glocdiff_ros.ros.conversions import (finite_pose, floorplan_to_msg, msg_to_image, points_to_msg, pose_msg_xyyaw,
                                          stamp_to_sec, xyyaw_to_pose)
from glocdiff_ros.ros.qos import LATCHED, STREAM
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node

_CODES = {
    PlanningError.GOAL_OUTSIDE_MAP: SetGoal.Response.GOAL_OUTSIDE_MAP,
    PlanningError.GOAL_IN_OBSTACLE: SetGoal.Response.GOAL_IN_OBSTACLE,
    PlanningError.NO_PATH: SetGoal.Response.NO_PATH,
    PlanningError.INVALID_INPUT: SetGoal.Response.GOAL_OUTSIDE_MAP,
}


class PlannerNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("planner_node", **node_args)

    def configure(self):
        self.node_config = nc = declare_config(self, PlannerNodeConfig)
        yaml_filename, self.frame_id, self.robot_frame = nc.yaml_filename, nc.frame_id, nc.robot_frame
        rate = float(nc.publish_rate)
        if not rate > 0:
            raise FloorPlanError(f"planner_node: publish_rate must be > 0 Hz, got {rate}")
        self.pose_timeout = float(nc.pose_timeout)
        # guidance for every pose (stamped with it), or at publish_rate (stamped with the pose it
        # was planned from): policy_node re-expresses the newest guidance into its newest pose either way
        self.guidance_on_pose = bool(nc.guidance_on_pose)
        self.planner_config = declare_config(self, PlannerConfig)
        self.guidance_config = declare_config(self, GuidanceConfig, "guidance.")
        seen = declare_config(self, SeenObstacleConfig, "seen.")
        self.seen_marks = bool(nc.seen_marks)
        if not yaml_filename:
            raise FloorPlanError("planner_node: parameter 'yaml_filename' (the map YAML) is not set")
        self.floorplan = load_floorplan(yaml_filename)
        self.contact_marks = bool(nc.contact_marks)
        contact_depth = float(nc.contact_depth)   # MarkedPlanner checks it
        collision_topic = str(nc.collision_topic)
        self.planner = MarkedPlanner(self.floorplan, self.planner_config,   # marked only with contact_marks
                                     contact_depth=contact_depth, seen=seen if self.seen_marks else None)
        self.get_logger().info(
            f"loaded {yaml_filename}: {self.floorplan.width}x{self.floorplan.height} cells at "
            f"{self.floorplan.resolution} m")

        self._lock = threading.Lock()
        self.goal = None        # (x, y) map frame, after snapping
        self.pose = None        # (x, y, yaw)
        self.pose_stamp = None
        self.diag = Diagnostics(self)
        self.map_pub = self.create_publisher(OccupancyGrid, "/floorplan", LATCHED)
        self.map_pub.publish(floorplan_to_msg(self.floorplan, self.get_clock().now().to_msg(), self.frame_id))
        self.plan_pub = self.create_publisher(Path, "/plan", 10)
        self.guidance_pub = self.create_publisher(PathGuidance, "/glocdiff/path_guidance", STREAM)
        self.obstacle_radius = float(nc.obstacle_radius)
        if not (self.obstacle_radius >= 0.0 and self.obstacle_radius < 50.0):
            raise FloorPlanError(f"planner_node: obstacle_radius must be in [0, 50) m, got {self.obstacle_radius}")
        # the walls and marks near the robot, for policy_node's map_clearance (and a view of the marks)
        self.obstacles_seen = bool(nc.obstacles_seen)
        self.obstacles_pub = (self.create_publisher(OccupancyGrid, "/glocdiff/obstacles", STREAM)
                              if self.obstacle_radius > 0 else None)
        self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 10,
                                 frames=(self.frame_id,))
        self.create_subscription(PoseStamped, "/goal_pose", self._on_goal_pose, 10)
        # the goal in use, latched by navigator_node: a restarted planner picks the drive up again
        self.create_subscription(PoseStamped, "/glocdiff/goal", self._on_current_goal, LATCHED,
                                 frames=(self.frame_id, ""))
        if self.contact_marks:
            self.create_subscription(CollisionEvent, collision_topic, self._on_collision, 10)
        if self.seen_marks:   # policy_node's predicted depth (publish_depth), or a depth camera's
            self.create_subscription(Image, str(nc.depth_topic), self._on_depth, 2)
        self.create_service(SetGoal, "/planner/set_goal", self._on_set_goal)
        self.create_timer(1.0 / rate, self._tick)
        self.diag.set(Diagnostics.OK, "no goal")

    # -- inputs ----------------------------------------------------------------------------
    def _on_pose(self, msg: PoseWithCovarianceStamped):
        pose = pose_msg_xyyaw(msg)
        if not finite_pose(pose):
            self.get_logger().warn(f"ignoring non-finite pose {pose}", throttle_duration_sec=2.0)
            return
        with self._lock:
            self.pose, self.pose_stamp = pose, msg.header.stamp
        if self.guidance_on_pose:
            self._publish(guidance_only=True)

    def _on_collision(self, msg: CollisionEvent):
        with self._lock:
            pose = self.pose
            if pose is None or self.goal is None:
                return
            self.planner.mark_contact(pose, float(msg.bearing))
            marked = self.planner.marked_cells
        self.get_logger().info(f"collision at ({pose[0]:.2f}, {pose[1]:.2f}): {marked} cells marked on the plan")

    def _on_depth(self, msg: Image):
        """What the depth shows ahead marked on the plan (seen free: cleared), at the newest
        pose if it is no older than pose_timeout."""
        try:
            depth = msg_to_image(msg, "32FC1")
        except ValueError as e:
            self.get_logger().warn(f"ignoring depth image: {e}", throttle_duration_sec=2.0)
            return
        with self._lock:
            pose, stamp = self.pose, self.pose_stamp
            if pose is None or self.goal is None:
                return
            if abs(stamp_to_sec(msg.header.stamp) - stamp_to_sec(stamp)) > self.pose_timeout:
                self.get_logger().warn("ignoring depth image: no pose within pose_timeout of it",
                                       throttle_duration_sec=2.0)
                return
            try:
                self.planner.mark_seen(depth, pose)
            except ValueError as e:
                self.get_logger().warn(f"ignoring depth image: {e}", throttle_duration_sec=2.0)

    def _set_goal(self, goal_msg: PoseStamped):
        """Validate and store a goal -> (error_code, message, goal_used, path_length)."""
        if goal_msg.header.frame_id not in ("", self.frame_id):
            return (SetGoal.Response.GOAL_OUTSIDE_MAP,
                    f"goal frame '{goal_msg.header.frame_id}' is not the map frame '{self.frame_id}'", None, 0.0)
        xy = np.array([goal_msg.pose.position.x, goal_msg.pose.position.y])
        try:
            cell, snap = self.planner.goal_cell(xy)
            goal_used = self.floorplan.cell_to_world(np.array(cell)) if snap > 0 else xy
            length = 0.0
            with self._lock:
                pose = self.pose
            if pose is not None:   # a new goal starts without the last drive's bumps
                length = self.planner.base.plan(pose[:2], goal_used).length
        except PlanningError as e:
            return _CODES.get(e.code, SetGoal.Response.NO_PATH), e.message, None, 0.0
        with self._lock:
            self.goal = np.asarray(goal_used, dtype=float)
            self.planner.reset()              # bumps belong to the drive they happened on
        note = f"goal moved {snap:.2f} m to free space" if snap > 0 else ""
        return SetGoal.Response.NONE, note, goal_used, length

    def _on_goal_pose(self, msg: PoseStamped):
        code, message, _, _ = self._set_goal(msg)
        if code != SetGoal.Response.NONE:
            self.warn_limited("/planner/set_goal", f"goal refused: {message}", "error")
        else:
            self.get_logger().info(f"goal set to ({msg.pose.position.x:.2f}, {msg.pose.position.y:.2f}) {message}")

    def _on_current_goal(self, msg: PoseStamped):
        if msg.header.frame_id == "":                 # no goal running
            return
        xy = np.array([msg.pose.position.x, msg.pose.position.y])
        with self._lock:
            same = self.goal is not None and float(np.hypot(*(self.goal - xy))) < 1e-6
        if same:                                      # the goal set through /planner/set_goal
            return
        code, message, _, _ = self._set_goal(msg)
        if code == SetGoal.Response.NONE:
            self.get_logger().info(f"goal from /glocdiff/goal: ({xy[0]:.2f}, {xy[1]:.2f})")
        else:
            self.warn_limited("/glocdiff/goal", f"goal refused: {message}", "error")

    def _on_set_goal(self, req: SetGoal.Request, resp: SetGoal.Response):
        if req.clear:
            with self._lock:
                self.goal = None
            resp.accepted, resp.error_code = True, SetGoal.Response.NONE
            return resp
        code, message, goal_used, length = self._set_goal(req.goal)
        resp.accepted = code == SetGoal.Response.NONE
        resp.error_code = code
        resp.message = message
        resp.path_length = float(length)
        if goal_used is not None:
            resp.goal_used.x, resp.goal_used.y = float(goal_used[0]), float(goal_used[1])
        if not resp.accepted:
            self.warn_limited("/planner/set_goal", f"goal refused: {message}", "error")
        return resp

    # -- output ----------------------------------------------------------------------------
    def _tick(self):
        self._publish(guidance_only=False)

    def _publish(self, guidance_only):
        """/plan (on the timer) and /glocdiff/path_guidance (on the timer, or on every pose)."""
        with self._lock:
            goal, pose, stamp = self.goal, self.pose, self.pose_stamp
        if goal is None or pose is None:
            self.diag.set(Diagnostics.OK, "waiting for " + ("a goal" if goal is None else "a pose"))
            return
        age = stamp_to_sec(self.get_clock().now().to_msg()) - stamp_to_sec(stamp)
        if age > self.pose_timeout:
            self.diag.set(Diagnostics.WARN, f"pose is {age:.1f} s old")
            self.get_logger().warn(f"pose is {age:.1f} s old; not planning", throttle_duration_sec=2.0)
            return
        try:
            with self._lock:                  # marks change the planner (collision callback)
                result = self.planner.plan(pose[:2], goal)
                guides = guidance_only or not self.guidance_on_pose     # this call publishes guidance
                window = (self.planner.obstacle_window(pose[:2], self.obstacle_radius, self.obstacles_seen)
                          if guides and self.obstacles_pub is not None else None)
        except PlanningError as e:
            self.diag.set(Diagnostics.ERROR, e.message)
            self.get_logger().error(f"planning failed: {e.message}", throttle_duration_sec=2.0)
            return
        if not guidance_only:
            path = Path()
            path.header.stamp, path.header.frame_id = stamp, self.frame_id
            for x, y in result.path:
                ps = PoseStamped()
                ps.header = path.header
                ps.pose = xyyaw_to_pose(x, y, 0.0)
                path.poses.append(ps)
            self.plan_pub.publish(path)
            if self.guidance_on_pose:
                return
        guidance = PathGuidance()
        guidance.header.stamp, guidance.header.frame_id = stamp, self.robot_frame
        guidance.points = points_to_msg(path_guidance(result.path, pose, self.guidance_config))
        guidance.spacing = float(self.guidance_config.spacing)
        guidance.path_length = float(result.length)
        g = world_to_agent(result.goal, pose)
        guidance.goal.x, guidance.goal.y = float(g[0]), float(g[1])
        self.guidance_pub.publish(guidance)
        if window is not None:                # the marks the guidance was planned with, stamped as it
            self.obstacles_pub.publish(floorplan_to_msg(window, stamp, self.frame_id))
        self.diag.set(Diagnostics.OK, "planning", path_length=f"{result.length:.2f}")


def main(args=None):
    return run_node(PlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
