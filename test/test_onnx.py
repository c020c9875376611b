"""The ONNX export and the onnxruntime backend: the same waypoints from the same noise, and
files that do not belong to the policy's weights or settings are refused by name."""
import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.policy import Policy, PolicyConfig
from glocdiff_ros.sim.world import WorldConfig, generate_world

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    """The shipped weights exported through the command a user runs."""
    out = tmp_path_factory.mktemp("onnx")
    proc = subprocess.run([sys.executable, "-m", "glocdiff_ros", "export", "onnx", "--out", str(out),
                           "--model", str(MODELS / "glocdiff.safetensors"),
                           "--depth", str(MODELS / "depth_rgb.safetensors")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "wrote 5 ONNX files" in proc.stdout
    return out


def _config(**changes):
    return PolicyConfig(model_path=str(MODELS / "glocdiff.safetensors"),
                        depth_path=str(MODELS / "depth_rgb.safetensors"), **changes)


def _drive(policy, world, frames=4):
    """A few steps on fixed frames and fixed seeds: (samples, chosen index) per step."""
    policy.set_floorplan(world.floorplan, key=world.name)
    rng = np.random.default_rng(3)
    ep = world.episodes[0]
    guidance = np.cumsum(np.tile([[0.045, 0.01]], (32, 1)), axis=0)
    out = []
    for i in range(frames):
        policy.push_frame(rng.integers(0, 256, (96, 96, 3), dtype=np.uint8))
        step = policy.step(ep.start, ep.goal, guidance, seed=11 + i)
        out.append((step.samples, step.index, policy.last_depth.copy()))
    return out


def test_export_writes_five_graphs_and_a_manifest_of_their_weights(export):
    manifest = json.loads((export / "manifest.json").read_text())
    assert sorted(manifest["files"]) == sorted(["depth_encoder", "depth_decoder", "floorplan_encoder",
                                                "condition_encoder", "denoiser"])
    for name in manifest["files"].values():
        assert (export / name).stat().st_size > 100_000
    assert manifest["num_samples"] == 8 and manifest["timesteps"] == list(range(9, -1, -1))
    assert not list(export.glob("*.tmp"))


def test_onnxruntime_gives_the_torch_waypoints_from_the_same_noise(export):
    world = generate_world(5, WorldConfig(size=(8.0, 9.0)))
    torch_steps = _drive(Policy.load(_config(backend="torch")), world)
    onnx_steps = _drive(Policy.load(_config(backend="onnxruntime", onnx_dir=str(export))), world)
    for (a, ia, da), (b, ib, db) in zip(torch_steps, onnx_steps):
        assert a.shape == b.shape == (8, 32, 2)
        assert np.abs(a - b).max() < 1e-4            # metres
        assert ia == ib
        assert np.abs(da - db).max() < 1e-3          # the decoded depth that clearance reads, metres
    # the noise does matter: another seed moves the samples far more than the backends differ
    assert np.abs(torch_steps[0][0] - torch_steps[1][0]).max() > 1e-2


def test_an_export_for_another_k_or_schedule_is_refused(export):
    with pytest.raises(GlocDiffError, match="num_samples=8, the policy runs num_samples=4"):
        Policy.load(_config(backend="onnxruntime", onnx_dir=str(export), num_samples=4))
    with pytest.raises(GlocDiffError, match="timesteps"):
        Policy.load(_config(backend="onnxruntime", onnx_dir=str(export), diffusion_steps=5))


def test_an_export_of_other_weights_is_refused(export, tmp_path):
    depth = tmp_path / "depth_rgb.safetensors"
    shutil.copy(MODELS / "depth_rgb.safetensors", depth)
    with open(depth, "r+b") as f:                       # one byte of a tensor changed
        f.seek(-5, 2)
        byte = f.read(1)
        f.seek(-5, 2)
        f.write(bytes([byte[0] ^ 1]))
    cfg = dataclasses.replace(_config(backend="onnxruntime", onnx_dir=str(export)), depth_path=str(depth))
    with pytest.raises(GlocDiffError, match="exported from other weights"):
        Policy.load(cfg)


def test_a_missing_or_broken_export_names_the_fix(export, tmp_path):
    with pytest.raises(GlocDiffError, match="glocdiff export onnx"):
        Policy.load(_config(backend="onnxruntime", onnx_dir=str(tmp_path / "none")))
    broken = tmp_path / "broken"
    shutil.copytree(export, broken)
    (broken / "denoiser.onnx").write_bytes((export / "denoiser.onnx").read_bytes()[:1000])
    with pytest.raises(GlocDiffError, match="cannot load denoiser.onnx"):
        Policy.load(_config(backend="onnxruntime", onnx_dir=str(broken)))
    with pytest.raises(GlocDiffError, match="backend must be torch, onnxruntime or auto"):
        Policy.load(_config(backend="tensorflow"))


def test_auto_runs_a_matching_export_and_falls_back_to_torch_with_the_reason(export, tmp_path):
    assert Policy.load(_config(backend="auto", onnx_dir=str(export))).backend == "onnxruntime"
    fallback = Policy.load(_config(backend="auto", onnx_dir=str(export), num_samples=4))
    assert fallback.backend == "torch" and "num_samples=8, the policy runs num_samples=4" in fallback.backend_note
    assert Policy.load(_config(backend="auto", onnx_dir=str(tmp_path))).backend == "torch"


def test_networks_built_in_memory_never_run_an_export_of_other_files(export):
    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig

    cfg = _config(backend="auto", onnx_dir=str(export))
    assert Policy(GlocDiffNet(ModelConfig()), DepthNet(), cfg).backend == "torch"
    with pytest.raises(GlocDiffError, match="load the policy from those files"):
        Policy(GlocDiffNet(ModelConfig()), DepthNet(), dataclasses.replace(cfg, backend="onnxruntime"))


@pytest.mark.parametrize("make", [lambda nn: nn.Conv1d(6, 5, 5, padding=2), lambda nn: nn.Conv1d(6, 5, 3, stride=2, padding=1),
                                  lambda nn: nn.Conv1d(6, 5, 1), lambda nn: nn.ConvTranspose1d(6, 5, 4, stride=2, padding=1)])
def test_a_1d_convolution_exported_as_2d_computes_the_same(make):
    import torch
    from torch import nn

    from glocdiff_ros.core.model.onnx_export import Conv1dAs2d, for_export

    torch.manual_seed(0)
    conv = make(nn).eval()
    x = torch.randn(8, 6, 32)
    assert torch.allclose(Conv1dAs2d(conv)(x), conv(x), atol=1e-5)
    swapped = for_export(nn.Sequential(conv, nn.Mish()))
    assert type(swapped[0]) is Conv1dAs2d and type(swapped[1]).__name__ == "ExpMish"
    assert torch.allclose(swapped(x), nn.Mish()(conv(x)), atol=1e-5)


def test_the_rgbd_model_exports_and_gives_the_torch_waypoints_on_a_depth_image(tmp_path, export):
    model, depth = MODELS / "glocdiff_rgbd.safetensors", MODELS / "depth_autoencoder.safetensors"
    proc = subprocess.run([sys.executable, "-m", "glocdiff_ros", "export", "onnx", "--out", str(tmp_path),
                           "--model", str(model), "--depth", str(depth)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    world = generate_world(5, WorldConfig(size=(8.0, 9.0)))
    ep = world.episodes[0]
    guidance = np.cumsum(np.tile([[0.045, 0.01]], (32, 1)), axis=0)
    image = np.random.default_rng(3).uniform(0.3, 5.0, (96, 96)).astype(np.float32)
    image[:12] = np.nan                                                  # the depth camera's holes
    steps = []
    for backend in ("torch", "onnxruntime"):
        policy = Policy.load(PolicyConfig(model_path=str(model), depth_path=str(depth), backend=backend,
                                          onnx_dir=str(tmp_path)))
        assert policy.reads_depth
        policy.set_floorplan(world.floorplan, key=world.name)
        for _ in range(5):
            policy.push_image(image)
        steps.append(policy.step(ep.start, ep.goal, guidance, seed=11))
    assert np.abs(steps[0].samples - steps[1].samples).max() < 1e-4 and steps[0].index == steps[1].index
    with pytest.raises(GlocDiffError, match="image_channels=3, the policy runs image_channels=1"):
        Policy.load(PolicyConfig(model_path=str(model), depth_path=str(depth), backend="onnxruntime",
                                 onnx_dir=str(export)))           # the RGB model's export


@pytest.mark.parametrize("pair", ["rgb", "rgbd"])
def test_setup_exports_each_shipped_pair_where_its_graph_overrides_look(pair):
    """scripts/setup.sh exports both shipped models; the overrides that run a pair in the graph
    (demo, eval --graph) name its own export, which backend auto then runs."""
    from glocdiff_ros.tools.bringup import MODEL_FILES, weights_overrides

    model, depth = (MODELS / name for name in MODEL_FILES[pair])
    params = weights_overrides(model, depth)["policy_node"]
    assert Path(params["onnx_dir"]) == MODELS / ("onnx" if pair == "rgb" else "onnx/rgbd")
    assert (Path(params["onnx_dir"]) / ".glocdiff-export").is_file(), "run scripts/setup.sh"
    policy = Policy.load(PolicyConfig(model_path=str(model), depth_path=str(depth), backend="auto",
                                      onnx_dir=params["onnx_dir"]))
    assert policy.backend == "onnxruntime"
