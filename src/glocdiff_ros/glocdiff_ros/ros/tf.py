"""Frames on /tf and /tf_static as REP-105 names them (map -> odom -> base_link -> sensors),
published as tf2_ros does: tf2_msgs/TFMessage, /tf_static latched. Written here rather than
taken from tf2_ros, which the ROS 2 wheels lack; the messages are the real type."""
from __future__ import annotations

from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from glocdiff_ros.core.geometry import quaternion_from_yaw

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def transform(stamp, parent: str, child: str, x: float, y: float, yaw: float, z: float = 0.0) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = float(x), float(y), float(z)
    qx, qy, qz, qw = quaternion_from_yaw(float(yaw))
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = qx, qy, qz, qw
    return t


class TfBroadcaster:
    """Dynamic transforms on /tf."""

    def __init__(self, node):
        self.pub = node.create_publisher(TFMessage, "/tf", TF_QOS)

    def send(self, *transforms: TransformStamped):
        self.pub.publish(TFMessage(transforms=list(transforms)))


class StaticTfBroadcaster:
    """Transforms that never change, on /tf_static, latched: all of them in one message (a late
    subscriber gets the last message only)."""

    def __init__(self, node):
        self.pub = node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        self.transforms: dict = {}

    def send(self, *transforms: TransformStamped):
        for t in transforms:
            self.transforms[t.child_frame_id] = t
        self.pub.publish(TFMessage(transforms=list(self.transforms.values())))
