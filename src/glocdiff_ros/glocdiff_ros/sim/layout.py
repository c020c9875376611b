"""Procedural building layouts: rooms, corridors and doors, as wall rectangles.

Binary space partition of a rectangle: every split adds one wall with a door (sometimes
two), so all rooms connect; split lines avoid existing door openings, so a door is never
narrowed by a later wall. Pure numpy: the simulator turns walls into MuJoCo boxes, the
planner benchmark rasterises them.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from glocdiff_ros.core.floorplan import FloorPlan


@dataclasses.dataclass
class LayoutConfig:
    width: float = 12.0          # m, outer size
    height: float = 10.0         # m
    wall_thickness: float = 0.1  # m
    min_room: float = 2.5        # m, smallest room side
    max_room: float = 6.0        # m, rooms larger than this are always split
    door_width: tuple = (0.9, 1.3)  # m, range; at least 0.8 m
    corridor_width: float = 0.0  # m; > 0: a corridor along the long axis first (offices)
    corridor_door_spacing: float = 4.0  # m between doors along a corridor wall
    extra_door_prob: float = 0.3 # chance of a second door in a long wall (loops)


@dataclasses.dataclass
class Layout:
    """Walls as axis-aligned rectangles (x0, y0, x1, y1) in metres, origin at (0, 0)."""

    width: float
    height: float
    walls: np.ndarray              # (N, 4)
    rooms: list                    # [(x0, y0, x1, y1)] interior of each room
    doors: list                    # [(x0, y0, x1, y1)] door openings

    def rasterize(self, resolution: float, margin: float = 0.0) -> FloorPlan:
        """Floor plan (walls only) at `resolution` m/cell; margin adds free space around."""
        w = int(round((self.width + 2 * margin) / resolution))
        h = int(round((self.height + 2 * margin) / resolution))
        occ = np.zeros((h, w), dtype=bool)
        for x0, y0, x1, y1 in self.walls:
            c0 = int(np.floor((x0 + margin) / resolution + 1e-9))
            c1 = int(np.ceil((x1 + margin) / resolution - 1e-9))
            r0 = int(np.floor((y0 + margin) / resolution + 1e-9))
            r1 = int(np.ceil((y1 + margin) / resolution - 1e-9))
            occ[max(r0, 0):max(r1, 0), max(c0, 0):max(c1, 0)] = True
        grid = np.where(occ, 100, 0).astype(np.int8)
        return FloorPlan(grid=grid, resolution=resolution, origin=(-margin, -margin, 0.0))


def generate_layout(seed: int, config: LayoutConfig | None = None) -> Layout:
    cfg = config or LayoutConfig()
    rng = np.random.default_rng(seed)
    t = cfg.wall_thickness
    W, H = cfg.width, cfg.height
    walls = [(0, 0, W, t), (0, H - t, W, H), (0, 0, t, H), (W - t, 0, W, H)]
    doors: list = []   # (axis, coord, lo, hi): axis 'h' wall at y=coord spanning x in [lo, hi]
    rooms: list = []

    def blocked(axis, s, lo, hi):
        """A split at s (axis 'v': x = s) over [lo, hi] would cut a door in a bounding wall."""
        margin = t + 0.2
        for d_axis, coord, dlo, dhi in doors:
            if d_axis != axis and lo - t <= coord <= hi + t and dlo - margin < s < dhi + margin:
                return True
        return False

    def add_wall(axis, s, lo, hi, n_doors=None):
        """Wall at s from lo to hi with one or two doors; lo/hi are inner faces of the bounds."""
        length = hi - lo
        if n_doors is None:
            n_doors = 2 if (length > 5.0 and rng.random() < cfg.extra_door_prob) else 1
        spans = []
        for k in range(n_doors):
            dw = float(rng.uniform(*cfg.door_width))
            seg_lo = lo + k * length / n_doors + 0.15
            seg_hi = lo + (k + 1) * length / n_doors - 0.15 - dw
            if seg_hi <= seg_lo:
                dlo = lo + (length - dw) / 2
            else:
                dlo = float(rng.uniform(seg_lo, seg_hi))
            spans.append((dlo, dlo + dw))
        cur = lo
        for dlo, dhi in spans:
            if dlo > cur:
                walls.append((s - t / 2, cur, s + t / 2, dlo) if axis == "v" else (cur, s - t / 2, dlo, s + t / 2))
            doors.append((axis, s, dlo, dhi))
            cur = dhi
        if hi > cur:
            walls.append((s - t / 2, cur, s + t / 2, hi) if axis == "v" else (cur, s - t / 2, hi, s + t / 2))

    def split(x0, y0, x1, y1, depth=0):
        w, h = x1 - x0, y1 - y0
        can_v = w >= 2 * cfg.min_room + t
        can_h = h >= 2 * cfg.min_room + t
        big = max(w, h) > cfg.max_room
        if not (can_v or can_h) or (not big and rng.random() < 0.35 and depth > 1):
            rooms.append((x0, y0, x1, y1))
            return
        axis = "v" if (can_v and (w >= h or not can_h)) else "h"
        lo_b, hi_b = (x0, x1) if axis == "v" else (y0, y1)
        span_lo, span_hi = (y0, y1) if axis == "v" else (x0, x1)
        for _ in range(30):
            s = float(rng.uniform(lo_b + cfg.min_room + t / 2, hi_b - cfg.min_room - t / 2))
            if not blocked(axis, s, span_lo, span_hi):
                break
        else:
            rooms.append((x0, y0, x1, y1))
            return
        add_wall(axis, s, span_lo, span_hi)
        if axis == "v":
            split(x0, y0, s - t / 2, y1, depth + 1)
            split(s + t / 2, y0, x1, y1, depth + 1)
        else:
            split(x0, y0, x1, s - t / 2, depth + 1)
            split(x0, s + t / 2, x1, y1, depth + 1)

    if cfg.corridor_width > 0 and max(W, H) >= 8.0 and min(W, H) >= 2 * cfg.min_room + cfg.corridor_width + 3 * t:
        # A corridor through the middle along the long axis; rooms on both sides open onto it.
        horizontal = W >= H
        long_lo, long_hi = t, (W if horizontal else H) - t
        short = H if horizontal else W
        mid = float(rng.uniform(0.4, 0.6)) * short
        c_lo, c_hi = mid - cfg.corridor_width / 2, mid + cfg.corridor_width / 2
        n = max(2, int((long_hi - long_lo) / cfg.corridor_door_spacing))
        axis = "h" if horizontal else "v"
        add_wall(axis, c_lo - t / 2, long_lo, long_hi, n_doors=n)
        add_wall(axis, c_hi + t / 2, long_lo, long_hi, n_doors=n)
        if horizontal:
            rooms.append((t, c_lo, W - t, c_hi))
            split(t, t, W - t, c_lo - t, 1)
            split(t, c_hi + t, W - t, H - t, 1)
        else:
            rooms.append((c_lo, t, c_hi, H - t))
            split(t, t, c_lo - t, H - t, 1)
            split(c_hi + t, t, W - t, H - t, 1)
    else:
        split(t, t, W - t, H - t)
    door_rects = []
    for axis, s, lo, hi in doors:
        door_rects.append((s - t / 2, lo, s + t / 2, hi) if axis == "v" else (lo, s - t / 2, hi, s + t / 2))
    return Layout(width=W, height=H, walls=np.array(walls, dtype=float), rooms=rooms, doors=door_rects)


# -- industrial layouts -------------------------------------------------------------------
INDUSTRIAL_STYLES = ("warehouse", "depot")
INDUSTRIAL_SIZE = (30.0, 50.0)     # m, the range of an industrial world's sides unless told otherwise


def industrial_layout(seed: int, style: str, width: float, height: float, wall_thickness: float = 0.2) -> Layout:
    """A warehouse (rows of racks along x with aisles of 2.4-3.6 m, cross aisles every
    10-18 m, a staging area at each end) or a depot (an open hall with a grid of pillars
    every 5-9 m and a walled office block in a corner). Racks, pillars and the office are in
    the floor plan, as they are on a site's map; what is not (pallets, carts) is furniture.
    `rooms` are open areas for clutter."""
    if width < 20.0 or height < 20.0:
        raise ValueError(f"an industrial layout needs at least 20 x 20 m, got {width} x {height} m")
    rng = np.random.default_rng(seed)
    t, W, H = wall_thickness, float(width), float(height)
    walls = [(0, 0, W, t), (0, H - t, W, H), (0, 0, t, H), (W - t, 0, W, H)]
    rooms = []
    if style == "warehouse":
        staging = float(rng.uniform(4.0, 7.0))
        x_lo, x_hi = staging, W - float(rng.uniform(3.0, 5.0))
        rack_depth = float(rng.uniform(1.0, 2.2))       # single or back-to-back
        y = t + float(rng.uniform(2.4, 3.6))
        while y + rack_depth < H - t - 2.4:
            x = x_lo
            while x < x_hi - 2.0:
                run = float(rng.uniform(10.0, 18.0))
                end = min(x + run, x_hi)
                walls.append((x, y, end, y + rack_depth))
                x = end + float(rng.uniform(2.6, 3.6))  # a cross aisle
            rooms.append((x_lo, y + rack_depth, x_hi, min(y + rack_depth + 2.4, H - t)))
            y += rack_depth + float(rng.uniform(2.4, 3.6))
        rooms += [(t, t, staging, H - t), (x_hi, t, W - t, H - t)]
    elif style == "depot":
        ox, oy = float(rng.uniform(6.0, 10.0)), float(rng.uniform(5.0, 8.0))   # office block, one corner
        walls += [(W - t - ox, H - t - oy, W - t, H - t - oy + t), (W - t - ox, H - t - oy, W - t - ox + t, H - t)]
        door = float(rng.uniform(1.0, ox - 2.5))                                 # its door, in the bottom wall
        x0 = W - t - ox
        walls[-2] = (x0, H - t - oy, x0 + door, H - t - oy + t)
        walls.append((x0 + door + 1.2, H - t - oy, W - t, H - t - oy + t))
        sx, sy = float(rng.uniform(5.0, 9.0)), float(rng.uniform(5.0, 9.0))
        p = float(rng.uniform(0.4, 0.7)) / 2
        for cx in np.arange(sx, W - 2.0, sx):
            for cy in np.arange(sy, H - 2.0, sy):
                if cx + p > x0 - 1.0 and cy + p > H - t - oy - 1.0:
                    continue                                                    # not in or at the office
                walls.append((cx - p, cy - p, cx + p, cy + p))
        for cx in np.arange(t, W - sx, sx):
            for cy in np.arange(t, H - sy, sy):
                rooms.append((cx + 0.5, cy + 0.5, cx + sx - 0.5, cy + sy - 0.5))
    else:
        raise ValueError(f"unknown industrial style {style!r}; expected one of {INDUSTRIAL_STYLES}")
    return Layout(width=W, height=H, walls=np.array(walls, dtype=float), rooms=rooms, doors=[])
