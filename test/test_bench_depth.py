"""The depth network's per-look error measurement (`glocdiff bench depth`)."""
import numpy as np
import pytest
import torch

from glocdiff_ros.core.model.depth import DepthNet
from glocdiff_ros.sim.world import WorldConfig, generate_world
from glocdiff_ros.tools.bench_depth import depth_errors, measure, path_poses, scale_to_brightness


@pytest.fixture(scope="module")
def world():
    return generate_world(900003, WorldConfig(size=(8.0, 10.0), episodes=2))


def test_a_perfect_prediction_has_no_error_and_a_doubled_one_a_relative_error_of_one():
    true = np.full((2, 4, 4), 3.0)
    true[0, 0, 0] = np.inf            # nothing in range: not counted
    true[1, :2] = 1.0                 # near pixels
    ok = depth_errors(np.where(np.isfinite(true), true, 10.0), true)
    assert ok["abs_rel"] == 0.0 and ok["abs_rel_near"] == 0.0 and ok["delta_1_25"] == 1.0
    off = depth_errors(2.0 * np.where(np.isfinite(true), true, 1.0), true)
    assert off["abs_rel"] == pytest.approx(1.0) and off["abs_rel_near"] == pytest.approx(1.0)
    assert off["delta_1_25"] == 0.0
    with pytest.raises(ValueError, match="0.1-10 m"):
        depth_errors(np.ones((1, 2, 2)), np.full((1, 2, 2), np.inf))


def test_poses_lie_on_free_floor_along_the_shortest_path_and_face_along_it(world):
    ep = world.episodes[0]
    poses = path_poses(world, ep, 4, np.random.default_rng(0))
    assert len(poses) == 4
    free = ~world.true_map().obstacle_mask()
    for x, y, yaw in poses:
        c, r = world.true_map().world_to_cell([x, y])
        assert free[r, c] and np.isfinite(yaw)
    # spread from start towards goal: the last is nearer the goal than the first
    d = [np.hypot(x - ep.goal[0], y - ep.goal[1]) for x, y, _ in poses]
    assert d[-1] < d[0]


def test_the_rows_are_seeded_and_the_reference_look_has_no_latent_shift(world):
    torch.manual_seed(0)
    net = DepthNet().eval()
    configs = (("plain", "plain", ""), ("held_out", "held_out", ""), ("held_out no lens", "held_out", "lens"))
    a = measure([world], 1, net, configs=configs, seed=1)
    b = measure([world], 1, net, configs=configs, seed=1)
    assert a == b
    assert [r["look"] for r in a] == ["plain", "held_out", "held_out no lens"]
    assert a[0]["latent_shift"] == 0.0 and a[1]["latent_shift"] > 0.0
    assert a[1]["abs_rel"] != a[2]["abs_rel"]           # switching a part off changes the frames
    assert all(r["frames"] == a[0]["frames"] > 0 for r in a)


def test_scaling_to_a_brightness_sets_each_frames_mean_and_keeps_shape_and_type():
    rng = np.random.default_rng(0)
    frames = np.stack([rng.integers(0, 60, (8, 8, 3)), rng.integers(100, 200, (8, 8, 3))]).astype(np.uint8)
    out = scale_to_brightness(frames, 0.3)
    assert out.shape == frames.shape and out.dtype == np.uint8
    assert np.allclose(out.reshape(2, -1).mean(1) / 255, 0.3, atol=0.01)
    assert scale_to_brightness(np.zeros((1, 2, 2, 3), np.uint8), 0.3).max() == 0   # black stays black


def test_the_scaled_errors_come_with_the_rows_when_asked(world):
    torch.manual_seed(0)
    rows = measure([world], 1, DepthNet().eval(), configs=(("held_out", "held_out", ""),), exposure_target=0.25)
    r = rows[0]
    assert 0.0 < r["brightness"] < 1.0 and np.isfinite(r["abs_rel_scaled"]) and r["abs_rel_scaled"] != r["abs_rel"]
