"""What policy_node shows in RViz and Foxglove: the K sampled trajectories, the chosen one and
the floor-plan guidance, as a visualization_msgs/MarkerArray in the map frame."""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from glocdiff_ros.core.geometry import agent_to_world

# (namespace, line width m, colour RGBA)
SAMPLES = ("samples", 0.01, (0.6, 0.6, 0.6, 0.6))
CHOSEN = ("chosen", 0.035, (0.1, 0.8, 0.2, 1.0))
GUIDANCE = ("guidance", 0.02, (0.2, 0.4, 1.0, 0.9))
LIFETIME_S = 1.0    # a marker not renewed within a second disappears: no stale plan on screen


def _strip(ns, ident, width, rgba, xy_map, stamp, frame_id) -> Marker:
    m = Marker(ns=ns, id=int(ident), type=Marker.LINE_STRIP, action=Marker.ADD)
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.pose.orientation.w = 1.0
    m.scale.x = float(width)
    m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
    m.lifetime = Duration(sec=int(LIFETIME_S), nanosec=int((LIFETIME_S % 1) * 1e9))
    m.points = [Point(x=float(x), y=float(y), z=0.02) for x, y in xy_map]
    return m


def plan_markers(samples: np.ndarray, chosen_index: int, guidance: np.ndarray | None, pose, stamp,
                 frame_id: str = "map") -> MarkerArray:
    """samples (K, T, 2) and guidance (m, 2) in the agent frame at pose (x, y, yaw, map frame):
    K sample strips, the chosen one drawn again on top, the guidance; each strip starts at the
    robot."""
    pose = np.asarray(pose, float)
    origin = pose[None, :2]
    out = MarkerArray()
    for k, sample in enumerate(samples):
        xy = np.concatenate([origin, agent_to_world(np.asarray(sample, float), pose)])
        out.markers.append(_strip(SAMPLES[0], k, SAMPLES[1], SAMPLES[2], xy, stamp, frame_id))
    xy = np.concatenate([origin, agent_to_world(np.asarray(samples[chosen_index], float), pose)])
    out.markers.append(_strip(CHOSEN[0], 0, CHOSEN[1], CHOSEN[2], xy, stamp, frame_id))
    if guidance is not None and len(guidance):
        xy = np.concatenate([origin, agent_to_world(np.asarray(guidance, float), pose)])
        out.markers.append(_strip(GUIDANCE[0], 0, GUIDANCE[1], GUIDANCE[2], xy, stamp, frame_id))
    return out
