"""Message <-> numpy conversions over the message fields (no cv_bridge in the wheels): stamps,
poses, point lists, occupancy grids, images."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, PoseWithCovarianceStamped, Quaternion
from nav_msgs.msg import OccupancyGrid

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.geometry import quaternion_from_yaw, yaw_from_quaternion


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
    """The grid as a FloorPlan; a grid whose data is not width x height, whose resolution is
    not a positive finite number or whose origin is not finite is refused by name."""
    w, h, res = int(msg.info.width), int(msg.info.height), float(msg.info.resolution)
    if w <= 0 or h <= 0 or len(msg.data) != w * h:
        raise GlocDiffError(f"occupancy grid: {len(msg.data)} cells of data for {w} x {h}")
    if not (math.isfinite(res) and res > 0):
        raise GlocDiffError(f"occupancy grid: resolution {res} is not a positive number")
    origin = pose_to_xyyaw(msg.info.origin)
    if not all(math.isfinite(v) for v in origin):
        raise GlocDiffError(f"occupancy grid: origin {origin} is not finite")
    grid = np.asarray(msg.data, dtype=np.int8).reshape(h, w)
    return FloorPlan(grid=grid, resolution=res, origin=origin)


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



# (x, y, yaw) rows and columns of a 6 x 6 pose covariance (x, y, z, roll, pitch, yaw), row-major
_XYYAW = (0, 1, 5)


def covariance_to_msg(cov3) -> list[float]:
    """A 3 x 3 covariance of (x, y, yaw) -> the 36 floats of a PoseWithCovariance."""
    out = [0.0] * 36
    for i, a in enumerate(_XYYAW):
        for j, b in enumerate(_XYYAW):
            out[6 * a + b] = float(cov3[i][j])
    return out


def covariance_from_msg(cov36) -> list[list[float]]:
    """The (x, y, yaw) 3 x 3 block of a PoseWithCovariance's 36 floats."""
    return [[float(cov36[6 * a + b]) for b in _XYYAW] for a in _XYYAW]
