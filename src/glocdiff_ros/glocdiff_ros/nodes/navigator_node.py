"""navigator_node: the NavigateToGoal action server (and /goal_pose for RViz).

Validates a goal with the planner (off the map or in a wall -> the matching error code and
a message), starts and stops the pipeline through /glocdiff/goal and /glocdiff/status,
counts collisions and recoveries (turn 45 degrees and re-predict, as the paper does),
sends feedback at 2 Hz, and ends with a result on arrival within goal_tolerance, timeout,
too many collisions or cancel. A pose less certain than max_pose_sigma (localization lost)
holds the goal (HOLDING: the robot stops) until the pose is good again, at most
lost_hold_timeout. The execute callback is a coroutine, so one thread serves it
and every subscription."""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.action import ActionClient, ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.task import Future

from glocdiff_msgs.action import NavigateToGoal
from glocdiff_msgs.msg import CollisionEvent, NavStatus, WaypointPlan
from glocdiff_msgs.srv import SetGoal
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.liveness import PublisherLiveness
from glocdiff_ros.core.localization import position_sigma
from glocdiff_ros.core.loop import REACHED, TIMEOUT, TOO_MANY_COLLISIONS, Recovery, RecoveryConfig, episode_end
from glocdiff_ros.core.settings import NavigatorConfig
from glocdiff_ros.ros.conversions import covariance_from_msg, pose_msg_xyyaw, stamp_to_sec
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node
from glocdiff_ros.ros.qos import ALIVE_OFFERED, LATCHED, check_lease, plans_watched, publisher_ids

R = NavigateToGoal.Result
_PLANNER_CODES = {SetGoal.Response.GOAL_OUTSIDE_MAP: R.GOAL_OUTSIDE_MAP,
                  SetGoal.Response.GOAL_IN_OBSTACLE: R.GOAL_IN_OBSTACLE, SetGoal.Response.NO_PATH: R.NO_PATH,
                  SetGoal.Response.NO_LOCALIZATION: R.NO_LOCALIZATION}


class NavigatorNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("navigator_node", **node_args)

    def configure(self):
        self.config = c = declare_config(self, NavigatorConfig)
        for name in ("feedback_rate", "status_period"):
            if not getattr(c, name) > 0:
                raise GlocDiffError(f"navigator_node: {name} must be > 0, got {getattr(c, name)}")
        self.goal_tolerance, self.default_timeout = float(c.goal_tolerance), float(c.timeout)
        # the paper's recovery: turn 45 degrees away from the touched side (the same way again
        # while wedged, backing out first when recovery_backup_distance > 0)
        self.recovery = Recovery(RecoveryConfig(angle=float(c.recovery_angle), timeout=float(c.recovery_timeout),
                                                stuck_distance=float(c.recovery_stuck_distance),
                                                backup_distance=float(c.recovery_backup_distance)))
        self.pose_timeout = float(c.pose_timeout)
        self.first_pose_timeout = float(c.first_pose_timeout)
        self.planner_timeout = float(c.planner_timeout)
        if not self.planner_timeout > 0:
            raise GlocDiffError(f"navigator_node: planner_timeout must be > 0 s, got {self.planner_timeout}")
        self.feedback_period = 1.0 / float(c.feedback_rate)
        self.frame_id = str(c.frame_id)
        collision_topic = str(c.collision_topic)
        self.pose = None
        self.pose_time = None
        self.pose_sigma = 0.0        # m, of the newest pose (position_sigma of its covariance)
        self.collision_count = 0     # events seen since start
        self.collision_bearing = math.nan   # of the newest event (base frame, rad)
        self.active = False
        self.status_pub = self.create_publisher(NavStatus, "/glocdiff/status", ALIVE_OFFERED)
        self.goal_pub = self.create_publisher(PoseStamped, "/glocdiff/goal", LATCHED)
        self.planner = self.create_client(SetGoal, "/planner/set_goal")
        self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 10,
                                 frames=(self.frame_id,))
        self.create_subscription(CollisionEvent, collision_topic, self._on_collision, 10)
        self.create_subscription(PoseStamped, "/goal_pose", self._on_goal_pose, 10)
        self.policy_lost = None      # why, once policy_node stopped showing it is alive
        self._policy_heard = False   # policy_node's plans (or liveliness) heard at least once
        self.policy_lost_since = None   # steady seconds
        self.policy = PublisherLiveness(publisher_ids(self, "/glocdiff/waypoints"))
        check_lease("navigator_node", "policy_lease", c.policy_lease)
        if c.policy_lease > 0:
            self.create_subscription(WaypointPlan, "/glocdiff/waypoints", self._on_plan, plans_watched(c.policy_lease),
                                     event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_policy_liveliness))
        elif c.plan_timeout > 0:
            self.create_subscription(WaypointPlan, "/glocdiff/waypoints", self._on_plan, plans_watched(0.0))
        if not c.plan_timeout >= 0:
            raise GlocDiffError(f"navigator_node: plan_timeout must be >= 0 s (0: not watched), got {c.plan_timeout}")
        self.plan_time = -math.inf       # node-clock seconds of the newest plan heard
        self.navigating_since = None     # node-clock seconds the state last became NAVIGATING
        self.diag = Diagnostics(self)
        self.server = self.own(ActionServer(self, NavigateToGoal, "navigate_to_goal", execute_callback=self._execute,
                                            goal_callback=self._on_goal_request,
                                            cancel_callback=lambda _: CancelResponse.ACCEPT))
        self._self_client = self.own(ActionClient(self, NavigateToGoal, "navigate_to_goal"))
        self.abort_reason = None     # set on deactivation while a goal runs: the goal ends with DEACTIVATED
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.status = NavStatus(state=NavStatus.IDLE)
        # a heartbeat: policy_node decides by the status as of an image's stamp and waits for a
        # status stamped at or after it (a replay must see the same epochs); 20 Hz keeps that wait short
        self.create_timer(float(c.status_period),
                          lambda: self.status_pub.publish(self._stamped(self.status)))

    # -- inputs ----------------------------------------------------------------------------
    def _now(self):
        return stamp_to_sec(self.get_clock().now().to_msg())

    def _on_pose(self, msg):
        self.pose, self.pose_time = pose_msg_xyyaw(msg), stamp_to_sec(msg.header.stamp)
        self.pose_sigma = position_sigma(covariance_from_msg(msg.pose.covariance))

    def _on_plan(self, msg):
        self.plan_time = self._now()
        self._policy_change(self.policy.message(stamp_to_sec(msg.header.stamp)))

    def _on_policy_liveliness(self, info):
        self._policy_change(self.policy.liveliness(info.alive_count, info.alive_count_change, self._now()))

    def _poll_policy(self):
        """A respawned policy whose liveliness event never came is found in the graph."""
        self._policy_change(self.policy.poll())

    def _policy_change(self, change):
        if self.policy.seen and not self._policy_heard:   # once: when a goal may count on it
            self._policy_heard = True
            self.get_logger().info("policy_node heard on /glocdiff/waypoints")
        if change == "lost":
            self.policy_lost = f"policy_node lost: /glocdiff/waypoints' publisher not alive for {self.config.policy_lease} s"
            self.policy_lost_since = self._steady.now().nanoseconds * 1e-9
        elif change == "back":
            self.policy_lost = self.policy_lost_since = None

    def _on_collision(self, msg):
        self.collision_count += 1
        self.collision_bearing = float(msg.bearing)

    def deactivate(self):
        if self.active:
            self.abort_reason = ("navigator_node deactivated: its lifecycle manager took the graph down "
                                 "(a node died or stopped answering)")

    def _on_goal_request(self, goal_request):
        if not self.is_active:
            self.warn_limited("navigate_to_goal (rejected)", "navigator_node is not active; rejecting the goal")
            return GoalResponse.REJECT
        if self.active:
            self.warn_limited("navigate_to_goal (rejected)", "a goal is already running; rejecting the new one (cancel it first)")
            return GoalResponse.REJECT
        self.active = True           # taken now: a goal arriving before this one's execute starts is refused too
        return GoalResponse.ACCEPT

    def _on_goal_pose(self, msg: PoseStamped):
        """RViz's 2D Goal Pose: the same path as an action goal."""
        if not self._self_client.server_is_ready():
            return
        goal = NavigateToGoal.Goal()
        goal.pose = msg
        self._self_client.send_goal_async(goal)

    # -- helpers ---------------------------------------------------------------------------
    def _stamped(self, status):
        status.header.stamp = self.get_clock().now().to_msg()
        status.header.frame_id = self.frame_id
        return status

    def _set_state(self, state, message=""):
        if state == NavStatus.NAVIGATING and self.status.state != NavStatus.NAVIGATING:
            self.navigating_since = self._now()
        self.status.state, self.status.message = state, message
        self.status_pub.publish(self._stamped(self.status))

    async def _sleep(self, seconds):
        """Await `seconds` of wall time without blocking the executor (a steady clock: a
        paused or not yet started /clock must not hang the action)."""
        fut = Future()
        timer = None

        def done():
            timer.cancel()
            if not fut.done():
                fut.set_result(True)

        timer = self.create_timer(seconds, done, clock=self._steady)
        await fut
        self.destroy_timer(timer)

    def _finish(self, handle, code, message, stats):
        result = NavigateToGoal.Result(error_code=code, error_msg=message)
        result.path_length, result.collisions, result.recoveries = stats["driven"], stats["collisions"], stats["recoveries"]
        result.elapsed = float(self._now() - stats["t0"])
        if self.pose is not None:
            g = handle.request.pose.pose.position
            result.final_distance = float(math.hypot(self.pose[0] - g.x, self.pose[1] - g.y))
        clear = PoseStamped()
        self.goal_pub.publish(clear)                  # empty frame_id: no goal
        state = {R.NONE: NavStatus.SUCCEEDED, R.CANCELED: NavStatus.CANCELED}.get(code, NavStatus.FAILED)
        self._set_state(state, message)
        if code == R.NONE:
            handle.succeed()
        elif code == R.CANCELED:
            handle.canceled()
        else:
            handle.abort()
        self.active, self.abort_reason = False, None
        level = Diagnostics.OK if code in (R.NONE, R.CANCELED) else Diagnostics.WARN
        self.diag.set(level, message or "goal reached")
        if code != R.NONE:
            self.warn_limited(f"navigate_to_goal ({message.split(':')[0][:40]})", f"goal ended: {message}")
        else:
            self.get_logger().info(f"goal reached: {stats['driven']:.2f} m, {stats['collisions']} collisions")
        return result

    # -- the action ------------------------------------------------------------------------
    async def _execute(self, handle):
        """Every goal ends with a result, whatever raised: one that did not would hold the
        navigator busy, refusing every later goal."""
        self.active = True
        stats = {"t0": self._now(), "driven": 0.0, "collisions": 0, "recoveries": 0}
        try:
            return await self._drive(handle, stats)
        except Exception as e:  # noqa: BLE001 - the goal ends, the navigator takes the next one
            self.get_logger().error(f"goal failed: {type(e).__name__}: {e}")
            return self._finish(handle, R.UNKNOWN, f"navigator_node failed: {type(e).__name__}: {e}", stats)
        finally:
            self.active = False      # even when ending the goal raised too

    async def _ask_planner(self, handle, goal, stats):
        """planner_node's SetGoal answer, or (None, the result that ended the goal): a planner
        that never answers, or a cancel while waiting, must not hold the goal for ever."""
        fut = self.planner.call_async(SetGoal.Request(goal=goal))
        deadline = self._steady.now().nanoseconds * 1e-9 + self.planner_timeout
        while not fut.done():
            if handle.is_cancel_requested or self._steady.now().nanoseconds * 1e-9 > deadline:
                self.planner.remove_pending_request(fut)
                if handle.is_cancel_requested:
                    return None, self._finish(handle, R.CANCELED, "canceled", stats)
                return None, self._finish(handle, R.PIPELINE_NOT_READY, "planner_node did not answer "
                                          f"/planner/set_goal within {self.planner_timeout:g} s", stats)
            await self._sleep(0.02)
        return fut.result(), None

    async def _drive(self, handle, stats):
        req = handle.request
        # a running clock, a first pose and a live policy (one lost before the goal, e.g. respawned
        # and not yet seen alive again, gets this long too, not what is left of policy_lost_timeout)
        for _ in range(int(self.first_pose_timeout / 0.05) + 1):
            if handle.is_cancel_requested:
                return self._finish(handle, R.CANCELED, "canceled", stats)
            self._poll_policy()
            if self._now() > 0 and self.pose is not None and not self.policy_lost:
                break
            await self._sleep(0.05)
        else:
            if self._now() > 0 and self.pose is not None:
                return self._finish(handle, R.PIPELINE_NOT_READY,
                                    f"{self.policy_lost} (waited {self.first_pose_timeout:g} s)", stats)
            return self._finish(handle, R.NO_LOCALIZATION, f"no /localization/pose (or no /clock under "
                                f"use_sim_time) within {self.first_pose_timeout:g} s", stats)
        stats["t0"] = self._now()
        tolerance = req.goal_tolerance if req.goal_tolerance > 0 else self.goal_tolerance
        timeout = req.timeout if req.timeout > 0 else self.default_timeout
        goal = req.pose
        if goal.header.frame_id == "":
            goal.header.frame_id = self.frame_id
        if not all(math.isfinite(v) for v in (goal.pose.position.x, goal.pose.position.y)):
            return self._finish(handle, R.GOAL_OUTSIDE_MAP, "goal position is not finite", stats)
        if not self.planner.wait_for_service(timeout_sec=0.0):
            for _ in range(20):
                await self._sleep(0.25)
                if self.planner.service_is_ready():
                    break
            else:
                return self._finish(handle, R.PIPELINE_NOT_READY, "planner_node's /planner/set_goal is not up", stats)
        resp, ended = await self._ask_planner(handle, goal, stats)
        if ended is not None:
            return ended
        if not resp.accepted:
            return self._finish(handle, _PLANNER_CODES.get(resp.error_code, R.UNKNOWN), resp.message, stats)
        target = (resp.goal_used.x, resp.goal_used.y)
        goal.pose.position.x, goal.pose.position.y = target
        self.goal_pub.publish(goal)
        self.status = NavStatus(state=NavStatus.IDLE, goal=goal)
        self._set_state(NavStatus.NAVIGATING)      # and navigating_since
        seen_collisions = self.collision_count
        last_pose, last_feedback = self.pose, -1e9
        held_since = None            # when the pose became too uncertain to drive on
        self.recovery.reset()
        while True:
            await self._sleep(self.config.status_period)
            now = self._now()
            if handle.is_cancel_requested:
                return self._finish(handle, R.CANCELED, "canceled", stats)
            if self.abort_reason:
                return self._finish(handle, R.DEACTIVATED, self.abort_reason, stats)
            if now - self.pose_time > self.pose_timeout:
                return self._finish(handle, R.NO_LOCALIZATION,
                                    f"/localization/pose is {now - self.pose_time:.1f} s old", stats)
            self._poll_policy()
            if self.policy_lost and (self._steady.now().nanoseconds * 1e-9 - self.policy_lost_since
                                     > self.config.policy_lost_timeout):
                return self._finish(handle, R.PIPELINE_NOT_READY, self.policy_lost, stats)
            silent = now - max(self.plan_time, self.navigating_since or now)
            if self.config.plan_timeout > 0 and self.status.state == NavStatus.NAVIGATING \
                    and silent > self.config.plan_timeout:
                return self._finish(handle, R.PIPELINE_NOT_READY, f"no plan on /glocdiff/waypoints for {silent:.0f} s "
                                    "while navigating: policy_node is not planning (no camera frames or no guidance? "
                                    "its /diagnostics say why)", stats)
            if self.config.max_pose_sigma > 0 and not self.pose_sigma <= self.config.max_pose_sigma:
                if held_since is None:
                    held_since = now
                    self.recovery.reset()
                    self._set_state(NavStatus.HOLDING, f"localization lost (position sigma {self.pose_sigma:.2f} m > "
                                    f"{self.config.max_pose_sigma} m): holding the goal")
                    self.get_logger().warn(self.status.message)
                elif now - held_since > self.config.lost_hold_timeout:
                    return self._finish(handle, R.LOCALIZATION_LOST, f"localization lost for {now - held_since:.0f} s "
                                        f"(position sigma {self.pose_sigma:.2f} m)", stats)
                seen_collisions = self.collision_count
                last_pose = None
                if timeout and now - stats["t0"] > timeout:
                    return self._finish(handle, R.TIMEOUT, f"not there after {timeout:.0f} s (holding)", stats)
                continue
            if held_since is not None:
                held_since = None
                self.get_logger().info(f"localization back (position sigma {self.pose_sigma:.2f} m): driving on")
                self._set_state(NavStatus.NAVIGATING)
            if last_pose is not None:
                stats["driven"] += math.hypot(self.pose[0] - last_pose[0], self.pose[1] - last_pose[1])
            last_pose = self.pose
            dist = math.hypot(self.pose[0] - target[0], self.pose[1] - target[1])
            self.status.distance_remaining = float(dist)
            self.status.collisions, self.status.recoveries = stats["collisions"], stats["recoveries"]
            self.status.distance_driven = float(stats["driven"])
            new_collisions = self.collision_count - seen_collisions
            stats["collisions"] += new_collisions
            seen_collisions = self.collision_count
            end = episode_end(dist, now - stats["t0"], stats["collisions"], tolerance, timeout, req.max_collisions)
            if end == REACHED:
                return self._finish(handle, R.NONE, "", stats)
            if end == TIMEOUT:
                return self._finish(handle, R.TIMEOUT, f"not there after {timeout:.0f} s ({dist:.2f} m to go)", stats)
            if end == TOO_MANY_COLLISIONS:
                return self._finish(handle, R.TOO_MANY_COLLISIONS,
                                    f"{stats['collisions']} collisions (limit {req.max_collisions})", stats)
            if new_collisions and not self.recovery.active:
                stats["recoveries"] += 1
                self.status.recovery_direction = self.recovery.start(self.collision_bearing, self.pose, now)
                self.status.recovery_backing = self.recovery.backing
                side = "left" if self.status.recovery_direction > 0 else "right"
                turn = f"turning {math.degrees(self.recovery.config.angle):.0f} degrees {side}"
                self._set_state(NavStatus.RECOVERING, f"collision while wedged: backing out "
                                f"{self.recovery.config.backup_distance:.2f} m, then {turn}"
                                if self.recovery.backing else f"collision: {turn}")
            elif self.recovery.active:
                going_on = self.recovery.update(self.pose, now)
                self.status.recovery_backing = self.recovery.backing
                if not going_on:
                    self._set_state(NavStatus.NAVIGATING)
            if now - last_feedback >= self.feedback_period:
                last_feedback = now
                fb = NavigateToGoal.Feedback(distance_remaining=float(dist), collisions=stats["collisions"],
                                             recoveries=stats["recoveries"], elapsed=float(now - stats["t0"]))
                fb.current_pose.header.stamp = self.get_clock().now().to_msg()
                fb.current_pose.header.frame_id = self.frame_id
                fb.current_pose.pose.position.x, fb.current_pose.pose.position.y = self.pose[0], self.pose[1]
                handle.publish_feedback(fb)


def main(args=None):
    return run_node(NavigatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
