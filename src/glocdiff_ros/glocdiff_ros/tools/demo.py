"""`glocdiff demo`: the main job, end to end, on a generated apartment.

Generates a world, starts the whole graph (params/sim_bringup.yaml: simulator, camera,
KISS-ICP odometry, localization, planner, policy, controller, navigator) as separate
processes on a private ROS domain with sim time, sends the episode's goal through the
NavigateToGoal action, and reports outcome, path length, SPL and collisions, with a
top-down PNG of the driven path over the floor plan.
"""
from __future__ import annotations

import argparse
import threading
from pathlib import Path

import numpy as np


RECORDED_TOPICS = ("/camera/image_raw", "/glocdiff/image", "/scan", "/odom", "/sim/ground_truth",
                   "/localization/pose", "/glocdiff/path_guidance", "/glocdiff/waypoints", "/cmd_vel",
                   "/glocdiff/status", "/glocdiff/goal", "/floorplan", "/plan", "/sim/collision", "/clock",
                   "/glocdiff/markers", "/glocdiff/obstacles")   # the markers: the bag opens in Foxglove with params/glocdiff.foxglove.json


def recorder_spec(bag_dir, topics=RECORDED_TOPICS):
    """The bag recorder as one more process of the graph (`glocdiff bag record`)."""
    import shutil
    import sys

    from glocdiff_ros.tools.bringup import NodeSpec

    bag_dir = Path(bag_dir)
    if bag_dir.exists():
        shutil.rmtree(bag_dir)
    return NodeSpec("bag_record", [sys.executable, "-m", "glocdiff_ros", "bag", "record", str(bag_dir), *topics,
                                   "--discovery-timeout", "60"])


def main(argv=None) -> int:
    from glocdiff_ros.core.settings import project_root

    root = project_root()
    ap = argparse.ArgumentParser(prog="glocdiff demo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=7, help="world generator seed")
    ap.add_argument("--episode", type=int, default=None, help="episode index (default: the first whose "
                    "floor-plan path furniture blocks: the case the policy is for)")
    ap.add_argument("--graph", default=str(root / "params" / "sim_bringup.yaml"))
    ap.add_argument("--models", default=str(root / "models"))
    ap.add_argument("--model", choices=["rgb", "rgbd"], default="rgb",
                    help="rgb: the shipped RGB model (default); rgbd: the RGB-D model, its depth cue reading "
                    "the simulated depth camera (holes, range limits, noise) through camera_node.depth_topic")
    ap.add_argument("--localization", choices=["odom", "ground_truth"], default="odom",
                    help="odom: KISS-ICP on the simulated LiDAR (default); ground_truth: the simulator's pose")
    ap.add_argument("--out", default=str(root / "out" / "demo"), help="folder for the world and the PNG")
    ap.add_argument("--timeout", type=float, default=150.0, help="s of sim time")
    ap.add_argument("--rtf", type=float, default=1.0, help="real-time factor of the simulator")
    ap.add_argument("--no-bag", action="store_true", help="do not record the run (default: <out>/bag)")
    args = ap.parse_args(argv)

    from nav_msgs.msg import Odometry

    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.ros.conversions import pose_msg_xyyaw
    from glocdiff_ros.sim.topdown import DRIVEN_PATH, draw_world
    from glocdiff_ros.sim.world import WorldConfig, generate_world
    from glocdiff_ros.tools.bringup import (MODEL_FILES, GraphError, graph_session, load_graph, merge_overrides,
                                           node_names, wait_for_graph, weights_overrides)

    models = Path(args.models).resolve()
    for name in MODEL_FILES[args.model]:
        if not (models / name).is_file():
            how = "glocdiff train --input depth" if args.model == "rgbd" else "glocdiff train"
            print(f"demo: {models / name} is missing; `{how}` makes it", flush=True)
            return 2
    out = Path(args.out)
    world = generate_world(args.seed, WorldConfig(style="apartment", size=(8.0, 14.0)))
    folder = world.save(out / "world")
    if args.episode is None:
        args.episode = next((i for i, e in enumerate(world.episodes) if e.blocked), 0)
    ep = world.episodes[args.episode]
    print(f"demo: world {world.name} ({world.floorplan.size_m[0]:.1f} x {world.floorplan.size_m[1]:.1f} m, "
          f"{len(world.furniture)} furniture), episode {args.episode}: start ({ep.start[0]:.2f}, {ep.start[1]:.2f}), "
          f"goal ({ep.goal[0]:.2f}, {ep.goal[1]:.2f}), shortest {ep.geodesic:.2f} m, floor-plan path "
          f"{'blocked by furniture' if ep.blocked else 'clear'}", flush=True)

    model, depth = (models / name for name in MODEL_FILES[args.model])
    specs = load_graph(args.graph, overrides=merge_overrides(weights_overrides(model, depth), {
        "sim_agv_node": {"world_dir": str(folder.resolve()), "episode": args.episode, "real_time_factor": args.rtf},
        "planner_node": {"yaml_filename": str((folder / "floorplan.yaml").resolve())},
        "localization_node": {"mode": args.localization, "initial_pose": [float(v) for v in ep.start]}}))
    code = 1
    with graph_session("glocdiff_demo", use_sim_time=True) as (graph, node):
        trace, lock = [], threading.Lock()

        def on_truth(msg):
            with lock:
                trace.append(pose_msg_xyyaw(msg)[:2])

        node.create_subscription(Odometry, "/sim/ground_truth", on_truth, 10)
        nav = GlocDiffNavigator(node=node)
        try:
            for spec in specs:
                graph.start(spec)
            if not args.no_bag:
                depth_topics = ("/camera/depth/image_raw", "/glocdiff/image_depth") if args.model == "rgbd" else ()
                graph.start(recorder_spec(out / "bag", RECORDED_TOPICS + depth_topics))
            wait_for_graph(graph, node, node_names(specs))
            if not nav.wait_for_server(60):
                raise GraphError("navigator_node offers no navigate_to_goal action")
            if not nav.go_to_pose(*ep.goal, timeout=args.timeout):
                raise GraphError("the goal was rejected")
            last = 0.0
            while not nav.is_task_complete(0.5):
                fb = nav.get_feedback()
                if fb is not None and fb.elapsed - last >= 10.0:
                    last = fb.elapsed
                    print(f"demo: {fb.elapsed:5.1f} s  {fb.distance_remaining:5.2f} m to go  "
                          f"{fb.collisions} collisions", flush=True)
                if any(p.poll() is not None for p in graph.procs.values()):
                    raise GraphError("a node died during the run")
            result = nav.get_result()
            with lock:
                path = np.array(trace)
            driven = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0
            success = result.error_code == 0
            spl = ep.geodesic / max(driven, ep.geodesic) if success else 0.0
            outcome = "SUCCEEDED" if success else f"{nav.code_name(result.error_code)} ({result.error_msg})"
            td = draw_world(world, args.episode)
            td.path(path, DRIVEN_PATH, 2)
            td.text([f"driven (red): {driven:.2f} m, {outcome}, SPL {spl:.2f}, {result.collisions} collisions"])
            png = td.save(out / "demo_path.png")
            print(f"demo: {outcome} in {result.elapsed:.1f} s sim time | path length {driven:.2f} m | shortest "
                  f"{ep.geodesic:.2f} m | SPL {spl:.3f} | collisions {result.collisions} | recoveries "
                  f"{result.recoveries} | PNG {png}" + ("" if args.no_bag else f" | bag {out / 'bag'}"), flush=True)
            code = 0 if success else 1
        except KeyboardInterrupt:
            code = 130
        except GraphError as e:
            print(f"demo: {e}", flush=True)
        finally:
            nav.destroy()
    return code
