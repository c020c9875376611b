"""The policy's networks as ONNX files with static shapes, for ONNX Runtime (and TensorRT).

Five graphs, each what one call of the policy step computes; the DDPM/DDIM loop between
them stays in Python (`Policy._denoise`), so that both backends share the sampler and its
noise:

    depth_encoder       image (1, C, H, W)                        -> latent (1, D)
    depth_decoder       latent (1, D)                             -> depth (1, 1, H, W) metres
    floorplan_encoder   floor plan (1, 1, S, S)                   -> feature (1, F)
    condition_encoder   depth features (1, N, D), floor-plan feature (1, F), pose_goal (1, P),
                        guidance (1, T, 2)                        -> film (m, .), f2, f1 (m, d0, T)
    denoiser            sample (K, T, 2), film (1, .), f2, f1     -> noise (K, T, 2)

The condition encoder holds the schedule's m timesteps as constants and the denoiser the K
samples as its batch: a Policy with another schedule or K refuses the files (manifest.json
says what they were made for, and from which weights).
"""
from __future__ import annotations

import copy
import hashlib
import json
import warnings
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

MANIFEST = "manifest.json"
FORMAT = 2                 # 2: 1-D convolutions exported as 2-D ones
PARTS = ("depth_encoder", "depth_decoder", "floorplan_encoder", "condition_encoder", "denoiser")


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class _DepthEncoder(nn.Module):
    def __init__(self, depth):
        super().__init__()
        self.depth = depth

    def forward(self, image):
        return self.depth.encode(image)


class _DepthDecoder(nn.Module):
    def __init__(self, depth):
        super().__init__()
        self.depth = depth

    def forward(self, latent):
        return self.depth.depth_from_latent(latent)


class _ConditionEncoder(nn.Module):
    """C_l, C_g and the U-Net's condition for every timestep of the schedule, in one batch."""

    def __init__(self, net, timesteps):
        super().__init__()
        self.net = net
        self.register_buffer("timesteps", torch.tensor(timesteps, dtype=torch.long))

    def forward(self, depth_features, floorplan_feature, pose_goal, guidance):
        c_l = self.net.geometry_guidance(depth_features, floorplan_feature, pose_goal)
        c_g = self.net.local_condition(guidance)
        m = self.timesteps.shape[0]
        return self.net.unet.condition(self.timesteps, c_l.expand(m, -1), c_g.expand(m, -1, -1))


class _Denoiser(nn.Module):
    def __init__(self, unet):
        super().__init__()
        self.unet = unet

    def forward(self, sample, film, f2, f1):
        return self.unet.forward_conditioned(sample, film, f2, f1)


class ExpMish(nn.Module):
    """mish(x) = x tanh(softplus(x)) = x n / (n + 2) with n = e^x (e^x + 2): Exp, Mul, Add and
    Div, where ONNX Runtime's CPU Softplus cost 130 us a call at the U-Net's sizes (a quarter
    of a denoising step). e^x is capped at x = 20, beyond which the ratio is 1 in float32."""

    def forward(self, x):
        e = torch.exp(torch.clamp(x, max=20.0))
        n = e * (e + 2.0)
        return x * n / (n + 2.0)


class Conv1dAs2d(nn.Module):
    """nn.Conv1d (or nn.ConvTranspose1d) as the 2-D convolution of a one-row image: ONNX
    Runtime's CPU provider runs 2-D convolutions in its blocked (NCHWc) kernels, 1-D ones not;
    one denoising step of the U-Net took 7.4 ms with 1-D and 5.7 ms with 2-D convolutions
    (one thread, this project's 2-core machine)."""

    def __init__(self, conv):
        super().__init__()
        if conv.dilation != (1,) or conv.groups != 1 or conv.padding_mode != "zeros" or isinstance(conv.padding, str):
            raise ValueError(f"Conv1dAs2d: unsupported {conv}")
        self.transposed = isinstance(conv, nn.ConvTranspose1d)
        if self.transposed and conv.output_padding != (0,):
            raise ValueError(f"Conv1dAs2d: unsupported {conv}")
        self.stride, self.padding = (1, conv.stride[0]), (0, conv.padding[0])
        self.register_buffer("weight", conv.weight.detach()[:, :, None, :].clone())
        self.register_buffer("bias", conv.bias.detach().clone() if conv.bias is not None else None)

    def forward(self, x):
        op = F.conv_transpose2d if self.transposed else F.conv2d
        return op(x[:, :, None, :], self.weight, self.bias, stride=self.stride, padding=self.padding)[:, :, 0, :]


def for_export(module: nn.Module) -> nn.Module:
    """A copy of module with every nn.Mish as ExpMish and every 1-D convolution as a 2-D one
    (the same functions, cheaper in ONNX Runtime)."""
    module = copy.deepcopy(module).eval()
    for _, child in list(module.named_modules()):
        for attr, sub in list(child.named_children()):
            if type(sub) is nn.Mish:
                setattr(child, attr, ExpMish())
            elif type(sub) in (nn.Conv1d, nn.ConvTranspose1d):
                setattr(child, attr, Conv1dAs2d(sub))
    return module


def _export(module, args, path, input_names, output_names):
    tmp = path.with_suffix(".tmp")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(module.eval(), args, str(tmp), input_names=list(input_names),
                          output_names=list(output_names), dynamo=True, external_data=False, verbose=False,
                          optimize=True)
    return tmp


def export_onnx(policy, out_dir) -> dict:
    """Write the five graphs of policy (a core.policy.Policy, torch backend) and their manifest
    into out_dir; returns the manifest. Files are written under temporary names and renamed
    only when all five exported, so a failed export leaves the folder as it was."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    net, depth, cfg, mc = for_export(policy.net), for_export(policy.depth), policy.config, policy.model_config
    if not hasattr(depth, "depth_from_latent"):
        raise ValueError("export onnx: the depth module has no depth_from_latent (the decoder graph needs it)")
    size, k, t = cfg.image_size, cfg.num_samples, mc.horizon
    steps = policy.schedule()
    feature = torch.zeros(1, depth.feature_dim)
    fp_image = torch.zeros(1, 1, mc.floorplan_size, mc.floorplan_size)
    fp_feature = net.floorplan(fp_image).detach()
    depth_features = torch.zeros(1, mc.context, depth.feature_dim)
    pose_goal = torch.zeros(1, mc.pose_dim)
    guidance = torch.zeros(1, t, 2)
    cond = _ConditionEncoder(net, steps).eval()
    with torch.no_grad():
        film, f2, f1 = cond(depth_features, fp_feature, pose_goal, guidance)
    jobs = {
        "depth_encoder": (_DepthEncoder(depth), (torch.zeros(1, depth.in_channels, size, size),), ["image"], ["latent"]),
        "depth_decoder": (_DepthDecoder(depth), (feature,), ["latent"], ["depth"]),
        "floorplan_encoder": (net.floorplan, (fp_image,), ["floorplan"], ["feature"]),
        "condition_encoder": (cond, (depth_features, fp_feature, pose_goal, guidance),
                              ["depth_features", "floorplan_feature", "pose_goal", "guidance"], ["film", "f2", "f1"]),
        "denoiser": (_Denoiser(net.unet), (torch.zeros(k, t, 2), film[:1], f2[:1], f1[:1]),
                     ["sample", "film", "f2", "f1"], ["noise"]),
    }
    written = {}
    try:
        for name, (module, args, ins, outs) in jobs.items():
            written[name] = _export(module, args, out / f"{name}.onnx", ins, outs)
    except Exception:
        for tmp in written.values():
            tmp.unlink(missing_ok=True)
        raise
    manifest = {"format": FORMAT, "model": Path(cfg.model_path).name, "model_sha256": file_sha256(cfg.model_path),
                "depth": Path(cfg.depth_path).name, "depth_sha256": file_sha256(cfg.depth_path),
                "num_samples": k, "horizon": t, "context": mc.context, "image_size": size,
                "image_channels": depth.in_channels, "timesteps": [int(s) for s in steps],
                "files": {name: f"{name}.onnx" for name in PARTS}, "torch": torch.__version__}
    for name, tmp in written.items():
        tmp.rename(out / f"{name}.onnx")
    (out / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest
