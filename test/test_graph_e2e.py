"""The whole graph with the shipped model, separate processes, sim time."""
import math
import time
from pathlib import Path

import numpy as np
import pytest

from glocdiff_msgs.msg import WaypointPlan
from glocdiff_ros.navigator_client import GlocDiffNavigator
from glocdiff_ros.sim.world import WorldConfig, generate_world
from glocdiff_ros.tools.bringup import load_graph

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


REPLAYED = ("/glocdiff/image", "/localization/pose", "/glocdiff/path_guidance", "/glocdiff/goal",
            "/glocdiff/status", "/floorplan", "/clock")     # what policy_node reads (and the clock)


def _start_graph(g, folder, episode, skip=(), localization="ground_truth", extra=None, start=None):
    ep_start = start or __import__("glocdiff_ros.sim.world", fromlist=["World"]).World.load(folder).episodes[episode].start
    # the simulator at half real time, its clock waiting for a pose more than 0.2 s behind: on 2
    # busy cores at 1.0 the pose fell 0.5-0.7 s (sim) behind the image and the policy held;
    # behaviour in sim time is the same, the nodes get the CPU they need
    overrides = {"sim_agv_node": {"world_dir": str(folder), "episode": episode, "real_time_factor": 0.5,
                                  "pace_pose_lag": 0.2,
                                  "start": [float(v) for v in ep_start]},
                 "planner_node": {"yaml_filename": str(folder / "floorplan.yaml")},
                 "localization_node": {"mode": localization, "initial_pose": [float(v) for v in ep_start]},
                 "policy_node": {"model_path": str(ROOT / "models" / "glocdiff.safetensors"),
                                 "depth_path": str(ROOT / "models" / "depth_rgb.safetensors")}}
    for k, v in (extra or {}).items():
        overrides.setdefault(k, {}).update(v)
    specs = [s for s in load_graph(ROOT / "params" / "sim_bringup.yaml", overrides) if s.name not in skip]
    for spec in specs:
        g.graph.start(spec)
    for spec in specs:
        g.wait_for_node(spec.name, timeout=60, process=spec.name)
    return {s.name: s for s in specs}


@pytest.mark.timeout(720)
def test_whole_graph_reaches_a_goal_its_bag_opens_in_rosbags_and_replays_to_the_same_waypoints(ros_graph, tmp_path):
    from glocdiff_ros.tools.demo import recorder_spec

    world = generate_world(31, WorldConfig(size=(8.0, 9.0), min_distance=5.0))
    folder = world.save(tmp_path / "world")
    # the graph is under test here, not the policy's skill (the benchmark measures that): the
    # shortest episode, one whose floor-plan path no furniture blocks where there is one
    episode = min(range(len(world.episodes)), key=lambda i: (world.episodes[i].blocked, world.episodes[i].geodesic))
    # a goal 2.5 m along that episode's true shortest path: a short drive that still needs the
    # whole pipeline (camera, ICP-free ground-truth pose, planner, policy, controller, navigator)
    from glocdiff_ros.core.guidance import resample_path
    from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig

    ep = world.episodes[episode]
    truth = FloorPlanPlanner(world.true_map(), PlannerConfig(robot_radius=0.24, wall_cost=1.0, wall_cost_distance=0.3))
    path = resample_path(truth.plan(ep.start[:2], ep.goal).path, 0.05)
    goal = path[50]
    # facing along the path: a start facing away makes the policy dither between turning left
    # and right (a skill the benchmark measures; here it would only make the test flaky)
    start = (ep.start[0], ep.start[1], math.atan2(*(path[10] - path[0])[::-1]))
    specs = _start_graph(ros_graph, folder, episode, start=start)
    ros_graph.graph.start(recorder_spec(tmp_path / "bag"))      # what the demo records
    deadline = time.monotonic() + 60                             # recording before the goal is sent
    while time.monotonic() < deadline and not all(f"bag record: {t} [" in ros_graph.output("bag_record")
                                                  for t in REPLAYED):
        time.sleep(0.1)
    nav = GlocDiffNavigator(node=ros_graph.node)
    assert nav.wait_for_server(30)
    assert nav.go_to_pose(*goal, timeout=90.0)
    deadline = time.monotonic() + 150
    while not nav.is_task_complete(0.5) and time.monotonic() < deadline:
        pass
    result = nav.get_result()
    assert result is not None, "no result"
    assert result.error_code == 0, f"{nav.code_name(result.error_code)}: {result.error_msg}"
    assert result.final_distance <= 0.25
    assert result.path_length >= math.dist(start[:2], goal) - 0.3
    ros_graph.stop("bag_record")                                 # SIGINT: the recorder closes the bag
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    from rosbags.typesys import get_types_from_msg
    from glocdiff_ros.bag import message_definition

    for name in ("WaypointPlan", "PathGuidance"):
        store.register(get_types_from_msg(message_definition(f"glocdiff_msgs/msg/{name}").split("=" * 80)[0],
                                          f"glocdiff_msgs/msg/{name}"))

    def stamps_of(reader, topics, topic, msgtype):
        return {(m.header.stamp.sec, m.header.stamp.nanosec) for m in
                (store.deserialize_cdr(raw, msgtype) for _, _, raw in reader.messages(connections=[topics[topic]]))}

    with Reader(tmp_path / "bag") as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {"/camera/image_raw", "/cmd_vel", "/glocdiff/waypoints", "/sim/ground_truth"} <= set(topics)
        plans = [store.deserialize_cdr(raw, "glocdiff_msgs/msg/WaypointPlan")
                 for _, _, raw in reader.messages(connections=[topics["/glocdiff/waypoints"]])]
        # the inputs the bag holds: a plan can be made from exact inputs only where both exist
        pose_stamps = stamps_of(reader, topics, "/localization/pose", "geometry_msgs/msg/PoseWithCovarianceStamped")
        guidance_stamps = stamps_of(reader, topics, "/glocdiff/path_guidance", "glocdiff_msgs/msg/PathGuidance")
    # nothing lost: every pose and guidance a live plan was made from is in the bag
    lost = [(p.header.stamp.sec, p.header.stamp.nanosec) for p in plans
            if (p.pose_stamp.sec, p.pose_stamp.nanosec) not in pose_stamps
            or (p.guidance_stamp.sec, p.guidance_stamp.nanosec) not in guidance_stamps]
    assert not lost, f"{len(lost)} live plans were made from inputs the bag lacks: {lost[:10]}"
    assert len(plans) > 5 and plans[0].num_samples == 8 and len(plans[0].waypoints) == 32
    # the bag replayed into a fresh policy_node in replay mode (the rest of the graph gone): each
    # recorded plan is remade from the inputs its stamps name, with no waiting: the same waypoints
    for name in list(ros_graph.graph.procs):
        ros_graph.stop(name)
    from glocdiff_ros.tools.bringup import NodeSpec

    ros_graph.graph.start(NodeSpec("policy_replay", [*specs["policy_node"].argv, "-p",
                                                     "replay_plans_topic:=/glocdiff/recorded_waypoints"]))
    ros_graph.wait_for_node("policy_node", timeout=60, process="policy_replay")
    replayed = ros_graph.collect(WaypointPlan, "/glocdiff/waypoints", qos=50)
    import sys

    code, out = ros_graph.run_to_exit("bag_play", timeout=300, command=[
        sys.executable, "-m", "glocdiff_ros", "bag", "play", str(tmp_path / "bag"), "--topics", *REPLAYED,
        "/glocdiff/waypoints", "--remap", "/glocdiff/waypoints:=/glocdiff/recorded_waypoints",
        "--wait-subscribers", "10", "--rate", "2"])
    assert code == 0, out
    live = {(p.header.stamp.sec, p.header.stamp.nanosec): p for p in plans}
    deadline, seen, quiet_since = time.monotonic() + 120, 0, time.monotonic()
    while time.monotonic() < deadline and len(replayed) < len(live) and time.monotonic() - quiet_since < 10.0:
        if len(replayed) != seen:
            seen, quiet_since = len(replayed), time.monotonic()
        time.sleep(0.1)
    again = {(p.header.stamp.sec, p.header.stamp.nanosec): p for p in replayed}

    def stamps(p):
        return [(s.sec, s.nanosec) for s in p.context_stamps]

    # every live plan was made from inputs the bag holds (checked above): every one is remade,
    # from the same recorded inputs, to the bit
    assert sorted(again) == sorted(live), f"live only: {sorted(set(live) - set(again))[:10]}"
    for k, p in again.items():
        assert stamps(p) == stamps(live[k]) and len(stamps(p)) == 5
        assert np.array_equal(np.array([(q.x, q.y) for q in p.samples]),
                              np.array([(q.x, q.y) for q in live[k].samples])), k
        assert p.chosen_index == live[k].chosen_index
    # and `glocdiff bag eval` remakes them the same way, offline
    code, out = ros_graph.run_to_exit("bag_eval", timeout=300, command=[
        sys.executable, "-m", "glocdiff_ros", "bag", "eval", str(tmp_path / "bag"), "--models", str(ROOT / "models")])
    assert code == 0, out
    import json

    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["live_plans"] == len(live) and summary["remade"] == len(live)
    assert summary["identical"] == len(live), summary
    print(f"replay: {len(live)} live plans, all remade to the bit by policy_node and by bag eval")
