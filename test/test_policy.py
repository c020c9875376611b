"""The shipped policy: it loads, it answers in the agent frame, and it uses both cues."""
import math
from pathlib import Path

import numpy as np
import pytest

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.features import FloorPlanImage, pose_goal_vector
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import Furniture, World
from glocdiff_ros.tools.train import _pose_goal

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def test_batched_pose_goal_matches_the_deployed_one():
    from worlds import three_rooms

    fp = three_rooms()
    fpi = FloorPlanImage(fp)
    pose, goal = (1.0, -0.5, 0.7), (4.5, 0.3)
    meta = np.array([[fp.origin[0], fp.origin[1], fp.resolution, fpi.scale]])
    batched = _pose_goal(np.array([pose]), np.array([goal]), meta)[0]
    assert np.allclose(batched, pose_goal_vector(fpi, pose, goal), atol=1e-6)


@pytest.fixture(scope="module")
def policy():
    from glocdiff_ros.core.policy import Policy, PolicyConfig

    cfg = PolicyConfig(model_path=str(MODELS / "glocdiff.safetensors"), depth_path=str(MODELS / "depth_rgb.safetensors"),
                       seed=0, jit=False)
    return Policy.load(cfg)


def corridor(box=False):
    w, h, t = 8.0, 3.0, 0.1
    walls = [(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)]
    furn = [Furniture("cabinet", "box", 2.6, 1.5, 0.0, (0.3, 0.5), 1.0, (0.8, 0.2, 0.2, 1.0))] if box else []
    return World.from_walls(walls, w, h, furniture=furn, name=f"corridor-{box}")


def _predict(policy, world, guidance, seed=0):
    import torch

    sim = AgvSim(world)
    sim.reset((1.0, 1.5, 0.0))
    policy.reset()
    policy.set_floorplan(world.floorplan, key=world.name)
    rgb, _ = sim.render()
    for _ in range(5):
        policy.push_frame(rgb)
    policy.generator = torch.Generator().manual_seed(seed)
    out = policy.step(sim.pose, (7.0, 1.5), guidance)
    sim.close()
    return out


def test_policy_follows_the_path_guidance(policy):
    straight = np.stack([np.arange(32) * 0.045, np.zeros(32)], axis=1)
    left = np.stack([np.arange(32) * 0.045 * np.cos(0.6), np.arange(32) * 0.045 * np.sin(0.6)], axis=1)
    a = _predict(policy, corridor(), straight)
    b = _predict(policy, corridor(), left)
    assert a.samples.shape == (8, 32, 2) and a.chosen.shape == (32, 2)
    assert a.chosen[-1, 0] > 0.5                                  # it drives forward
    assert b.chosen[-1, 1] - a.chosen[-1, 1] > 0.1                # and bends where C_g bends


def test_policy_sees_an_obstacle_in_front_of_the_camera(policy):
    straight = np.stack([np.arange(32) * 0.045, np.zeros(32)], axis=1)
    clear = _predict(policy, corridor(False), straight)
    blocked = _predict(policy, corridor(True), straight)
    assert np.linalg.norm(clear.samples.mean(0) - blocked.samples.mean(0), axis=1).mean() > 0.05
    # it saw the box: samples pass within 0.5 m of what the depth shows (clearance is inf beyond),
    # where in the empty corridor none does
    assert np.isinf(clear.clearance).all() and np.isfinite(blocked.clearance).any()


def test_policy_rejects_bad_input(policy):
    with pytest.raises(GlocDiffError, match=r"image must be \(96, 96, 3\) uint8"):
        policy.push_frame(np.zeros((64, 64, 3), np.uint8))
    policy.set_floorplan(corridor().floorplan, key="c")
    policy.push_frame(np.zeros((96, 96, 3), np.uint8))
    with pytest.raises(GlocDiffError, match="finite"):
        policy.step((math.nan, 0.0, 0.0), (1.0, 1.0), np.zeros((32, 2)))
    with pytest.raises(GlocDiffError, match=r"path guidance must be \(32, 2\) points.*got \(16, 2\)"):
        policy.step((0.0, 0.0, 0.0), (1.0, 1.0), np.zeros((16, 2)))


def test_a_seeded_step_depends_on_its_inputs_only(policy):
    policy.set_floorplan(corridor().floorplan, key="c")
    policy.reset()
    policy.push_frame(np.full((96, 96, 3), 90, np.uint8))
    guidance = np.stack([np.linspace(0.05, 1.4, 32), np.zeros(32)], axis=1)
    a = policy.step((0.5, 0.0, 0.0), (4.0, 0.0), guidance, seed=11)
    policy.step((0.5, 0.0, 0.0), (4.0, 0.0), guidance)           # the unseeded sampler moves on
    b = policy.step((0.5, 0.0, 0.0), (4.0, 0.0), guidance, seed=11)
    c = policy.step((0.5, 0.0, 0.0), (4.0, 0.0), guidance, seed=12)
    assert np.array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)


def test_obstacle_memory_keeps_what_a_turn_took_out_of_view():
    import dataclasses

    from glocdiff_ros.core.policy import Policy, PolicyConfig

    base = PolicyConfig(model_path=str(MODELS / "glocdiff.safetensors"), depth_path=str(MODELS / "depth_rgb.safetensors"),
                        jit=False)
    world = corridor(box=True)                     # a box 1.45 m ahead of the start, across the corridor
    sim = AgvSim(world)
    toward_box = np.stack([np.zeros(32), -np.arange(32) * 0.045], axis=1)[None]   # after the turn: agent -y
    got = {}
    for memory in (0, 3):
        p = Policy.load(dataclasses.replace(base, obstacle_memory=memory))
        sim.reset((1.0, 1.5, 0.0))
        rgb, depth = sim.render()
        p.push_frame(rgb, depth, pose=sim.pose)    # the box in view
        sim.reset((1.0, 1.5, math.pi / 2))
        rgb, depth = sim.render()
        p.push_frame(rgb, depth, pose=sim.pose)    # turned left: the box is behind the camera's right edge
        got[memory] = p.clearance(toward_box, sim.pose)[0]
    sim.close()
    assert got[3] < 0.3          # driving into the remembered box
    assert got[0] > 1.0          # only the far wall is in view
    p.push_frame(rgb, depth)                       # no pose: used, not remembered
    assert len(p.memory) == 2
    with pytest.raises(GlocDiffError, match="pose must be finite"):
        p.push_frame(rgb, depth, pose=(1.0, math.nan, 0.0))


def test_nearest_obstacle_distance_matches_brute_force_to_a_cell():
    from glocdiff_ros.core.costmap import nearest_obstacle_distance

    rng = np.random.default_rng(3)
    for n_obs in (3000, 40, 1):
        obs = rng.uniform(-2.5, 2.5, (n_obs, 2))
        q = rng.uniform(-0.5, 1.6, (256, 2))
        d = nearest_obstacle_distance(q, obs, cell=0.01, reach=0.5)
        truth = np.linalg.norm(q[:, None] - obs[None], axis=-1).min(axis=1)
        near = truth <= 0.48
        assert np.all(np.abs(d[near] - truth[near]) <= 0.01 * math.sqrt(2) + 1e-9)
        assert np.all(np.isinf(d[truth > 0.52]))
    assert np.all(np.isinf(nearest_obstacle_distance(q, np.zeros((0, 2)))))


def test_a_contact_is_remembered_ahead_of_the_base_and_expires_with_the_frames():
    import dataclasses

    from glocdiff_ros.core.policy import Policy, PolicyConfig

    cfg = PolicyConfig(model_path=str(MODELS / "glocdiff.safetensors"), depth_path=str(MODELS / "depth_rgb.safetensors"),
                       jit=False, obstacle_memory=2)
    p = Policy.load(cfg)
    far = np.full((96, 96), 10.0, np.float32)           # RGB-D: nothing in view
    frame = np.zeros((96, 96, 3), np.uint8)
    pose = (2.0, 1.0, math.pi / 2)                       # facing map +y
    p.push_frame(frame, far, pose=pose)
    ahead = np.stack([np.arange(1, 33) * 0.045, np.zeros(32)], axis=1)
    samples = np.stack([ahead, -ahead])                  # forward into the contact, and back out
    assert np.all(np.isinf(p.clearance(samples, pose)))
    p.mark_contact(pose)
    c = p.clearance(samples, pose)
    assert c[0] < cfg.robot_radius and c[1] > c[0] + 0.15  # forward is blocked, reversing is not
    assert p.choose(c) == 1
    p.push_frame(frame, far, pose=pose)
    p.push_frame(frame, far, pose=pose)                  # two frames later the contact has expired
    assert np.all(np.isinf(p.clearance(samples, pose)))
    left = np.stack([np.zeros(32), np.arange(1, 33) * 0.045], axis=1)
    p.mark_contact(pose, bearing=math.pi / 2)            # touched on its left side
    c = p.clearance(np.stack([ahead, left]), pose)
    assert c[1] < 0.05 and c[0] > 0.15                   # turning left runs into it, going ahead passes its edge
    off = Policy.load(dataclasses.replace(cfg, obstacle_memory=0))
    off.mark_contact(pose)                               # no memory: nothing to remember it in
    assert len(off.memory) == 0


def test_map_clearance_keeps_the_choice_off_a_wall_beside_the_camera():
    import dataclasses

    from glocdiff_ros.core.policy import Policy, PolicyConfig

    cfg = PolicyConfig(model_path=str(MODELS / "glocdiff.safetensors"), depth_path=str(MODELS / "depth_rgb.safetensors"),
                       jit=False, map_clearance=True)
    p = Policy.load(cfg)
    pose = (2.0, 1.0, 0.0)
    ahead = np.stack([np.arange(1, 33) * 0.045, np.zeros(32)], axis=1)
    left = np.stack([np.arange(1, 33) * 0.03, np.arange(1, 33) * 0.03], axis=1)
    samples = np.stack([left, ahead])                    # the first sample turns into a wall on the left
    wall = np.stack([np.linspace(1.5, 4.0, 60), np.full(60, 1.6)], axis=1)   # map frame, 0.6 m to the left
    on_map = p.map_clearance(samples, pose, wall)
    assert on_map.tolist() == [False, True]
    no_depth = np.full(2, np.inf)                        # the camera shows nothing: without the map, sample 0
    assert p.choose(no_depth) == 0 and p.choose(no_depth, on_map) == 1
    # a robot already nearer than the margin (in a doorway) may keep its distance, not gain it
    close = np.stack([np.linspace(1.5, 4.0, 60), np.full(60, 1.2)], axis=1)  # 0.2 m to the left
    assert p.map_clearance(samples, pose, close).tolist() == [False, True]
    assert p.map_clearance(samples, pose, np.zeros((0, 2))) is None
    off = Policy.load(dataclasses.replace(cfg, map_clearance=False))
    assert off.map_clearance(samples, pose, wall) is None
    # 'guidance': of the safe samples the one nearest the guidance, not the first; of the
    # allowed ones only; with none safe, the farthest as before
    guided = Policy.load(dataclasses.replace(cfg, selection="guidance"))
    assert guided.choose(np.array([1.0, 1.0, 1.0]), None, np.array([0.5, 0.1, 0.3])) == 1
    assert guided.choose(np.array([1.0, 0.1, 1.0]), None, np.array([0.5, 0.1, 0.3])) == 2
    assert guided.choose(np.array([1.0, 1.0, 1.0]), np.array([True, False, False]), np.array([0.5, 0.1, 0.3])) == 0
    assert guided.choose(np.array([0.1, 0.2, 0.15]), None, np.array([0.5, 0.1, 0.3])) == 1
    with pytest.raises(GlocDiffError, match="selection must be one of"):
        Policy.load(dataclasses.replace(cfg, selection="nearest"))
    # a gap the planner leads through, 0.21 m from its middle to a mark ahead: map_margin 0 keeps
    # the robot's radius (0.18, the planner's inflation) off it, the default 0.05 more than that
    gap = np.stack([np.linspace(3.0, 3.5, 12), np.full(12, 1.21)], axis=1)
    assert p.map_clearance(samples[1:], pose, gap).tolist() == [False]
    assert Policy.load(dataclasses.replace(cfg, map_margin=0.0)).map_clearance(samples[1:], pose, gap).tolist() == [True]
    with pytest.raises(GlocDiffError, match="finite pose"):
        p.map_clearance(samples, (math.nan, 1.0, 0.0), wall)
