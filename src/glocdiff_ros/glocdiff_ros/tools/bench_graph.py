"""`glocdiff bench graph`: latency from a camera frame to the cmd_vel it causes, through the
real graph of separate processes (params/sim_bringup.yaml, 10 Hz camera, ground-truth
localization, real time), and the CPU each node uses. The frame's arrival is timed where
camera_node reads it (/camera/image_raw), the cmd_vel is the first after the waypoint set
made from that frame (stamped with it). From the same run, the policy step as policy_node
times it (WaypointPlan.inference_latency): the graph's latency beyond the step is what the
graph adds (transport, the executors, the processes sharing the cores). Last line: JSON."""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def _cpu_seconds(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench graph", description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0, help="wall seconds measured")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--models", default="models")
    ap.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    ap.add_argument("--one-process", action="store_true", help="the nodes in one process (glocdiff bringup "
                    "--one-process) instead of one each")
    args = ap.parse_args(argv)
    from glocdiff_ros.tools.cli import sets_or_exit

    extra = sets_or_exit(ap, args.set)
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import Image

    from glocdiff_msgs.msg import WaypointPlan
    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.ros.conversions import stamp_to_sec
    from glocdiff_ros.tools.bringup import graph_session, long_episode_graph, node_names, wait_for_graph
    from glocdiff_ros.core.settings import project_root

    root = project_root()
    world, ep, specs = long_episode_graph(args.seed, root / "out" / "bench_graph" / "world", args.models, extra,
                                          one_process=args.one_process)
    frames, lat, pending, steps = {}, [], [], []

    def on_image(msg):
        frames[stamp_to_sec(msg.header.stamp)] = time.perf_counter()

    def on_plan(msg):
        t = stamp_to_sec(msg.header.stamp)
        steps.append(float(msg.inference_latency))
        if t in frames:
            pending.append(frames[t])

    def on_cmd(msg):
        now = time.perf_counter()
        while pending:
            lat.append(now - pending.pop())

    with graph_session("glocdiff_bench_graph", out=open(os.devnull, "w")) as (graph, node):
        node.create_subscription(Image, "/camera/image_raw", on_image, 10)
        node.create_subscription(WaypointPlan, "/glocdiff/waypoints", on_plan, 10)
        node.create_subscription(Twist, "/cmd_vel", on_cmd, 10)
        nav = GlocDiffNavigator(node=node)
        try:
            for s in specs:
                graph.start(s)
            wait_for_graph(graph, node, node_names(specs))
            nav.wait_for_server(60)
            nav.go_to_pose(*ep.goal)
            time.sleep(5.0)                       # warm-up: JIT, first plans
            lat.clear()
            steps.clear()
            cpu0 = {n: _cpu_seconds(p.pid) for n, p in graph.procs.items()}
            t0 = time.perf_counter()
            time.sleep(args.seconds)
            wall = time.perf_counter() - t0
            cpu = {n: round(100 * (_cpu_seconds(p.pid) - cpu0[n]) / wall, 1) for n, p in graph.procs.items()}
        finally:
            nav.destroy()
    ms, step = np.array(lat) * 1e3, np.array(steps) * 1e3
    if len(ms) == 0 or len(step) == 0:
        print("bench graph: no frame reached cmd_vel")
        return 1
    p95, step95 = float(np.percentile(ms, 95)), float(np.percentile(step, 95))
    print(f"frame -> cmd_vel: p50 {np.percentile(ms, 50):.1f} ms, p95 {p95:.1f} ms over {len(ms)} frames in {wall:.0f} s")
    print(f"policy step (inside policy_node): p50 {np.percentile(step, 50):.1f} ms, p95 {step95:.1f} ms over "
          f"{len(step)} plans; frame -> cmd_vel p95 is {p95 / step95:.2f} x the step's p95 "
          f"(target: at most 1.3 x + 25 ms = {1.3 * step95 + 25:.0f} ms: {'met' if p95 <= 1.3 * step95 + 25 else 'missed'})")
    print("CPU per node (% of one core): " + ", ".join(f"{n} {c}" for n, c in cpu.items()))
    print(json.dumps({"latency_p50_ms": round(float(np.percentile(ms, 50)), 1), "latency_p95_ms": round(p95, 1),
                      "step_p50_ms": round(float(np.percentile(step, 50)), 1), "step_p95_ms": round(step95, 1),
                      "frames": int(len(ms)), "plans": int(len(step)), "cpu_percent": cpu}))
    return 0
