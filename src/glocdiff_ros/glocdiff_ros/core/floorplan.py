"""Floor plans in the Nav2 map_server format: a YAML beside a PGM/PNG image.

Loading follows map_server's rules (mode trinary / scale / raw, negate, occupied_thresh,
free_thresh), so any map a Nav2 user already has loads unchanged. Colour images are averaged
to grey, as ROS 1 map_server did. Values are OccupancyGrid values: 0 free, 100 occupied,
-1 unknown, 1..99 in scale mode.
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import cv2
import numpy as np
import yaml

from glocdiff_ros.core import geometry
from glocdiff_ros.core.errors import FloorPlanError

MODES = ("trinary", "scale", "raw")
# A floor plan larger than this (cells) is almost surely a wrong file or resolution:
# 25 M cells is a 250 m x 250 m building at 5 cm. Raise it with max_cells where needed.
MAX_CELLS = 25_000_000
IMAGE_SUFFIXES = (".pgm", ".png", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff")


@dataclasses.dataclass
class FloorPlan:
    """An occupancy grid with its placement in the world.

    grid: int8 (height, width), OccupancyGrid order (row 0 at the origin, lowest y).
    resolution: metres per cell. origin: (x, y, yaw) of cell (0, 0)'s lower-left corner.
    """

    grid: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = ""

    @property
    def height(self) -> int:
        return int(self.grid.shape[0])

    @property
    def width(self) -> int:
        return int(self.grid.shape[1])

    @property
    def size_m(self) -> tuple[float, float]:
        return self.width * self.resolution, self.height * self.resolution

    def obstacle_mask(self, lethal: int = 65, unknown_is_obstacle: bool = True) -> np.ndarray:
        """Cells a robot may not enter: value >= lethal, and unknown cells unless told otherwise."""
        mask = self.grid >= lethal
        if unknown_is_obstacle:
            mask |= self.grid < 0
        return mask

    def world_to_cell(self, xy) -> np.ndarray:
        return geometry.world_to_cell(xy, self.resolution, self.origin)

    def cell_to_world(self, cells) -> np.ndarray:
        return geometry.cell_to_world(cells, self.resolution, self.origin)

    def in_bounds(self, cells) -> np.ndarray:
        c = np.asarray(cells)
        return (c[..., 0] >= 0) & (c[..., 0] < self.width) & (c[..., 1] >= 0) & (c[..., 1] < self.height)

    def contains(self, xy) -> bool:
        return bool(self.in_bounds(self.world_to_cell(xy)))


def _field(doc: dict, key: str, path: Path, kind, default=None, required=True):
    if key not in doc:
        if required:
            raise FloorPlanError(f"{path}: missing required key '{key}'")
        return default
    value = doc[key]
    try:
        if kind is float:
            if isinstance(value, bool):
                raise TypeError
            out = float(value)
            if not math.isfinite(out):
                raise ValueError
            return out
        if kind is int:
            if isinstance(value, bool):
                return int(value)
            if isinstance(value, float) and value.is_integer():
                return int(value)
            if not isinstance(value, int):
                raise TypeError
            return value
        if kind is str:
            if not isinstance(value, str):
                raise TypeError
            return value
    except (TypeError, ValueError):
        raise FloorPlanError(f"{path}: key '{key}' must be a {kind.__name__}, got {value!r}") from None
    raise AssertionError(kind)


def load_floorplan(yaml_path, max_cells: int = MAX_CELLS) -> FloorPlan:
    """Load a Nav2 map YAML and its image. Raises FloorPlanError naming the file and the field."""
    path = Path(yaml_path)
    if not path.is_file():
        raise FloorPlanError(f"{path}: map YAML not found")
    try:
        doc = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise FloorPlanError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(doc, dict):
        raise FloorPlanError(f"{path}: expected a mapping of map_server keys, got {type(doc).__name__}")

    image = _field(doc, "image", path, str)
    resolution = _field(doc, "resolution", path, float)
    if resolution <= 0:
        raise FloorPlanError(f"{path}: 'resolution' must be > 0 m/cell, got {resolution}")
    origin = doc.get("origin")
    if origin is None:
        raise FloorPlanError(f"{path}: missing required key 'origin'")
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise FloorPlanError(f"{path}: 'origin' must be [x, y, yaw], got {origin!r}")
    try:
        origin = tuple(float(v) for v in origin)
    except (TypeError, ValueError):
        raise FloorPlanError(f"{path}: 'origin' must hold three numbers, got {origin!r}") from None
    if not all(math.isfinite(v) for v in origin):
        raise FloorPlanError(f"{path}: 'origin' must be finite, got {origin!r}")
    negate = _field(doc, "negate", path, int, default=0, required=False)
    if negate not in (0, 1):
        raise FloorPlanError(f"{path}: 'negate' must be 0 or 1, got {negate}")
    occupied_thresh = _field(doc, "occupied_thresh", path, float, default=0.65, required=False)
    free_thresh = _field(doc, "free_thresh", path, float, default=0.25, required=False)
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise FloorPlanError(
            f"{path}: need 0 <= free_thresh < occupied_thresh <= 1, got free_thresh={free_thresh}, "
            f"occupied_thresh={occupied_thresh}")
    mode = _field(doc, "mode", path, str, default="trinary", required=False)
    if mode not in MODES:
        raise FloorPlanError(f"{path}: unknown 'mode' {mode!r}; expected one of {', '.join(MODES)}")

    image_path = Path(image) if os.path.isabs(image) else path.parent / image
    folder = path.parent.resolve()
    if not image_path.resolve().is_relative_to(folder):
        # a map file names its image beside it (as map_saver writes it); one that reaches out of
        # its folder could make the loader read any file the robot's user can read
        raise FloorPlanError(f"{path}: 'image' {image!r} is outside the map's folder {folder}; "
                             "put the image beside the YAML and name it relative to it")
    if not image_path.is_file():
        raise FloorPlanError(f"{path}: 'image' file not found: {image_path}")
    pixels = _read_image(image_path, path, max_cells)
    grid = _pixels_to_grid(pixels, mode, negate, occupied_thresh, free_thresh)
    if not (grid == 0).any():
        raise FloorPlanError(f"{path}: the map has no free cell (check 'negate' and the thresholds)")
    return FloorPlan(grid=grid, resolution=resolution, origin=origin, source=str(path))


def _read_image(image_path: Path, yaml_path: Path, max_cells: int) -> np.ndarray:
    """uint8 (H, W) grey or (H, W, 2|4) grey/colour + alpha; header checked before decoding."""
    size = _image_size(image_path)
    if size is not None and size[0] * size[1] > max_cells:
        raise FloorPlanError(
            f"{yaml_path}: image {image_path.name} is {size[0]}x{size[1]} cells, more than the "
            f"{max_cells} a floor plan may have")
    raw = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.size == 0:
        raise FloorPlanError(f"{yaml_path}: image {image_path} could not be decoded")
    if raw.shape[0] * raw.shape[1] > max_cells:
        raise FloorPlanError(
            f"{yaml_path}: image {image_path.name} is {raw.shape[1]}x{raw.shape[0]} cells, more than "
            f"the {max_cells} a floor plan may have")
    if raw.dtype == np.uint16:
        raw = (raw >> 8).astype(np.uint8)
    elif raw.dtype != np.uint8:
        raise FloorPlanError(f"{yaml_path}: image {image_path.name} has pixel type {raw.dtype}; need 8 or 16 bit")
    return raw


def _image_size(image_path: Path):
    """(width, height) from a PGM or PNG header without decoding, else None."""
    with open(image_path, "rb") as f:
        head = f.read(64)
    if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head[:2] in (b"P5", b"P2"):
        tokens = []
        text = head.split(b"\n")
        for line in text[1:]:
            line = line.split(b"#")[0]
            tokens += line.split()
            if len(tokens) >= 2:
                try:
                    return int(tokens[0]), int(tokens[1])
                except ValueError:
                    return None
        return None
    return None


def _pixels_to_grid(raw: np.ndarray, mode: str, negate: int, occ_th: float, free_th: float) -> np.ndarray:
    alpha = None
    if raw.ndim == 3:
        channels = raw.shape[2]
        if channels in (2, 4):
            alpha = raw[..., -1]
            raw = raw[..., :-1]
        grey = raw.astype(np.float64).mean(axis=2)
    else:
        grey = raw.astype(np.float64)
    if mode == "raw":
        value = np.rint(grey).astype(np.int16)
        grid = np.where(value <= 100, value, -1).astype(np.int8)
    else:
        shade = grey / 255.0
        occ = shade if negate else 1.0 - shade
        grid = np.full(grey.shape, -1, dtype=np.int8)
        if mode == "trinary":
            grid[occ > occ_th] = 100
            grid[occ < free_th] = 0
        else:  # scale
            mid = (occ >= free_th) & (occ <= occ_th)
            grid[mid] = np.rint(99.0 * (occ[mid] - free_th) / (occ_th - free_th)).astype(np.int8)
            grid[occ > occ_th] = 100
            grid[occ < free_th] = 0
            if alpha is not None:
                grid[alpha < 255] = -1
    return np.ascontiguousarray(np.flipud(grid))  # image row 0 is the top (highest y)


def save_floorplan(plan: FloorPlan, yaml_path, image_format: str = "png") -> Path:
    """Write a trinary map YAML + image as map_saver does (free 254, occupied 0, unknown 205)."""
    path = Path(yaml_path)
    if image_format not in ("png", "pgm"):
        raise FloorPlanError(f"{path}: image_format must be 'png' or 'pgm', got {image_format!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    image_path = path.with_suffix("." + image_format)
    img = np.full(plan.grid.shape, 205, dtype=np.uint8)
    img[plan.grid == 0] = 254
    img[plan.grid >= 65] = 0
    if not cv2.imwrite(str(image_path), np.flipud(img)):
        raise FloorPlanError(f"{image_path}: could not write the map image")
    doc = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(plan.resolution),
        "origin": [float(v) for v in plan.origin],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,  # 205 (unknown) stays unknown: 1 - 205/255 = 0.196 is not < 0.196
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def floorplan_from_mask(occupied: np.ndarray, resolution: float, origin=(0.0, 0.0, 0.0)) -> FloorPlan:
    """A floor plan from a boolean (H, W) mask in OccupancyGrid order (True = wall)."""
    grid = np.where(np.asarray(occupied, dtype=bool), 100, 0).astype(np.int8)
    return FloorPlan(grid=grid, resolution=float(resolution), origin=tuple(float(v) for v in origin))
