"""The simulated depth camera's faults: range limits, quantisation and noise that grow with
range, holes; shape and type kept."""
import numpy as np

from glocdiff_ros.sim.depth_camera import DepthCameraConfig, depth_camera


def test_depth_camera_faults_follow_a_stereo_sensor():
    rng = np.random.default_rng(0)
    z = np.tile(np.linspace(0.1, 8.0, 96, dtype=np.float32), (96, 1))
    z[:, -3:] = np.inf                                          # nothing hit
    cfg = DepthCameraConfig(hole_share=0.0, edge_hole_prob=0.0)
    out = depth_camera(z, rng, cfg)
    assert out.shape == z.shape and out.dtype == np.float32
    assert np.isneginf(out[z < cfg.range_min]).all()           # too near: -inf (REP 118)
    assert np.isposinf(out[z > cfg.range_max]).all()           # too far or nothing: +inf
    ok = (z >= cfg.range_min) & (z <= cfg.range_max)
    err = np.abs(out[ok] - z[ok])
    near, far = ok & (z < 1.5), ok & (z > 4.5)
    assert np.abs(out[near] - z[near]).mean() < 0.02
    assert np.abs(out[far] - z[far]).mean() > 3 * np.abs(out[near] - z[near]).mean()   # grows with range
    assert err.max() < 1.0
    same = depth_camera(z, np.random.default_rng(0), cfg)
    assert np.array_equal(out, same, equal_nan=True)           # seeded


def test_holes_in_blobs_and_at_depth_edges():
    z = np.full((96, 96), 3.0, np.float32)
    z[:, 48:] = 1.0                                              # an edge between 3 m and 1 m
    out = depth_camera(z, np.random.default_rng(1), DepthCameraConfig(hole_share=0.05, edge_hole_prob=1.0))
    assert np.isnan(out[:, 48]).all()                            # the edge (the near side) has no return
    share = np.isnan(out).mean()
    assert 0.02 < share < 0.3
    none = depth_camera(z, np.random.default_rng(1), DepthCameraConfig(hole_share=0.0, edge_hole_prob=0.0))
    assert not np.isnan(none).any()
