"""Camera frames to the model's input: centre crop to the model's aspect, resize."""
from __future__ import annotations

import cv2
import numpy as np

from glocdiff_ros.core.errors import GlocDiffError


def prepare_image(img: np.ndarray, width: int = 96, height: int = 96) -> np.ndarray:
    """(H, W, 3) uint8 RGB of any size -> (height, width, 3) uint8: centre crop, then area resize."""
    if img is None or img.ndim != 3 or img.shape[2] != 3 or img.shape[0] < 2 or img.shape[1] < 2:
        raise GlocDiffError(f"image must be (H, W, 3) with H, W >= 2, got {None if img is None else img.shape}")
    h, w = img.shape[:2]
    target = width / height
    if w / h > target:           # too wide: crop the sides
        cw = int(round(h * target))
        x0 = (w - cw) // 2
        img = img[:, x0:x0 + cw]
    elif w / h < target:         # too tall: crop top and bottom
        ch = int(round(w / target))
        y0 = (h - ch) // 2
        img = img[y0:y0 + ch]
    if img.shape[:2] != (height, width):
        img = cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(img, dtype=np.uint8)
