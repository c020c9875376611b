"""The simulated AGV and its worlds: determinism, solvable episodes, collisions, sensors."""
import json
import math

import numpy as np
import pytest

from glocdiff_ros.core.floorplan import load_floorplan, save_floorplan
from glocdiff_ros.core.planner import FloorPlanPlanner, PlannerConfig
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import Furniture, World, WorldConfig, generate_world, walls_from_grid, world_from_map

T = 0.1  # wall thickness


def box_room(w=6.0, h=4.0, furniture=()):
    walls = [(0, 0, w, T), (0, h - T, w, h), (0, 0, T, h), (w - T, 0, w, h)]
    return World.from_walls(walls, w, h, furniture=furniture)


@pytest.fixture(scope="module")
def generated():
    return generate_world(11, WorldConfig(style="apartment", size=(9.0, 12.0)))


def test_generator_is_deterministic(tmp_path):
    a = generate_world(5, WorldConfig(size=(8.0, 10.0))).save(tmp_path / "a")
    b = generate_world(5, WorldConfig(size=(8.0, 10.0))).save(tmp_path / "b")
    for name in ("world.json", "episodes.json", "floorplan.yaml", "floorplan.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    c = generate_world(6, WorldConfig(size=(8.0, 10.0))).save(tmp_path / "c")
    assert (a / "world.json").read_bytes() != (c / "world.json").read_bytes()


@pytest.mark.parametrize("style", ["apartment", "office"])
def test_every_generated_episode_is_solvable_and_far_enough(style):
    for seed in (1, 2):
        world = generate_world(seed, WorldConfig(style=style, size=(10.0, 14.0)))
        assert len(world.episodes) == 10
        truth = world.true_map()
        planner = FloorPlanPlanner(truth, PlannerConfig(wall_cost=0.0, snap_distance=0.0))
        for ep in world.episodes:
            assert math.dist(ep.start[:2], ep.goal) >= 5.0
            r = planner.plan(ep.start[:2], ep.goal)      # raises if unreachable
            assert ep.geodesic <= r.length + 1e-6        # the shortcut length is a lower bound
            assert ep.geodesic >= ep.euclidean - 1e-6
        # doors are at least 0.8 m wide: the layout records them
        assert world.walls.shape[1] == 4 and len(world.furniture) > 0


def test_furniture_blocks_many_floorplan_paths(generated):
    share = np.mean([e.blocked for e in generated.episodes])
    assert share >= 0.5


def test_driving_into_a_wall_is_blocked_and_counted_once():
    sim = AgvSim(box_room())
    sim.reset((3.0, 2.0, 0.0))                    # facing the east wall, inner face at x = 5.9
    sim.run(0.5, 0.0, 12.0)
    x, y, yaw = sim.pose
    assert sim.collisions == 1
    assert x + sim.config.robot_radius <= 5.9 + 1e-6
    assert x > 5.9 - sim.config.robot_radius - 0.05  # it got there, then stopped
    sim.run(-0.3, 0.0, 1.0)                        # back off, then hit again: a second collision
    sim.run(0.5, 0.0, 3.0)
    assert sim.collisions == 2


@pytest.mark.parametrize("slip", [0.0, 0.5])
def test_wheels_held_by_a_wall_count_their_slip_share_in_the_odometry(slip):
    from glocdiff_ros.sim.agv import SimConfig

    sim = AgvSim(box_room(), SimConfig(odom_linear_noise=0.0, odom_angular_noise=0.0, odom_contact_slip=slip))
    sim.reset((3.0, 2.0, 0.0))                    # facing the east wall, 2.9 m from its inner face
    sim.run(0.5, 0.0, 8.0)                        # there at ~5.8 s, then held for ~2 s
    held_x, odom_x = sim.pose[0], sim.odom[0]
    assert sim.in_contact
    if slip == 0.0:                               # the wheels stopped with the base
        assert odom_x == pytest.approx(held_x - 3.0, abs=1e-6)
    sim.run(0.5, 0.0, 2.0)                        # 2 s more against the wall
    assert sim.pose[0] == pytest.approx(held_x, abs=1e-6)
    assert sim.odom[0] - odom_x == pytest.approx(slip * 0.5 * 2.0, abs=0.02)
    sim.run(-0.3, 0.0, 1.0)                       # free again: the wheels and the base agree
    assert sim.odom[0] - odom_x - slip * 1.0 == pytest.approx(sim.pose[0] - held_x, abs=0.02)
    with pytest.raises(ValueError, match=r"odom_contact_slip must be within \[0, 1\].*got nan"):
        AgvSim(box_room(), SimConfig(odom_contact_slip=float("nan")))


def test_velocity_and_acceleration_limits():
    sim = AgvSim(box_room(20.0, 20.0))
    sim.reset((2.0, 10.0, 0.0))
    sim.step(5.0, 9.0)
    assert sim.v == pytest.approx(sim.config.max_linear_accel * sim.config.dt)
    sim.run(5.0, 0.0, 2.0)
    assert sim.v == pytest.approx(0.5)
    sim.run(0.0, 9.0, 2.0)
    assert sim.w == pytest.approx(1.5)


def test_depth_to_a_wall_at_known_distance_within_1cm():
    sim = AgvSim(box_room())
    for d in (0.8, 1.7, 3.2):
        sim.reset((5.9 - d, 2.0, 0.0))               # robot centre d metres from the east wall
        rgb, depth = sim.render()
        assert rgb.shape == (96, 96, 3) and depth.dtype == np.float32
        expected = d - sim.config.robot_radius * 0.6   # the camera sits ahead of the centre
        centre = depth[44:52, 44:52]
        assert np.abs(centre - expected).max() < 0.01


def test_lidar_ranges_match_the_geometry():
    pillar = Furniture("pillar", "cylinder", 4.0, 2.0, 0.0, (0.2,), 2.5, (0.5, 0.2, 0.2, 1.0))
    sim = AgvSim(box_room(furniture=[pillar]))
    sim.reset((2.0, 2.0, math.pi / 2))               # facing +y (north)
    ranges = sim.scan()
    assert ranges.shape == (360,)
    assert ranges[0] == pytest.approx(1.9 - 0.0, abs=0.01)      # ahead: north wall at y = 3.9
    assert ranges[90] == pytest.approx(2.0 - T, abs=0.01)       # left: west wall at x = 0.1
    assert ranges[180] == pytest.approx(2.0 - T, abs=0.01)      # behind: south wall at y = 0.1
    assert ranges[270] == pytest.approx(4.0 - 2.0 - 0.2, abs=0.01)  # right: the pillar's face


def test_map_yaml_becomes_a_world_and_back(tmp_path):
    original = generate_world(3, WorldConfig(size=(8.0, 9.0))).floorplan
    yaml_path = save_floorplan(original, tmp_path / "building.yaml")
    walls = walls_from_grid(load_floorplan(yaml_path))
    world = world_from_map(yaml_path)
    assert np.array_equal(world.floorplan.grid, original.grid)
    assert len(world.walls) == len(walls) and len(world.furniture) == 0
    # the MuJoCo boxes cover exactly the occupied cells: rasterise them back
    re = World.from_walls(world.walls - [original.origin[0], original.origin[1]] * 2,
                          *original.size_m).floorplan
    assert np.array_equal(re.grid, original.grid)
    furnished = world_from_map(yaml_path, furniture_seed=4)
    assert len(furnished.furniture) > 0 and len(furnished.episodes) > 0
    sim = AgvSim(furnished)                           # and the simulator drives in it
    assert np.isfinite(sim.scan()).any()


def test_episode_file_round_trip(tmp_path, generated):
    folder = generated.save(tmp_path / "w")
    back = World.load(folder)
    assert back.episodes == generated.episodes
    doc = json.loads((folder / "episodes.json").read_text())
    assert {"start", "goal", "geodesic", "blocked"} <= set(doc["episodes"][0])


def test_a_blocked_move_says_where_it_touched():
    sim = AgvSim(box_room())
    sim.reset((5.5, 2.0, 0.0))                    # the east wall (x = 5.9) ahead
    res = [sim.step(0.5, 0.0) for _ in range(200)]
    hit = next(r for r in res if r.new_collision)
    assert abs(hit.bearing) < 0.1
    sim.reset((5.5, 2.0, math.pi / 2))            # the same wall on its right
    res = [sim.step(0.3, -1.0) for _ in range(400)]
    hit = next(r for r in res if r.new_collision)
    assert -math.pi / 2 - 0.6 < hit.bearing < -0.2
    assert all(math.isnan(r.bearing) for r in res if not r.collided)


def test_the_pose_lag_pacer_holds_only_while_a_live_pose_lags():
    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.sim.pacing import PoseLagPacer

    off = PoseLagPacer(0.0)
    off.on_pose(0.0, wall=0.0)
    assert not off.holds(10.0, wall=0.1)
    p = PoseLagPacer(0.25, gone_after=2.0)
    assert not p.holds(5.0, wall=0.0)                       # no pose yet: free
    p.on_pose(1.0, wall=10.0)
    assert not p.holds(1.2, wall=10.1) and p.holds(1.3, wall=10.1)
    p.on_pose(float("nan"), wall=10.5)                      # a NaN stamp is no news
    assert p.holds(1.3, wall=11.9) and not p.holds(1.3, wall=12.1)   # gone after 2 s: free
    p.on_pose(0.5, wall=12.2)                               # an older stamp does not move it back
    assert p.stamp == 1.0 and p.holds(1.3, wall=12.3)
    with pytest.raises(GlocDiffError, match="pace_pose_lag"):
        PoseLagPacer(-1.0)
