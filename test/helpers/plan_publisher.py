"""Test peer: a stand-in for policy_node that publishes a straight plan at 5 Hz, stamped with
its clock (sim time), with policy_node's QoS (liveliness offered), in its own process."""
import numpy as np
from geometry_msgs.msg import Point
from rclpy.node import Node

from glocdiff_msgs.msg import WaypointPlan
from glocdiff_ros.ros.node import run_node
from glocdiff_ros.ros.qos import PLANS_OFFERED


class PlanPublisher(Node):
    def __init__(self):
        super().__init__("plan_publisher")
        self.pub = self.create_publisher(WaypointPlan, "/glocdiff/waypoints", PLANS_OFFERED)
        self.waypoints = [Point(x=float(x), y=0.0) for x in np.arange(1, 33) * 0.045]
        self.create_timer(0.2, self.tick)

    def tick(self):
        plan = WaypointPlan(horizon=32, num_samples=1)
        plan.header.stamp, plan.header.frame_id = self.get_clock().now().to_msg(), "base_link"
        plan.waypoints = self.waypoints
        self.pub.publish(plan)


if __name__ == "__main__":
    raise SystemExit(run_node(PlanPublisher))
