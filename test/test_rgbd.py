"""The RGB-D model: a depth cue that reads a depth camera's image, trained by the same
pipeline from the same data, loaded and fed as the RGB model is."""
import numpy as np
import pytest
import torch

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.model.depth import DepthNet
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.depth_camera import depth_camera


def test_the_depth_autoencoder_reads_holes_and_range_limits():
    net = DepthNet(in_channels=1).eval()
    z = np.full((1, 1, 96, 96), 2.0, np.float32)
    faulted = z.copy()
    faulted[..., :10, :] = np.nan          # no return
    faulted[..., 40:50, :] = -np.inf       # too near
    faulted[..., 80:, :] = np.inf          # too far
    with torch.no_grad():
        clean, holed = net.encode(torch.from_numpy(z)), net.encode(torch.from_numpy(faulted))
        depth = net.predict_depth(torch.from_numpy(faulted))
    assert torch.isfinite(holed).all() and torch.isfinite(depth).all() and depth.shape == (1, 1, 96, 96)
    assert not torch.allclose(clean, holed)                          # the faults are seen, not dropped
    holes, ones = z.copy(), z.copy()
    holes[..., :10, :], ones[..., :10, :] = np.nan, 1.0
    with torch.no_grad():                                            # a hole is not read as some depth
        assert not torch.allclose(net.encode(torch.from_numpy(holes)), net.encode(torch.from_numpy(ones)))


def _tiny_rgbd(tmp_path):
    from glocdiff_ros.tools.dataset import build_chunk
    from glocdiff_ros.tools.train import main

    data, models = tmp_path / "data", tmp_path / "models"
    build_chunk(4247, str(data), episodes=1, size=(8.0, 9.0))
    # an RGB model's on-policy round in the same folder: not the RGB-D model's data
    (data / "chunk_r1_0004247.npz").write_bytes((data / "chunk_0004247.npz").read_bytes())
    assert main(["--input", "depth", "--stages", "depth,features,policy", "--data", str(data), "--models", str(models),
                 "--depth-iters", "2", "--depth-batch", "4", "--iters", "2", "--batch", "4",
                 "--ckpt-dir", str(tmp_path / "ckpt")]) == 0
    return data, models


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return _tiny_rgbd(tmp_path_factory.mktemp("rgbd"))


def test_train_input_depth_makes_the_rgbd_files_from_the_same_data(tiny):
    from glocdiff_ros.core.weights import read_metadata

    data, models = tiny
    assert int(read_metadata(models / "depth_autoencoder.safetensors")["in_channels"]) == 1
    meta = read_metadata(models / "glocdiff_rgbd.safetensors")
    assert meta["depth_input"] == "depth" and meta["features"] == "dfeat_"
    assert (data / "dfeat_0004247.npy").exists() and not (data / "dfeat_r1_0004247.npy").exists()
    assert not (data / "feat_0004247.npy").exists()                 # the RGB model's features untouched
    assert not (models / "glocdiff.safetensors").exists()


def _policy(models, model="glocdiff_rgbd.safetensors", depth="depth_autoencoder.safetensors"):
    from glocdiff_ros.core.policy import Policy, PolicyConfig

    return Policy.load(PolicyConfig(model_path=str(models / model), depth_path=str(models / depth), seed=0, jit=False))


def test_the_rgbd_model_loads_and_its_waypoints_follow_its_depth_image(tiny):
    _depth_image_reaches_the_waypoints(tiny[1])


def test_the_shipped_rgbd_model_loads_and_its_waypoints_follow_its_depth_image():
    from glocdiff_ros.core.settings import project_root

    _depth_image_reaches_the_waypoints(project_root() / "models")


def test_a_depth_reading_pair_runs_the_simulated_depth_camera_into_the_policy(tiny):
    from glocdiff_ros.tools.bringup import MODEL_FILES, weights_overrides

    _, models = tiny
    rgbd = weights_overrides(*(models / name for name in MODEL_FILES["rgbd"]))
    assert rgbd["policy_node"]["depth_path"].endswith("depth_autoencoder.safetensors")
    assert rgbd["sim_agv_node"]["depth_faults"] is True
    assert rgbd["camera_node"]["depth_topic"] == "/camera/depth/image_raw"
    assert rgbd["policy_node"]["onnx_dir"] == str(models.resolve() / "onnx" / "rgbd")
    from glocdiff_ros.core.settings import project_root

    rgb = weights_overrides(*(project_root() / "models" / name for name in MODEL_FILES["rgb"]))
    assert set(rgb) == {"policy_node"}                               # the RGB model reads the colour frames only
    with pytest.raises(GlocDiffError, match="not found"):
        weights_overrides(models / "glocdiff_rgbd.safetensors", models / "missing.safetensors")


def _depth_image_reaches_the_waypoints(models):
    from test_policy import corridor

    policy = _policy(models)
    assert policy.reads_depth and policy.input_encoding == "32FC1"
    world = corridor()
    sim = AgvSim(world)
    sim.reset((1.0, 1.5, 0.0))
    rgb, depth = sim.render()
    sim.close()
    with pytest.raises(GlocDiffError, match="reads the depth image"):
        policy.push_frame(rgb)
    with pytest.raises(GlocDiffError, match=r"\(96, 96\) float32"):
        policy.push_image(rgb)
    guidance = np.stack([np.linspace(0, 1.5, 32), np.zeros(32)], axis=1)

    def predict(d):
        policy.reset()
        policy.set_floorplan(world.floorplan, key=world.name)
        for _ in range(5):
            policy.push_image(d.astype(np.float32))
        policy.generator = torch.Generator().manual_seed(0)
        return policy.step(sim.pose, (7.0, 1.5), guidance)

    faulted = depth_camera(depth, np.random.default_rng(0))
    assert np.isnan(faulted).any()
    open_floor = predict(faulted)
    assert np.isfinite(open_floor.samples).all()
    blocked = faulted.copy()
    blocked[20:76, 30:66] = 0.6                                      # something 0.6 m ahead
    assert not np.allclose(predict(blocked).samples, open_floor.samples)   # the depth image reaches the waypoints


def test_an_rgb_policy_with_the_depth_autoencoder_is_refused_by_name(tiny, tmp_path):
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.weights import save_module

    _, models = tiny
    rgb = GlocDiffNet(ModelConfig())
    save_module(rgb, tmp_path / "glocdiff.safetensors", rgb.config, {"kind": "GlocDiffNet"})
    with pytest.raises(GlocDiffError, match="trained on depth features of rgb frames.*reads depth"):
        _policy(tmp_path, model="glocdiff.safetensors", depth=str(models / "depth_autoencoder.safetensors"))


def test_train_refuses_an_rgbd_ablation_and_a_plain_look_share():
    from glocdiff_ros.tools.train import parse_args

    for argv in (["--input", "depth", "--ablation", "no-path"], ["--input", "depth", "--plain-worlds", "10"]):
        with pytest.raises(SystemExit):
            parse_args(argv)
    args = parse_args(["--input", "depth"])
    assert args.out_name == "glocdiff_rgbd.safetensors" and args.plain_worlds == 0 and args.dagger_rounds == 1


def test_the_shipped_weights_fit_in_50_mb_and_are_safetensors_only():
    from glocdiff_ros.core.settings import project_root

    models = project_root() / "models"
    weights = sorted(models.glob("*.safetensors"))
    assert {w.name for w in weights} >= {"glocdiff.safetensors", "depth_rgb.safetensors",
                                         "glocdiff_rgbd.safetensors", "depth_autoencoder.safetensors"}
    assert sum(w.stat().st_size for w in weights) <= 50_000_000
    assert not [p for p in models.rglob("*") if p.suffix in {".pt", ".pth", ".ckpt", ".pkl", ".bin"}]


def test_the_demo_names_the_missing_rgbd_file_and_how_to_make_it(tmp_path, capsys):
    from glocdiff_ros.tools.demo import main

    assert main(["--model", "rgbd", "--models", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    out = capsys.readouterr().out
    assert "glocdiff_rgbd.safetensors is missing" in out and "glocdiff train --input depth" in out
