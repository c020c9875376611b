"""Worlds the simulated AGV drives in: a building (walls only, the floor plan), furniture the
plan does not show, colours, and seeded start/goal episodes with their true shortest paths.

Everything is seeded and deterministic. A world is saved as a folder:
    floorplan.yaml / floorplan.png   walls only, Nav2 map_server format (what the robot gets)
    world.json                       walls, furniture, colours (what the simulator builds)
    episodes.json                    start, goal, true shortest length, blocked flag
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import cv2
import numpy as np

from glocdiff_ros.core.errors import GlocDiffError, PlanningError
from glocdiff_ros.core.floorplan import FloorPlan, load_floorplan, save_floorplan
from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig, shortcut_path
from glocdiff_ros.core.geometry import polyline_length
from glocdiff_ros.sim.layout import INDUSTRIAL_SIZE, INDUSTRIAL_STYLES, Layout, LayoutConfig, generate_layout, industrial_layout

RESOLUTION = 0.05
ROBOT_RADIUS = 0.18

# kind: (shape, size ranges (m): box (length, depth) / cylinder (radius,), height range)
FURNITURE = {
    "table": ("box", ((0.7, 1.6), (0.6, 1.0)), (0.7, 0.8)),
    "sofa": ("box", ((1.4, 2.2), (0.8, 0.95)), (0.75, 0.9)),
    "shelf": ("box", ((0.8, 1.6), (0.3, 0.45)), (1.6, 2.0)),
    "cabinet": ("box", ((0.5, 1.0), (0.4, 0.6)), (0.8, 1.2)),
    "pillar": ("cylinder", ((0.15, 0.3),), (2.4, 2.6)),
    "round_table": ("cylinder", ((0.3, 0.5),), (0.7, 0.8)),
}


@dataclasses.dataclass
class Furniture:
    kind: str
    shape: str                 # "box" | "cylinder"
    x: float
    y: float
    yaw: float
    size: tuple                # box: (half_x, half_y); cylinder: (radius,)
    height: float
    rgba: tuple

    def footprint(self, res: float, origin, shape_hw, inflate: float = 0.0) -> np.ndarray:
        """Boolean (H, W) mask of cells this piece covers, grown by `inflate` metres."""
        mask = np.zeros(shape_hw, dtype=np.uint8)
        to_px = lambda pts: ((np.asarray(pts) - np.asarray(origin[:2])) / res).astype(np.float32)  # noqa: E731
        if self.shape == "cylinder":
            c = to_px([self.x, self.y])
            cv2.circle(mask, (int(round(c[0] * 16)), int(round(c[1] * 16))),
                       int(round((self.size[0] + inflate) / res * 16)), 1, -1, shift=4)
        else:
            hx, hy = self.size[0] + inflate, self.size[1] + inflate
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) @ np.array([[c, s], [-s, c]])
            poly = to_px(corners + [self.x, self.y])
            cv2.fillPoly(mask, [np.round(poly * 16).astype(np.int32)], 1, shift=4)
        return mask.astype(bool)


@dataclasses.dataclass
class Episode:
    start: tuple               # (x, y, yaw) map frame
    goal: tuple                # (x, y)
    geodesic: float            # true shortest path length (walls + furniture, robot radius), m
    euclidean: float
    floorplan_length: float    # floor-plan shortest path length, m
    blocked: bool              # furniture lies on the floor-plan shortest path


@dataclasses.dataclass
class WorldConfig:
    style: str = "apartment"           # "apartment" | "office" | "warehouse" | "depot"
    size: tuple = (8.0, 25.0)          # m, range of the outer sides
    furniture_per_room: tuple = (1, 3) # pieces against walls and in rooms
    on_path_furniture: int = 8         # pieces dropped onto floor-plan paths (what blocks them)
    episodes: int = 10
    min_distance: float = 5.0          # m, start-goal Euclidean distance
    robot_radius: float = ROBOT_RADIUS
    resolution: float = RESOLUTION


@dataclasses.dataclass
class World:
    seed: int
    walls: np.ndarray                  # (N, 4) x0, y0, x1, y1
    wall_rgba: list                    # per wall
    floor_rgb: tuple                   # two checker colours
    furniture: list                    # [Furniture]
    floorplan: FloorPlan               # walls only
    episodes: list = dataclasses.field(default_factory=list)
    name: str = ""

    @property
    def bounds(self):
        ox, oy = self.floorplan.origin[:2]
        w, h = self.floorplan.size_m
        return ox, oy, ox + w, oy + h

    def true_map(self) -> FloorPlan:
        """Walls and furniture, as the robot's body meets them (for experts and metrics)."""
        grid = self.floorplan.grid.copy()
        for f in self.furniture:
            grid[f.footprint(self.floorplan.resolution, self.floorplan.origin, grid.shape)] = 100
        return FloorPlan(grid=grid, resolution=self.floorplan.resolution, origin=self.floorplan.origin)

    @classmethod
    def from_walls(cls, walls, width: float, height: float, furniture=(), resolution: float = RESOLUTION,
                   name: str = "walls") -> "World":
        """A world from wall rectangles (x0, y0, x1, y1) within [0, width] x [0, height]."""
        walls = np.asarray(walls, dtype=float).reshape(-1, 4)
        layout = Layout(width=width, height=height, walls=walls, rooms=[], doors=[])
        grey = (0.7, 0.7, 0.7, 1.0)
        return cls(seed=0, walls=walls, wall_rgba=[grey] * len(walls), floor_rgb=((0.4, 0.4, 0.4), (0.5, 0.5, 0.5)),
                   furniture=list(furniture), floorplan=layout.rasterize(resolution), name=name)

    # -- persistence -----------------------------------------------------------------------
    def save(self, folder) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        save_floorplan(self.floorplan, folder / "floorplan.yaml")
        doc = {"seed": self.seed, "name": self.name, "walls": self.walls.round(4).tolist(),
               "wall_rgba": [list(map(float, c)) for c in self.wall_rgba],
               "floor_rgb": [list(map(float, c)) for c in self.floor_rgb],
               "furniture": [dataclasses.asdict(f) for f in self.furniture]}
        (folder / "world.json").write_text(json.dumps(doc, indent=1))
        save_episodes(self.episodes, folder / "episodes.json")
        return folder

    @classmethod
    def load(cls, folder) -> "World":
        folder = Path(folder)
        path = folder / "world.json"
        if not path.is_file():
            raise GlocDiffError(f"{folder}: not a world folder (no world.json)")
        doc = json.loads(path.read_text())
        furniture = [Furniture(**{**f, "size": tuple(f["size"]), "rgba": tuple(f["rgba"])}) for f in doc["furniture"]]
        episodes = load_episodes(folder / "episodes.json") if (folder / "episodes.json").is_file() else []
        return cls(seed=doc["seed"], walls=np.array(doc["walls"], dtype=float).reshape(-1, 4),
                   wall_rgba=[tuple(c) for c in doc["wall_rgba"]], floor_rgb=tuple(tuple(c) for c in doc["floor_rgb"]),
                   furniture=furniture, floorplan=load_floorplan(folder / "floorplan.yaml"),
                   episodes=episodes, name=doc.get("name", ""))


def save_episodes(episodes, path):
    Path(path).write_text(json.dumps({"episodes": [dataclasses.asdict(e) for e in episodes]}, indent=1))


def load_episodes(path) -> list:
    doc = json.loads(Path(path).read_text())
    return [Episode(**{**e, "start": tuple(e["start"]), "goal": tuple(e["goal"])}) for e in doc["episodes"]]


# -- generation ---------------------------------------------------------------------------
def _palette(rng, n, lo=0.25, hi=0.95):
    return [tuple(rng.uniform(lo, hi, 3).round(3).tolist()) + (1.0,) for _ in range(n)]


def industrial_config(style: str, episodes: int = 10, **changes) -> WorldConfig:
    """An industrial world's settings unless told otherwise: 30-50 m sides, start and goal over
    10 m apart, 16 pieces dropped on floor-plan paths (the benchmark's industrial split, the
    simulator node and `glocdiff world generate` alike)."""
    return dataclasses.replace(WorldConfig(style=style, size=INDUSTRIAL_SIZE, episodes=episodes, min_distance=10.0,
                                           on_path_furniture=16, furniture_per_room=(0, 2)), **changes)


def generate_world(seed: int, config: WorldConfig | None = None) -> World:
    """A building with furniture and episodes, all from one seed."""
    cfg = config or WorldConfig()
    rng = np.random.default_rng(seed)
    w, h = (float(rng.uniform(*cfg.size)) for _ in range(2))
    if cfg.style in INDUSTRIAL_STYLES:
        if min(cfg.size) < 20.0:
            raise GlocDiffError(f"{cfg.style} worlds need sides of at least 20 m: a size range from 20 m up, "
                                f"got {tuple(cfg.size)} m")
        layout = industrial_layout(int(rng.integers(1 << 31)), cfg.style, round(max(w, h), 2), round(min(w, h), 2))
        floorplan = layout.rasterize(cfg.resolution)
        return furnish(floorplan, layout.walls, rng, cfg, seed=seed, rooms=layout.rooms, name=f"{cfg.style}-{seed}")
    lc = LayoutConfig(width=round(w, 2), height=round(h, 2))
    if cfg.style == "office":
        lc = dataclasses.replace(lc, corridor_width=float(rng.uniform(1.4, 2.0)), min_room=2.8, max_room=6.0)
    elif cfg.style == "apartment":
        lc = dataclasses.replace(lc, min_room=2.4, max_room=5.5)
    else:
        raise GlocDiffError(f"unknown world style {cfg.style!r}; expected 'apartment', 'office', "
                            + ", ".join(f"'{x}'" for x in INDUSTRIAL_STYLES))
    layout = generate_layout(int(rng.integers(1 << 31)), lc)
    floorplan = layout.rasterize(cfg.resolution)
    return furnish(floorplan, layout.walls, rng, cfg, seed=seed, rooms=layout.rooms, name=f"{cfg.style}-{seed}")


def furnish(floorplan: FloorPlan, walls: np.ndarray, rng, cfg: WorldConfig, seed: int = 0,
            rooms: list | None = None, name: str = "") -> World:
    """Add colours, furniture and episodes to a floor plan: the shared second half of
    generate_world and world_from_map."""
    world = World(seed=seed, walls=walls, wall_rgba=_palette(rng, len(walls), 0.45, 0.95),
                  floor_rgb=tuple(tuple(c[:3]) for c in _palette(rng, 2, 0.2, 0.7)), furniture=[],
                  floorplan=floorplan, name=name)
    fp_planner = FloorPlanPlanner(floorplan, PlannerConfig(robot_radius=cfg.robot_radius))
    free = np.argwhere(fp_planner.clearance > cfg.robot_radius + 0.3)  # [row, col]
    if len(free) < 10:
        raise GlocDiffError(f"{name}: too little free space for furniture and episodes")
    rooms = rooms or []
    # 1. Furniture against walls and in rooms (clutter, visual variety).
    for x0, y0, x1, y1 in rooms:
        for _ in range(int(rng.integers(cfg.furniture_per_room[0], cfg.furniture_per_room[1] + 1))):
            piece = _random_piece(rng, world)
            piece.x = float(rng.uniform(x0, x1))
            piece.y = float(rng.uniform(y0, y1))
            _try_add(world, piece, fp_planner, cfg)
    # 2. Furniture on floor-plan shortest paths between random far-apart points.
    for _ in range(cfg.on_path_furniture * 3):
        if sum(1 for f in world.furniture if f.kind.endswith("*")) >= cfg.on_path_furniture:
            break
        a, b = free[rng.choice(len(free), 2, replace=False)]
        pa, pb = floorplan.cell_to_world(a[::-1]), floorplan.cell_to_world(b[::-1])
        if np.linalg.norm(pa - pb) < cfg.min_distance:
            continue
        try:
            path = fp_planner.plan(pa, pb).path
        except PlanningError:
            continue
        k = int(rng.integers(len(path) // 5, max(len(path) // 5 + 1, 4 * len(path) // 5)))
        piece = _random_piece(rng, world, on_path=True)
        piece.x, piece.y = (float(v) for v in path[k] + rng.normal(0, 0.15, 2))
        piece.kind += "*"
        _try_add(world, piece, fp_planner, cfg)
    for f in world.furniture:
        f.kind = f.kind.rstrip("*")
    world.episodes = make_episodes(world, cfg.episodes, cfg.min_distance, rng, cfg.robot_radius)
    return world


def _random_piece(rng, world, on_path=False) -> Furniture:
    kinds = ["table", "round_table", "pillar", "cabinet", "sofa"] if on_path else list(FURNITURE)
    kind = str(rng.choice(kinds))
    shape, sizes, heights = FURNITURE[kind]
    size = tuple(float(rng.uniform(*r)) / (2 if shape == "box" else 1) for r in sizes)
    yaw = float(rng.choice([0.0, math.pi / 2])) + (float(rng.normal(0, 0.2)) if on_path else 0.0)
    rgba = tuple(rng.uniform(0.1, 0.9, 3).round(3).tolist()) + (1.0,)
    return Furniture(kind, shape, 0.0, 0.0, yaw, size, float(rng.uniform(*heights)), rgba)


def _try_add(world: World, piece: Furniture, fp_planner: FloorPlanPlanner, cfg: WorldConfig) -> bool:
    """Add the piece if it overlaps no wall or furniture, and the free space stays one
    connected region for the robot's footprint (so no start/goal pair is ever cut off)."""
    fp = world.floorplan
    mask = piece.footprint(fp.resolution, fp.origin, fp.grid.shape)
    if not mask.any() or (fp.grid[mask] != 0).any():
        return False
    for other in world.furniture:
        if (other.footprint(fp.resolution, fp.origin, fp.grid.shape, inflate=0.05) & mask).any():
            return False
    before = _free_components(world, cfg.robot_radius)
    world.furniture.append(piece)
    after = _free_components(world, cfg.robot_radius)
    if after > before:
        world.furniture.pop()
        return False
    return True


def _free_components(world: World, radius: float) -> int:
    """Connected regions of the robot's traversable space, ignoring slivers under 1 m^2."""
    truth = world.true_map()
    free = (~truth.obstacle_mask()).astype(np.uint8)
    clearance = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * truth.resolution
    trav = (clearance > radius).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(trav, connectivity=8)
    min_cells = 1.0 / truth.resolution ** 2
    return int((stats[1:, cv2.CC_STAT_AREA] >= min_cells).sum())


def make_episodes(world: World, n: int, min_distance: float, rng, radius: float = ROBOT_RADIUS) -> list:
    """n start/goal pairs at least min_distance apart, reachable on the true map."""
    truth = world.true_map()
    true_planner = FloorPlanPlanner(truth, PlannerConfig(robot_radius=radius, wall_cost=0.0, snap_distance=0.0))
    fp_planner = FloorPlanPlanner(world.floorplan, PlannerConfig(robot_radius=radius))
    furn = np.zeros(truth.grid.shape, dtype=bool)
    for f in world.furniture:
        furn |= f.footprint(truth.resolution, truth.origin, truth.grid.shape, inflate=radius)
    safe = np.argwhere(true_planner.clearance > radius + 0.15)
    episodes, tries = [], 0
    while len(episodes) < n and tries < 200 * max(n, 1):
        tries += 1
        a, b = safe[rng.choice(len(safe), 2, replace=False)]
        s_xy, g_xy = truth.cell_to_world(a[::-1]), truth.cell_to_world(b[::-1])
        euclid = float(np.linalg.norm(g_xy - s_xy))
        if euclid < min_distance:
            continue
        try:
            true_path = true_planner.plan(s_xy, g_xy).path
            fp_path = fp_planner.plan(s_xy, g_xy).path
        except PlanningError:
            continue
        geodesic = polyline_length(shortcut_path(true_path, true_planner.traversable, truth))
        cells = world.floorplan.world_to_cell(fp_path)
        blocked = bool(furn[cells[:, 1], cells[:, 0]].any())
        yaw = float(rng.uniform(-math.pi, math.pi))
        episodes.append(Episode(start=(float(s_xy[0]), float(s_xy[1]), yaw), goal=(float(g_xy[0]), float(g_xy[1])),
                                geodesic=round(geodesic, 4), euclidean=round(euclid, 4),
                                floorplan_length=round(polyline_length(fp_path), 4), blocked=blocked))
    return episodes


# -- from a Nav2 map ----------------------------------------------------------------------
def walls_from_grid(plan: FloorPlan, lethal: int = 65) -> np.ndarray:
    """Occupied cells merged into axis-aligned boxes (x0, y0, x1, y1): horizontal runs per
    row, then identical runs in consecutive rows merged."""
    occ = plan.obstacle_mask(lethal, unknown_is_obstacle=True)
    res = plan.resolution
    ox, oy = plan.origin[:2]
    open_runs: dict = {}
    boxes = []
    for r in range(occ.shape[0] + 1):
        runs = set()
        if r < occ.shape[0]:
            row = np.concatenate([[False], occ[r], [False]])
            d = np.diff(row.astype(np.int8))
            runs = set(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))
        for run in list(open_runs):
            if run not in runs:
                r0 = open_runs.pop(run)
                boxes.append((ox + run[0] * res, oy + r0 * res, ox + run[1] * res, oy + r * res))
        for run in runs:
            open_runs.setdefault(run, r)
    return np.array(boxes, dtype=float).reshape(-1, 4)


def world_from_map(yaml_path, furniture_seed: int | None = None, config: WorldConfig | None = None) -> World:
    """Any Nav2 map YAML as a world: occupied (and unknown) cells become wall boxes, plus
    seeded furniture and episodes when furniture_seed is given."""
    cfg = config or WorldConfig()
    plan = load_floorplan(yaml_path)
    if plan.origin[2] != 0.0:
        raise GlocDiffError(f"{yaml_path}: maps with a rotated origin (yaw != 0) cannot become worlds yet")
    walls = walls_from_grid(plan)
    seed = int(furniture_seed) if furniture_seed is not None else 0
    rng = np.random.default_rng(seed)
    grid = np.where(plan.obstacle_mask(), 100, 0).astype(np.int8)
    floorplan = FloorPlan(grid=grid, resolution=plan.resolution, origin=plan.origin, source=plan.source)
    if furniture_seed is None:
        cfg = dataclasses.replace(cfg, furniture_per_room=(0, 0), on_path_furniture=0)
    return furnish(floorplan, walls, rng, cfg, seed=seed, rooms=_rooms_from_free(floorplan, rng),
                   name=Path(yaml_path).stem)


def _rooms_from_free(plan: FloorPlan, rng, n: int = 12) -> list:
    """Boxes of free space (for clutter placement) on a map without room annotations."""
    free = np.argwhere(plan.grid == 0)
    out = []
    for i in rng.choice(len(free), min(n, len(free)), replace=False):
        c = plan.cell_to_world(free[i, ::-1])
        out.append((c[0] - 1.0, c[1] - 1.0, c[0] + 1.0, c[1] + 1.0))
    return out


def load_world(world_dir: str = "", map_yaml: str = "", furniture_seed: int = -1, world_seed: int = -1,
               style: str = "apartment", out_dir: str = "") -> World:
    """The world named by the first of world_dir, map_yaml, world_seed that is set."""
    if world_dir:
        return World.load(world_dir)
    if map_yaml:
        world = world_from_map(map_yaml, furniture_seed if furniture_seed >= 0 else None)
    elif world_seed >= 0:
        world = generate_world(world_seed, industrial_config(style) if style in INDUSTRIAL_STYLES
                               else WorldConfig(style=style))
    else:
        raise GlocDiffError("set one of 'world_dir', 'map_yaml' or 'world_seed'")
    folder = Path(out_dir or f"/tmp/glocdiff_world_{world.name}")
    world.save(folder)
    return World.load(folder)
