"""The floor-plan planner: optimal, robust to bad starts and goals, never hanging."""
import math

import numpy as np
import pytest

from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig, exact_grid_cost
from glocdiff_ros.sim.layout import LayoutConfig, generate_layout
from worlds import three_rooms

BARE = PlannerConfig(robot_radius=0.0, wall_cost=0.0, snap_distance=0.3)


def open_plan(w=20, h=10, res=0.1):
    occ = np.zeros((h, w), dtype=bool)
    return FloorPlan(np.where(occ, 100, 0).astype(np.int8), res, (0.0, 0.0, 0.0))


def test_straight_and_diagonal_paths_have_known_lengths():
    p = FloorPlanPlanner(open_plan(), BARE)
    r = p.plan((0.05, 0.05), (1.05, 0.05))
    assert r.length == pytest.approx(1.0, abs=1e-9)
    r = p.plan((0.05, 0.05), (0.85, 0.85))
    assert r.length == pytest.approx(0.8 * math.sqrt(2), abs=1e-9)
    # 3 right + 1 up: one diagonal and two straight cells
    r = p.plan((0.05, 0.05), (0.35, 0.15))
    assert r.cost == pytest.approx(0.1 * (2 + math.sqrt(2)), abs=1e-9)


def test_path_goes_through_the_door():
    plan = three_rooms()
    p = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1, wall_cost=0.0))
    r = p.plan((0.0, 0.0), (4.5, 0.0))
    cells = plan.world_to_cell(r.path)
    on_wall = cells[:, 0] == 20
    assert on_wall.any()
    assert np.all((cells[on_wall, 1] >= 15) & (cells[on_wall, 1] < 25))
    assert np.allclose(r.path[0], [0.0, 0.0]) and np.allclose(r.path[-1], [4.5, 0.0])
    assert not plan.obstacle_mask()[cells[:, 1], cells[:, 0]].any()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cost_is_within_one_percent_of_exact_optimum(seed):
    layout = generate_layout(seed, LayoutConfig(width=8.0, height=6.0, min_room=2.0, max_room=4.0))
    plan = layout.rasterize(0.1)
    cfg = PlannerConfig(robot_radius=0.1, wall_cost=0.5, wall_cost_distance=0.1)
    p = FloorPlanPlanner(plan, cfg)
    rng = np.random.default_rng(seed)
    free = np.argwhere(p.traversable)
    for _ in range(5):
        (sr, sc), (gr, gc) = free[rng.choice(len(free), 2, replace=False)]
        r = p.plan(plan.cell_to_world([sc, sr]), plan.cell_to_world([gc, gr]))
        exact = exact_grid_cost(p.cost / 4.0, (sc, sr), (gc, gr), plan.resolution)
        assert r.cost >= exact - 1e-9
        assert r.cost <= exact * 1.01


def test_wall_cost_keeps_the_path_off_walls():
    plan = open_plan(40, 21)
    plan.grid[10, :30] = 100       # a long wall with the goal and start beside it
    near = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1, wall_cost=0.0, wall_cost_distance=0.3))
    far = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1, wall_cost=2.0, wall_cost_distance=0.3))
    s, g = (0.25, 1.25), (2.75, 1.25)
    cl_near = near.clearance[tuple(plan.world_to_cell(near.plan(s, g).path[3:-3])[:, ::-1].T)]
    cl_far = far.clearance[tuple(plan.world_to_cell(far.plan(s, g).path[3:-3])[:, ::-1].T)]
    assert cl_far.mean() > cl_near.mean()


def test_goal_in_wall_snaps_within_bound_and_reports_it():
    plan = three_rooms()
    p = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1, snap_distance=0.5))
    wall_x = plan.cell_to_world([20, 30])  # on the inner wall, above the door
    r = p.plan((0.0, 0.0), wall_x)
    assert 0.0 < r.goal_snap <= 0.5
    assert p.traversable[tuple(plan.world_to_cell(r.goal)[::-1])]


def test_goal_in_obstacle_beyond_snap_bound_is_goal_in_obstacle():
    plan = open_plan(40, 40)
    plan.grid[5:35, 5:35] = 100
    p = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.0, snap_distance=0.3))
    with pytest.raises(PlanningError) as e:
        p.plan((0.2, 0.2), (2.0, 2.0))
    assert e.value.code == PlanningError.GOAL_IN_OBSTACLE
    assert "snap_distance 0.3" in str(e.value)


def test_goal_outside_map_and_unreachable_goal_are_named_errors():
    plan = three_rooms()
    p = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1))
    with pytest.raises(PlanningError) as e:
        p.plan((0.0, 0.0), (50.0, 0.0))
    assert e.value.code == PlanningError.GOAL_OUTSIDE_MAP
    closed = three_rooms()
    closed.grid[:, 20] = 100  # close the door
    p = FloorPlanPlanner(closed, PlannerConfig(robot_radius=0.1))
    with pytest.raises(PlanningError) as e:
        p.plan((0.0, 0.0), (2.0, 0.0))
    assert e.value.code == PlanningError.NO_PATH


@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.inf), "here", (1.0,)])
def test_non_finite_or_malformed_points_are_invalid_input(bad):
    p = FloorPlanPlanner(three_rooms())
    with pytest.raises(PlanningError) as e:
        p.plan(bad, (1.0, 0.0))
    assert e.value.code == PlanningError.INVALID_INPUT


def test_start_in_wall_snaps_and_start_outside_map_fails():
    plan = three_rooms()
    p = FloorPlanPlanner(plan, PlannerConfig(robot_radius=0.1, snap_distance=0.5))
    r = p.plan(plan.cell_to_world([20, 30]), (4.5, 0.0))
    assert r.start_snap > 0
    with pytest.raises(PlanningError) as e:
        p.plan((-30.0, 0.0), (4.5, 0.0))
    assert e.value.code == PlanningError.START_OUTSIDE_MAP


def test_goal_fields_are_cached_per_goal():
    p = FloorPlanPlanner(three_rooms(), PlannerConfig(robot_radius=0.1, cache_goals=2))
    p.plan((0.0, 0.0), (4.5, 0.0))
    field = next(iter(p._fields.values()))
    p.plan((0.3, 0.2), (4.5, 0.0))
    assert len(p._fields) == 1 and next(iter(p._fields.values())) is field
    p.plan((0.0, 0.0), (2.0, 0.0))
    p.plan((0.0, 0.0), (2.5, 1.0))
    assert len(p._fields) == 2


def test_contacts_close_a_door_and_the_path_takes_the_other_one():
    from glocdiff_ros.core.planner import MarkedPlanner

    occ = np.zeros((30, 40), dtype=bool)              # 4 m x 3 m, a wall at x = 2 m with two doors
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 20] = True
    occ[4:9, 20] = False                              # the near door, y 0.4-0.9 m
    occ[20:26, 20] = False                            # the far door, y 2.0-2.6 m
    plan = FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (0.0, 0.0, 0.0))
    cfg = PlannerConfig(robot_radius=0.15, wall_cost=0.0)
    planner = MarkedPlanner(plan, cfg)
    start, goal = (1.0, 0.6), (3.0, 0.6)
    first = planner.plan(start, goal)
    assert first.path[:, 1].max() < 1.0               # through the near door
    for y in (0.45, 0.65, 0.85):                      # bumped into what blocks it (not on the plan)
        planner.mark_contact((1.8, y, 0.0), 0.0)
    assert planner.marked_cells > 0
    with pytest.raises(PlanningError):                # a start off the map: an error, and the bumps stay
        planner.plan((-5.0, -5.0), goal)
    assert planner.marked_cells > 0
    around = planner.plan(start, goal)
    assert around.path[:, 1].max() > 2.0              # the far door
    assert around.length > first.length + 2.0
    planner.reset()
    assert planner.plan(start, goal).length == pytest.approx(first.length)
    with pytest.raises(PlanningError, match="finite"):
        planner.mark_contact((1.0, math.nan, 0.0), 0.0)


def gap_and_far_way():
    """4 m x 3 m, a wall at x = 2 m with a 1 m gap (y 1.0-2.0 m) and a far way round (y 2.6-2.9 m)."""
    occ = np.zeros((30, 40), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 20] = True
    occ[10:20, 20] = False
    occ[26:29, 20] = False
    return FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (0.0, 0.0, 0.0))


def test_a_deep_contact_mark_stands_for_an_obstacle_beyond_the_touched_arc():
    from glocdiff_ros.core.costmap import contact_points
    from glocdiff_ros.core.planner import MarkedPlanner

    thin, deep = contact_points(0.0, 0.18), contact_points(0.0, 0.18, depth=0.3)
    assert np.linalg.norm(thin, axis=1) == pytest.approx(np.full(len(thin), 0.2))
    r = np.linalg.norm(deep, axis=1)
    assert r.min() == pytest.approx(0.2) and r.max() == pytest.approx(0.5)
    assert np.all(deep[:, 0] > 0)                      # all ahead (bearing 0)
    assert np.linalg.norm(contact_points(0.0, 0.18, depth=0.33), axis=1).max() == pytest.approx(0.53)
    with pytest.raises(ValueError, match="contact depth"):
        contact_points(0.0, 0.18, depth=-0.1)
    for bad in (-0.1, math.nan):
        with pytest.raises(PlanningError, match="contact_depth"):
            MarkedPlanner(open_plan(40, 10), contact_depth=bad)
    # a 1 m wide gap between two walls, bumped once in its middle: a thin mark leaves room on
    # either side, a 0.3 m deep one closes it and the path goes the long way round
    plan = gap_and_far_way()
    cfg = PlannerConfig(robot_radius=0.12, wall_cost=0.0)
    start, goal = (1.0, 1.5), (3.0, 1.5)
    highest = {}
    for depth in (0.0, 0.3):
        planner = MarkedPlanner(plan, cfg, contact_depth=depth)
        planner.mark_contact((1.7, 1.5, 0.0), 0.0)
        highest[depth] = planner.plan(start, goal).path[:, 1].max()
    assert highest[0.0] < 2.0                          # through the gap, beside the mark
    assert highest[0.3] > 2.5                          # the far way


def test_inflated_marks_close_a_gap_only_a_little_wider_than_the_robot():
    from glocdiff_ros.core.planner import MarkedPlanner

    # the 1 m gap, an obstacle sensed in it from y 1.0 to 1.7 m: 0.3 m is left beside it, room for
    # a 0.24 m robot but not for 0.10 m more
    plan = gap_and_far_way()
    start, goal = (1.0, 1.5), (3.0, 1.5)
    sensed = np.array([[0.15, y - 1.5] for y in np.arange(1.0, 1.61, 0.05)])   # agent frame at (1.9, 1.5)
    highest, marked = {}, {}
    for inflation in (0.0, 0.1):
        planner = MarkedPlanner(plan, PlannerConfig(robot_radius=0.12, wall_cost=0.0, mark_inflation=inflation))
        planner.mark_points(sensed, (1.9, 1.5, 0.0))
        highest[inflation] = planner.plan(start, goal).path[:, 1].max()
        marked[inflation] = planner.marked_cells
    assert highest[0.0] < 2.0                          # through the gap, beside the obstacle
    assert highest[0.1] > 2.5                          # the far way
    assert marked[0.0] == marked[0.1] > 0              # the same marks; only the room planned around them grows
    for bad in (-0.1, 1.0, math.nan):
        with pytest.raises(PlanningError, match="mark_inflation"):
            MarkedPlanner(plan, PlannerConfig(mark_inflation=bad))


def test_deep_marks_that_close_the_only_door_are_re_marked_as_felt():
    """A bump beside a doorway, marked 0.5 m deep, closes it; the planner keeps the bump as the
    arc it felt (no longer forgetting every mark) and the path passes beside it."""
    from glocdiff_ros.core.costmap import contact_points
    from glocdiff_ros.core.planner import MarkedPlanner

    occ = np.zeros((30, 40), dtype=bool)               # 4 m x 3 m, one 0.8 m door at x = 2 m
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 20] = True
    occ[10:18, 20] = False                             # the door, y 1.0-1.8 m
    plan = FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (0.0, 0.0, 0.0))
    cfg = PlannerConfig(robot_radius=0.12, wall_cost=0.0)
    start, goal, touch = (1.0, 1.4), (3.0, 1.4), (1.7, 1.4, 0.0)
    deep = MarkedPlanner(plan, cfg, contact_depth=0.5)
    deep.mark_contact(touch, 0.0)
    with pytest.raises(PlanningError):                 # marked 0.5 m deep, the door is closed
        FloorPlanPlanner(deep.grid.floorplan(), cfg).plan(start, goal)
    r = deep.plan(start, goal)
    assert deep.depth == 0.0 and deep.marked_cells > 0
    felt = touch[:2] + contact_points(0.0, cfg.robot_radius)
    gap = np.linalg.norm(r.path[:, None, :] - felt[None, :, :], axis=2).min()
    assert gap > cfg.robot_radius                      # beside the felt arc, through the door
    assert r.length > 2.0 + 0.05
    deep.mark_contact((1.7, 1.2, 0.0), 0.0)            # after that, bumps are marked as felt
    assert deep.marked_cells < 2.5 * len(felt)
    deep.reset()
    assert deep.depth == 0.5 and deep.marked_cells == 0


def test_marks_that_make_a_long_detour_give_way_until_a_gap_is_felt_blocked():
    """detour_factor: a deep bump that closes the short gap sends the path the long way round;
    with the rule, the bumps are re-marked as felt and the path takes the gap again, and once
    bumps felt all across the gap close it, the long way stands."""
    from glocdiff_ros.core.planner import MarkedPlanner

    plan = gap_and_far_way()
    start, goal = (1.0, 1.5), (3.0, 1.5)
    routes = {}
    for factor in (0.0, 1.5):
        cfg = PlannerConfig(robot_radius=0.12, wall_cost=0.0, detour_factor=factor, detour_min=1.0)
        planner = MarkedPlanner(plan, cfg, contact_depth=0.3)
        planner.mark_contact((1.7, 1.5, 0.0), 0.0)
        routes[factor] = planner.plan(start, goal)
    assert routes[0.0].path[:, 1].max() > 2.5 and routes[0.0].length > 3.4     # the far way
    assert routes[1.5].path[:, 1].max() < 2.0 and routes[1.5].length < 2.5     # the gap, beside the felt arc
    assert planner.depth == 0.0 and planner.marked_cells > 0
    for y in np.arange(1.05, 2.0, 0.1):                # then felt all across the gap
        planner.mark_contact((1.7, y, 0.0), 0.0)
    blocked = planner.plan(start, goal)
    assert blocked.path[:, 1].max() > 2.5              # the far way, though long
    assert planner.marked_cells > 0


def test_contacts_that_cut_the_goal_off_are_forgotten():
    from glocdiff_ros.core.planner import MarkedPlanner

    planner = MarkedPlanner(open_plan(40, 10), PlannerConfig(robot_radius=0.1, wall_cost=0.0))
    for y in np.arange(0.05, 1.0, 0.1):               # a line of bumps across the whole corridor
        planner.mark_contact((2.0, y, 0.0), 0.0)
    r = planner.plan((0.5, 0.5), (3.5, 0.5))          # no way past them: the floor plan's path
    assert r.length == pytest.approx(3.0, abs=0.05)
    assert planner.marked_cells == 0


def test_obstacles_near_a_position_are_the_walls_and_the_marks_within_reach():
    from glocdiff_ros.core.planner import MarkedPlanner

    plan = gap_and_far_way()
    planner = MarkedPlanner(plan, PlannerConfig(robot_radius=0.15, wall_cost=0.0))
    near = planner.obstacles_near((1.0, 1.5), radius=0.5)
    assert len(near) == 0                             # open floor, 1 m from the wall at x = 2 m
    near = planner.obstacles_near((1.7, 1.2), radius=0.5)
    assert len(near) > 0 and np.allclose(near[:, 0], 2.05)   # the wall's cells below the gap, nothing else
    assert np.all(np.linalg.norm(near - (1.7, 1.2), axis=1) <= 0.5) and near[:, 1].max() < 1.0
    planner.mark_contact((1.0, 1.5, 0.0), 0.0)        # a bump ahead of a robot in open floor
    marked = planner.obstacles_near((1.0, 1.5), radius=0.5)
    assert len(marked) > 0 and np.all(marked[:, 0] > 1.0)
    assert len(planner.obstacles_near((-9.0, -9.0), radius=0.5)) == 0   # off the map: nothing near
    with pytest.raises(PlanningError, match="finite"):
        planner.obstacles_near((math.nan, 1.0))


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.0, -2.0, 0.6)])
def test_the_obstacle_window_sits_where_its_cells_are_on_the_map(origin):
    from glocdiff_ros.core.planner import MarkedPlanner, obstacle_points

    base = gap_and_far_way()
    plan = FloorPlan(base.grid, base.resolution, origin)
    planner = MarkedPlanner(plan, PlannerConfig(robot_radius=0.15, wall_cost=0.0))
    xy = plan.cell_to_world(np.array([17, 12]))       # beside the wall at column 20
    window = planner.obstacle_window(xy, radius=0.6)
    assert window.width == window.height == 13 and window.resolution == plan.resolution
    everywhere = obstacle_points(FloorPlan(np.where(plan.grid >= 65, 100, 0).astype(np.int8), plan.resolution, origin),
                                 xy, 0.6)
    got = obstacle_points(window, xy, 0.6)
    assert len(got) == len(everywhere) > 0
    assert np.allclose(np.sort(got, axis=0), np.sort(everywhere, axis=0))
    assert np.allclose(got, planner.obstacles_near(xy, 0.6))
    with pytest.raises(PlanningError, match="radius"):
        planner.obstacle_window(xy, radius=0.0)
