"""A contact sheet of camera frames in the simulator's looks: what training data and the
held-out look show the camera, to judge by eye."""
from __future__ import annotations

import math

import cv2
import numpy as np

from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig


def view_poses(world, n: int) -> list:
    """n poses a robot would drive through: 1.5 m along each episode's path, facing along it."""
    planner = FloorPlanPlanner(world.true_map(), PlannerConfig(wall_cost=0.0, snap_distance=0.3))
    poses = []
    for ep in world.episodes:
        try:
            path = planner.plan(ep.start[:2], ep.goal).path
        except PlanningError:
            continue
        k = min(len(path) - 2, int(1.5 / world.floorplan.resolution))
        if k < 1:
            continue
        d = path[k + 1] - path[k]
        poses.append((float(path[k][0]), float(path[k][1]), math.atan2(d[1], d[0])))
        if len(poses) == n:
            break
    return poses


def frames(world, look: str, n: int, scale: int = 2, seed: int = 0) -> list:
    """n frames of `world` in `look` (episode looks seed .. seed + n - 1), scaled up for viewing."""
    from glocdiff_ros.sim.agv import AgvSim, SimConfig

    sim = AgvSim(world, SimConfig(look=look))
    out = []
    try:
        for i, pose in enumerate(view_poses(world, n)):
            sim.randomize_look(seed + i)
            sim.reset(pose)
            rgb, _ = sim.render()
            out.append(cv2.resize(rgb, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST))
    finally:
        sim.close()
    return out


def contact_sheet(rows: list, labels: list, gap: int = 4) -> np.ndarray:
    """Rows of equal-size RGB frames -> one RGB image, each row under its label."""
    h, w = rows[0][0].shape[:2]
    cols = max(len(r) for r in rows)
    band = 22
    sheet = np.full((len(rows) * (h + band + gap) + gap, cols * (w + gap) + gap, 3), 255, np.uint8)
    for r, (row, label) in enumerate(zip(rows, labels)):
        y = gap + r * (h + band + gap)
        cv2.putText(sheet, label, (gap, y + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        for c, img in enumerate(row):
            x = gap + c * (w + gap)
            sheet[y + band:y + band + h, x:x + w] = img
    return sheet
