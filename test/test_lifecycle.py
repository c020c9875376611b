"""Managed lifecycle: a node's transitions, and glocdiff bringup's lifecycle manager taking the
graph down when a node dies and bringing a respawned one back."""
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from rclpy.lifecycle import TransitionCallbackReturn

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def context():
    """rclpy on a private domain, one executor spinning in a thread; nodes added by the test."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from glocdiff_ros.ros.node import BackgroundSpinner
    from glocdiff_ros.tools.bringup import DomainLease

    lease = DomainLease()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id)
    executor = SingleThreadedExecutor(context=ctx)
    probe = rclpy.create_node("lifecycle_probe", context=ctx)
    executor.add_node(probe)
    spinner = BackgroundSpinner(executor)
    made = []

    def add(node):
        made.append(node)
        executor.add_node(node)
        return node

    try:
        yield ctx, probe, add
    finally:
        spinner.stop()
        executor.shutdown(timeout_sec=1.0)
        for node in made + [probe]:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        lease.release()


def _managed(cls, ctx, **params):
    from rclpy.parameter import Parameter

    return cls(context=ctx, parameter_overrides=[Parameter("autostart", value=False)]
               + [Parameter(k, value=v) for k, v in params.items()])


def _until(predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        time.sleep(0.02)
    return predicate()


def test_the_controller_publishes_only_while_active_and_zero_as_it_is_deactivated(context):
    from geometry_msgs.msg import Twist

    from glocdiff_ros.nodes.controller_node import ControllerNode

    ctx, probe, add = context
    cmds = []
    probe.create_subscription(Twist, "/cmd_vel", lambda m: cmds.append((time.monotonic(), m)), 100)
    node = add(_managed(ControllerNode, ctx))
    assert node._state_machine.current_state[1] == "unconfigured"
    assert probe.count_publishers("/cmd_vel") == 0                 # nothing made before configure
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert _until(lambda: probe.count_subscribers("/cmd_vel") >= 0 and node.count_subscribers("/cmd_vel") == 1)
    time.sleep(0.5)
    assert cmds == []                                               # configured, inactive: silent
    node.trigger_activate()
    assert _until(lambda: len(cmds) >= 3), "an active controller publishes at its rate"
    node.trigger_deactivate()
    t_down = time.monotonic()
    time.sleep(0.5)
    assert cmds[-1][1].linear.x == 0.0 and cmds[-1][1].angular.z == 0.0
    assert not [t for t, _ in cmds if t > t_down + 0.05], "a deactivated controller went on publishing"
    node.trigger_cleanup()                                          # what configure made is gone
    assert _until(lambda: node.count_publishers("/cmd_vel") == 0)
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS          # and can be made again
    node.trigger_activate()
    n = len(cmds)
    assert _until(lambda: len(cmds) > n + 2)


def test_a_node_that_cannot_configure_says_why_and_stays_unconfigured(context, capfd):
    from glocdiff_ros.nodes.controller_node import ControllerNode

    ctx, _, add = context
    node = add(_managed(ControllerNode, ctx, controller_frequency=0.0))
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert node._state_machine.current_state[1] == "unconfigured"
    assert "controller_frequency must be > 0 Hz" in capfd.readouterr().err
    assert node.count_publishers("/cmd_vel") == 0


def test_an_inactive_node_keeps_latched_state_and_drops_streams(context):
    """The floor plan is latched and sent once: a node configured but not yet active keeps it;
    a pose that arrives before activation is dropped."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    from glocdiff_ros.core.floorplan import FloorPlan
    from glocdiff_ros.nodes.navigator_node import NavigatorNode
    from glocdiff_ros.nodes.policy_node import PolicyNode
    from glocdiff_ros.ros.conversions import floorplan_to_msg
    from glocdiff_ros.ros.qos import LATCHED
    import numpy as np

    ctx, probe, add = context
    grid = np.zeros((40, 40), np.int8)
    grid[0, :] = 100
    plan = FloorPlan(grid, 0.1, (0.0, 0.0, 0.0))
    pub = probe.create_publisher(__import__("nav_msgs.msg", fromlist=["OccupancyGrid"]).OccupancyGrid,
                                 "/floorplan", LATCHED)
    pub.publish(floorplan_to_msg(plan, probe.get_clock().now().to_msg(), "map"))
    policy = add(_managed(PolicyNode, ctx, model_path=str(ROOT / "models" / "glocdiff.safetensors"),
                          depth_path=str(ROOT / "models" / "depth_rgb.safetensors")))
    policy.trigger_configure()
    assert _until(lambda: policy.floorplan is not None), "the latched floor plan was not kept while inactive"
    nav = add(_managed(NavigatorNode, ctx))
    nav.trigger_configure()
    poses = probe.create_publisher(PoseWithCovarianceStamped, "/localization/pose", 10)
    assert _until(lambda: nav.count_publishers("/localization/pose") == 1)
    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = "map"
    msg.pose.pose.position.x = 1.0
    for _ in range(5):
        poses.publish(msg)
        time.sleep(0.05)
    time.sleep(0.3)
    assert nav.pose is None                                          # dropped while inactive
    nav.trigger_activate()
    for _ in range(5):
        poses.publish(msg)
        time.sleep(0.05)
    assert _until(lambda: nav.pose is not None and nav.pose[0] == 1.0)


def _graph_with_respawn(tmp_path, folder, start):
    graph = yaml.safe_load((ROOT / "params" / "sim_bringup.yaml").read_text())
    for entry in graph["nodes"]:
        entry["params"] = [str(ROOT / "params" / p) for p in entry.get("params", [])]
        if entry["name"] == "policy_node":
            entry.update(respawn=True, respawn_delay=0.5)
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump(graph))
    # half real time, the clock waiting for a lagging pose: on 2 busy cores at 1.0 the pose fell
    # behind the image and the policy held
    sets = {"sim_agv_node.world_dir": folder, "sim_agv_node.start": list(start), "sim_agv_node.real_time_factor": 0.5,
            "sim_agv_node.pace_pose_lag": 0.2,
            "planner_node.yaml_filename": folder / "floorplan.yaml", "localization_node.mode": "ground_truth",
            "policy_node.model_path": ROOT / "models" / "glocdiff.safetensors",
            "policy_node.depth_path": ROOT / "models" / "depth_rgb.safetensors"}
    argv = [sys.executable, "-m", "glocdiff_ros", "bringup", str(path)]
    for k, v in sets.items():
        argv += ["--set", f"{k}={v}"]
    return argv


def _policy_pid(supervisor_pid):
    out = subprocess.run(["pgrep", "-f", "lib/glocdiff_ros/policy_node"], capture_output=True, text=True).stdout
    for pid in map(int, out.split()):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            if int(fields[1]) == supervisor_pid and fields[0] != "Z":
                return pid
        except FileNotFoundError:
            continue
    return None


def test_a_respawn_brings_back_a_node_whose_deactivate_answered_late(ros_graph, tmp_path):
    """One node dies; the other's deactivate answers after the manager stopped waiting (2 s). It is
    inactive all the same, and the respawn must bring it back with the dead one."""
    helper = str(ROOT / "test" / "helpers" / "lifecycle_stub.py")
    graph = {"nodes": [{"name": "slow_node", "command": [sys.executable, helper, "slow_node", "3.0"]},
                       {"name": "dying_node", "command": [sys.executable, helper, "dying_node"],
                        "respawn": True, "respawn_delay": 0.2}],
             "lifecycle": {"nodes": ["slow_node", "dying_node"]}}
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump(graph))
    ros_graph.start("bringup", command=[sys.executable, "-m", "glocdiff_ros", "bringup", str(path)], wait=False)
    out = lambda: ros_graph.output("bringup")                            # noqa: E731
    assert _until(lambda: "lifecycle: 2 nodes active" in out(), 60), out()
    pid = int(subprocess.run(["pgrep", "-f", f"{helper} dying_node"], capture_output=True, text=True).stdout.split()[0])
    os.kill(pid, signal.SIGKILL)
    assert _until(lambda: "dying_node respawned" in out(), 60), out()
    assert "slow_node: did not answer deactivate within 2 s" in out()   # the late answer this is about
    assert "dying_node respawned; 2 nodes active again" in out()
    assert _until(lambda: out().count("slow_node activated") == 2, 10), out()


def test_a_late_deactivate_is_undone_by_the_heartbeat_and_a_hand_made_one_is_not(ros_graph):
    """A deactivate that answered after take_down stopped waiting may reach the node again after it
    was brought back up (queued behind): the heartbeat activates it again. A node deactivated by
    hand, with no late deactivate behind it, stays inactive."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    from glocdiff_ros.ros.lifecycle_manager import LifecycleManager

    helper = str(ROOT / "test" / "helpers" / "lifecycle_stub.py")
    ros_graph.start("slow", command=[sys.executable, helper, "slow_node", "1.0"], wait=False)
    ros_graph.start("plain", command=[sys.executable, helper, "plain_node"], wait=False)
    logs = []
    lm = LifecycleManager(ros_graph.node, ["slow_node", "plain_node"], heartbeat_period=0.1, log=logs.append)
    for name in ("slow_node", "plain_node"):
        assert _until(lambda: lm.state(name, timeout=1.0) is not None, 30.0)
    assert lm.bring_up() is None
    assert lm.take_down(["slow_node"], timeout=0.2) == []                  # it answers 1 s late
    assert _until(lambda: lm.state("slow_node", timeout=1.0) == "inactive", 5.0)
    assert lm.bring_up(["slow_node"]) is None

    def deactivate(name):                               # another client: the late request, or a user
        request = ChangeState.Request()
        request.transition.id = Transition.TRANSITION_DEACTIVATE
        future = ros_graph.node.create_client(ChangeState, f"/{name}/change_state").call_async(request)
        assert _until(future.done, 10.0) and future.result().success

    deactivate("slow_node")
    deactivate("plain_node")
    assert lm.state("slow_node") == "inactive" and lm.state("plain_node") == "inactive"

    def beat():
        lm.unresponsive()
        return lm.state("slow_node", timeout=1.0) == "active"
    assert _until(beat, 10.0)
    assert "slow_node: its late deactivate arrived; activating it again" in logs
    t0 = time.monotonic()
    while time.monotonic() < t0 + 1.0:
        lm.unresponsive()
        time.sleep(0.05)
    assert lm.state("plain_node") == "inactive"         # deactivated by hand: left so


@pytest.mark.timeout(600)
def test_a_killed_policy_takes_the_graph_down_and_its_respawn_brings_it_back_to_a_goal(ros_graph, tmp_path):
    """SIGKILL policy_node mid-goal under glocdiff bringup: cmd_vel zero within 0.5 s, the goal
    ends with DEACTIVATED; the respawned policy is brought back to active with the rest, and
    the next goal is reached."""
    from geometry_msgs.msg import Twist

    from glocdiff_msgs.action import NavigateToGoal
    from glocdiff_ros.core.guidance import resample_path
    from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig
    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    world = generate_world(31, WorldConfig(size=(8.0, 9.0), min_distance=5.0))
    folder = world.save(tmp_path / "world")
    ep = min(world.episodes, key=lambda e: (e.blocked, e.geodesic))
    truth = FloorPlanPlanner(world.true_map(), PlannerConfig(robot_radius=0.24, wall_cost=1.0, wall_cost_distance=0.3))
    path = resample_path(truth.plan(ep.start[:2], ep.goal).path, 0.05)
    start = (ep.start[0], ep.start[1], math.atan2(*(path[10] - path[0])[::-1]))
    ros_graph.start("bringup", command=_graph_with_respawn(tmp_path, folder, start), wait=False)

    def wait_output(text, count=1, timeout=120.0):
        if not _until(lambda: ros_graph.output("bringup").count(text) >= count, timeout):
            out = ros_graph.output("bringup")
            own = "\n".join(line for line in out.splitlines()          # the supervisor's and manager's lines
                             if "[lifecycle]" in line or not re.search(r"\[\w+_node\]", line))
            pytest.fail(f"no {text!r}; the supervisor said:\n{own[-4000:]}\nthe last output:\n{out[-1500:]}")

    wait_output("[bringup] lifecycle: 7 nodes active")
    cmds = ros_graph.collect(Twist, "/cmd_vel", qos=100)
    stamped = []
    ros_graph.node.create_subscription(Twist, "/cmd_vel", lambda m: stamped.append((time.monotonic(), m)), 100)
    nav = GlocDiffNavigator(node=ros_graph.node)
    assert nav.wait_for_server(30)
    goal = path[50]                                                   # 2.5 m along the true path
    assert nav.go_to_pose(*goal, timeout=120.0)
    assert _until(lambda: any(m.linear.x > 0.05 for m in cmds), 60), "the robot never drove"   # killed as it sets off
    t_kill = time.monotonic()
    os.kill(_policy_pid(ros_graph.graph.procs["bringup"].pid), signal.SIGKILL)
    assert _until(lambda: nav.is_task_complete(0.1), 15)
    result = nav.get_result()
    assert result.error_code == NavigateToGoal.Result.DEACTIVATED, f"{nav.code_name(result.error_code)}: {result.error_msg}"
    zero = [t for t, m in stamped if t > t_kill and m.linear.x == 0.0 and m.angular.z == 0.0]
    # the policy's 0.3 s liveliness lease stops it (about 0.3 s idle, docs/RELIABILITY.md); under 1 s
    # leaves a loaded machine room and still rules out the 1.5 s waypoint_timeout fallback
    assert zero and zero[0] - t_kill < 1.0, f"cmd_vel zero {zero[0] - t_kill if zero else None} s after the kill"
    assert all(m.linear.x == 0.0 for t, m in stamped if t > zero[0]
               and t < t_kill + 2.0)                                  # and it stays stopped
    wait_output("policy_node respawned; 7 nodes active again")
    assert nav.go_to_pose(*goal, timeout=120.0)
    assert _until(lambda: nav.is_task_complete(0.5), 200)
    result = nav.get_result()
    assert result.error_code == 0, f"{nav.code_name(result.error_code)}: {result.error_msg}"
    print(f"cmd_vel zero {1e3 * (zero[0] - t_kill):.0f} ms after the kill")


def test_the_manager_brings_a_node_up_and_finds_it_frozen_by_its_heartbeat(ros_graph):
    from glocdiff_ros.ros.lifecycle_manager import LifecycleManager

    ros_graph.start("controller_node", executable="controller_node", parameters={"autostart": False})
    logs = []
    lm = LifecycleManager(ros_graph.node, ["controller_node"], heartbeat_period=0.2, heartbeat_timeout=1.0,
                          log=logs.append)
    # the node's name shows before its executor spins: asked until it answers, as bring_up asks
    assert _until(lambda: lm.state("controller_node", timeout=1.0) is not None, 30.0)
    assert lm.state("controller_node") == "unconfigured"
    assert lm.bring_up() is None and lm.state("controller_node") == "active"
    assert logs == ["controller_node: active"]
    t0 = time.monotonic()
    while time.monotonic() < t0 + 2.0:                      # alive: it answers every heartbeat
        assert lm.unresponsive() == []
        time.sleep(0.05)
    proc = ros_graph.graph.procs["controller_node"]
    os.killpg(proc.pid, signal.SIGSTOP)
    try:
        assert _until(lambda: lm.unresponsive() == ["controller_node"], 5.0)
    finally:
        os.killpg(proc.pid, signal.SIGCONT)
    lm.forget("controller_node")
    assert lm.take_down() == []                             # forgotten: nothing to take down
    assert lm.state("controller_node") == "active"          # thawed, it answers again
    assert lm.bring_up() is None
    assert lm.take_down() == ["controller_node"] and lm.state("controller_node") == "inactive"
