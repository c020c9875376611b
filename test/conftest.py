import os
import sys
from pathlib import Path

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # DDS never leaves loopback
os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parents[1]
HELPERS = Path(__file__).resolve().parent / "helpers"


@pytest.fixture
def ros_graph():
    """Separate processes on a private ROS domain; all stopped at teardown."""
    from glocdiff_ros.testing import RosTestGraph

    g = RosTestGraph()
    try:
        yield g
    finally:
        g.close()


@pytest.fixture
def helper():
    """Command line of a helper script in test/helpers."""
    return lambda name, *args: [sys.executable, str(HELPERS / name), *map(str, args)]
