"""The supervisor's shutdown paths: a failing node, Ctrl-C/SIGTERM, an exit_on_done node."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from glocdiff_ros.tools.bringup import GraphError, graph_nodes, load_graph

HELPERS = Path(__file__).resolve().parent / "helpers"


def _graph(tmp_path, nodes):
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump({"nodes": nodes}))
    return path


def _sleeper(name, *args, **extra):
    return {"name": name, "command": [sys.executable, str(HELPERS / "sleeper.py"), *args], **extra}


def _bringup(graph_path):
    return subprocess.Popen([sys.executable, "-m", "glocdiff_ros", "bringup", str(graph_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _pids_alive(pids):
    alive = []
    for pid in pids:
        try:
            os.kill(pid, 0)
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split()[2] != "Z":
                    alive.append(pid)
        except (ProcessLookupError, FileNotFoundError):
            pass
    return alive


def _children(pid):
    out = subprocess.run(["pgrep", "-f", str(HELPERS / "sleeper.py")], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def test_node_exiting_nonzero_stops_the_graph_and_returns_its_code(tmp_path):
    g = _graph(tmp_path, [_sleeper("steady", "forever"), _sleeper("failing", "exit", "3")])
    proc = _bringup(g)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 3
    assert "[failing]" in out and "sleeper exit up" in out
    assert "failing exited with code 3" in out
    assert "sleeper interrupted" in out  # the steady node got SIGINT, not a kill
    assert not _children(proc.pid)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_node_cleanly(tmp_path, sig):
    g = _graph(tmp_path, [_sleeper("a", "forever"), _sleeper("b", "forever")])
    proc = _bringup(g)
    deadline = time.monotonic() + 20
    seen = ""
    while time.monotonic() < deadline and seen.count("up") < 2:
        seen += proc.stdout.readline()
    pids = _children(proc.pid)
    assert len(pids) == 2
    os.kill(proc.pid, sig)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0
    assert out.count("sleeper interrupted") == 2
    assert not _pids_alive(pids)


def test_stop_all_interrupts_each_node_once_so_a_slow_shutdown_runs_to_the_end(monkeypatch):
    """A second SIGINT during a node's shutdown would cut it short (a KeyboardInterrupt in its
    cleanup). The sends are spaced so that each lands after the last was handled."""
    import io

    from glocdiff_ros.tools import bringup

    sent, real_killpg = [], os.killpg

    def spaced_killpg(pid, sig):
        real_killpg(pid, sig)
        sent.append((pid, sig))
        if sig == signal.SIGINT:
            time.sleep(0.3)

    graph = bringup.ProcessGraph(env=bringup.child_env(), out=io.StringIO())
    for name in ("a", "b"):
        graph.start(bringup.NodeSpec(name, _sleeper(name, "slow-shutdown")["command"]))
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and sum("up" in "".join(v) for v in graph.lines.values()) < 2:
        time.sleep(0.05)
    monkeypatch.setattr(bringup.os, "killpg", spaced_killpg)
    graph.stop_all(timeout=10.0)
    for name in ("a", "b"):
        out = "".join(graph.lines[name])
        assert "sleeper shut down" in out and "KeyboardInterrupt" not in out, f"{name}: {out}"
        assert sum(1 for pid, sig in sent if pid == graph.procs[name].pid and sig == signal.SIGINT) == 1


def test_node_ignoring_sigint_is_killed_and_nothing_is_left(tmp_path):
    g = _graph(tmp_path, [_sleeper("stubborn", "stubborn"), _sleeper("failing", "exit", "4", "1.0")])
    proc = _bringup(g)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 4
    assert not _children(proc.pid)


def test_exit_on_done_node_ends_the_graph_with_success(tmp_path):
    g = _graph(tmp_path, [_sleeper("steady", "forever"), _sleeper("client", "exit", "0", exit_on_done=True)])
    proc = _bringup(g)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0
    assert "client finished" in out


def test_a_killed_node_with_respawn_is_started_again_and_the_graph_keeps_running(tmp_path):
    g = _graph(tmp_path, [_sleeper("steady", "forever"),
                          _sleeper("policy", "forever", "respawned", respawn=True, respawn_delay=0.2)])
    proc = _bringup(g)

    def read_until(text, count):
        seen, deadline = "", time.monotonic() + 20
        while time.monotonic() < deadline and seen.count(text) < count:
            seen += proc.stdout.readline()
        return seen

    seen = read_until("forever up", 2)
    tagged = [p for p in _children(proc.pid) if "respawned" in open(f"/proc/{p}/cmdline").read()]
    assert len(tagged) == 1
    os.kill(tagged[0], signal.SIGKILL)
    seen += read_until("forever up", 1)                           # the same node, a new process
    again = [p for p in _children(proc.pid) if "respawned" in open(f"/proc/{p}/cmdline").read()]
    os.kill(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert "policy exited with code -9; respawning in 0.2 s" in seen
    assert len(again) == 1 and again != tagged, (seen, again, tagged)
    assert proc.returncode == 0 and (seen + out).count("sleeper interrupted") == 2   # both stopped cleanly


def test_graph_errors_name_the_file_and_the_entry(tmp_path):
    with pytest.raises(GraphError, match="graph file not found"):
        load_graph(tmp_path / "missing.yaml")
    bad = _graph(tmp_path, [{"name": "x", "executable": "no_such_node"}])
    with pytest.raises(GraphError, match="no_such_node"):
        load_graph(bad)
    missing_params = _graph(tmp_path, [{"name": "x", "command": ["true"], "params": ["nope.yaml"]}])
    with pytest.raises(GraphError, match=r"nodes\[0\].*params file not found"):
        load_graph(missing_params)
    dup = _graph(tmp_path, [{"name": "x", "command": ["true"]}, {"name": "x", "command": ["true"]}])
    with pytest.raises(GraphError, match="duplicate node name"):
        load_graph(dup)


def test_a_graph_file_with_unknown_keys_is_refused_before_anything_starts(tmp_path):
    marker = tmp_path / "ran"
    typo = _graph(tmp_path, [{"name": "x", "command": ["touch", str(marker)], "parameter": {"a": 1}}])
    with pytest.raises(GraphError, match=r"nodes\[0\] \(x\): unknown key 'parameter' \(did you mean 'parameters'\?\)"):
        load_graph(typo)
    doc = tmp_path / "top.yaml"
    doc.write_text("nodes: [{name: x, command: [touch, %s]}]\nuse_sim_tme: true\n" % marker)
    with pytest.raises(GraphError, match="unknown key 'use_sim_tme' \\(did you mean 'use_sim_time'\\?\\)"):
        load_graph(doc)
    cli = subprocess.run([sys.executable, "-m", "glocdiff_ros", "bringup", str(doc)], capture_output=True, text=True,
                         timeout=60)
    assert cli.returncode == 2 and "unknown key 'use_sim_tme'" in cli.stderr and "Traceback" not in cli.stderr
    assert not marker.exists()                     # nothing was started


def test_params_and_inline_parameters_become_ros_args(tmp_path):
    (tmp_path / "p.yaml").write_text("planner_node:\n  ros__parameters:\n    publish_rate: 5.0\n")
    g = tmp_path / "graph.yaml"
    g.write_text(yaml.safe_dump({"use_sim_time": True, "nodes": [
        {"name": "planner_node", "executable": "planner_node", "params": ["p.yaml"],
         "parameters": {"yaml_filename": "/x/map.yaml", "robot_radius": 0.2}}]}))
    (spec,) = load_graph(g, overrides={"planner_node": {"publish_rate": 2.0}})
    assert spec.argv[0].endswith("lib/glocdiff_ros/planner_node")
    args = spec.argv[spec.argv.index("--ros-args") + 1:]
    assert ["--params-file", str(tmp_path / "p.yaml")] == args[:2]
    assert "yaml_filename:=/x/map.yaml" in args and "robot_radius:=0.2" in args
    assert "publish_rate:=2.0" in args and "use_sim_time:=true" in args
    assert "__node:=planner_node" in args


def test_the_lifecycle_section_is_checked_and_only_its_nodes_start_unconfigured(tmp_path):
    def graph(lifecycle):
        return _write(tmp_path, {"nodes": [{"name": "planner_node", "executable": "planner_node"},
                                           {"name": "policy_node", "executable": "policy_node"}],
                                 "lifecycle": lifecycle})

    with pytest.raises(GraphError, match="lifecycle: 'camera_node' is not a node of the graph"):
        load_graph(graph({"nodes": ["planner_node", "camera_node"]}))
    with pytest.raises(GraphError, match="lifecycle: unknown key 'bond_timeout'"):
        load_graph(graph({"nodes": ["planner_node"], "bond_timeout": 4.0}))
    with pytest.raises(GraphError, match="heartbeat_timeout must be a number > 0"):
        load_graph(graph({"nodes": ["planner_node"], "heartbeat_timeout": 0}))
    g = graph({"nodes": ["policy_node"]})
    managed = {s.name: s for s in load_graph(g, manage=True)}
    assert managed["policy_node"].managed and "autostart:=false" in managed["policy_node"].argv
    assert not managed["planner_node"].managed and "autostart:=false" not in managed["planner_node"].argv
    # without a manager (tests, benchmarks, the container) every node brings itself up
    assert not any("autostart:=false" in s.argv for s in load_graph(g))
    assert not any("autostart:=false" in s.argv for s in load_graph(g, manage=True, one_process=True))


def _write(tmp_path, doc):
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("graph", ["sim_bringup.yaml", "robot_bringup.yaml"])
def test_every_node_of_a_shipped_graph_hears_the_same_collisions(graph):
    """navigator_node counts collisions and planner_node marks them: both on one topic."""
    root = Path(__file__).resolve().parents[1] / "params"
    entries, _ = graph_nodes(root / graph)
    topics = {}
    for e in entries:
        topic = e["parameters"].get("collision_topic")
        for f in e["params"]:
            node_params = (yaml.safe_load(Path(f).read_text()) or {}).get(e["name"], {}).get("ros__parameters", {})
            topic = e["parameters"].get("collision_topic", node_params.get("collision_topic", topic))
        if topic is not None:
            topics[e["name"]] = topic
    assert {"navigator_node", "planner_node"} <= set(topics), topics
    assert len(set(topics.values())) == 1, topics


@pytest.mark.ros
def test_one_process_runs_each_node_with_its_own_parameters(ros_graph, tmp_path):
    """--one-process: the package's nodes in one container process, each with its params
    files and inline parameters, none leaking into another node; commands stay processes."""
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from glocdiff_ros.core.floorplan import save_floorplan
    from glocdiff_ros.tools.bringup import NodeSpec, node_names
    from worlds import three_rooms

    yaml_path = save_floorplan(three_rooms(), tmp_path / "plan.yaml")
    params = Path(__file__).resolve().parents[1] / "params"
    g = _graph(tmp_path, [
        {"name": "planner_node", "executable": "planner_node", "params": [str(params / "planner.yaml")],
         "parameters": {"yaml_filename": str(yaml_path), "frame_id": "floor"}},
        {"name": "localization_node", "executable": "localization_node",
         "params": [str(params / "localization.yaml")], "parameters": {"mode": "ground_truth"}},
        _sleeper("helper", "forever")])
    specs = load_graph(g, one_process=True)
    assert [s.name for s in specs] == ["container", "helper"]
    assert node_names(specs) == ["planner_node", "localization_node", "helper"]
    for s in specs:
        ros_graph.graph.start(NodeSpec(s.name, s.argv))
    for name in ("planner_node", "localization_node"):
        ros_graph.wait_for_node(name, timeout=60, process="container")
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    grid = ros_graph.wait_for_message(OccupancyGrid, "/floorplan", timeout=20, qos=latched)
    assert grid.header.frame_id == "floor" and (grid.info.width, grid.info.height) == (60, 40)
    from rcl_interfaces.srv import GetParameters

    client = ros_graph.node.create_client(GetParameters, "/localization_node/get_parameters")
    assert client.wait_for_service(timeout_sec=10)
    fut = client.call_async(GetParameters.Request(names=["frame_id", "mode"]))
    deadline = time.monotonic() + 10
    while not fut.done() and time.monotonic() < deadline:
        time.sleep(0.05)
    frame_id, mode = (v.string_value for v in fut.result().values)
    assert (frame_id, mode) == ("map", "ground_truth")          # the planner's frame_id stayed the planner's
    assert ros_graph.graph.procs["container"].poll() is None
