"""QoS presets, named for what they carry."""
from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

# the newest value for late joiners too: /floorplan, /glocdiff/goal (as map_server latches /map)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
# only the newest sample matters and a lost one is replaced by the next: camera frames
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
# every message matters and bursts come (guidance on every pose at 50 Hz): a second of history
STREAM = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


# /glocdiff/waypoints: policy_node offers liveliness with this lease, so that a subscriber
# that asks for it (controller_node, navigator_node) hears within its own lease when the
# policy's process is gone or frozen, whatever its plans' timing
PLAN_LEASE_OFFERED = 0.2    # s
PLANS_OFFERED = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.AUTOMATIC,
                           liveliness_lease_duration=Duration(seconds=PLAN_LEASE_OFFERED))


def plans_watched(lease_s: float) -> QoSProfile:
    """A subscription to plans that asks its publisher to be alive every lease_s seconds (0:
    asks nothing, so that any publisher matches, e.g. a bag player with default QoS)."""
    return watched(lease_s, depth=5)


# /localization/pose and /glocdiff/status offer the same lease: controller_node stops the robot
# when the localization or the navigator is gone or frozen, as it does for the policy. A
# reliable writer keeps only its last `depth` samples for a reader that has not taken them: 50
# is a second of poses at 50 Hz, so that a recorder stalled that long still gets every pose a
# plan was made from
ALIVE_OFFERED = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.AUTOMATIC,
                           liveliness_lease_duration=Duration(seconds=PLAN_LEASE_OFFERED))


def check_lease(node_name: str, name: str, lease_s: float):
    """A lease the publishers cannot keep matches none of them: refused by name."""
    from glocdiff_ros.core.errors import GlocDiffError

    if 0 < lease_s < PLAN_LEASE_OFFERED:
        raise GlocDiffError(f"{node_name}: {name} {lease_s} s is shorter than the {PLAN_LEASE_OFFERED} s lease "
                            "its publishers offer, so it would match none (0: not watched)")


def watched(lease_s: float, depth: int = 10) -> QoSProfile:
    """A reliable subscription that asks its publisher to be alive every lease_s seconds (0:
    asks nothing). A subscriber that asks matches only publishers that offer a lease at least
    as short: a bag player's default QoS does not."""
    if lease_s <= 0:
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=lease_s))


def publisher_ids(node, topic: str):
    """The `publishers` of a core.liveness.PublisherLiveness for a node's topic: (endpoint GID,
    node's full name) of each."""
    def endpoints():
        return [(bytes(i.endpoint_gid), f"{i.node_namespace.rstrip('/')}/{i.node_name}")
                for i in node.get_publishers_info_by_topic(topic)]

    return endpoints
