"""Obstacles seen by a sensor, marked on a copy of the floor plan: what the classical
baselines plan on (Map-A*: predicted depth; costmap A*: LiDAR). Marks persist (no ray
clearing), as a static-layer-plus-obstacle-layer costmap without decay."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.geometry import agent_to_world


@dataclasses.dataclass
class ObstacleGridConfig:
    min_hits: int = 2          # a cell counts as an obstacle after this many observed points
    max_range: float = 4.0     # m; farther points are not marked (noise grows with range)


class ObstacleGrid:
    def __init__(self, floorplan: FloorPlan, config: ObstacleGridConfig | None = None):
        self.base = floorplan
        self.config = config or ObstacleGridConfig()
        self.hits = np.zeros(floorplan.grid.shape, dtype=np.int32)
        self.version = 0      # bumps when the set of obstacle cells changes
        self.resets = 0       # bumps at each reset (cells only ever join the set in between)
        self.added = []       # (N, 2) cells (col, row) that became obstacles since the reset, per add

    def reset(self):
        self.hits[:] = 0
        self.version += 1
        self.resets += 1
        self.added = []

    def add_points(self, points_agent: np.ndarray, pose) -> int:
        """Mark obstacle points (N, 2) given in the agent frame at `pose`; returns new obstacle cells."""
        pts = np.asarray(points_agent, dtype=float).reshape(-1, 2)
        if len(pts) == 0 or not all(math.isfinite(v) for v in pose):
            return 0
        pts = pts[np.linalg.norm(pts, axis=1) <= self.config.max_range]
        if len(pts) == 0:
            return 0
        cells = self.base.world_to_cell(agent_to_world(pts, pose))
        cells = cells[self.base.in_bounds(cells)]
        if len(cells) == 0:
            return 0
        touched = np.unique(cells, axis=0)         # only these can change: no pass over the whole grid
        before = self.hits[touched[:, 1], touched[:, 0]] >= self.config.min_hits
        np.add.at(self.hits, (cells[:, 1], cells[:, 0]), 1)
        now = self.hits[touched[:, 1], touched[:, 0]] >= self.config.min_hits
        new = now & ~before
        if new.any():
            self.version += 1
            self.added.append(touched[new])
        return int(new.sum())

    def floorplan(self) -> FloorPlan:
        """The floor plan with every observed obstacle cell set to 100."""
        grid = self.base.grid.copy()
        grid[self.hits >= self.config.min_hits] = 100
        return dataclasses.replace(self.base, grid=grid)


def contact_points(bearing: float, robot_radius: float, arc: float = 0.6, n: int = 13, depth: float = 0.0) -> np.ndarray:
    """Where a felt collision is, as obstacle points in the agent frame: an arc just outside
    the base (robot_radius + 2 cm), +-arc rad around the bearing that touched (0 ahead, +left;
    NaN, a bumper that does not say where: ahead), n points; with depth > 0, arcs every 5 cm
    out to that much farther too (what touched has some size: furniture is tens of cm deep)."""
    if not math.isfinite(bearing):
        bearing = 0.0
    if not depth >= 0.0:
        raise ValueError(f"contact depth must be >= 0 m, got {depth}")
    a = np.linspace(-arc, arc, n) + bearing
    steps = np.arange(0.0, depth + 1e-9, 0.05)
    if depth - steps[-1] > 1e-9:
        steps = np.append(steps, depth)
    r = robot_radius + 0.02 + steps
    return np.stack([np.outer(r, np.cos(a)).ravel(), np.outer(r, np.sin(a)).ravel()], axis=1)


def scan_points(ranges: np.ndarray, max_range: float) -> np.ndarray:
    """LiDAR ranges (counter-clockwise from +X, evenly over 360 degrees) -> (N, 2) agent-frame points."""
    r = np.asarray(ranges, dtype=float)
    a = np.arange(len(r)) * (2 * math.pi / len(r))
    ok = np.isfinite(r) & (r <= max_range)
    return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)


def depth_obstacle_points(depth: np.ndarray, fov_deg: float, height_m: float, forward_m: float,
                          min_height: float = 0.2, max_height: float = 1.6, max_range: float = 2.5) -> np.ndarray:
    """Obstacles in a depth image (metres along the optical axis, a pinhole camera looking
    forward, level): (N, 2) agent-frame points of pixels between min_height and max_height
    above the floor and nearer than max_range (lower points are floor)."""
    d = np.asarray(depth, dtype=np.float32)
    h, w = d.shape
    f = (w / 2) / math.tan(math.radians(fov_deg) / 2)
    v, u = np.mgrid[0:h, 0:w]
    height = height_m - (v - (h - 1) / 2) * d / f
    keep = np.isfinite(d) & (d < max_range) & (height > min_height) & (height < max_height)
    x = d[keep] + forward_m
    y = -(u[keep] - (w - 1) / 2) * d[keep] / f
    return np.stack([x, y], axis=1)


def nearest_obstacle_distance(queries: np.ndarray, obstacles: np.ndarray, cell: float = 0.02,
                              reach: float = 0.5) -> np.ndarray:
    """Distance from each query point (N, 2) to the nearest obstacle point (M, 2), exact to a
    cell (an Euclidean distance transform on a raster around the queries), inf where none is
    within `reach`. The brute-force N x M distances of a depth image's ~3000 points cost
    10-30 ms a policy step; this costs well under one."""
    import cv2

    queries = np.asarray(queries, dtype=float).reshape(-1, 2)
    out = np.full(len(queries), np.inf)
    if len(queries) == 0 or len(obstacles) == 0:
        return out
    lo = queries.min(axis=0) - reach - cell
    hi = queries.max(axis=0) + reach + cell
    obs = np.asarray(obstacles, dtype=float)
    obs = obs[np.all((obs >= lo) & (obs < hi), axis=1)]
    if len(obs) == 0:
        return out
    shape = np.ceil((hi - lo) / cell).astype(int) + 1          # (nx, ny)
    free = np.ones((shape[1], shape[0]), np.uint8)              # rows: y, cols: x
    oi = np.floor((obs - lo) / cell).astype(int)
    free[oi[:, 1], oi[:, 0]] = 0
    dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * cell
    qi = np.floor((queries - lo) / cell).astype(int)
    d = dist[qi[:, 1], qi[:, 0]].astype(float)
    out[d <= reach] = d[d <= reach]
    return out


@dataclasses.dataclass
class SeenObstacleConfig:
    min_hits: int = 2          # frames that show a cell occupied before it is marked
    clear_after: int = 1       # frames that show a marked cell free before it is cleared
    max_range: float = 2.0     # m; farther depth is not marked, nor cleared beyond
    columns: int = 24          # image columns cast as rays (free space short of their nearest obstacle)
    min_height: float = 0.2    # m; lower points are floor (predicted depth is noisy there)
    max_height: float = 1.6    # m; higher ones are above the robot
    # the camera the depth comes from: level, this high, this far ahead of the base (policy_node's camera_*)
    camera_fov_deg: float = 90.0
    camera_height: float = 0.45
    camera_forward: float = 0.108


class SeenObstacles:
    """What the camera shows ahead, on a grid over the floor plan, the way a costmap's
    obstacle layer marks and clears: the nearest obstacle in each of `columns` image columns
    is a hit on its cell, and the cells its ray crosses short of it are seen free. A cell hit
    in min_hits frames is marked; seen free in clear_after frames since its last hit, it is
    cleared (depth, predicted or measured, is wrong in places, so a mark is never as sure as a
    bump; yet one wrong frame that clears a blocked gap sends the guidance back to it). A cell
    hit too few times to be marked is cleared by one free sighting. Floor-plan walls are not
    marks."""

    def __init__(self, floorplan: FloorPlan, config: SeenObstacleConfig | None = None):
        self.base = floorplan
        self.config = config or SeenObstacleConfig()
        if not (self.config.min_hits >= 1 and self.config.clear_after >= 1 and self.config.columns >= 1
                and self.config.max_range > 0):
            raise ValueError(f"seen obstacles: min_hits, clear_after and columns must be >= 1 and max_range > 0, "
                             f"got {self.config}")
        self.walls = floorplan.obstacle_mask(65, True)
        self.hits = np.zeros(floorplan.grid.shape, dtype=np.int16)
        self.frees = np.zeros(floorplan.grid.shape, dtype=np.int16)   # free sightings since the last hit
        self.version = 0      # bumps when the set of marked cells changes

    @property
    def marked(self) -> np.ndarray:
        return self.hits >= self.config.min_hits

    def reset(self):
        if self.hits.any():
            self.version += 1
        self.hits[:] = 0
        self.frees[:] = 0

    def update(self, depth: np.ndarray, pose, fov_deg: float, height_m: float, forward_m: float) -> bool:
        """One depth image (metres along the optical axis, level pinhole camera at height_m,
        forward_m ahead of the base) seen at pose (map frame) -> whether the marks changed."""
        d = np.asarray(depth, dtype=np.float32)
        if d.ndim != 2 or not all(math.isfinite(v) for v in pose[:3]):
            raise ValueError(f"seen obstacles: a 2-D depth image and a finite pose, got {d.shape} and {pose}")
        cfg, res = self.config, self.base.resolution
        h, w = d.shape
        f = (w / 2) / math.tan(math.radians(fov_deg) / 2)
        v = np.arange(h, dtype=np.float32)[:, None]
        height = height_m - (v - (h - 1) / 2) * d / f
        solid = np.isfinite(d) & (d > 0) & (height > cfg.min_height) & (height < cfg.max_height)
        cols = np.unique(np.linspace(0, w - 1, min(cfg.columns, w)).round().astype(int))
        depth_cols = np.where(solid[:, cols], d[:, cols], np.inf).min(axis=0)      # nearest obstacle per column
        lateral = -(cols - (w - 1) / 2) / f                                         # y / x of each column's ray
        ray_len = np.sqrt(1.0 + lateral ** 2)                                       # range per metre of depth
        hit = depth_cols * ray_len <= cfg.max_range
        # a depth camera's holes (NaN; -inf: too near) say nothing: such a column clears only up
        # to an obstacle it does see, and nothing when it sees none
        holed = (np.isnan(d[:, cols]) | np.isneginf(d[:, cols])).any(axis=0)
        free_to = np.where(hit, depth_cols * ray_len, np.where(holed, 0.0, cfg.max_range))   # seen free, per ray
        before = self.marked
        # free: samples every half cell from the lens to a cell short of the hit
        steps = np.arange(0.0, cfg.max_range, 0.5 * res)
        r = steps[None, :] * np.ones((len(cols), 1))
        keep = r < (free_to - res)[:, None]
        ux, uy = 1.0 / ray_len, lateral / ray_len
        fx = (r * ux[:, None])[keep] + forward_m
        fy = (r * uy[:, None])[keep]
        self._apply(np.stack([fx, fy], axis=1), pose, clear=True)
        if hit.any():
            hx = depth_cols[hit] + forward_m
            hy = lateral[hit] * depth_cols[hit]
            self._apply(np.stack([hx, hy], axis=1), pose, clear=False)
        changed = bool((self.marked != before).any())
        if changed:
            self.version += 1
        return changed

    def _apply(self, points_agent, pose, clear: bool):
        cells = self.base.world_to_cell(agent_to_world(points_agent, pose))
        cells = cells[self.base.in_bounds(cells)]
        cells = cells[~self.walls[cells[:, 1], cells[:, 0]]]
        cells = np.unique(cells, axis=0)               # one sighting a frame per cell
        r, c = cells[:, 1], cells[:, 0]
        if clear:
            frees = np.minimum(self.frees[r, c] + 1, 1000)
            gone = (self.hits[r, c] < self.config.min_hits) | (frees >= self.config.clear_after)
            self.hits[r, c] = np.where(gone, 0, self.hits[r, c])
            self.frees[r, c] = np.where(gone, 0, frees)
        else:
            self.hits[r, c] = np.minimum(self.hits[r, c] + 1, 1000)
            self.frees[r, c] = 0
