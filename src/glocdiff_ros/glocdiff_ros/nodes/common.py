"""What every node shares: config dataclasses as ROS parameters, message conversions,
diagnostics, and a main() that exits cleanly on Ctrl-C / SIGTERM."""
from __future__ import annotations

import dataclasses
import math
import faulthandler
import signal
import sys
import traceback

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, PoseWithCovarianceStamped, Quaternion
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.geometry import quaternion_from_yaw, yaw_from_quaternion


# -- parameters ---------------------------------------------------------------------------
def declare_config(node: Node, cls, prefix: str = ""):
    """Declare one ROS parameter per dataclass field (defaults from the dataclass), and
    return the dataclass filled from the parameters. The params YAML mirrors the fields."""
    values = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        name = prefix + f.name
        value = node.declare_parameter(name, list(default) if isinstance(default, tuple) else default).value
        if isinstance(default, tuple):
            value = tuple(value)
        elif isinstance(default, float) and isinstance(value, int):
            value = float(value)
        values[f.name] = value
    return cls(**values)


# -- conversions --------------------------------------------------------------------------
def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(t: float) -> Time:
    sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=int(sec), nanosec=int(nanosec))


def pose_to_xyyaw(pose: Pose) -> tuple[float, float, float]:
    q = pose.orientation
    return (pose.position.x, pose.position.y, yaw_from_quaternion(q.x, q.y, q.z, q.w))


def xyyaw_to_pose(x: float, y: float, yaw: float) -> Pose:
    qx, qy, qz, qw = quaternion_from_yaw(yaw)
    return Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def finite_pose(pose: tuple) -> bool:
    return all(math.isfinite(v) for v in pose)


def pose_msg_xyyaw(msg) -> tuple[float, float, float]:
    """(x, y, yaw) of a Pose, PoseStamped, PoseWithCovarianceStamped or Odometry."""
    if isinstance(msg, PoseWithCovarianceStamped):
        return pose_to_xyyaw(msg.pose.pose)
    if isinstance(msg, PoseStamped):
        return pose_to_xyyaw(msg.pose)
    if isinstance(msg, Pose):
        return pose_to_xyyaw(msg)
    return pose_to_xyyaw(msg.pose.pose)  # nav_msgs/Odometry


def points_to_msg(xy: np.ndarray) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(xy, dtype=float)]


def msg_to_points(points) -> np.ndarray:
    return np.array([[p.x, p.y] for p in points], dtype=float).reshape(-1, 2)


def floorplan_to_msg(plan: FloorPlan, stamp: Time, frame_id: str = "map") -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.info.map_load_time = stamp
    msg.info.resolution = float(plan.resolution)
    msg.info.width = plan.width
    msg.info.height = plan.height
    msg.info.origin = xyyaw_to_pose(*plan.origin)
    msg.data = plan.grid.astype(np.int8).ravel().tolist()
    return msg


def msg_to_floorplan(msg: OccupancyGrid) -> FloorPlan:
    grid = np.asarray(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)
    return FloorPlan(grid=grid, resolution=msg.info.resolution, origin=pose_to_xyyaw(msg.info.origin))


_ENCODINGS = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "mono8": (np.uint8, 1), "32FC1": (np.float32, 1),
              "16UC1": (np.uint16, 1)}


def image_to_msg(array: np.ndarray, encoding: str, stamp: Time, frame_id: str):
    """sensor_msgs/Image from an (H, W[, C]) array (cv_bridge is not on the registries)."""
    from sensor_msgs.msg import Image

    dtype, channels = _ENCODINGS[encoding]
    a = np.ascontiguousarray(array, dtype=dtype)
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(a.shape[1] * channels * a.itemsize)
    msg.data = a.tobytes()
    return msg


def msg_to_image(msg, expect_encoding=None) -> np.ndarray:
    """(H, W[, C]) array of a sensor_msgs/Image; ValueError names what is wrong."""
    if msg.encoding not in _ENCODINGS:
        raise ValueError(f"unsupported image encoding '{msg.encoding}' (supported: {', '.join(_ENCODINGS)})")
    if expect_encoding and msg.encoding not in (expect_encoding if isinstance(expect_encoding, (list, tuple))
                                                else (expect_encoding,)):
        raise ValueError(f"image encoding '{msg.encoding}', expected {expect_encoding}")
    dtype, channels = _ENCODINGS[msg.encoding]
    itemsize = np.dtype(dtype).itemsize
    row = msg.width * channels * itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ValueError(f"image {msg.width}x{msg.height} {msg.encoding}: step {msg.step} and "
                         f"{len(msg.data)} bytes do not hold it")
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)[:, :row]
    a = buf.copy().view(dtype).reshape(msg.height, msg.width, channels) if channels > 1 else \
        buf.copy().view(dtype).reshape(msg.height, msg.width)
    if msg.is_bigendian and itemsize > 1:
        a = a.byteswap()
    if msg.encoding == "bgr8":
        a = a[..., ::-1].copy()
    return a


# -- diagnostics --------------------------------------------------------------------------
class Diagnostics:
    """A DiagnosticArray on /diagnostics once a second: level, message and key values."""

    OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

    def __init__(self, node: Node, period: float = 1.0):
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.level, self.message, self.values = self.OK, "starting", {}
        node.create_timer(period, self.publish)

    def set(self, level, message: str, **values):
        self.level, self.message = level, message
        self.values.update({k: str(v) for k, v in values.items()})

    def publish(self):
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        status = DiagnosticStatus(level=self.level, name=self._node.get_fully_qualified_name(),
                                  message=self.message, hardware_id="glocdiff")
        status.values = [KeyValue(key=k, value=v) for k, v in self.values.items()]
        msg.status = [status]
        self._pub.publish(msg)


class BackgroundSpinner:
    """Spin an executor in a thread; stop() joins it before anything is shut down (a context
    shut down under a spinning executor aborts the process)."""

    def __init__(self, executor):
        import threading

        self.executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


# -- process ------------------------------------------------------------------------------
def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run_node(node_factory, args=None, threads: int = 1) -> int:
    """Create the node and spin it. Returns 0 on Ctrl-C / SIGTERM; bad configuration
    (GlocDiffError) is one logged line and exit 2, anything else a traceback and exit 1.

    rclpy's own signal handler would invalidate the context while executor threads still
    run callbacks (publish errors, sometimes an abort); we turn SIGINT and SIGTERM into
    KeyboardInterrupt instead and shut down in order: executor, node, context.

    threads=1 (the default) spins a SingleThreadedExecutor: rclpy 7.1's MultiThreadedExecutor
    busy-waits on ready entities (100% of a core with /clock at 100 Hz, measured here), so
    nodes keep slow work off the executor in threads of their own instead."""
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # `kill -USR1 <pid>`: where is a hung node?
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    code = 0
    try:
        node = node_factory()
        executor = SingleThreadedExecutor() if threads <= 1 else MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except GlocDiffError as e:
        print(f"[FATAL] {e}", file=sys.stderr, flush=True)
        code = 2
    except Exception:  # noqa: BLE001 - the process must say why it died
        traceback.print_exc()
        code = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C must not cut the shutdown short
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for step in (lambda: executor and executor.shutdown(timeout_sec=2.0),
                     lambda: node and node.destroy_node(), rclpy.try_shutdown):
            try:
                step()
            except Exception:  # noqa: BLE001 - shutting down; nothing left to save
                pass
    return code
