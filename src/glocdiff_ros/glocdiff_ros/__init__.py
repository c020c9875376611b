"""GlocDiff-ROS: floor-plan-guided visual navigation on ROS 2.

`core/` and `sim/` hold every algorithm and import no rclpy; `nodes/` are thin rclpy
adapters over them; `tools/` is the `glocdiff` command line.
"""
__version__ = "0.1.0"
