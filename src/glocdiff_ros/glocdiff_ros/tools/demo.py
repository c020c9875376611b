"""`glocdiff demo`: the main job, end to end on a generated apartment.

Generates a world, starts the node graph (params/demo_graph.yaml) as separate processes on
a private ROS domain with sim time, sends the episode's goal, drives, and reports outcome,
path length, SPL and collisions, with a top-down PNG of the driven path.

Until the policy and its nodes land, the demo drives Loc-A*: the PD controller (core) tracks
the floor-plan path guidance from planner_node, and ground truth stands in for localization.
Furniture the floor plan does not show blocks that path in most episodes: that is the gap
the GlocDiff policy closes.
"""
from __future__ import annotations

import argparse
import math
import os
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[4] if (Path(__file__).resolve().parents[4] / "params").is_dir() else Path.cwd()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff demo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=7, help="world generator seed")
    ap.add_argument("--episode", type=int, default=None, help="episode index (default: first unblocked, else 0)")
    ap.add_argument("--graph", default=str(ROOT / "params" / "demo_graph.yaml"))
    ap.add_argument("--out", default=str(ROOT / "out" / "demo"), help="folder for the world and the PNG")
    ap.add_argument("--timeout", type=float, default=120.0, help="s of sim time")
    ap.add_argument("--rtf", type=float, default=1.0, help="real-time factor of the simulator")
    args = ap.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from glocdiff_msgs.msg import CollisionEvent, PathGuidance
    from glocdiff_msgs.srv import SetGoal
    from glocdiff_ros.core.controller import PDController
    from glocdiff_ros.nodes.common import BackgroundSpinner, msg_to_points, pose_msg_xyyaw, stamp_to_sec
    from glocdiff_ros.sim.topdown import DRIVEN_PATH, draw_world
    from glocdiff_ros.sim.world import WorldConfig, generate_world
    from glocdiff_ros.tools.bringup import DomainLease, ProcessGraph, child_env, load_graph

    out = Path(args.out)
    seed = args.seed
    while True:  # Loc-A* cannot pass furniture: until the policy lands, find an episode it can drive
        world = generate_world(seed, WorldConfig(style="apartment", size=(8.0, 14.0)))
        if args.episode is not None or any(not e.blocked for e in world.episodes) or seed > args.seed + 50:
            break
        seed += 1
    folder = world.save(out / "world")
    if args.episode is None:
        args.episode = next((i for i, e in enumerate(world.episodes) if not e.blocked), 0)
    ep = world.episodes[args.episode]
    print(f"demo: world {world.name} ({world.floorplan.size_m[0]:.1f} x {world.floorplan.size_m[1]:.1f} m, "
          f"{len(world.furniture)} furniture), episode {args.episode}: start ({ep.start[0]:.2f}, {ep.start[1]:.2f}), "
          f"goal ({ep.goal[0]:.2f}, {ep.goal[1]:.2f}), "
          f"shortest {ep.geodesic:.2f} m, floor-plan path {'blocked' if ep.blocked else 'clear'}", flush=True)

    lease = DomainLease()
    specs = load_graph(args.graph, overrides={
        "sim_agv_node": {"world_dir": str(folder), "episode": args.episode, "real_time_factor": args.rtf},
        "planner_node": {"yaml_filename": str(folder / "floorplan.yaml")}})
    graph = ProcessGraph(env=child_env(lease.domain_id))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    node = rclpy.create_node("glocdiff_demo", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = BackgroundSpinner(executor)
    state = {"pose": None, "stamp": None, "guidance": None, "collisions": 0, "trace": []}
    lock = threading.Lock()
    loc_pub = node.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    cmd_pub = node.create_publisher(Twist, "/cmd_vel", 10)

    def on_truth(msg):  # ground truth stands in for localization_node in this demo
        relay = PoseWithCovarianceStamped()
        relay.header = msg.header
        relay.pose.pose = msg.pose.pose
        loc_pub.publish(relay)
        with lock:
            state["pose"], state["stamp"] = pose_msg_xyyaw(msg), stamp_to_sec(msg.header.stamp)
            state["trace"].append(state["pose"][:2])

    def on_guidance(msg):
        with lock:
            state["guidance"] = msg_to_points(msg.points)

    def on_collision(msg):
        with lock:
            state["collisions"] = msg.count

    node.create_subscription(Odometry, "/sim/ground_truth", on_truth, 10)
    node.create_subscription(PathGuidance, "/glocdiff/path_guidance", on_guidance, 10)
    node.create_subscription(CollisionEvent, "/sim/collision", on_collision, 10)
    outcome, code = "TIMEOUT", 1
    try:
        for spec in specs:
            graph.start(spec)
        _wait(lambda: {"sim_agv_node", "planner_node"} <= set(node.get_node_names()) and state["pose"], 60,
              "the graph did not come up", graph)
        client = node.create_client(SetGoal, "/planner/set_goal")
        if not client.wait_for_service(timeout_sec=30):
            raise RuntimeError("planner_node offers no /planner/set_goal")
        req = SetGoal.Request()
        req.goal.header.frame_id = "map"
        req.goal.pose.position.x, req.goal.pose.position.y = ep.goal
        resp = _call(client, req)
        if not resp.accepted:
            raise RuntimeError(f"goal refused: {resp.message}")
        controller = PDController()
        t0 = state["stamp"]
        last = t0
        while True:
            time.sleep(0.05 / max(args.rtf, 0.1))
            with lock:
                pose, now, guidance, collisions = state["pose"], state["stamp"], state["guidance"], state["collisions"]
            if math.dist(pose[:2], ep.goal) <= 0.25:
                outcome, code = "SUCCEEDED", 0
                break
            if now - t0 > args.timeout:
                break
            if guidance is not None and now > last:
                v, w = controller.command(guidance, now - last)
                last = now
                cmd = Twist()
                cmd.linear.x, cmd.angular.z = v, w
                cmd_pub.publish(cmd)
        cmd_pub.publish(Twist())
        trace = np.array(state["trace"])
        driven = float(np.linalg.norm(np.diff(trace, axis=0), axis=1).sum()) if len(trace) > 1 else 0.0
        success = outcome == "SUCCEEDED"
        spl = ep.geodesic / max(driven, ep.geodesic) if success else 0.0
        td = draw_world(world, args.episode)
        td.path(trace, DRIVEN_PATH, 2)
        td.text(["", "", f"driven (red): {driven:.2f} m, {outcome}, SPL {spl:.2f}, {state['collisions']} collisions"])
        png = td.save(out / "demo_path.png")
        print(f"demo: {outcome} in {now - t0:.1f} s sim time | path length {driven:.2f} m | shortest "
              f"{ep.geodesic:.2f} m | SPL {spl:.3f} | collisions {state['collisions']} | PNG {png}", flush=True)
    except KeyboardInterrupt:
        outcome, code = "CANCELED", 130
    except RuntimeError as e:
        print(f"demo: {e}", flush=True)
        code = 1
    finally:
        try:
            cmd_pub.publish(Twist())
        except Exception:  # noqa: BLE001
            pass
        graph.stop_all()
        spinner.stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        lease.release()
    return code


def _wait(cond, timeout, what, graph):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        for name, proc in graph.procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f"{name} exited with code {proc.returncode}:\n{graph.output(name)}")
        time.sleep(0.1)
    raise RuntimeError(what)


def _call(client, req, timeout=30.0):
    done = threading.Event()
    fut = client.call_async(req)
    fut.add_done_callback(lambda _: done.set())
    if not done.wait(timeout):
        raise RuntimeError("service call timed out")
    return fut.result()
