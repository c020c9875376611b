"""Camera frames to the model's input: crop to the model's field of view (from the camera's
intrinsics) or to its aspect (centre), then resize."""
from __future__ import annotations

import math

import cv2
import numpy as np

from glocdiff_ros.core.errors import GlocDiffError


def fov_crop_box(width: int, height: int, fx: float, fy: float, cx: float, cy: float,
                 fov_deg: float, aspect: float = 1.0) -> tuple[int, int, int, int]:
    """The pixel box (x0, y0, x1, y1) of a pinhole camera's image (intrinsics fx, fy, cx, cy as
    in sensor_msgs/CameraInfo's K) that sees fov_deg horizontally around the optical axis, at
    the model's aspect (width / height). Raises GlocDiffError naming both fields of view when
    the camera sees less than the model needs."""
    if not (fx > 0 and fy > 0 and np.isfinite([fx, fy, cx, cy]).all()):
        raise GlocDiffError(f"camera_info: intrinsics must be finite with fx, fy > 0, got fx={fx}, fy={fy}")
    half_w = fx * math.tan(math.radians(fov_deg) / 2)            # pixels from the axis to the crop's edge
    half_h = half_w / aspect * (fy / fx)
    x0, x1, y0, y1 = cx - half_w, cx + half_w, cy - half_h, cy + half_h
    if x0 < -0.5 or x1 > width + 0.5 or y0 < -0.5 or y1 > height + 0.5:
        horizontal = math.degrees(2 * math.atan(min(cx, width - cx) / fx))
        vertical = math.degrees(2 * math.atan(min(cy, height - cy) / fy))
        need_v = math.degrees(2 * math.atan(half_h / fy))
        raise GlocDiffError(
            f"the camera sees {horizontal:.1f} x {vertical:.1f} degrees around its axis; the model needs "
            f"{fov_deg:.1f} x {need_v:.1f} (MODEL_CARD.md): use a wider lens or a model trained for this camera")
    return (max(0, int(round(x0))), max(0, int(round(y0))), min(width, int(round(x1))), min(height, int(round(y1))))


def _crop(img: np.ndarray, box, target: float, what: str) -> np.ndarray:
    """The camera_info crop box (if any), then the centre at the aspect (width / height) `target`."""
    if box is not None:
        x0, y0, x1, y1 = box
        if x1 > img.shape[1] or y1 > img.shape[0]:
            raise GlocDiffError(f"{what} is {img.shape[1]}x{img.shape[0]}, smaller than its camera_info's crop {box}")
        img = img[y0:y1, x0:x1]
    h, w = img.shape[:2]
    if w / h > target:           # too wide: crop the sides
        cw = int(round(h * target))
        x0 = (w - cw) // 2
        return img[:, x0:x0 + cw]
    if w / h < target:           # too tall: crop top and bottom
        ch = int(round(w / target))
        y0 = (h - ch) // 2
        return img[y0:y0 + ch]
    return img


def prepare_image(img: np.ndarray, width: int = 96, height: int = 96, box=None) -> np.ndarray:
    """(H, W, 3) uint8 RGB of any size -> (height, width, 3) uint8: the crop box (fov_crop_box)
    or a centre crop to the model's aspect, then area resize."""
    if img is None or img.ndim != 3 or img.shape[2] != 3 or img.shape[0] < 2 or img.shape[1] < 2:
        raise GlocDiffError(f"image must be (H, W, 3) with H, W >= 2, got {None if img is None else img.shape}")
    img = _crop(img, box, width / height, "image")
    if img.shape[:2] != (height, width):
        img = cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(img, dtype=np.uint8)


def project_ground(points: np.ndarray, width: int, height: int, fov_deg: float, camera_xyz) -> tuple:
    """Floor points (N, 2) in the base frame (x forward, y left, metres) -> their pixels (N, 2)
    (u right, v down) in a level pinhole camera at camera_xyz on the base with fov_deg
    horizontally, and which of them lie in front of it and inside the image."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    f = width / 2 / math.tan(math.radians(fov_deg) / 2)
    ahead = pts[:, 0] - camera_xyz[0]
    lateral = pts[:, 1] - camera_xyz[1]
    safe = np.where(ahead > 1e-3, ahead, np.nan)
    uv = np.stack([width / 2 - f * lateral / safe, height / 2 + f * camera_xyz[2] / safe], axis=1)
    inside = (ahead > 0.05) & np.isfinite(uv).all(axis=1)
    inside &= (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
    return uv, inside


def prepare_depth(depth: np.ndarray, width: int = 96, height: int = 96, box=None, scale: float = 1.0) -> np.ndarray:
    """A depth image aligned with the colour camera ((H, W) float metres, or uint16 in units of
    `scale` metres, 0 meaning no return: a 16UC1 image in millimetres has scale 0.001) ->
    (height, width) float32 metres, cropped exactly as prepare_image crops the colour frame.
    Resized by nearest neighbour, never averaged: a mean of a wall and what is behind it is
    neither; no return stays NaN."""
    if depth is None or depth.ndim != 2 or depth.shape[0] < 2 or depth.shape[1] < 2:
        raise GlocDiffError(f"depth image must be (H, W) with H, W >= 2, got {None if depth is None else depth.shape}")
    d = depth.astype(np.float32)
    if np.issubdtype(depth.dtype, np.integer):
        d = np.where(depth == 0, np.nan, d * scale).astype(np.float32)
    d = _crop(d, box, width / height, "depth image")
    if d.shape != (height, width):
        d = cv2.resize(d, (width, height), interpolation=cv2.INTER_NEAREST)
    return np.ascontiguousarray(d, dtype=np.float32)
