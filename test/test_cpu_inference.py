"""The policy's CPU fast path computes the same function as the trained modules."""
import numpy as np
import pytest
import torch
from torch import nn

from glocdiff_ros.core.model.cpu_inference import (GemmConv1d, GemmConvTranspose1d, SoftplusMish,
                                                    for_cpu_inference)
from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig


@pytest.mark.parametrize("cin,cout,k,stride,pad,length", [
    (2, 32, 5, 1, 2, 32), (64, 64, 3, 2, 1, 16), (32, 2, 1, 1, 0, 32), (5, 7, 4, 3, 1, 11), (3, 3, 5, 1, 0, 9)])
def test_gemm_conv_equals_conv1d(cin, cout, k, stride, pad, length):
    torch.manual_seed(0)
    conv = nn.Conv1d(cin, cout, k, stride=stride, padding=pad)
    x = torch.randn(4, cin, length)
    with torch.no_grad():
        ref, out = conv(x), GemmConv1d(conv)(x)
    assert out.shape == ref.shape
    assert torch.allclose(out, ref, atol=1e-5)


@pytest.mark.parametrize("length", [1, 8, 13])
def test_gemm_conv_transpose_equals_conv_transpose1d(length):
    torch.manual_seed(1)
    conv = nn.ConvTranspose1d(16, 8, 4, stride=2, padding=1)
    x = torch.randn(3, 16, length)
    with torch.no_grad():
        ref, out = conv(x), GemmConvTranspose1d(conv)(x)
    assert out.shape == ref.shape == (3, 8, 2 * length)
    assert torch.allclose(out, ref, atol=1e-5)


def test_unsupported_convolutions_are_refused_by_name():
    with pytest.raises(ValueError, match="unsupported"):
        GemmConv1d(nn.Conv1d(4, 4, 3, dilation=2))
    with pytest.raises(ValueError, match="kernel 4, stride 2"):
        GemmConvTranspose1d(nn.ConvTranspose1d(4, 4, 3, stride=2))


def test_softplus_mish_equals_mish_including_large_inputs():
    x = torch.linspace(-30, 30, 2001)
    assert torch.allclose(SoftplusMish()(x), nn.Mish()(x), atol=1e-6)


def test_rewritten_unet_predicts_the_same_noise_and_leaves_the_original_alone():
    torch.manual_seed(2)
    cfg = ModelConfig()
    unet = GlocDiffNet(cfg).unet.eval()
    fast = for_cpu_inference(unet)
    assert any(isinstance(m, nn.Conv1d) for m in unet.modules())             # the trained net keeps its modules
    assert not any(type(m) in (nn.Conv1d, nn.ConvTranspose1d, nn.Mish) for m in fast.modules())
    k, t = 8, cfg.horizon
    x, steps = torch.randn(k, t, 2), torch.tensor([9, 5, 0, 3, 3, 1, 2, 7])
    g, loc = torch.randn(k, cfg.cond_dim), torch.randn(k, t, 2)
    with torch.no_grad():
        ref, out = unet(x, steps, g, loc), fast(x, steps, g, loc)
        # the condition computed once (one row) and broadcast over the samples, as the policy does
        film, f2, f1 = fast.condition(steps[:1], g[:1], loc[:1])
        shared = fast.forward_conditioned(x, film, f2, f1)
        ref_shared = unet(x, steps[:1].expand(k), g[:1].expand(k, -1), loc[:1].expand(k, -1, -1))
    assert torch.allclose(out, ref, atol=1e-4)
    assert torch.allclose(shared, ref_shared, atol=1e-4)
    assert not torch.allclose(shared, ref, atol=1e-3)    # the condition matters: the check can fail


def test_fast_and_eager_policies_sample_the_same_waypoints():
    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.policy import Policy, PolicyConfig
    from glocdiff_ros.sim.world import World

    torch.manual_seed(3)
    net, depth = GlocDiffNet(ModelConfig()), DepthNet()
    world = World.from_walls([(0, 0, 6, 0.1), (0, 2.9, 6, 3), (0, 0, 0.1, 3), (5.9, 0, 6, 3)], 6.0, 3.0, name="box")
    rgb = np.random.default_rng(0).integers(0, 255, (96, 96, 3), dtype=np.uint8)
    guidance = np.stack([np.linspace(0.05, 1.4, 32), np.zeros(32)], axis=1)
    outs = []
    for jit in (True, False):
        policy = Policy(net, depth, PolicyConfig(jit=jit))
        policy.set_floorplan(world.floorplan, key=world.name)
        policy.push_frame(rgb)
        outs.append(policy.step((1.0, 1.5, 0.0), (5.0, 1.5), guidance, seed=11))
    assert np.allclose(outs[0].samples, outs[1].samples, atol=1e-3)
    assert outs[0].index == outs[1].index


def _session3_forward(unet, sample, timestep, global_cond, local_cond):
    """ConditionalUnet1D.forward as it was when the shipped weights were trained (commit
    9f98c16): every block computing its own FiLM from the condition. The split forward must
    stay this function."""
    def block(b, x, cond):
        out = b.blocks[0](x)
        scale, bias = b.cond(cond).unsqueeze(-1).chunk(2, dim=1)
        return b.blocks[1](scale * out + bias) + b.residual(x)

    x = sample.transpose(1, 2)
    cond = torch.cat([unet.step_emb(timestep), global_cond], dim=-1)
    loc = local_cond.transpose(1, 2)
    f2, f1 = block(unet.local_encoder[0], loc, cond), block(unet.local_encoder[1], loc, cond)
    skips = []
    for i, (res1, res2, downsample) in enumerate(unet.down):
        x = block(res1, x, cond)
        if i == 0:
            x = x + f2
        x = block(res2, x, cond)
        skips.append(x)
        x = downsample(x)
    for res in unet.mid:
        x = block(res, x, cond)
    for i, (res1, res2, upsample) in enumerate(unet.up):
        x = torch.cat([x, skips.pop()], dim=1)
        x = block(res1, x, cond)
        if i == len(unet.up) - 1:
            x = x + torch.nn.functional.adaptive_avg_pool1d(f1, x.shape[-1])
        x = block(res2, x, cond)
        x = upsample(x)
    return unet.final(x).transpose(1, 2)


def test_the_split_unet_is_the_function_the_weights_were_trained_as():
    from pathlib import Path

    from glocdiff_ros.core.policy import Policy, PolicyConfig

    models = Path(__file__).resolve().parents[1] / "models"
    unet = Policy.load(PolicyConfig(model_path=str(models / "glocdiff.safetensors"),
                                    depth_path=str(models / "depth_rgb.safetensors"), jit=False)).net.unet
    torch.manual_seed(4)
    k, t = 8, 32
    x, steps = torch.randn(k, t, 2), torch.tensor([9, 8, 7, 5, 3, 2, 1, 0])
    g = torch.randn(k, unet.local_encoder[0].cond[1].in_features - unet.step_emb[-1].out_features)
    loc = torch.randn(k, t, 2)
    with torch.no_grad():
        ref = _session3_forward(unet, x, steps, g, loc)
        assert torch.allclose(unet(x, steps, g, loc), ref, atol=1e-5)
        assert torch.allclose(for_cpu_inference(unet)(x, steps, g, loc), ref, atol=1e-4)
