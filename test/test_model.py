"""The GlocDiff network: shapes, diffusion round trip, learning, safetensors, and that the
policy uses both its conditions (C_g and C_l)."""

import numpy as np
import pytest
import torch

from glocdiff_ros.core.model.depth import DepthNet
from glocdiff_ros.core.model.diffusion import DDPMScheduler
from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
from glocdiff_ros.core.model.unet1d import ConditionalUnet1D
from glocdiff_ros.core.weights import load_module, read_metadata, save_module

SMALL = ModelConfig(down_dims=(16, 32, 64), embed_dim=32, heads=4, layers=1, depth_dim=32, floorplan_dim=32,
                    cond_dim=64)


def _batch(b=4, cfg=SMALL, seed=0):
    g = torch.Generator().manual_seed(seed)
    t = cfg.horizon
    wp = torch.cumsum(torch.full((b, t, 2), 0.045) * torch.tensor([1.0, 0.0]), dim=1)
    return (torch.randn(b, cfg.context, cfg.depth_dim, generator=g), torch.rand(b, 1, 128, 128, generator=g),
            torch.randn(b, cfg.pose_dim, generator=g), torch.randn(b, t, 2, generator=g) * 0.3, wp)


def test_shapes():
    torch.manual_seed(0)
    net = GlocDiffNet(SMALL)
    feats, fp, pg, guid, wp = _batch()
    c_l = net.geometry_guidance(feats, net.floorplan(fp), pg)
    assert c_l.shape == (4, SMALL.cond_dim)
    eps = net.unet(torch.randn(4, 32, 2), torch.zeros(4, dtype=torch.long), c_l, guid)
    assert eps.shape == (4, 32, 2)
    out = net.sample(c_l[:1], guid[:1], 8)
    assert out.shape == (8, 32, 2)
    depth = DepthNet(feature_dim=32, width=8)
    x = torch.rand(2, 3, 96, 96)
    assert depth.encode(x).shape == (2, 32) and depth.predict_depth(x).shape == (2, 1, 96, 96)


def test_action_normalisation_round_trips():
    net = GlocDiffNet(SMALL)
    wp = torch.cumsum(torch.randn(3, 32, 2) * 0.02 + torch.tensor([0.04, 0.0]), dim=1)
    assert torch.allclose(net.actions_to_waypoints(net.waypoints_to_actions(wp)), wp, atol=1e-5)


def test_diffusion_forward_then_reverse_recovers_the_sample_with_the_true_noise():
    sched = DDPMScheduler(10)
    assert torch.all(sched.betas > 0) and torch.all(sched.alphas_cumprod[1:] < sched.alphas_cumprod[:-1])
    x0 = torch.rand(2, 32, 2) * 1.6 - 0.8
    noise = torch.randn(2, 32, 2)
    k = 9
    xk = sched.add_noise(x0, noise, torch.full((2,), k))
    x = xk
    for s in reversed(range(k + 1)):  # an oracle noise predictor: eps from the known x0
        ab = sched.alphas_cumprod[s]
        eps = (x - ab.sqrt() * x0) / (1 - ab).sqrt()
        x = sched.ddim_step(eps, s, x)
    assert torch.allclose(x, x0, atol=1e-4)
    g = torch.Generator().manual_seed(0)
    x = xk
    for s in reversed(range(k + 1)):
        ab = sched.alphas_cumprod[s]
        x = sched.step((x - ab.sqrt() * x0) / (1 - ab).sqrt(), s, x, g)
    assert torch.allclose(x, x0, atol=1e-4)


def test_both_local_condition_injections_reach_the_output():
    torch.manual_seed(0)
    unet = ConditionalUnet1D(2, 16, 2, (16, 32, 64))
    x, k, c, loc = torch.randn(2, 32, 2), torch.zeros(2, dtype=torch.long), torch.randn(2, 16), torch.randn(2, 32, 2)
    unet(x, k, c, loc).sum().backward()
    for enc in unet.local_encoder:
        grad = sum(p.grad.abs().sum() for p in enc.parameters() if p.grad is not None)
        assert grad > 0


def test_a_few_training_steps_lower_the_loss():
    torch.manual_seed(0)
    net = GlocDiffNet(SMALL)
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3)
    batch = _batch(16)
    g = torch.Generator().manual_seed(1)

    def loss_now():
        with torch.no_grad():
            return float(np.mean([net.loss(*batch, generator=torch.Generator().manual_seed(s)) for s in range(8)]))

    before = loss_now()
    for _ in range(60):
        loss = net.loss(*batch, generator=g)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss_now() < 0.7 * before


def test_safetensors_round_trip_reproduces_outputs_exactly(tmp_path):
    torch.manual_seed(0)
    net = GlocDiffNet(SMALL).eval()
    path = tmp_path / "m.safetensors"
    save_module(net, path, SMALL, {"kind": "GlocDiffNet"})
    meta = read_metadata(path)
    assert meta["kind"] == "GlocDiffNet" and tuple(meta["config"]["down_dims"]) == SMALL.down_dims
    back = load_module(GlocDiffNet(ModelConfig(**{k: tuple(v) if isinstance(v, list) else v
                                                  for k, v in meta["config"].items()})), path).eval()
    feats, fp, pg, guid, _ = _batch(1)
    with torch.no_grad():
        c1 = net.geometry_guidance(feats, net.floorplan(fp), pg)
        c2 = back.geometry_guidance(feats, back.floorplan(fp), pg)
        a = net.sample(c1, guid, 4, generator=torch.Generator().manual_seed(3))
        b = back.sample(c2, guid, 4, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a, b)
    assert path.read_bytes()[:8] != b"\x80\x04\x95"  # not a pickle


def test_weights_with_wrong_shapes_or_extra_tensors_are_refused_by_name(tmp_path):
    from safetensors.torch import load_file, save_file

    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.core.weights import load_module, save_module

    net = GlocDiffNet(ModelConfig())
    good = tmp_path / "good.safetensors"
    save_module(net, good, net.config)
    state = load_file(str(good))
    name = next(k for k, v in state.items() if v.ndim == 2)
    wrong = dict(state, **{name: torch.zeros(state[name].shape[0] + 1, state[name].shape[1])})
    save_file(wrong, str(tmp_path / "wrong.safetensors"))
    with pytest.raises(GlocDiffError, match=f"1 tensors have the wrong shape, e.g. {name} is"):
        load_module(GlocDiffNet(ModelConfig()), tmp_path / "wrong.safetensors")
    save_file(dict(state, extra=torch.zeros(3)), str(tmp_path / "extra.safetensors"))
    with pytest.raises(GlocDiffError, match=r"1 unexpected, e.g. \['extra'\]"):
        load_module(GlocDiffNet(ModelConfig()), tmp_path / "extra.safetensors")
    target = GlocDiffNet(ModelConfig())
    before = {k: v.clone() for k, v in target.state_dict().items()}
    with pytest.raises(GlocDiffError):
        load_module(target, tmp_path / "wrong.safetensors")
    assert all(torch.equal(before[k], v) for k, v in target.state_dict().items())   # nothing half-loaded


def test_corrupt_weights_file_is_a_clear_error(tmp_path):
    from glocdiff_ros.core.errors import GlocDiffError

    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x00" * 20)
    with pytest.raises(GlocDiffError, match="not a readable safetensors file"):
        read_metadata(bad)
    with pytest.raises(GlocDiffError, match="weights file not found"):
        read_metadata(tmp_path / "none.safetensors")
