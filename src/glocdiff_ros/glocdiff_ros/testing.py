"""Topic-level test harness: nodes as separate processes on a private ROS domain.

Each RosTestGraph leases its own ROS_DOMAIN_ID (LOCALHOST discovery), starts processes
through the same ProcessGraph as `glocdiff bringup`, waits for readiness by watching the ROS
graph (never a fixed sleep), and on close stops every process it started.
"""
from __future__ import annotations

import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile

from glocdiff_ros.ros.node import BackgroundSpinner
from glocdiff_ros.tools.bringup import DomainLease, NodeSpec, ProcessGraph, child_env, node_argv


class RosTestGraph:
    def __init__(self):
        self.lease = DomainLease()
        self.domain_id = self.lease.domain_id
        self.env = child_env(self.domain_id)
        self.graph = ProcessGraph(env=self.env)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node("glocdiff_test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = BackgroundSpinner(self.executor)

    # -- processes -------------------------------------------------------------------------
    def start(self, name: str, executable: str | None = None, command: list | None = None,
              params: list | None = None, parameters: dict | None = None, node_name: str | None = None,
              wait: bool = True, timeout: float = 30.0, use_sim_time=None):
        entry = {"name": name, "params": params or [], "parameters": parameters or {}}
        if executable:
            entry["executable"] = executable
        else:
            entry["command"] = command
        argv = node_argv(entry, base=__import__("pathlib").Path("."), use_sim_time=use_sim_time, where=name)
        proc = self.graph.start(NodeSpec(name, argv))
        if wait:
            self.wait_for_node(node_name or name, timeout=timeout, process=name)
        return proc

    def wait_for_node(self, node_name: str, timeout: float = 30.0, process: str | None = None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if node_name in self.node.get_node_names():
                return
            if process and self.graph.procs[process].poll() is not None:
                raise RuntimeError(f"{process} exited with code {self.graph.procs[process].returncode} "
                                   f"before node '{node_name}' appeared:\n{self.graph.output(process)}")
            time.sleep(0.05)
        raise TimeoutError(f"node '{node_name}' did not appear within {timeout} s; output:\n"
                           + (self.graph.output(process) if process else ""))

    def run_to_exit(self, name: str, timeout: float = 30.0, **start_args) -> tuple[int, str]:
        """Start a process that is expected to end (a bad configuration, a CLI): (code, output)."""
        self.start(name, wait=False, **start_args)
        return self.graph.wait(name, timeout), self.graph.output(name)

    def stop(self, name: str) -> int | None:
        return self.graph.stop(name)

    def output(self, name: str) -> str:
        return self.graph.output(name)

    # -- topics ----------------------------------------------------------------------------
    def wait_for_message(self, msg_type, topic: str, timeout: float = 10.0, predicate=None, qos=10):
        """The first message on topic (that satisfies predicate), or TimeoutError."""
        got, done = [], threading.Event()

        def cb(msg):
            if not done.is_set() and (predicate is None or predicate(msg)):
                got.append(msg)
                done.set()

        sub = self.node.create_subscription(msg_type, topic, cb, qos if isinstance(qos, QoSProfile) else qos)
        try:
            if not done.wait(timeout):
                raise TimeoutError(f"no message on {topic} within {timeout} s")
            return got[0]
        finally:
            self.node.destroy_subscription(sub)

    def collect(self, msg_type, topic: str, qos=10):
        """Start collecting messages on topic; returns the (growing) list."""
        out = []
        self.node.create_subscription(msg_type, topic, out.append, qos)
        return out

    def close(self):
        self.graph.stop_all()
        left = self.graph.running()
        self._spinner.stop()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.lease.release()
        if left:
            raise RuntimeError(f"processes still running after close: {left}")
