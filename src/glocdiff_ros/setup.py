"""ament_python package: node executables install into lib/glocdiff_ros so `ros2 run` finds them."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "glocdiff_ros"

# Executable name -> module:function. One entry per node, plus the `glocdiff` CLI.
EXECUTABLES = {
    "glocdiff": "glocdiff_ros.tools.cli:main",
    "planner_node": "glocdiff_ros.nodes.planner_node:main",
    "sim_agv_node": "glocdiff_ros.nodes.sim_agv_node:main",
    "camera_node": "glocdiff_ros.nodes.camera_node:main",
    "odometry_node": "glocdiff_ros.nodes.odometry_node:main",
    "localization_node": "glocdiff_ros.nodes.localization_node:main",
    "policy_node": "glocdiff_ros.nodes.policy_node:main",
    "controller_node": "glocdiff_ros.nodes.controller_node:main",
    "navigator_node": "glocdiff_ros.nodes.navigator_node:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="GlocDiff-ROS developers",
    maintainer_email="glocdiff-ros@example.com",
    description="Floor-plan-guided visual navigation (GlocDiff) on ROS 2",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in EXECUTABLES.items()]},
)
