"""Re-planning after new obstacle marks on a large map, in a window around the robot.

A whole goal field on a 1000 x 1000 map costs a few hundred milliseconds; marks (bumps, what
a sensor sees) arrive several times a second. Marks only ever raise costs, so the goal field
made before them is a lower bound of the true distance everywhere. After a mark we solve
only a window around the robot, seeded on its border by that old field, and follow the old
field from where the window's path leaves it. When that continuation crosses no cell whose
cost has changed since the old field was made, the path is as short as a whole new field's
(its cost equals a lower bound), up to the ties any grid path has; when it does cross one,
the window grows, and then the whole field is made again (and the changed cells forgotten).
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import tcod.path

from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.planner import _COST_SCALE, _EDGES, _UNREACHED, FloorPlanPlanner, PlanResult, _finite_point


class _GoalEntry:
    """One goal's field and what changed since it was made."""

    def __init__(self, field: np.ndarray):
        self.field = field
        self.changed = np.zeros(field.shape, dtype=bool)   # cells whose cost rose since `field`
        self.any_changed = False
        self.window = None                                 # (r0, r1, c0, c1, local field), for the current costs


class WindowReplanner(FloorPlanPlanner):
    """A copy of a FloorPlanPlanner whose obstacles can be added in place (`add_obstacles`),
    and whose queries after an addition solve a window of `replan_window` m (at least)
    around the start. The goal fields the floor plan's planner has made are its first."""

    def __init__(self, base: FloorPlanPlanner, replan_window: float = 3.0):
        if not (math.isfinite(replan_window) and replan_window > 0):
            raise PlanningError(PlanningError.INVALID_INPUT, f"replan_window must be > 0 m, got {replan_window}")
        self.floorplan, self.config = base.floorplan, base.config
        self.clearance, self.traversable, self.cost = base.clearance.copy(), base.traversable.copy(), base.cost.copy()
        self.obstacles = base.floorplan.obstacle_mask(self.config.lethal_threshold,
                                                     self.config.unknown_is_obstacle).copy()
        self.replan_window = float(replan_window)
        self.marks = np.zeros(self.obstacles.shape, dtype=bool)   # cells add_obstacles was given
        self._fields = type(base._fields)()
        self._entries: dict[tuple[int, int], _GoalEntry] = {k: _GoalEntry(f) for k, f in base._fields.items()}
        self.full_solves = 0          # whole fields made (first queries for a goal, and fallbacks)
        self.window_solves = 0        # window fields made

    # -- marks -------------------------------------------------------------------------------
    def add_obstacles(self, cells) -> int:
        """Mark cells (N, 2) as (col, row) obstacles; -> cells whose cost changed."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if len(cells) == 0:
            return 0
        h, w = self.obstacles.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
        cells = cells[inside]
        self.marks[cells[:, 1], cells[:, 0]] = True
        cells = cells[~self.obstacles[cells[:, 1], cells[:, 0]]]
        if len(cells) == 0:
            return 0
        self.obstacles[cells[:, 1], cells[:, 0]] = True
        res = self.floorplan.resolution
        reach = int(math.ceil((self.config.robot_radius + self.config.wall_cost_distance) / res)) + 2
        # cells whose cost can change: within `reach` of a new obstacle; the obstacles that
        # set their clearance within that reach: within 2 x reach
        (c_lo, r_lo), (c_hi, r_hi) = cells.min(axis=0), cells.max(axis=0)
        ir0, ir1, ic0, ic1 = max(0, r_lo - reach), min(h, r_hi + reach + 1), max(0, c_lo - reach), min(w, c_hi + reach + 1)
        or0, or1, oc0, oc1 = max(0, ir0 - reach), min(h, ir1 + reach), max(0, ic0 - reach), min(w, ic1 + reach)
        free = (~self.obstacles[or0:or1, oc0:oc1]).astype(np.uint8)
        local = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res - 0.5 * res
        inner = local[ir0 - or0:ir1 - or0, ic0 - oc0:ic1 - oc0]
        # exact within `reach`: the nearer of the old obstacles and the new ones (all in the window)
        clearance = np.minimum(self.clearance[ir0:ir1, ic0:ic1], inner)
        self.clearance[ir0:ir1, ic0:ic1] = clearance
        traversable = clearance > self.config.robot_radius
        cost = np.zeros(clearance.shape, dtype=np.int32)
        cost[traversable] = _COST_SCALE
        near = traversable & (clearance <= self.config.robot_radius + self.config.wall_cost_distance)
        cost[near] = int(round(_COST_SCALE * (1.0 + self.config.wall_cost)))
        changed = cost != self.cost[ir0:ir1, ic0:ic1]
        self.traversable[ir0:ir1, ic0:ic1] = traversable
        self.cost[ir0:ir1, ic0:ic1] = cost
        n = int(changed.sum())
        if n:
            self._fields.clear()
            for entry in self._entries.values():
                entry.changed[ir0:ir1, ic0:ic1] |= changed
                entry.any_changed = True
                entry.window = None
        return n

    # -- queries -----------------------------------------------------------------------------
    def plan(self, start_xy, goal_xy) -> PlanResult:
        start_xy = _finite_point(start_xy, "start")
        goal_xy = _finite_point(goal_xy, "goal")
        goal_cell, goal_snap = self.goal_cell(goal_xy)
        entry = self._entry(goal_cell)
        cells, start_snap = None, 0.0
        if entry.any_changed:
            found = self._window_path(entry, start_xy, goal_cell)
            if found is None:                      # the old field is no guide here any more
                entry = self._solve(goal_cell)
            else:
                cells, start_snap = found
        if cells is None:
            start_cell, start_snap = self._start_cell(start_xy, entry.field)
            cells = tcod.path.hillclimb2d(entry.field, (start_cell[1], start_cell[0]), edge_map=_EDGES)[:, ::-1]
        return self._result(cells, start_xy, goal_xy, start_snap, goal_snap)

    def distance_field(self, goal_cell) -> np.ndarray:
        """The exact field for the current costs (made whole if marks changed it)."""
        entry = self._entry(goal_cell)
        if entry.any_changed:
            entry = self._solve(goal_cell)
        return entry.field

    # -- helpers -----------------------------------------------------------------------------
    def _entry(self, goal_cell) -> _GoalEntry:
        key = (int(goal_cell[0]), int(goal_cell[1]))
        entry = self._entries.get(key)
        if entry is None:
            entry = self._solve(key)
        return entry

    def _solve(self, goal_cell) -> _GoalEntry:
        key = (int(goal_cell[0]), int(goal_cell[1]))
        self._entries.pop(key, None)
        self._fields.pop(key, None)
        entry = _GoalEntry(super().distance_field(key))
        self.full_solves += 1
        self._entries[key] = entry
        while len(self._entries) > max(1, self.config.cache_goals):
            self._entries.pop(next(iter(self._entries)))
        return entry

    def _window_path(self, entry: _GoalEntry, start_xy, goal_cell):
        """(path cells, start snap) through a window around the start that is as short as a
        whole new field's, or None when the window cannot show that (then: a whole field)."""
        cell = self.floorplan.world_to_cell(start_xy)
        if not self.floorplan.in_bounds(cell):
            return None                            # the whole-field query names the error
        h, w = self.cost.shape
        c, r = int(cell[0]), int(cell[1])
        margin = int(math.ceil(self.replan_window / self.floorplan.resolution))
        for _ in range(2):                         # the window, then one twice its size
            win = entry.window
            if win is None or not (win[0] <= r < win[1] and win[2] <= c < win[3]) or win[5] < margin:
                win = entry.window = self._window_field(entry, r, c, margin, goal_cell)
            r0, r1, c0, c1, local, _ = win
            snapped = self._snap((c - c0, r - r0), start_xy, local, reached=True, offset=(c0, r0))
            if snapped is not None:
                (sc, sr), snap = snapped
                inner = tcod.path.hillclimb2d(local, (sr - r0, sc - c0), edge_map=_EDGES)[:, ::-1]
                # leave the window at the first border cell that kept the old field's value (a
                # seed): the descent goes on outside, not along the border
                on_ring = ((inner[:, 1] == 0) | (inner[:, 1] == r1 - r0 - 1) | (inner[:, 0] == 0)
                           | (inner[:, 0] == c1 - c0 - 1))
                inner = inner + (c0, r0)
                seeds = np.nonzero(on_ring & (local[inner[:, 1] - r0, inner[:, 0] - c0]
                                              == entry.field[inner[:, 1], inner[:, 0]]))[0]
                if len(seeds):
                    inner = inner[:seeds[0] + 1]
                end = inner[-1]
                if end[0] == goal_cell[0] and end[1] == goal_cell[1]:
                    return inner, snap
                rest = tcod.path.hillclimb2d(entry.field, (int(end[1]), int(end[0])), edge_map=_EDGES)[:, ::-1]
                if not entry.changed[rest[:, 1], rest[:, 0]].any():
                    return np.vstack([inner, rest[1:]]), snap
            margin *= 2
        return None

    def _window_field(self, entry: _GoalEntry, r, c, margin, goal_cell):
        """The field in the window around (r, c) for the current costs, seeded on its border
        (and at the goal, when inside) by the old field."""
        h, w = self.cost.shape
        r0, r1, c0, c1 = max(0, r - margin), min(h, r + margin + 1), max(0, c - margin), min(w, c + margin + 1)
        cost = np.ascontiguousarray(self.cost[r0:r1, c0:c1])
        local = np.full(cost.shape, _UNREACHED, dtype=np.int32)
        old = entry.field[r0:r1, c0:c1]
        ring = np.zeros(cost.shape, dtype=bool)
        ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
        seed = ring & (cost > 0) & (old != _UNREACHED)
        local[seed] = old[seed]
        gc, gr = int(goal_cell[0]), int(goal_cell[1])
        if r0 <= gr < r1 and c0 <= gc < c1:
            local[gr - r0, gc - c0] = 0
        tcod.path.dijkstra2d(local, cost, edge_map=_EDGES, out=local)
        self.window_solves += 1
        return r0, r1, c0, c1, local, margin
