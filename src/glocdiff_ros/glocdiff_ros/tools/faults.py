"""`glocdiff faults`: kill each node of the running sim graph in turn, and freeze it, mid-goal.

One graph (params/sim_bringup.yaml, ground-truth localization) drives a long episode. For
every node named (by default all but the simulator, which is the robot) and each fault,
SIGKILL or SIGSTOP for --hold seconds: the robot is driving when the fault comes; measured
are the time to the first zero /cmd_vel after it (the controller's answer; for the controller
itself, the base's watchdog: the first time the simulated base stands), the time until the
base stands still, and what the navigator said (the goal's result code, or its status). Then
the node is started again (a kill) or thawed (a freeze), and the robot must drive again (a new
goal where the old one ended). Last line: JSON."""
from __future__ import annotations

import argparse
import json
import os
import signal
import threading
import time
from pathlib import Path

NODES = ("camera_node", "odometry_node", "localization_node", "planner_node", "policy_node", "controller_node",
         "navigator_node")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff faults", description=__doc__)
    ap.add_argument("--nodes", default=",".join(NODES), help="comma-separated, in this order")
    ap.add_argument("--faults", default="kill,freeze")
    ap.add_argument("--hold", type=float, default=2.0, help="s from the fault to the restart or thaw")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--models", default="models")
    ap.add_argument("--log", default="out/faults/graph.log", help="every node's output, prefixed by its name")
    ap.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    args = ap.parse_args(argv)
    from glocdiff_ros.tools.cli import sets_or_exit

    extra = sets_or_exit(ap, args.set)
    nodes, faults = [n for n in args.nodes.split(",") if n], [f for f in args.faults.split(",") if f]
    bad = [n for n in nodes if n not in NODES] + [f for f in faults if f not in ("kill", "freeze")]
    if bad:
        ap.error(f"unknown node or fault {', '.join(bad)} (nodes: {', '.join(NODES)}; faults: kill, freeze)")
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry

    from glocdiff_msgs.msg import NavStatus
    from glocdiff_ros.core.settings import project_root
    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.tools.bringup import graph_session, long_episode_graph, node_names, wait_for_graph

    root = project_root()
    world, ep, specs = long_episode_graph(args.seed, root / "out" / "faults" / "world", args.models, extra)
    by_name = {s.name: s for s in specs}
    lock = threading.Lock()
    cmds, speeds, status = [], [], {"state": None, "message": ""}
    state_names = {v: k for k, v in vars(NavStatus).items() if k.isupper() and isinstance(v, int)}

    def on_cmd(msg):
        with lock:
            cmds.append((time.monotonic(), msg.linear.x, msg.angular.z))

    def on_truth(msg):
        with lock:
            speeds.append((time.monotonic(), abs(msg.twist.twist.linear.x) + 0.2 * abs(msg.twist.twist.angular.z)))

    def on_status(msg):
        status["state"], status["message"] = state_names.get(msg.state, str(msg.state)), msg.message

    def moving(since, span=0.5, threshold=0.1):
        with lock:
            recent = [s for t, s in speeds if t >= since]
        return len(recent) > 5 and min(recent[-max(1, int(span * 50)):]) > threshold

    results = []
    Path(args.log).parent.mkdir(parents=True, exist_ok=True)
    with open(args.log, "w") as log, graph_session("glocdiff_faults", out=log) as (graph, node):
        node.create_subscription(Twist, "/cmd_vel", on_cmd, 100)
        node.create_subscription(Odometry, "/sim/ground_truth", on_truth, 100)
        node.create_subscription(NavStatus, "/glocdiff/status", on_status, 10)
        nav = GlocDiffNavigator(node=node)
        goals = [ep.goal, ep.start[:2]]

        def drive(timeout=60.0):
            """Until the robot drives (a new goal when none runs): seconds it took, or None."""
            t0 = sent = time.monotonic()
            while time.monotonic() - t0 < timeout:
                # no goal, an ended one, or one whose server died with it (no result will come)
                if nav._handle is None or nav.is_task_complete(0.0) or time.monotonic() - sent > 15.0:
                    goals.reverse()
                    nav.wait_for_server(10.0)
                    nav.go_to_pose(*goals[0])
                    sent = time.monotonic()
                if moving(time.monotonic() - 1.0):
                    return time.monotonic() - t0
                time.sleep(0.2)
            return None

        try:
            for s in specs:
                graph.start(s)
            wait_for_graph(graph, node, node_names(specs))
            nav.wait_for_server(60)
            for name in nodes:
                for fault in faults:
                    if drive() is None:
                        results.append({"node": name, "fault": fault, "error": "the robot did not drive"})
                        continue
                    pid = graph.procs[name].pid
                    t0 = time.monotonic()
                    os.killpg(pid, signal.SIGKILL if fault == "kill" else signal.SIGSTOP)
                    time.sleep(args.hold)
                    with lock:
                        after_cmds = [(t, v, w) for t, v, w in cmds if t > t0]
                        after_speeds = [(t, s) for t, s in speeds if t > t0]
                    said = (f"goal ended {nav.code_name(nav.get_result().error_code)}" if nav.is_task_complete(0.0)
                            and nav.get_result() is not None else f"status {status['state']}")
                    if fault == "freeze":
                        os.killpg(pid, signal.SIGCONT)
                    else:
                        graph.start(by_name[name])
                    zero = next((t - t0 for t, v, w in after_cmds if v == 0.0 and w == 0.0), None)
                    stood = next((t - t0 for t, s in after_speeds if s < 0.02), None)
                    again = drive(60.0)
                    row = {"node": name, "fault": fault,
                           "cmd_zero_s": None if zero is None else round(zero, 3),
                           "base_stopped_s": None if stood is None else round(stood, 3),
                           "navigator": said, "drives_again_s": None if again is None else round(again, 1)}
                    results.append(row)
                    print(f"{name:18s} {fault:6s} cmd_vel zero {_s(zero)}, base stopped {_s(stood)}, {said}; "
                          f"drives again {'after ' + format(again, '.1f') + ' s' if again is not None else 'NO'}",
                          flush=True)
        finally:
            nav.destroy()
    print(json.dumps({"hold_s": args.hold, "results": results}))
    return 0 if all(r.get("drives_again_s") is not None for r in results) else 1


def _s(seconds):
    return "never" if seconds is None else f"{1e3 * seconds:.0f} ms"


if __name__ == "__main__":
    raise SystemExit(main())
