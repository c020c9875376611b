"""ROS 2 launch file for machines with a full ROS 2 Jazzy install (ros2 launch, launch_ros).

    ros2 launch glocdiff_ros glocdiff.launch.py graph:=/path/to/params/sim_bringup.yaml

Reads the same graph file as `glocdiff bringup` (glocdiff_ros.tools.bringup.graph_nodes), so
both start the same nodes with the same params files. Extra per-node parameters:
    ros2 launch ... graph:=... set:="planner_node.yaml_filename=/maps/office.yaml"
"""
import os

import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from glocdiff_ros.tools.bringup import graph_nodes


def _nodes(context):
    graph = LaunchConfiguration("graph").perform(context)
    overrides = {}
    for item in filter(None, LaunchConfiguration("set").perform(context).split(";")):
        target, value = item.split("=", 1)
        node, param = target.split(".", 1)
        overrides.setdefault(node.strip(), {})[param.strip()] = yaml.safe_load(value)
    entries, _ = graph_nodes(graph, overrides)
    actions = []
    for e in entries:
        if "executable" not in e:
            continue  # `command` entries are supervisor-only helpers
        actions.append(Node(package=e.get("package", "glocdiff_ros"), executable=e["executable"], name=e["name"],
                            parameters=[*e["params"], e["parameters"]],
                            remappings=list((e.get("remappings") or {}).items()),
                            arguments=[str(a) for a in e.get("args", [])], output="screen",
                            emulate_tty=True))
    return actions


def generate_launch_description():
    default = os.path.join(os.environ.get("GLOCDIFF_ROOT", os.getcwd()), "params", "sim_bringup.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("graph", default_value=default, description="graph file (params/<graph>.yaml)"),
        DeclareLaunchArgument("set", default_value="", description="node.param=value;node.param=value"),
        OpaqueFunction(function=_nodes),
    ])
