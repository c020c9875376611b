"""Top-down PNGs of worlds and driven paths, for people to look at."""
from __future__ import annotations

import cv2
import numpy as np

from glocdiff_ros.core.floorplan import FloorPlan


class TopDown:
    """A canvas over a floor plan: world coordinates in, BGR pixels out (y up)."""

    def __init__(self, floorplan: FloorPlan, scale: int = 4):
        self.fp = floorplan
        self.scale = scale
        g = np.flipud(floorplan.grid)
        img = np.full(g.shape + (3,), 255, np.uint8)
        img[g < 0] = (200, 200, 200)
        img[g >= 65] = (30, 30, 30)
        self.img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        self.caption: list[tuple[str, tuple | None]] = []   # (line, colour key or None), drawn above the map

    def px(self, xy) -> np.ndarray:
        p = (np.asarray(xy, dtype=float) - np.asarray(self.fp.origin[:2])) / self.fp.resolution
        p[..., 1] = self.fp.height - p[..., 1]
        return np.round(p * self.scale).astype(np.int32)

    def furniture(self, world, alpha: float = 0.85):
        over = self.img.copy()
        for f in world.furniture:
            big = f.footprint(self.fp.resolution / self.scale, self.fp.origin,
                              (self.fp.height * self.scale, self.fp.width * self.scale))
            over[np.flipud(big)] = tuple(int(255 * c) for c in f.rgba[2::-1])
        self.img = cv2.addWeighted(over, alpha, self.img, 1 - alpha, 0)

    def path(self, xy, colour, thickness=2):
        xy = np.asarray(xy, dtype=float)
        if len(xy) >= 2:
            cv2.polylines(self.img, [self.px(xy)], False, colour, thickness, cv2.LINE_AA)

    def marker(self, xy, colour, radius=6, label=None):
        p = tuple(int(v) for v in self.px(xy))
        cv2.circle(self.img, p, radius, colour, -1, cv2.LINE_AA)
        if label:
            cv2.putText(self.img, label, (p[0] + radius + 2, p[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1,
                        cv2.LINE_AA)

    def pose(self, pose, colour, length=0.4):
        x, y, yaw = pose
        self.marker((x, y), colour, 5)
        tip = (x + length * np.cos(yaw), y + length * np.sin(yaw))
        cv2.arrowedLine(self.img, tuple(map(int, self.px((x, y)))), tuple(map(int, self.px(tip))), colour, 2,
                        cv2.LINE_AA, tipLength=0.3)

    def text(self, lines, keys=None):
        """Caption lines, each with an optional colour key (the colour of the path it names):
        drawn in a band above the map at save(), so that no line hides a path."""
        keys = list(keys) if keys is not None else [None] * len(lines)
        if len(keys) != len(lines):
            raise ValueError(f"text: {len(lines)} lines but {len(keys)} colour keys")
        self.caption += [(str(line), key) for line, key in zip(lines, keys)]

    LINE_PX = 18
    FONT, FONT_SCALE = cv2.FONT_HERSHEY_SIMPLEX, 0.5

    def image(self) -> np.ndarray:
        """The map under its caption band, widened (white) where a caption line is wider than the map."""
        if not self.caption:
            return self.img
        indent = 8 + 22 * any(key is not None for _, key in self.caption)
        wide = max(cv2.getTextSize(line, self.FONT, self.FONT_SCALE, 1)[0][0] for line, _ in self.caption)
        h, w = self.img.shape[:2]
        width = max(w, indent + wide + 8)
        band = len(self.caption) * self.LINE_PX + 8
        out = np.full((band + h, width, 3), 255, np.uint8)
        out[band:, :w] = self.img
        for i, (line, key) in enumerate(self.caption):
            y = 18 + self.LINE_PX * i
            if key is not None:
                cv2.line(out, (8, y - 4), (24, y - 4), tuple(int(c) for c in key), 4, cv2.LINE_AA)
            cv2.putText(out, line, (indent, y), self.FONT, self.FONT_SCALE, (0, 0, 160), 1, cv2.LINE_AA)
        return out

    def save(self, path):
        cv2.imwrite(str(path), self.image(), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        return path


FLOORPLAN_PATH = (200, 120, 0)   # BGR: blue, the floor-plan (A*) path
TRUE_PATH = (0, 160, 0)          # green, the true shortest path
DRIVEN_PATH = (0, 0, 220)        # red, what the robot drove


def draw_world(world, episode_index: int | None = 0, scale: int = 4) -> TopDown:
    from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig, shortcut_path

    td = TopDown(world.floorplan, scale)
    td.furniture(world)
    lines = [f"{world.name}: {len(world.furniture)} furniture, {len(world.episodes)} episodes, "
             f"{sum(e.blocked for e in world.episodes)} with the floor-plan path blocked"]
    if episode_index is not None and world.episodes:
        ep = world.episodes[episode_index]
        fp_path = FloorPlanPlanner(world.floorplan).plan(ep.start[:2], ep.goal).path
        truth = world.true_map()
        tp = FloorPlanPlanner(truth, PlannerConfig(wall_cost=0.0, snap_distance=0.0))
        true_path = shortcut_path(tp.plan(ep.start[:2], ep.goal).path, tp.traversable, truth)
        td.path(fp_path, FLOORPLAN_PATH)
        td.path(true_path, TRUE_PATH)
        td.pose(ep.start, (0, 140, 255))
        td.marker(ep.goal, (180, 0, 180), 7, "goal")
        lines.append(f"episode {episode_index}: floor-plan path {ep.floorplan_length:.1f} m (blue), "
                     f"true shortest {ep.geodesic:.1f} m (green), blocked={ep.blocked}")
    td.text(lines)
    return td
