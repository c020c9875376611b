"""The look-invariance stage: pairs of one pose in the plain and randomised looks, and the
encoder fine-tune that maps them to one latent."""
from pathlib import Path

import numpy as np
import pytest
import torch

from glocdiff_ros.core.model.depth import DepthNet
from glocdiff_ros.core.weights import load_module, read_metadata, save_module
from glocdiff_ros.sim.world import WorldConfig, generate_world
from glocdiff_ros.tools.invariance import fine_tune, latent_loss, run_stage, world_pairs


@pytest.fixture(scope="module")
def world():
    return generate_world(1003, WorldConfig(size=(8.0, 10.0), episodes=1))


@pytest.fixture(scope="module")
def pairs(world):
    return world_pairs(world, per_episode=3, draws=2)


def test_pairs_are_seeded_and_each_draw_points_at_its_pose_plain_frame(world, pairs):
    again = world_pairs(world, per_episode=3, draws=2)
    for k in pairs:
        assert np.array_equal(pairs[k], again[k])
    n = len(pairs["plain"])
    assert n >= 2 and pairs["plain"].shape[1:] == (96, 96, 3) and pairs["plain"].dtype == np.uint8
    assert len(pairs["rgb"]) == len(pairs["depth"]) == len(pairs["index"]) == 2 * n
    assert sorted(pairs["index"]) == sorted(list(range(n)) * 2)
    # the two draws look different, and neither is the plain frame
    i = pairs["index"]
    first, second = pairs["rgb"][:n][np.argsort(i[:n])], pairs["rgb"][n:][np.argsort(i[n:])]
    assert np.abs(first.astype(int) - second).mean() > 5
    assert np.abs(first.astype(int) - pairs["plain"]).mean() > 5
    # the same pose: the depth of the two draws agrees but for the mount's small error
    d0, d1 = pairs["depth"][:n].astype(np.float32), pairs["depth"][n:].astype(np.float32)
    finite = np.isfinite(d0) & np.isfinite(d1)
    assert np.median(np.abs(d0[finite] - d1[finite])) < 0.3


def test_the_latent_loss_is_the_relative_squared_shift():
    target = torch.tensor([[3.0, 4.0]])
    assert float(latent_loss(target.clone(), target)) == 0.0
    assert float(latent_loss(torch.zeros(1, 2), target)) == pytest.approx(1.0)
    assert float(latent_loss(target * 2, target)) == pytest.approx(1.0)


def test_fine_tuning_pulls_the_draws_latents_to_the_plain_ones_and_keeps_the_decoder(tmp_path, pairs):
    torch.manual_seed(0)
    teacher = DepthNet()
    save_module(teacher, tmp_path / "teacher.safetensors", None, {"kind": "DepthNet", "in_channels": 3,
                                                                  "feature_dim": 256})

    def shift(net):
        with torch.no_grad():
            x = torch.from_numpy(pairs["rgb"]).permute(0, 3, 1, 2).float().div(255)
            p = torch.from_numpy(pairs["plain"][pairs["index"]]).permute(0, 3, 1, 2).float().div(255)
            return float(latent_loss(net.encode(x), teacher.encode(p)))

    before = shift(teacher)
    final = fine_tune(tmp_path / "teacher.safetensors", tmp_path / "student.safetensors", pairs, iters=30,
                      batch=8, lr=1e-3, log_every=1000)
    student = load_module(DepthNet(), tmp_path / "student.safetensors")
    assert shift(student) < 0.7 * before
    assert np.isfinite(final["latent"]) and np.isfinite(final["depth"])
    for a, b in zip(teacher.decoder.parameters(), student.decoder.parameters()):
        assert torch.equal(a, b)
    assert not torch.equal(teacher.encoder[0][0].weight, student.encoder[0][0].weight)
    assert read_metadata(tmp_path / "student.safetensors")["invariance"]["iters"] == 30


def test_the_stage_is_skipped_when_the_encoder_already_is_invariant(tmp_path):
    save_module(DepthNet(), tmp_path / "depth_rgb.safetensors", None,
                {"kind": "DepthNet", "in_channels": 3, "feature_dim": 256, "invariance": {"iters": 1}})
    assert run_stage(tmp_path, worlds=1) == {}
    assert not (tmp_path / "depth_rgb_pretrained.safetensors").exists()


def test_the_shipped_recipe_ends_with_the_stage_and_features_come_from_the_pre_trained_encoder(tmp_path, monkeypatch):
    from glocdiff_ros.tools import train

    assert train.parse_args([]).stages.split(",")[-1] == "invariance"
    for other in (["--look", "plain"], ["--input", "depth"], ["--ablation", "no-path"]):
        assert "invariance" not in train.parse_args(other).stages, other
    # after the stage, depth_rgb is the invariant encoder; the policy's features stay the
    # pre-trained one's (the encoder the policy was trained on)
    used = []
    monkeypatch.setattr(train, "compute_features", lambda data, weights, prefix="feat_", **_: used.append(Path(weights)))
    for name in ("depth_rgb.safetensors", "depth_rgb_pretrained.safetensors"):
        save_module(DepthNet(), tmp_path / name, None, {"kind": "DepthNet", "in_channels": 3, "feature_dim": 256})
    assert train.main(["--stages", "features", "--models", str(tmp_path), "--data", str(tmp_path / "data")]) == 0
    assert used == [tmp_path / "depth_rgb_pretrained.safetensors"]
    (tmp_path / "depth_rgb_pretrained.safetensors").unlink()
    assert train.main(["--stages", "features", "--models", str(tmp_path), "--data", str(tmp_path / "data")]) == 0
    assert used[-1] == tmp_path / "depth_rgb.safetensors"
