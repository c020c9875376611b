"""The nodes of a graph file in one process on one executor, as a component container runs
them (`glocdiff bringup --one-process`): each node keeps its own name, params files and
parameters (its command line's --ros-args, given to it alone); entries that are commands of
their own (a recorder, a helper) stay separate processes. One process is fewer DDS
participants and no context switches between nodes; the nodes' Python callbacks then share
one interpreter, while the policy's inference and the simulator's loop keep their own threads."""
from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path


def node_class(executable: str):
    """The rclpy Node subclass that glocdiff_ros.nodes.<executable> runs."""
    from rclpy.node import Node

    from glocdiff_ros.core.errors import GlocDiffError

    try:
        module = importlib.import_module(f"glocdiff_ros.nodes.{executable}")
    except ModuleNotFoundError:
        raise GlocDiffError(f"container: no node module glocdiff_ros.nodes.{executable}") from None
    classes = [c for c in vars(module).values()
               if isinstance(c, type) and issubclass(c, Node) and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise GlocDiffError(f"container: glocdiff_ros.nodes.{executable} defines {len(classes)} nodes, not one")
    return classes[0]


def contained(entries) -> list[dict]:
    """The graph entries the container runs: this package's node executables."""
    return [e for e in entries if "executable" in e and e.get("package", "glocdiff_ros") == "glocdiff_ros"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m glocdiff_ros.tools.container", description=__doc__)
    ap.add_argument("graph")
    ap.add_argument("--overrides", default="{}", help="JSON {node: {param: value}}")
    args = ap.parse_args(argv)
    from glocdiff_ros.ros.node import run_nodes
    from glocdiff_ros.tools.bringup import graph_nodes, node_argv

    entries, _ = graph_nodes(args.graph, json.loads(args.overrides))
    factories = []
    for e in contained(entries):
        cls = node_class(e["executable"])
        cli = node_argv(e, Path(args.graph).parent, None, e["where"])
        ros_args = cli[cli.index("--ros-args"):] if "--ros-args" in cli else []
        factories.append(lambda cls=cls, ros_args=ros_args: cls(cli_args=ros_args))
    return run_nodes(factories, sys.argv[:1])


if __name__ == "__main__":
    raise SystemExit(main())
