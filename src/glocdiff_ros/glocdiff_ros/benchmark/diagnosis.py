"""Why episodes fail: each failed episode of a log sorted by what its pose trace shows in its
last 30 s, and success by the length of the true shortest path, with how far (against that
path) and how fast the reached and the missed drove (`glocdiff eval --diagnose`).

The sorting, first match wins (the world is regenerated from the scene's seed, the floor-plan
distance to the goal is the A* length on the plan):
    too slow         still closing in: the floor-plan distance fell by over 1 m in the window
    wedged at furniture / at a wall or door frame
                     stayed within 0.5 m, beside furniture (not on the plan) or a wall of the plan
    oscillating      moved over 3 m in the window but stayed within 1.5 m of where it was
    led the wrong way  ended no nearer the goal along the floor plan than it started
    stalled          anything else
"""
from __future__ import annotations

import math
import statistics
from pathlib import Path

import numpy as np

from glocdiff_ros.benchmark.logs import load_rows, load_traces

WINDOW = 30.0          # s at the end of the episode
CATEGORIES = ("too slow", "wedged at furniture", "wedged at a wall or door frame", "oscillating",
              "led the wrong way", "stalled")
LENGTH_BINS = ((0.0, 10.0), (10.0, 25.0), (25.0, math.inf))   # m of true shortest path


def classify(trace, time_s: float, distance_to_goal, near_furniture, near_wall) -> str:
    """One failed episode's category. trace: (N, 2) poses evenly over time_s seconds;
    distance_to_goal(xy) -> floor-plan metres; near_furniture / near_wall(xy) -> metres to it."""
    trace = np.asarray(trace, dtype=float).reshape(-1, 2)
    if len(trace) < 2:
        return "stalled"
    step = time_s / (len(trace) - 1)
    window = trace[-max(2, int(round(WINDOW / step)) + 1):]
    spread = float(np.linalg.norm(window - window.mean(axis=0), axis=1).max())
    moved = float(np.linalg.norm(np.diff(window, axis=0), axis=1).sum())
    d0, d1 = distance_to_goal(window[0]), distance_to_goal(window[-1])
    if d0 - d1 > 1.0:
        return "too slow"
    if spread < 0.5:
        end = window[-1]
        return "wedged at furniture" if near_furniture(end) < near_wall(end) else "wedged at a wall or door frame"
    if moved > 3.0 and spread < 1.5:
        return "oscillating"
    if distance_to_goal(trace[-1]) >= distance_to_goal(trace[0]) - 0.25:
        return "led the wrong way"
    return "stalled"


def _world_probes(seed, episodes, map_yaml=None):
    """The scene's world -> (floor-plan planner, metres-to-furniture(xy), metres-to-wall(xy))."""
    import cv2

    from glocdiff_ros.benchmark.runner import scene_world
    from glocdiff_ros.core.planner import FloorPlanPlanner

    world = scene_world(seed, episodes, map_yaml)
    plan, truth = world.floorplan, world.true_map()
    walls = plan.obstacle_mask(65, True)
    furniture = truth.obstacle_mask(65, True) & ~walls
    res = plan.resolution

    def distance_to(mask):
        if not mask.any():
            return lambda xy: math.inf
        dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res

        def probe(xy):
            c = plan.world_to_cell(np.asarray(xy, dtype=float))
            return float(dist[c[1], c[0]]) if plan.in_bounds(c) else math.inf
        return probe

    return world, FloorPlanPlanner(plan), distance_to(furniture), distance_to(walls)


def length_bin(rows, lo: float, hi: float) -> dict:
    """SR@inf of the episodes whose true shortest path is in [lo, hi) m, and why the rest fail
    there: how much longer than that path they drove, how fast, how often they bumped."""
    inside = [r for r in rows if lo <= r["geodesic"] < hi]
    reached = [r for r in inside if r["success"]]
    missed = [r for r in inside if not r["success"]]

    def medians(group):
        if not group:
            return math.nan, math.nan
        return (statistics.median(r["path_length"] / max(r["geodesic"], 1e-6) for r in group),
                statistics.median(r["path_length"] / max(r["time"], 1e-6) for r in group))
    return {"lo": lo, "hi": hi, "episodes": len(inside),
            "sr": 100.0 * len(reached) / len(inside) if inside else math.nan,
            "collisions": statistics.fmean(r["collisions"] for r in inside) if inside else math.nan,
            "reached": medians(reached), "missed": medians(missed)}


def diagnose(out, method: str) -> dict:
    """Failures of <out>/<method>.jsonl sorted (CATEGORIES) and SR by path length."""
    from glocdiff_ros.core.errors import PlanningError

    log = Path(out) / f"{method}.jsonl"
    rows = load_rows(log)
    traces = load_traces(log, rows)
    episodes = max((r["episode"] for r in rows), default=-1) + 1
    counts = {c: [] for c in CATEGORIES}
    untraced = 0
    worlds = {}
    for r in rows:
        if r["success"]:
            continue
        trace = traces.get((r["scene"], r["episode"]))
        if trace is None:
            untraced += 1
            continue
        if r["scene"] not in worlds:
            worlds[r["scene"]] = _world_probes(r["scene"], episodes)
        world, planner, to_furniture, to_wall = worlds[r["scene"]]
        goal = world.episodes[r["episode"]].goal

        def to_goal(xy, planner=planner, goal=goal):
            try:
                return planner.plan(xy, goal).length
            except PlanningError:
                return math.inf
        counts[classify(trace, r["time"], to_goal, to_furniture, to_wall)].append(r["collisions"])
    bins = [length_bin(rows, lo, hi) for lo, hi in LENGTH_BINS]
    return {"method": method, "episodes": len(rows), "failures": sum(not r["success"] for r in rows),
            "untraced": untraced, "counts": counts, "bins": bins}


def report(result: dict) -> str:
    untraced = f"; {result['untraced']} without a pose trace, not sorted" if result["untraced"] else ""
    lines = [f"{result['method']}: {result['failures']} of {result['episodes']} episodes not reached "
             f"(SR@inf){untraced}", "", "| failure | episodes | collisions (median) |", "|---|---|---|"]
    for c in CATEGORIES:
        hits = result["counts"][c]
        lines.append(f"| {c} | {len(hits)} | {statistics.median(hits) if hits else '-'} |")
    lines += ["", "Driven / shortest and speed are medians of the reached and the missed episodes; "
              "collisions the mean of all.", "",
              "| true shortest path | episodes | SR@inf | collisions | driven / shortest, reached | missed "
              "| speed m/s, reached | missed |", "|---|---|---|---|---|---|---|---|"]

    def cell(value, digits):
        return "-" if not math.isfinite(value) else f"{value:.{digits}f}"
    for b in result["bins"]:
        lo, hi = b["lo"], b["hi"]
        span = f"{lo:.0f}-{hi:.0f} m" if math.isfinite(hi) else f"over {lo:.0f} m"
        lines.append(f"| {span} | {b['episodes']} | {cell(b['sr'], 1)} | {cell(b['collisions'], 1)} "
                     f"| {cell(b['reached'][0], 2)} | {cell(b['missed'][0], 2)} "
                     f"| {cell(b['reached'][1], 2)} | {cell(b['missed'][1], 2)} |")
    return "\n".join(lines) + "\n"
