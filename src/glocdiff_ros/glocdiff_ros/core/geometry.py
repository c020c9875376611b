"""Frames and transforms: world (map) <-> floor-plan pixel (paper eq. 1), world -> agent (eq. 2).

Conventions (REP-103): x forward, y left, yaw counter-clockwise from +x, metres and radians.
Pixel coordinates are (col, row) in OccupancyGrid order: row 0 is the row at the map origin
(lowest y), so the image file is flipped vertically on load. Cell (c, r) covers
[c, c+1) x [r, r+1) in pixel units; its centre is at (c + 0.5, r + 0.5).
"""
from __future__ import annotations

import math

import numpy as np


def wrap_angle(a):
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def world_to_pixel(xy, resolution: float, origin) -> np.ndarray:
    """Continuous pixel coordinates (col, row) of world points (eq. 1 inverted). xy: (..., 2)."""
    xy = np.asarray(xy, dtype=float)
    ox, oy, oyaw = float(origin[0]), float(origin[1]), float(origin[2])
    d = xy - np.array([ox, oy])
    if oyaw != 0.0:
        d = d @ rotation(oyaw)  # row vector times R == R^T d: into the map image's axes
    return d / resolution


def pixel_to_world(px, resolution: float, origin) -> np.ndarray:
    """World points of continuous pixel coordinates (eq. 1: p_w = mu * q_f + delta). px: (..., 2)."""
    px = np.asarray(px, dtype=float)
    ox, oy, oyaw = float(origin[0]), float(origin[1]), float(origin[2])
    d = px * resolution
    if oyaw != 0.0:
        d = d @ rotation(oyaw).T
    return d + np.array([ox, oy])


def world_to_cell(xy, resolution: float, origin) -> np.ndarray:
    """Integer (col, row) of the cells holding world points."""
    return np.floor(world_to_pixel(xy, resolution, origin)).astype(np.int64)


def cell_to_world(cells, resolution: float, origin) -> np.ndarray:
    """World coordinates of cell centres."""
    return pixel_to_world(np.asarray(cells, dtype=float) + 0.5, resolution, origin)


def world_to_agent(points_xy, pose) -> np.ndarray:
    """Points in the agent frame (eq. 2): agent at the origin, heading +X, left +Y.

    pose: (x, y, yaw) of the agent in the world. points_xy: (..., 2).
    """
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    d = np.asarray(points_xy, dtype=float) - np.array([x, y])
    return d @ rotation(yaw)  # (q_w - q_w0) . R, as the paper writes it


def agent_to_world(points_xy, pose) -> np.ndarray:
    """Inverse of world_to_agent."""
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    return np.asarray(points_xy, dtype=float) @ rotation(yaw).T + np.array([x, y])


def reexpress(points_xy, pose_then, pose_now) -> np.ndarray:
    """Points given in the agent frame at pose_then, in the agent frame at pose_now (both
    map or odom frame): a plan or a guidance carried forward by the motion since it was made."""
    return world_to_agent(agent_to_world(points_xy, pose_then), pose_now)


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def quaternion_from_yaw(yaw: float):
    """(x, y, z, w) of a rotation about +Z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def compose(a, b):
    """Pose a (x, y, yaw) composed with relative pose b, both SE(2)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], float(wrap_angle(a[2] + b[2])))


def inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], float(wrap_angle(-a[2])))


def polyline_length(xy) -> float:
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
