"""The U-Net's modules rewritten for the policy's inference on a CPU (`for_cpu_inference`).

At the U-Net's inference sizes (8 samples, 2-256 channels, 8-32 steps) oneDNN's convolution
costs 90-180 us a call, mostly fixed overhead (a 1x1 conv of 32 -> 2 channels took as long
as a 128 -> 128 one); unfolding the input and calling one GEMM costs 20-150 us at the same
sizes, and ATen's mish kernel costs twice x * tanh(softplus(x)). Measured on this project's
2-core machine: one denoising step 5.6 -> 3.5 ms (`glocdiff bench policy` measures the whole
step). Same weights, same function (to float rounding); training keeps the nn modules.
"""
from __future__ import annotations

import copy

import torch
import torch.nn.functional as F
from torch import nn


class GemmConv1d(nn.Module):
    """nn.Conv1d (any kernel, stride, zero padding; no dilation or groups) as unfold + addmm."""

    def __init__(self, conv: nn.Conv1d):
        super().__init__()
        if conv.dilation != (1,) or conv.groups != 1 or conv.padding_mode != "zeros" or isinstance(conv.padding, str):
            raise ValueError(f"GemmConv1d: unsupported {conv}")
        w = conv.weight.detach()                                   # (cout, cin, k)
        self.k, self.stride, self.pad = w.shape[-1], conv.stride[0], conv.padding[0]
        self.cout = w.shape[0]
        self.register_buffer("weight_t", w.reshape(self.cout, -1).t().contiguous())   # (cin*k, cout)
        b = conv.bias.detach() if conv.bias is not None else torch.zeros(self.cout)
        self.register_buffer("bias", b.clone())

    def forward(self, x):
        """(B, cin, T) -> (B, cout, T')"""
        if self.pad:
            x = F.pad(x, (self.pad, self.pad))
        b = x.shape[0]
        if self.k == 1 and self.stride == 1:
            cols = x.transpose(1, 2).reshape(-1, x.shape[1])               # (B T, cin)
        else:
            cols = x.unfold(2, self.k, self.stride).transpose(1, 2)        # (B, T', cin, k)
            cols = cols.reshape(-1, self.weight_t.shape[0])                # (B T', cin k)
        y = torch.addmm(self.bias, cols, self.weight_t)                    # (B T', cout)
        return y.view(b, -1, self.cout).transpose(1, 2)


class GemmConvTranspose1d(nn.Module):
    """nn.ConvTranspose1d with kernel 2s and padding s/2 (the U-Net's 2x upsampling: k=4,
    s=2, p=1) as one GEMM: every input step's k output taps at once, then overlap-add."""

    def __init__(self, conv: nn.ConvTranspose1d):
        super().__init__()
        k, s, p = conv.kernel_size[0], conv.stride[0], conv.padding[0]
        if (k, s, p) != (4, 2, 1) or conv.groups != 1 or conv.dilation != (1,) or conv.output_padding != (0,):
            raise ValueError(f"GemmConvTranspose1d: only kernel 4, stride 2, padding 1, got {conv}")
        w = conv.weight.detach()                                   # (cin, cout, k)
        self.cout = w.shape[1]
        self.register_buffer("weight_taps", w.permute(0, 2, 1).reshape(w.shape[0], -1).contiguous())  # (cin, k cout)
        b = conv.bias.detach() if conv.bias is not None else torch.zeros(self.cout)
        self.register_buffer("bias", b.clone())

    def forward(self, x):
        """(B, cin, T) -> (B, cout, 2T). Output 2m gets input m (tap 1) and m-1 (tap 3);
        output 2m+1 gets input m (tap 2) and m+1 (tap 0)."""
        b, _, t = x.shape
        y = torch.mm(x.transpose(1, 2).reshape(b * t, -1), self.weight_taps).view(b, t, 4, self.cout)
        y = F.pad(y, (0, 0, 0, 0, 1, 1))                                    # zero steps at -1 and T
        even = y[:, 1:t + 1, 1] + y[:, 0:t, 3]
        odd = y[:, 1:t + 1, 2] + y[:, 2:t + 2, 0]
        out = torch.stack([even, odd], dim=2).reshape(b, 2 * t, self.cout) + self.bias
        return out.transpose(1, 2)


class SoftplusMish(nn.Module):
    """mish(x) = x tanh(softplus(x)), in three vectorised kernels."""

    def forward(self, x):
        return x * torch.tanh(F.softplus(x))


def for_cpu_inference(module: nn.Module) -> nn.Module:
    """A copy of module (in eval mode) with every nn.Conv1d and 2x nn.ConvTranspose1d as a
    GEMM and every nn.Mish as SoftplusMish."""
    module = copy.deepcopy(module).eval()
    for _, child in list(module.named_modules()):
        for attr, sub in list(child.named_children()):
            if type(sub) is nn.Conv1d:
                setattr(child, attr, GemmConv1d(sub))
            elif type(sub) is nn.ConvTranspose1d:
                setattr(child, attr, GemmConvTranspose1d(sub))
            elif type(sub) is nn.Mish:
                setattr(child, attr, SoftplusMish())
    return module
