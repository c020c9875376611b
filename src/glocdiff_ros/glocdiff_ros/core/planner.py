"""Shortest paths on the floor plan (the paper's directional cue, A* on the plan).

For a fixed goal we compute one exact Dijkstra field over the 8-connected grid (tcod, in C)
and answer every new start by hill-climbing it: the robot asks for a path every cycle, the
goal changes rarely. Step weights are 70 (straight) and 99 (diagonal, 99/70 = 1.41429 vs
sqrt(2) = 1.41421), times a per-cell cost of 1 + wall_cost near walls, so paths are within
0.01% of the exact 8-connected optimum of the same cost.
"""
from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict

import cv2
import numpy as np
import tcod.path

from glocdiff_ros.core.costmap import ObstacleGrid, ObstacleGridConfig, SeenObstacleConfig, SeenObstacles, contact_points
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.geometry import polyline_length

_STRAIGHT, _DIAGONAL = 70, 99
_EDGES = np.array([[_DIAGONAL, _STRAIGHT, _DIAGONAL], [_STRAIGHT, 0, _STRAIGHT], [_DIAGONAL, _STRAIGHT, _DIAGONAL]])
_COST_SCALE = 4  # per-cell cost is an integer: 4 = 1.0, so wall_cost resolves to 0.25
_UNREACHED = np.iinfo(np.int32).max


@dataclasses.dataclass
class PlannerConfig:
    """Floor-plan planner parameters (names follow Nav2 where Nav2 has the concept)."""

    robot_radius: float = 0.18        # m; cells closer than this to an obstacle are not traversable
    wall_cost: float = 0.5            # extra cost per step near walls (the authors used +0.5 at 0.1 m)
    wall_cost_distance: float = 0.10  # m beyond robot_radius within which wall_cost applies
    snap_distance: float = 0.5        # m; a start/goal in an obstacle moves to free space this close
    lethal_threshold: int = 65        # OccupancyGrid value from which a cell is an obstacle
    unknown_is_obstacle: bool = True  # -1 cells are obstacles
    cache_goals: int = 4              # goal fields kept
    # after a new mark, maps of more cells than this re-plan in a window of replan_window m
    # around the robot (core.replanning; the same path, in milliseconds); smaller ones re-plan whole
    window_replan_cells: int = 250000
    replan_window: float = 3.0        # m
    # MarkedPlanner: a marked route this many times the floor plan's, and detour_min m longer,
    # is taken for marks that closed a passable gap (seen depth and deep bumps on both sides of
    # a narrow one): the seen marks are dropped, then the bumps re-marked as felt (0: never)
    detour_factor: float = 0.0
    detour_min: float = 10.0          # m
    # MarkedPlanner: cells this near a mark (bump or seen) are marked too, so that a gap beside
    # furniture must be this much wider than the robot before the guidance threads it (Nav2's
    # inflation, for the marks only: the floor plan's doors keep their width)
    mark_inflation: float = 0.0       # m


@dataclasses.dataclass
class PlanResult:
    """A path from start to goal in world coordinates, with what the planner had to adjust."""

    path: np.ndarray          # (N, 2) metres, map frame; first point the start, last the goal
    length: float             # metres along path
    cost: float               # weighted length (metres x cell cost), the quantity minimised
    start_snap: float         # metres the start was moved to reach free space (0 if not)
    goal_snap: float          # metres the goal was moved
    goal: np.ndarray          # (2,) goal actually used (after snapping)


class FloorPlanPlanner:
    """Shortest paths on one floor plan; per-goal distance fields are cached."""

    def __init__(self, floorplan: FloorPlan, config: PlannerConfig | None = None):
        self.floorplan = floorplan
        self.config = config or PlannerConfig()
        res = floorplan.resolution
        obstacles = floorplan.obstacle_mask(self.config.lethal_threshold, self.config.unknown_is_obstacle)
        free = (~obstacles).astype(np.uint8)
        # Distance (m) from each cell centre to the nearest obstacle cell's edge (the centre
        # distance less half a cell: an obstacle fills its whole cell, not just its centre).
        self.clearance = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res - 0.5 * res
        self.traversable = self.clearance > self.config.robot_radius
        cost = np.zeros(free.shape, dtype=np.int32)
        cost[self.traversable] = _COST_SCALE
        near = self.traversable & (self.clearance <= self.config.robot_radius + self.config.wall_cost_distance)
        cost[near] = int(round(_COST_SCALE * (1.0 + self.config.wall_cost)))
        self.cost = cost  # [row, col]
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()

    # -- queries ---------------------------------------------------------------------------
    def plan(self, start_xy, goal_xy) -> PlanResult:
        """Shortest path from start to goal. Raises PlanningError with a named code."""
        start_xy = _finite_point(start_xy, "start")
        goal_xy = _finite_point(goal_xy, "goal")
        goal_cell, goal_snap = self.goal_cell(goal_xy)
        field = self.distance_field(goal_cell)
        start_cell, start_snap = self._start_cell(start_xy, field)
        cells = tcod.path.hillclimb2d(field, (start_cell[1], start_cell[0]), edge_map=_EDGES)[:, ::-1]
        return self._result(cells, start_xy, goal_xy, start_snap, goal_snap)

    def _result(self, cells, start_xy, goal_xy, start_snap, goal_snap) -> PlanResult:
        """A cell path (col, row) as a PlanResult."""
        pts = self.floorplan.cell_to_world(cells)
        # The path begins at the robot and ends at the goal, not at their cell centres.
        pts[0] = start_xy if start_snap == 0.0 else pts[0]
        goal_used = goal_xy if goal_snap == 0.0 else pts[-1].copy()
        if len(pts) == 1:
            pts = np.vstack([pts, goal_used])
        else:
            pts[-1] = goal_used
        return PlanResult(path=pts, length=polyline_length(pts),
                          cost=self.path_cost(cells), start_snap=start_snap, goal_snap=goal_snap,
                          goal=np.asarray(goal_used, dtype=float))

    def goal_cell(self, goal_xy):
        """The goal's cell (col, row), snapped to traversable space; errors name the problem."""
        cell = self.floorplan.world_to_cell(goal_xy)
        if not self.floorplan.in_bounds(cell):
            w, h = self.floorplan.size_m
            ox, oy = self.floorplan.origin[:2]
            raise PlanningError(PlanningError.GOAL_OUTSIDE_MAP,
                                f"goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) is outside the map "
                                f"[{ox:.2f}, {ox + w:.2f}] x [{oy:.2f}, {oy + h:.2f}]")
        snapped = self._snap(cell, goal_xy, self.traversable)
        if snapped is None:
            raise PlanningError(PlanningError.GOAL_IN_OBSTACLE,
                                f"goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) is in an obstacle (or within "
                                f"robot_radius {self.config.robot_radius} m of one) and no free cell is "
                                f"within snap_distance {self.config.snap_distance} m")
        return snapped

    def distance_field(self, goal_cell) -> np.ndarray:
        """Exact weighted distance to goal_cell for every cell ([row, col], int32); cached."""
        key = (int(goal_cell[0]), int(goal_cell[1]))
        field = self._fields.get(key)
        if field is not None:
            self._fields.move_to_end(key)
            return field
        field = tcod.path.maxarray(self.cost.shape, dtype=np.int32)
        field[key[1], key[0]] = 0
        tcod.path.dijkstra2d(field, self.cost, edge_map=_EDGES, out=field)  # edge_map: ~10% faster
        self._fields[key] = field
        while len(self._fields) > max(1, self.config.cache_goals):
            self._fields.popitem(last=False)
        return field

    def path_cost(self, cells) -> float:
        """Weighted length in metres of a cell path, with exact step lengths (1 and sqrt 2)."""
        cells = np.asarray(cells)
        if len(cells) < 2:
            return 0.0
        steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
        step_len = np.where(steps == 2, math.sqrt(2.0), 1.0)
        entered = self.cost[cells[1:, 1], cells[1:, 0]] / _COST_SCALE
        return float((step_len * entered).sum() * self.floorplan.resolution)

    # -- helpers ---------------------------------------------------------------------------
    def _start_cell(self, start_xy, field):
        cell = self.floorplan.world_to_cell(start_xy)
        if not self.floorplan.in_bounds(cell):
            raise PlanningError(PlanningError.START_OUTSIDE_MAP,
                                f"start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) is outside the map")
        snapped = self._snap(cell, start_xy, field, reached=True)
        if snapped is not None:
            return snapped
        if self.traversable[cell[1], cell[0]] or self._snap(cell, start_xy, self.traversable) is not None:
            raise PlanningError(PlanningError.NO_PATH,
                                f"no path from ({start_xy[0]:.2f}, {start_xy[1]:.2f}) to the goal: "
                                "they lie in unconnected parts of the floor plan")
        raise PlanningError(PlanningError.START_IN_OBSTACLE,
                            f"start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) is in an obstacle and no free "
                            f"cell is within snap_distance {self.config.snap_distance} m")

    def _snap(self, cell, xy, allowed: np.ndarray, reached: bool = False, offset=(0, 0)):
        """Nearest allowed cell within snap_distance of xy -> ((col, row), metres moved), or None.

        allowed: a boolean mask, or (reached=True) a distance field whose reached cells count;
        cell indexes it; offset: the map cell (col, row) of its [0, 0] (a window of the map)."""
        c, r = int(cell[0]), int(cell[1])
        if (allowed[r, c] != _UNREACHED) if reached else allowed[r, c]:
            return (c + offset[0], r + offset[1]), 0.0
        res = self.floorplan.resolution
        k = int(math.ceil(self.config.snap_distance / res)) + 1
        r0, r1 = max(0, r - k), min(allowed.shape[0], r + k + 1)
        c0, c1 = max(0, c - k), min(allowed.shape[1], c + k + 1)
        window = allowed[r0:r1, c0:c1]
        rows, cols = np.nonzero(window != _UNREACHED if reached else window)
        if len(rows) == 0:
            return None
        cand = np.stack([cols + c0 + offset[0], rows + r0 + offset[1]], axis=1)
        centres = self.floorplan.cell_to_world(cand)
        d = np.linalg.norm(centres - np.asarray(xy, dtype=float), axis=1)
        i = int(np.argmin(d))
        if d[i] > self.config.snap_distance:
            return None
        return (int(cand[i, 0]), int(cand[i, 1])), float(d[i])


class MarkedPlanner:
    """The floor-plan planner, also avoiding obstacles marked since the last reset: what a
    sensor saw (`mark_points`: Map-A*, the LiDAR costmap A*) or where the robot bumped
    (`mark_contact`: planner_node's `contact_marks`).

    A floor plan lacks the furniture; a bump (bumper, or the simulator's contact) says where
    some is, for certain: it marks an arc of obstacle cells just outside the base around the
    bearing that touched (and `contact_depth` beyond it: furniture has depth), so that a
    doorway furniture blocks closes after a few bumps and the guidance takes the next way.
    When the marks cut the start or the goal off, the deep bumps are re-marked as only what
    was felt (the arcs; a bump beside a doorway marked deep can close the doorway it is
    beside), and when those still cut it off, all marks are cleared and the plan is the floor
    plan's (Nav2's clear-costmap recovery). With `seen`, what the camera's depth shows ahead
    is marked too (`mark_seen`: core.costmap.SeenObstacles, cleared when seen free again, and
    the first to go when the marks cut the way off). With `detour_factor`, a marked route that
    long against the floor plan's is treated the same way: marks on both sides of a narrow gap
    close a way the robot fits through, and the detour they make can outlast the episode."""

    def __init__(self, floorplan: FloorPlan, config: PlannerConfig | None = None, grid=None,
                 contact_depth: float = 0.0, seen: SeenObstacleConfig | None = None):
        """grid: an ObstacleGridConfig (default: one point marks a cell, 1 m range: bumps);
        contact_depth: how far beyond the touched arc a bump marks obstacle (m);
        seen: a SeenObstacleConfig to mark depth images by (None: mark_seen is refused)."""
        self.config = config or PlannerConfig()
        if not 0.0 <= contact_depth < 5.0:
            raise PlanningError(PlanningError.INVALID_INPUT, f"contact_depth must be in [0, 5) m, got {contact_depth}")
        if not 0.0 <= self.config.mark_inflation < 1.0:
            raise PlanningError(PlanningError.INVALID_INPUT,
                                f"mark_inflation must be in [0, 1) m, got {self.config.mark_inflation}")
        self.contact_depth = contact_depth
        self.base = FloorPlanPlanner(floorplan, self.config)
        self._walls = floorplan.obstacle_mask(self.config.lethal_threshold, self.config.unknown_is_obstacle)
        self._offsets = self._inflation_offsets()
        reach = max(1.0, self.config.robot_radius + 0.05 + contact_depth)   # a bump's marks all within range
        self.grid = ObstacleGrid(floorplan, grid or ObstacleGridConfig(min_hits=1, max_range=reach))
        self.seen = SeenObstacles(floorplan, seen) if seen is not None else None
        self.reset()

    def reset(self):
        self.grid.reset()
        if self.seen is not None:
            self.seen.reset()
        self.planner, self._version = self.base, self._versions()
        self._resets, self._added = None, 0     # the window re-planner's view of the marks
        self._contacts: list[tuple[np.ndarray, float]] = []   # (pose, bearing) of each bump since the reset
        self._sensed = False                                  # mark_points used: the marks are not all bumps
        self.depth = self.contact_depth                       # how deep bumps are marked now

    @property
    def marked_cells(self) -> int:
        """Cells marked now (bumps, sensed points, seen depth)."""
        return int(self._marks().sum())

    def mark_seen(self, depth, pose) -> bool:
        """A depth image seen at pose (map frame) by the seen config's camera: marks what it
        shows, clears what it shows free (core.costmap.SeenObstacles.update); -> whether the
        marks changed."""
        if self.seen is None:
            raise PlanningError(PlanningError.INVALID_INPUT, "this planner marks no depth (made without seen=)")
        _finite_point(pose[:2], "depth pose")
        c = self.seen.config
        return self.seen.update(depth, pose, c.camera_fov_deg, c.camera_height, c.camera_forward)

    def mark_points(self, points_agent, pose) -> int:
        """Obstacle points (N, 2) in the agent frame at pose (map frame); -> new obstacle cells."""
        self._sensed = True
        return self.grid.add_points(points_agent, pose)

    def mark_contact(self, pose, bearing: float):
        """A contact at pose (map frame), bearing (rad, base frame; NaN: ahead)."""
        _finite_point(pose[:2], "contact pose")
        if not math.isfinite(pose[2]):
            raise PlanningError(PlanningError.INVALID_INPUT, f"contact yaw must be finite, got {pose[2]}")
        pose = np.asarray(pose[:3], dtype=float)
        self._contacts.append((pose, float(bearing)))
        self.grid.add_points(contact_points(bearing, self.config.robot_radius, depth=self.depth), pose)

    def obstacle_window(self, xy, radius: float = 2.0, seen: bool = True) -> FloorPlan:
        """The square of cells within radius (m) of xy, clipped to the map: 100 where the floor
        plan or the marks make an obstacle (seen: the seen marks too, not only the bumps and
        sensed points), 0 elsewhere, placed in the map frame (planner_node publishes it for
        policy_node's map_clearance, and for a view of the marks)."""
        _finite_point(xy, "position")
        if not (math.isfinite(radius) and radius > 0):
            raise PlanningError(PlanningError.INVALID_INPUT, f"window radius must be > 0 m, got {radius}")
        plan = self.base.floorplan
        c, r = (int(v) for v in plan.world_to_cell(np.asarray(xy[:2], float)))
        k = int(math.ceil(radius / plan.resolution))
        r0, r1 = min(max(0, r - k), plan.height), max(0, min(plan.height, r + k + 1))
        c0, c1 = min(max(0, c - k), plan.width), max(0, min(plan.width, c + k + 1))
        r1, c1 = max(r0, r1), max(c0, c1)
        window = self._walls[r0:r1, c0:c1] | (self.grid.hits[r0:r1, c0:c1] >= self.grid.config.min_hits)
        if seen and self.seen is not None:
            window |= self.seen.marked[r0:r1, c0:c1]
        ox, oy, yaw = (float(v) for v in plan.origin)
        dx, dy = c0 * plan.resolution, r0 * plan.resolution
        corner = (ox + math.cos(yaw) * dx - math.sin(yaw) * dy, oy + math.sin(yaw) * dx + math.cos(yaw) * dy, yaw)
        return FloorPlan(np.where(window, 100, 0).astype(np.int8), plan.resolution, corner)

    def obstacles_near(self, xy, radius: float = 2.0, seen: bool = True) -> np.ndarray:
        """(N, 2) map-frame centres of the cells within radius (m) of xy that the floor plan
        or the marks make obstacles: what the policy's choice keeps off (map_clearance)."""
        return obstacle_points(self.obstacle_window(xy, radius, seen), xy, radius)

    def goal_cell(self, goal_xy):
        """As FloorPlanPlanner.goal_cell, on the floor plan (a goal is never refused for a mark)."""
        return self.base.goal_cell(goal_xy)

    def plan(self, start_xy, goal_xy) -> PlanResult:
        try:
            result = self._marked().plan(start_xy, goal_xy)
            if self.planner is self.base or not self._too_long(result, start_xy, goal_xy):
                return result
            return self._shorter(result, start_xy, goal_xy)
        except PlanningError:
            if self.planner is self.base:
                raise
        if self.seen is not None and self.seen.marked.any():
            self.seen.reset()         # the least certain marks go first
            try:
                return self._marked().plan(start_xy, goal_xy)
            except PlanningError:
                if self.planner is self.base:
                    raise
        if self.depth > 0.0 and self._contacts and not self._sensed:
            self._felt_only()
            try:
                return self._marked().plan(start_xy, goal_xy)
            except PlanningError:
                pass
        result = self.base.plan(start_xy, goal_xy)   # a bad start (not the marks) raises here, marks kept
        self.reset()
        return result

    def _felt_only(self):
        """Until the next reset, bumps are marked as felt: the arcs, no depth beyond."""
        self.depth = 0.0
        self.grid.reset()
        for pose, bearing in self._contacts:
            self.grid.add_points(contact_points(bearing, self.config.robot_radius), pose)

    def _too_long(self, result: PlanResult, start_xy, goal_xy) -> bool:
        """Whether the marked route is so much longer than the floor plan's that the marks may
        have closed a passable gap (PlannerConfig.detour_factor, detour_min)."""
        c = self.config
        if c.detour_factor <= 0.0 or self._sensed or result.length <= c.detour_min:
            return False
        free = self.base.plan(start_xy, goal_xy).length
        return result.length > c.detour_factor * free and result.length - free > c.detour_min

    def _shorter(self, result: PlanResult, start_xy, goal_xy) -> PlanResult:
        """A detour: the least certain marks go, as when the way is cut off (the seen ones,
        then the bumps' depth), until the route is no detour; what the marks felt stays, so a
        gap that is really blocked closes again after a bump or two."""
        if self.seen is not None and self.seen.marked.any():
            self.seen.reset()
            result = self._marked().plan(start_xy, goal_xy)   # fewer marks: no new way is cut off
            if self.planner is self.base or not self._too_long(result, start_xy, goal_xy):
                return result
        if self.depth > 0.0 and self._contacts:
            self._felt_only()
            result = self._marked().plan(start_xy, goal_xy)
        return result

    def _inflation_offsets(self) -> np.ndarray:
        """(col, row) offsets of the cells within mark_inflation of a cell (itself included)."""
        r = int(math.floor(self.config.mark_inflation / self.base.floorplan.resolution + 1e-9))
        d = np.arange(-r, r + 1)
        dc, dr = np.meshgrid(d, d)
        inside = dc ** 2 + dr ** 2 <= r * r
        return np.stack([dc[inside], dr[inside]], axis=1)

    def _inflate(self, marked: np.ndarray) -> np.ndarray:
        offsets = self._offsets
        if len(offsets) <= 1 or not marked.any():
            return marked
        r = int(np.abs(offsets).max())
        disc = np.zeros((2 * r + 1, 2 * r + 1), np.uint8)
        disc[offsets[:, 1] + r, offsets[:, 0] + r] = 1
        return cv2.dilate(marked.astype(np.uint8), disc).astype(bool)

    def _versions(self):
        return self.grid.version, (self.seen.version if self.seen is not None else 0)

    def _marks(self) -> np.ndarray:
        marked = self.grid.hits >= self.grid.config.min_hits
        return marked | self.seen.marked if self.seen is not None else marked

    def _marked(self) -> FloorPlanPlanner:
        if self._versions() == self._version:
            return self.planner
        self._version = self._versions()
        large = self.base.cost.size > self.config.window_replan_cells
        resets = (self.grid.resets, self.seen.version if self.seen is not None else 0)
        if large and self.planner is not self.base and resets == self._resets:
            # between resets, bumps and sensed points only ever join the marks: add the new ones
            added = np.concatenate(self.grid.added[self._added:] or [np.zeros((0, 2), int)])
            self.planner.add_obstacles(inflate_cells(added, self._offsets))
            self._added = len(self.grid.added)
            return self.planner
        marked = self._inflate(self._marks())
        self._resets, self._added = resets, len(self.grid.added)
        if not marked.any():
            self.planner = self.base
        elif not large:
            grid = self.base.floorplan.grid.copy()
            grid[marked] = 100
            self.planner = FloorPlanPlanner(dataclasses.replace(self.base.floorplan, grid=grid), self.config)
        else:
            from glocdiff_ros.core.replanning import WindowReplanner

            self.planner = WindowReplanner(self.base, self.config.replan_window)
            self.planner.add_obstacles(np.argwhere(marked)[:, ::-1])
        return self.planner


def inflate_cells(cells, offsets) -> np.ndarray:
    """Cells (N, 2) with every offset (M, 2) added: (N x M, 2), not deduplicated (callers
    clip to the map)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(offsets) <= 1 or len(cells) == 0:
        return cells
    return (cells[:, None, :] + np.asarray(offsets, dtype=np.int64)[None, :, :]).reshape(-1, 2)


def segment_free(a, b, traversable: np.ndarray, floorplan: FloorPlan) -> bool:
    """True when every cell under the segment a-b (sampled at half a cell) is traversable."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.5 * floorplan.resolution))) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    cells = floorplan.world_to_cell(pts)
    inside = floorplan.in_bounds(cells)
    if not inside.all():
        return False
    return bool(traversable[cells[:, 1], cells[:, 0]].all())


def shortcut_path(path: np.ndarray, traversable: np.ndarray, floorplan: FloorPlan) -> np.ndarray:
    """Greedy line-of-sight shortening: from each kept point, jump to the farthest later
    point still visible. Turns an 8-connected path into a near any-angle one (used for the
    true shortest length of an episode and for smooth expert paths)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 3:
        return path
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = i + 1
        while j + 1 < len(path) and segment_free(path[i], path[j + 1], traversable, floorplan):
            j += 1
        out.append(path[j])
        i = j
    return np.array(out)


def _finite_point(xy, name):
    try:
        p = np.asarray(xy, dtype=float).reshape(-1)[:2]
    except (TypeError, ValueError):
        raise PlanningError(PlanningError.INVALID_INPUT, f"{name} must be (x, y), got {xy!r}") from None
    if p.shape != (2,) or not np.isfinite(p).all():
        raise PlanningError(PlanningError.INVALID_INPUT, f"{name} must be two finite numbers, got {xy!r}")
    return p


def exact_grid_cost(cost_cells: np.ndarray, start_cell, goal_cell, resolution: float) -> float:
    """Reference optimum: textbook heapq A* with float weights (1, sqrt 2) x cell cost and the
    octile heuristic (admissible: every cell cost is >= 1), so the result is exact.

    cost_cells: float (H, W), 0 = blocked. Cells are (col, row). Pure Python and slow: the
    tests and the benchmark use it to check FloorPlanPlanner, nothing else should.
    """
    import heapq

    h, w = cost_cells.shape
    sc, sr = start_cell
    gc, gr = goal_cell
    root2 = math.sqrt(2.0)

    def octile(r, c):
        dr, dc = abs(r - gr), abs(c - gc)
        return (dr + dc) + (root2 - 2.0) * min(dr, dc)

    dist = {(sr, sc): 0.0}
    heap = [(octile(sr, sc), 0.0, sr, sc)]
    moves = [(dr, dc, math.hypot(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
    closed = set()
    while heap:
        _, d, r, c = heapq.heappop(heap)
        if (r, c) in closed:
            continue
        closed.add((r, c))
        if r == gr and c == gc:
            return d * resolution
        for dr, dc, step in moves:
            nr, nc = r + dr, c + dc
            if 0 <= nr < h and 0 <= nc < w and cost_cells[nr, nc] > 0:
                nd = d + step * cost_cells[nr, nc]
                if nd < dist.get((nr, nc), math.inf):
                    dist[(nr, nc)] = nd
                    heapq.heappush(heap, (nd + octile(nr, nc), nd, nr, nc))
    return math.inf


def obstacle_points(window: FloorPlan, xy=None, radius: float = math.inf) -> np.ndarray:
    """(N, 2) map-frame centres of a grid's obstacle cells (value >= 65), those within radius
    of xy when given: MarkedPlanner.obstacle_window's, or the window planner_node published."""
    rows, cols = np.nonzero(window.grid >= 65)
    if len(rows) == 0:
        return np.zeros((0, 2))
    centres = window.cell_to_world(np.stack([cols, rows], axis=1))
    if xy is not None and math.isfinite(radius):
        centres = centres[np.linalg.norm(centres - np.asarray(xy[:2], float), axis=1) <= radius]
    return centres
