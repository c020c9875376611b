"""`glocdiff eval --graph`: the benchmark's episodes driven through the deployed graph
(params/sim_bringup.yaml: the MuJoCo AGV, camera, KISS-ICP odometry, localization, planner,
policy, controller and navigator as separate processes on a private ROS domain, sim time),
logging the same per-episode rows as the fast evaluator (marked loop=graph).

Each episode starts a fresh graph on the episode's world and start (KISS-ICP's map and every
node's state begin empty, as on a robot switched on there), sends the goal through the
NavigateToGoal action with the protocol's time limit and goal tolerance, and measures path
length and the final distance on /sim/ground_truth. The simulator runs at `real_time_factor`
(1: the policy's compute time costs the robot what it costs on this CPU)."""
from __future__ import annotations

import math
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from glocdiff_ros.benchmark.episode import EpisodeResult
from glocdiff_ros.benchmark.methods import METHODS, weights_for
from glocdiff_ros.benchmark.runner import episode_row, scene_config, scene_world

# the pose rows the graph can drive: ground truth (localization_node mode ground_truth) and
# KISS-ICP LiDAR odometry anchored at the start (mode odom)
GRAPH_POSES = {"gt": "ground_truth", "lidar": "odom"}


class GraphSceneRunner:
    """A scene_runner for benchmark.runner.run_rows: scenes one after the other, each episode
    through its own graph."""

    def __init__(self, real_time_factor: float = 1.0, graph_file=None, startup_timeout: float = 120.0, out=None,
                 overrides: dict | None = None):
        from glocdiff_ros.core.settings import project_root

        self.rtf = float(real_time_factor)
        self.graph_file = Path(graph_file or project_root() / "params" / "sim_bringup.yaml")
        self.startup_timeout = startup_timeout
        self.out = out                       # where the nodes' output goes (default: discarded)
        self.overrides = overrides or {}     # {node: {param: value}}, over the graph file's (--set)

    def __call__(self, jobs):
        for seed, method, episodes, models, map_yaml, ablations, only, cfg, _world, _params in jobs:
            spec = METHODS[method]
            if spec.kind != "glocdiff" or spec.pose not in GRAPH_POSES or not spec.use_path or spec.ablation:
                raise SystemExit(f"eval --graph: {method} is not a graph the nodes run (the shipped GlocDiff "
                                 f"with pose {' or '.join(GRAPH_POSES)} is)")
            world = scene_world(seed, episodes, map_yaml)
            cfg = scene_config(cfg, seed, map_yaml)
            rows = []
            with tempfile.TemporaryDirectory(prefix="glocdiff_graph_") as tmp:
                folder = world.save(Path(tmp) / "world")
                for i in range(min(episodes, len(world.episodes))):
                    if only is not None and i not in only:
                        continue
                    t0 = time.perf_counter()
                    r = self.episode(world, folder, i, spec, models, ablations, cfg)
                    look = spec.look or self.overrides.get("sim_agv_node", {}).get("look", "plain")
                    rows.append(episode_row(seed, i, method, r, time.perf_counter() - t0, cfg, loop="graph", look=look))
                    rows[-1]["outcome"] = r.outcome
            yield rows

    def episode(self, world, folder, index, spec, models, ablations, cfg) -> EpisodeResult:
        from nav_msgs.msg import Odometry

        from glocdiff_msgs.msg import WaypointPlan
        from glocdiff_ros.navigator_client import GlocDiffNavigator
        from glocdiff_ros.ros.conversions import pose_msg_xyyaw
        from glocdiff_ros.tools.bringup import (GraphError, graph_session, load_graph, merge_overrides, node_names,
                                               wait_for_graph, weights_overrides)

        ep = world.episodes[index]
        model, depth = weights_for(spec, models, ablations)
        overrides = merge_overrides(weights_overrides(model, depth), {
            "sim_agv_node": {"world_dir": str(Path(folder).resolve()), "episode": index,
                             "real_time_factor": self.rtf},
            "planner_node": {"yaml_filename": str((Path(folder) / "floorplan.yaml").resolve())},
            "localization_node": {"mode": GRAPH_POSES[spec.pose], "initial_pose": [float(v) for v in ep.start]},
            "policy_node": {}})
        if spec.selection is not None:
            overrides["policy_node"]["selection"] = spec.selection
        if spec.look is not None:
            overrides["sim_agv_node"]["look"] = spec.look
        if spec.backup_distance is not None:
            overrides["navigator_node"] = {"recovery_backup_distance": float(spec.backup_distance)}
        if spec.seen_marks is not None:
            overrides["planner_node"]["seen_marks"] = bool(spec.seen_marks)
            overrides["policy_node"]["publish_depth"] = bool(spec.seen_marks)
        if spec.map_clearance is not None:
            overrides["policy_node"]["map_clearance"] = bool(spec.map_clearance)
        if spec.map_margin is not None:
            overrides["policy_node"]["map_margin"] = float(spec.map_margin)
        if spec.obstacle_radius is not None:
            overrides["planner_node"]["obstacle_radius"] = float(spec.obstacle_radius)
        if spec.obstacles_seen is not None:
            overrides["planner_node"]["obstacles_seen"] = bool(spec.obstacles_seen)
        for node_name, values in self.overrides.items():
            overrides.setdefault(node_name, {}).update(values)
        specs = load_graph(self.graph_file, overrides=overrides)
        out = self.out or open(os.devnull, "w")
        with graph_session("glocdiff_eval_graph", use_sim_time=True, out=out) as (graph, node):
            trace, latencies, lock = [], [], threading.Lock()

            def on_truth(msg):
                with lock:
                    trace.append(pose_msg_xyyaw(msg))

            def on_plan(msg):
                with lock:
                    latencies.append(float(msg.inference_latency))

            node.create_subscription(Odometry, "/sim/ground_truth", on_truth, 50)
            node.create_subscription(WaypointPlan, "/glocdiff/waypoints", on_plan, 10)
            # the client goes with the node, once graph_session has stopped spinning it (an
            # action client destroyed under a spinning executor breaks its wait set)
            nav = GlocDiffNavigator(node=node)
            for s in specs:
                graph.start(s)
            wait_for_graph(graph, node, node_names(specs), timeout=self.startup_timeout)
            if not nav.wait_for_server(60):
                raise GraphError("navigator_node offers no navigate_to_goal action")
            if not nav.go_to_pose(*ep.goal, goal_tolerance=cfg.goal_tolerance, timeout=cfg.time_limit(ep.geodesic),
                                  max_collisions=cfg.max_collisions):
                raise GraphError("the goal was rejected")
            # the navigator ends the goal at the time limit (sim time); the wall deadline only
            # guards against a graph that stopped its clock
            deadline = time.monotonic() + 3 * cfg.time_limit(ep.geodesic) / self.rtf + 60
            while not nav.is_task_complete(0.5):
                if time.monotonic() > deadline:
                    raise GraphError("no result from navigate_to_goal in time")
                dead = [n for n, p in graph.procs.items() if p.poll() is not None]
                if dead:
                    raise GraphError(f"{', '.join(dead)} died during the episode")
            result = nav.get_result()
            with lock:
                path = np.array([p[:2] for p in trace]) if trace else np.array([ep.start[:2]])
                lat = list(latencies)
        driven = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0
        final = math.dist(path[-1], ep.goal)
        # success as the protocol scores it: the navigator reached the goal and the true pose
        # came within tau_d (to the 2 cm the robot moves between ground-truth messages)
        closest = float(np.min(np.linalg.norm(path - np.asarray(ep.goal), axis=1)))
        return EpisodeResult(success=result.error_code == 0 and closest <= cfg.goal_tolerance + 0.02,
                            path_length=driven, collisions=int(result.collisions), time=float(result.elapsed),
                            geodesic=ep.geodesic, final_distance=final, blocked=ep.blocked,
                            latency_ms=float(np.mean(lat) * 1e3) if lat else 0.0, trace=path[::5],
                            outcome=nav.code_name(result.error_code))
