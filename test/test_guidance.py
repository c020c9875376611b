"""Path guidance C_g: shape, frame, spacing, padding and the training perturbations."""
import math

import numpy as np
import pytest

from glocdiff_ros.core.guidance import (GuidanceConfig, guidance_points, localization_offsets, path_guidance,
                                        perturb_path, perturb_pose, perturbation_bound, resample_path, smooth_path)
from glocdiff_ros.core.localization import LocalizationConfig, Localizer


def test_path_straight_ahead_gives_points_on_plus_x():
    pose = (1.0, 2.0, math.pi / 2)                  # facing +y in the map
    path = np.array([[1.0, 2.0], [1.0, 5.0]])       # straight ahead
    g = path_guidance(path, pose, GuidanceConfig(horizon=32, spacing=0.045))
    assert g.shape == (32, 2)
    assert np.allclose(g[:, 1], 0.0, atol=1e-9)
    assert np.allclose(g[:, 0], np.arange(32) * 0.045)


def test_path_to_the_left_gives_points_on_plus_y():
    g = path_guidance(np.array([[0.0, 0.0], [-3.0, 0.0]]), (0.0, 0.0, math.pi / 2), GuidanceConfig())
    assert np.all(g[1:, 1] > 0) and np.allclose(g[:, 0], 0.0, atol=1e-9)  # facing +y, path to -x
    g = path_guidance(np.array([[0.0, 0.0], [0.0, 3.0]]), (0.0, 0.0, 0.0), GuidanceConfig())
    assert np.all(g[1:, 1] > 0) and np.allclose(g[:, 0], 0.0, atol=1e-9)


def test_short_path_is_padded_with_the_goal():
    g = path_guidance(np.array([[0.0, 0.0], [0.1, 0.0]]), (0.0, 0.0, 0.0), GuidanceConfig(horizon=8))
    assert g.shape == (8, 2)
    assert np.allclose(g[-1], [0.1, 0.0]) and np.allclose(g[3:], [[0.1, 0.0]] * 5)


def test_resample_keeps_spacing_along_corners():
    path = np.array([[0, 0], [1, 0], [1, 1]], dtype=float)
    pts = resample_path(path, 0.1)
    assert len(pts) == 21
    assert np.allclose(np.linalg.norm(np.diff(pts[:10], axis=0), axis=1), 0.1)
    assert np.allclose(pts[-1], [1, 1])
    with pytest.raises(ValueError):
        resample_path(path, 0.0)


def test_smoothing_keeps_end_points():
    stairs = np.array([[i * 0.05, (i // 2) * 0.05] for i in range(20)])
    s = smooth_path(stairs, 5)
    assert np.allclose(s[0], stairs[0]) and np.allclose(s[-1], stairs[-1])
    assert np.abs(np.diff(s[:, 1], 2)).max() < np.abs(np.diff(stairs[:, 1], 2)).max()


def test_perturbation_bound_follows_the_paper_schedule():
    assert perturbation_bound(0, 20) == 0.0
    assert perturbation_bound(20, 20) == pytest.approx(0.1)
    assert perturbation_bound(10, 20) == pytest.approx(0.1 * math.sin(math.pi / 4))
    rng = np.random.default_rng(0)
    pts = np.zeros((1000, 2))
    noisy = perturb_path(pts, 0.05, rng)
    assert noisy.min() >= 0.0 and noisy.max() <= 0.05 and noisy.std() > 0.01
    poses = np.array([perturb_pose((0.0, 0.0, 0.0), rng) for _ in range(2000)])
    assert poses[:, 0].std() == pytest.approx(0.1, rel=0.1)
    assert poses[:, 2].std() == pytest.approx(math.pi / 36, rel=0.1)


def test_localization_offsets_are_the_localizers_error():
    """The training perturbation draws the error the noisy localization adds at test time."""
    e = localization_offsets(np.random.default_rng(0), 1.0, 4000)
    loc = Localizer(LocalizationConfig(mode="ground_truth", noise=1.0, seed=3))
    ref = np.array([loc.pose((2.0, -1.0, 0.3))[:2] for _ in range(4000)]) - [2.0, -1.0]
    for x in (e, ref):
        r = np.linalg.norm(x, axis=1)
        assert r.max() <= 1.0 and np.mean(r) == pytest.approx(0.5, abs=0.03)
        assert np.abs(x.mean(axis=0)).max() < 0.03                   # no preferred direction
    assert np.quantile(np.linalg.norm(e, axis=1), [0.25, 0.75]) == pytest.approx(
        np.quantile(np.linalg.norm(ref, axis=1), [0.25, 0.75]), abs=0.04)
    assert not localization_offsets(np.random.default_rng(0), 0.0, 5).any()



def test_guidance_points_are_the_guidance_in_the_map_frame():
    from glocdiff_ros.core.geometry import agent_to_world

    path, pose = np.array([[1.0, 2.0], [3.0, 2.5], [3.0, 6.0]]), (1.0, 2.0, 0.7)
    assert np.allclose(agent_to_world(path_guidance(path, pose), pose), guidance_points(path))
