"""GlocDiffNavigator: NavigateToGoal in three lines, in the manner of nav2_simple_commander.

    nav = GlocDiffNavigator()            # or GlocDiffNavigator(node=existing_node)
    nav.go_to_pose(x, y)
    while not nav.is_task_complete(): print(nav.get_feedback())
    result = nav.get_result()            # NavigateToGoal.Result (error_code, error_msg, ...)
"""
from __future__ import annotations

import threading
import time

import rclpy
from rclpy.action import ActionClient

from glocdiff_msgs.action import NavigateToGoal

CODE_NAMES = {v: k for k, v in vars(NavigateToGoal.Result).items() if k.isupper() and isinstance(v, int)}


class GlocDiffNavigator:
    def __init__(self, node=None, server: str = "navigate_to_goal"):
        self._own = node is None
        if self._own:
            if not rclpy.ok():
                rclpy.init()
            node = rclpy.create_node("glocdiff_navigator_client")
        self.node = node
        self.client = ActionClient(node, NavigateToGoal, server)
        self._feedback = None
        self._result = None
        self._handle = None
        self._done = threading.Event()

    def wait_for_server(self, timeout: float = 30.0) -> bool:
        return self.client.wait_for_server(timeout_sec=timeout)

    def go_to_pose(self, x: float, y: float, frame_id: str = "map", goal_tolerance: float = 0.0,
                   max_collisions: int = 0, timeout: float = 0.0, wait_accept: float = 10.0) -> bool:
        """Send a goal; True when the server accepted it."""
        goal = NavigateToGoal.Goal(goal_tolerance=float(goal_tolerance), max_collisions=int(max_collisions),
                                   timeout=float(timeout))
        goal.pose.header.frame_id = frame_id
        goal.pose.pose.position.x, goal.pose.pose.position.y = float(x), float(y)
        goal.pose.pose.orientation.w = 1.0
        self._done.clear()
        self._result = self._feedback = None
        accepted = threading.Event()

        def send():
            fut = self.client.send_goal_async(goal, feedback_callback=self._on_feedback)
            fut.add_done_callback(lambda f: (self._on_accepted(f), accepted.set()))

        self._in_executor(send)
        self._spin_until(accepted, wait_accept)
        return self._handle is not None and self._handle.accepted

    def _in_executor(self, fn):
        """Run fn where the node is spun.

        rclpy's ActionClient is not thread-safe: a goal sent from this thread while another thread
        spins the node can be answered before send_goal_async has registered its future (seen in
        CI: ValueError in remove_future, or the response dropped as unexpected). A one-shot timer
        hands the call to the spinning thread.
        """
        if self._own:
            fn()
            return
        ran, failed = threading.Event(), []
        timer = None

        def once():
            timer.cancel()
            try:
                fn()
            except Exception as exc:  # raised in the caller, not in someone else's executor
                failed.append(exc)
            finally:
                ran.set()

        timer = self.node.create_timer(0.0, once)
        try:
            if not ran.wait(10.0):
                raise TimeoutError("GlocDiffNavigator: the node passed in is not being spun")
        finally:
            self.node.destroy_timer(timer)
        if failed:
            raise failed[0]

    def _on_feedback(self, msg):
        self._feedback = msg.feedback

    def _on_accepted(self, fut):
        self._handle = fut.result()
        if self._handle.accepted:
            self._handle.get_result_async().add_done_callback(self._on_result)
        else:
            self._done.set()

    def _on_result(self, fut):
        self._result = fut.result().result
        self._done.set()

    def _spin_until(self, event, timeout):
        deadline = time.monotonic() + timeout
        while not event.is_set() and time.monotonic() < deadline:
            if self._own:
                rclpy.spin_once(self.node, timeout_sec=0.05)
            else:
                time.sleep(0.02)

    def is_task_complete(self, wait: float = 0.1) -> bool:
        self._spin_until(self._done, wait)
        return self._done.is_set()

    def get_feedback(self):
        return self._feedback

    def get_result(self):
        return self._result

    def cancel_task(self):
        if self._handle is not None:
            self._in_executor(self._handle.cancel_goal_async)

    @staticmethod
    def code_name(code: int) -> str:
        return CODE_NAMES.get(code, str(code))

    def destroy(self):
        """On a node passed in, call this only once nothing spins that node any more (an
        action client destroyed under a spinning executor breaks its wait set), or leave the
        client to the node's destroy_node."""
        self.client.destroy()
        if self._own:
            self.node.destroy_node()
