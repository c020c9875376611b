"""Re-planning in a window after new marks gives the path a whole new field gives."""
import dataclasses

import numpy as np
import pytest

from glocdiff_ros.core.costmap import contact_points
from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.geometry import agent_to_world
from glocdiff_ros.core.planner import FloorPlanPlanner, MarkedPlanner, PlannerConfig
from glocdiff_ros.core.replanning import WindowReplanner
from glocdiff_ros.sim.layout import LayoutConfig, generate_layout
from worlds import depth_view


def _maze(cells=300, seed=3):
    layout = generate_layout(seed, LayoutConfig(width=cells * 0.05, height=cells * 0.05, max_room=6.0))
    return layout.rasterize(0.05)


def _bumps_along(path, every=25):
    """A bump ahead, with its depth, at every `every`-th cell of a path: (pose, contact points)."""
    for k in range(5, len(path) - 10, every):
        d = path[k + 5] - path[k]
        pose = np.array([*path[k], np.arctan2(d[1], d[0])])
        yield pose, agent_to_world(contact_points(0.0, 0.18, depth=0.5), pose)


def test_the_window_path_costs_what_a_whole_new_field_gives():
    plan = _maze()
    base = FloorPlanPlanner(plan)
    goal, start = np.array([13.5, 13.5]), np.array([1.0, 1.0])
    route = base.plan(start, goal).path
    replanner = WindowReplanner(base, replan_window=1.5)
    marks = plan.grid.copy()
    checked = 0
    for pose, points in _bumps_along(route):
        cells = plan.world_to_cell(points)
        replanner.add_obstacles(cells)
        marks[cells[:, 1], cells[:, 0]] = 100
        whole = FloorPlanPlanner(dataclasses.replace(plan, grid=marks))
        try:
            expected = whole.plan(pose[:2], goal)
        except PlanningError as e:                     # the marks closed the way: the same answer
            with pytest.raises(PlanningError) as got:
                replanner.plan(pose[:2], goal)
            assert got.value.code == e.code
            continue
        assert np.array_equal(replanner.cost, whole.cost)
        result = replanner.plan(pose[:2], goal)
        assert result.cost == pytest.approx(expected.cost, rel=1e-9)
        cells_on = plan.world_to_cell(result.path[1:-1])
        assert replanner.traversable[cells_on[:, 1], cells_on[:, 0]].all()
        checked += 1
    assert checked >= 5
    assert replanner.window_solves > replanner.full_solves       # mostly windows


def test_a_closed_way_falls_back_to_a_whole_field():
    plan = _maze()
    base = FloorPlanPlanner(plan)
    goal, start = np.array([13.5, 13.5]), np.array([1.0, 1.0])
    route = base.plan(start, goal)
    replanner = WindowReplanner(base, replan_window=0.5)
    # a wall of marks across the route, 1 m long, far from where the query starts
    mid = route.path[len(route.path) // 2]
    d = route.path[len(route.path) // 2 + 3] - mid
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    wall = mid + np.linspace(-0.6, 0.6, 60)[:, None] * normal
    replanner.add_obstacles(plan.world_to_cell(wall))
    result = replanner.plan(start, goal)
    marks = plan.grid.copy()
    cells = plan.world_to_cell(wall)
    marks[cells[:, 1], cells[:, 0]] = 100
    expected = FloorPlanPlanner(dataclasses.replace(plan, grid=marks)).plan(start, goal)
    assert result.cost == pytest.approx(expected.cost, rel=1e-9)
    assert result.cost > route.cost                                 # it goes around
    assert replanner.full_solves == 1                               # the window could not show it


@pytest.mark.parametrize("inflation", [0.0, 0.1])
def test_marked_planner_replans_large_maps_in_a_window_with_the_same_paths(inflation):
    plan = _maze()
    goal, start = np.array([13.5, 13.5]), np.array([1.0, 1.0])
    whole = MarkedPlanner(plan, PlannerConfig(window_replan_cells=10 ** 9, mark_inflation=inflation), contact_depth=0.5)
    window = MarkedPlanner(plan, PlannerConfig(window_replan_cells=0, replan_window=1.5, mark_inflation=inflation),
                           contact_depth=0.5)
    route = whole.plan(start, goal).path
    window.plan(start, goal)
    for pose, _ in _bumps_along(route, every=30):
        for planner in (whole, window):
            planner.mark_contact(pose, 0.0)
        a, b = whole.plan(pose[:2], goal), window.plan(pose[:2], goal)
        assert b.cost == pytest.approx(a.cost, rel=1e-9)
    assert isinstance(window.planner, WindowReplanner) and not isinstance(whole.planner, WindowReplanner)
    window.reset()
    assert window.plan(start, goal).cost == pytest.approx(FloorPlanPlanner(plan).plan(start, goal).cost)


def test_a_bad_window_is_refused():
    with pytest.raises(PlanningError, match="replan_window"):
        WindowReplanner(FloorPlanPlanner(_maze(60)), replan_window=0.0)


def test_what_the_camera_shows_is_marked_and_cleared_when_seen_free():
    from glocdiff_ros.core.costmap import SeenObstacleConfig, SeenObstacles

    plan = _maze(200, seed=5)
    base = FloorPlanPlanner(plan)
    free = np.argwhere(base.clearance > 1.3)                    # a spot with room ahead
    x, y = plan.cell_to_world(free[len(free) // 2][::-1])
    pose = np.array([x, y, 0.0])
    seen = SeenObstacles(plan, SeenObstacleConfig(min_hits=2))
    camera = dict(fov_deg=90.0, height_m=0.45, forward_m=0.1)
    assert not seen.update(depth_view(1.0), pose, **camera)   # once: not yet a mark
    assert seen.update(depth_view(1.0), pose, **camera)       # twice: marked
    cells = np.argwhere(seen.marked)[:, ::-1]
    ahead = plan.cell_to_world(cells) - pose[:2]
    assert len(cells) >= 3
    assert np.allclose(ahead[:, 0], 1.1, atol=0.06) and np.abs(ahead[:, 1]).max() < 0.25
    holes = depth_view(None)
    holes[:, ::2] = np.nan                                     # a depth camera without returns there
    holes[40:, 1::2] = -np.inf                                 # ... or too near to range
    assert not seen.update(holes, pose, **camera)             # holes say nothing: the mark stays
    assert seen.update(depth_view(None), pose, **camera)      # seen free: cleared
    assert not seen.marked.any()
    with pytest.raises(ValueError, match="finite pose"):
        seen.update(depth_view(1.0), (np.nan, 0.0, 0.0), **camera)


def test_a_mark_seen_free_clears_only_after_clear_after_frames_since_its_last_hit():
    from glocdiff_ros.core.costmap import SeenObstacleConfig, SeenObstacles

    plan = _maze(200, seed=5)
    free = np.argwhere(FloorPlanPlanner(plan).clearance > 1.3)
    x, y = plan.cell_to_world(free[len(free) // 2][::-1])
    pose = np.array([x, y, 0.0])
    camera = dict(fov_deg=90.0, height_m=0.45, forward_m=0.1)
    seen = SeenObstacles(plan, SeenObstacleConfig(min_hits=2, clear_after=3))
    for _ in range(2):
        seen.update(depth_view(1.0), pose, **camera)
    marked = seen.marked.copy()
    assert marked.any()
    assert not seen.update(depth_view(None), pose, **camera)      # one free sighting of three
    assert not seen.update(depth_view(None), pose, **camera)
    seen.update(depth_view(1.0), pose, **camera)                   # hit again: the count starts over
    for _ in range(2):
        seen.update(depth_view(None), pose, **camera)
    assert (seen.marked == marked).all()
    assert seen.update(depth_view(None), pose, **camera)          # the third since the last hit
    assert not seen.marked.any()
    seen.update(depth_view(1.0), pose, **camera)                   # hit once, not a mark yet:
    seen.update(depth_view(None), pose, **camera)                  # one free sighting forgets it
    assert not seen.update(depth_view(1.0), pose, **camera)
    with pytest.raises(ValueError, match="clear_after"):
        SeenObstacles(plan, SeenObstacleConfig(clear_after=0))


def _side_view(x_robot, side=0.5, x0=3.0, x1=5.0, top=0.8, size=96, fov=90.0, height=0.45, forward=0.108):
    """A level camera's depth driving along +x at x_robot past a furniture side `side` m to its
    left from x0 to x1 (world x), `top` m high."""
    import math

    depth = depth_view(None, size=size, fov=fov, height=height)
    f = (size / 2) / math.tan(math.radians(fov) / 2)
    v = np.arange(size) - (size - 1) / 2
    for u in range(size):
        lateral = -(u - (size - 1) / 2) / f          # y / x of the column's ray
        if lateral <= 0 or not x0 <= x_robot + forward + side / lateral <= x1:
            continue
        d = side / lateral
        h = height - v * d / f
        rows = (h > 0.0) & (h < top) & (d < depth[:, u])
        depth[rows, u] = d
    return depth


@pytest.mark.parametrize("columns", [24, 96])
def test_a_furniture_side_driven_past_is_marked_along_its_length(columns):
    from glocdiff_ros.core.costmap import SeenObstacleConfig, SeenObstacles
    from glocdiff_ros.core.floorplan import FloorPlan

    plan = FloorPlan(np.zeros((200, 200), np.int8), 0.05)
    seen = SeenObstacles(plan, SeenObstacleConfig(columns=columns))
    for k in range(25):                                   # 0.09 m a frame: 0.45 m/s at 5 Hz
        x = 2.0 + 0.09 * k
        seen.update(_side_view(x), (x, 5.0, 0.0), 90.0, 0.45, 0.108)
    marks = plan.cell_to_world(np.argwhere(seen.marked)[:, ::-1])
    assert np.abs(marks[:, 1] - 5.5).max() < 0.1          # on the side, nowhere else
    along = np.arange(3.5, 4.5, 0.05)                    # its middle metre, every 5 cm
    near = np.hypot(marks[None, :, 0] - along[:, None], marks[None, :, 1] - 5.5).min(axis=1)
    assert (near < 0.1).all()


def test_the_guidance_goes_around_what_the_camera_shows():
    from glocdiff_ros.core.costmap import SeenObstacleConfig

    plan = _maze(200, seed=5)
    base = FloorPlanPlanner(plan)
    free = np.argwhere(base.clearance > 1.3)
    x, y = plan.cell_to_world(free[len(free) // 2][::-1])
    pose, goal = np.array([x, y, 0.0]), np.array([x + 2.0, y])
    planner = MarkedPlanner(plan, seen=SeenObstacleConfig(min_hits=1, camera_forward=0.1))
    straight = planner.plan(pose[:2], goal)
    assert planner.mark_seen(depth_view(1.0, cols=(20, 44)), pose)
    around = planner.plan(pose[:2], goal)
    assert around.length > straight.length + 0.05
    assert planner.marked_cells > 0
    seen = planner.obstacles_near(pose[:2], 1.5)               # the box 1 m ahead, in the window
    assert np.any(np.abs(seen[:, 0] - (x + 1.15)) < 0.2)
    assert len(planner.obstacles_near(pose[:2], 1.5, seen=False)) < len(seen)   # walls and bumps only
    planner.mark_seen(depth_view(None), pose)                 # it is gone
    assert planner.marked_cells == 0
    assert planner.plan(pose[:2], goal).length == pytest.approx(straight.length)
    with pytest.raises(PlanningError, match="marks no depth"):
        MarkedPlanner(plan).mark_seen(depth_view(1.0), pose)
