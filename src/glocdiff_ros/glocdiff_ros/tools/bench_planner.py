"""`glocdiff bench planner`: floor-plan planner timings on 1000x1000 and 300x300 mazes.

For each maze (rooms and doors from the simulator's layout generator, 5 cm cells): the
first query for a new goal (the Dijkstra field), new starts for the same goal (a robot
moving along the path, and random starts), a plain heapq A* on the same grid and cost, and
our cost against that exact optimum; then the re-plan after each new mark (a bump every
metre of a drive along the path, marked as planner_node marks it), in a window around the
robot as planner_node does on maps over window_replan_cells, and whole. Last line: one JSON
object.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from glocdiff_ros.core.planner import FloorPlanPlanner, MarkedPlanner, PlannerConfig, exact_grid_cost
from glocdiff_ros.sim.layout import LayoutConfig, generate_layout


def bench_maze(cells: int, seed: int, goals: int, rng) -> dict:
    res = 0.05
    size = cells * res
    layout = generate_layout(seed, LayoutConfig(width=size, height=size, max_room=8.0))
    plan = layout.rasterize(res)
    t0 = time.perf_counter()
    planner = FloorPlanPlanner(plan, PlannerConfig())
    init_ms = (time.perf_counter() - t0) * 1e3
    free = np.argwhere(planner.traversable)
    first, nxt, ratios, lengths, heapq_ms = [], [], [], [], []
    for k in range(goals):
        # far-apart start and goal: opposite corners of the building, jittered
        s_xy = np.array([0.5 + 0.5 * k, 0.5]) + rng.uniform(0, 1, 2)
        g_xy = np.array([size - 1.0 - 0.5 * k, size - 1.0]) - rng.uniform(0, 1, 2)
        planner._fields.clear()
        t0 = time.perf_counter()
        r = planner.plan(s_xy, g_xy)
        first.append((time.perf_counter() - t0) * 1e3)
        # a robot moving along the path, then random starts anywhere
        for p in r.path[:: max(1, len(r.path) // 20)]:
            t0 = time.perf_counter()
            planner.plan(p + rng.normal(0, 0.05, 2), g_xy)
            nxt.append((time.perf_counter() - t0) * 1e3)
        for i in rng.choice(len(free), 20, replace=False):
            t0 = time.perf_counter()
            planner.plan(plan.cell_to_world(free[i, ::-1]), g_xy)
            nxt.append((time.perf_counter() - t0) * 1e3)
        start_cell = tuple(int(v) for v in plan.world_to_cell(r.path[0]))
        goal_cell = tuple(int(v) for v in plan.world_to_cell(r.goal))
        t0 = time.perf_counter()
        exact = exact_grid_cost(planner.cost / 4.0, start_cell, goal_cell, res)
        heapq_ms.append((time.perf_counter() - t0) * 1e3)
        ours = planner.path_cost(plan.world_to_cell(planner.plan(r.path[0], g_xy).path))
        ratios.append(ours / exact)
        lengths.append(r.length)
    window, whole = replan_after_marks(plan, r.path, g_xy, window=True), replan_after_marks(plan, r.path, g_xy, window=False)
    return {
        "cells": f"{cells}x{cells}", "init_ms": init_ms,
        "replan_ms": statistics.median(window["ms"]), "replan_p95_ms": float(np.percentile(window["ms"], 95)),
        "replan_max_ms": max(window["ms"]), "replan_whole_ms": statistics.median(whole["ms"]),
        "replan_marks": len(window["ms"]), "replan_same_cost": window["cost"] == whole["cost"],
        "first_query_ms": statistics.median(first), "first_query_max_ms": max(first),
        "next_query_ms": statistics.median(nxt), "next_query_p95_ms": float(np.percentile(nxt, 95)),
        "next_query_max_ms": max(nxt), "heapq_ms": statistics.median(heapq_ms),
        "length_ratio": max(ratios), "path_length_m": statistics.median(lengths),
    }


def replan_after_marks(plan, path, goal, window: bool, every: int = 20) -> dict:
    """A drive along `path` that bumps into something ahead every `every` cells: the time of
    mark + re-plan (ms) and the plan's cost after each."""
    from glocdiff_ros.core.settings import PlannerNodeConfig, config_from, read_params

    params = read_params("planner_node")
    config = config_from(PlannerConfig, params)
    config.window_replan_cells = 0 if window else plan.grid.size + 1
    planner = MarkedPlanner(plan, config, contact_depth=float(config_from(PlannerNodeConfig, params).contact_depth))
    planner.plan(path[0], goal)
    ms, cost = [], []
    for k in range(every, len(path) - every, every):
        d = path[k + 5] - path[k]
        pose = np.array([path[k][0], path[k][1], np.arctan2(d[1], d[0])])
        t0 = time.perf_counter()
        planner.mark_contact(pose, 0.0)
        result = planner.plan(pose[:2], goal)
        ms.append((time.perf_counter() - t0) * 1e3)
        cost.append(round(result.cost, 6))
    return {"ms": ms, "cost": cost}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench planner", description=__doc__)
    ap.add_argument("--goals", type=int, default=3, help="goals per maze (default 3)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    out = {}
    for cells in (1000, 300):
        r = bench_maze(cells, args.seed, args.goals, rng)
        print(f"{r['cells']:>9}: init {r['init_ms']:.1f} ms | first query {r['first_query_ms']:.1f} ms "
              f"(max {r['first_query_max_ms']:.1f}) | next query p50 {r['next_query_ms']:.2f} ms, "
              f"p95 {r['next_query_p95_ms']:.2f}, max {r['next_query_max_ms']:.2f} | heapq A* "
              f"{r['heapq_ms']:.0f} ms | cost / exact optimum {r['length_ratio']:.5f} | path "
              f"{r['path_length_m']:.1f} m", flush=True)
        print(f"{'':>9}  re-plan after a new mark ({r['replan_marks']} marks): window p50 {r['replan_ms']:.1f} ms, "
              f"p95 {r['replan_p95_ms']:.1f}, max {r['replan_max_ms']:.1f} | whole p50 {r['replan_whole_ms']:.1f} ms "
              f"| same paths' cost: {'yes' if r['replan_same_cost'] else 'NO'}", flush=True)
        for k, v in r.items():
            if k != "cells":
                out[f"{k}_{cells}"] = round(v, 4) if isinstance(v, float) else v
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
