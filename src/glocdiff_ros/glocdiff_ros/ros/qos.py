"""QoS presets, named for what they carry."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# the newest value for late joiners too: /floorplan, /glocdiff/goal (as map_server latches /map)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
# only the newest sample matters and a lost one is replaced by the next: camera frames
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
