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
