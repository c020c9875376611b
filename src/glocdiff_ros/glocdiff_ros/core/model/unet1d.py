"""Conditional 1-D U-Net noise predictor eps(A_k, k, C_l, C_g) of the paper (Fig. 3).

Global condition C_l and the timestep embedding modulate every residual block (FiLM). The
path guidance C_g (B, T, 2) and the timestep go through two residual blocks, giving f2
(added after the first residual block of the first down module) and f1 (added after the
first residual block of the final up module, pooled to its length). diffusion_policy's
ConditionalUnet1D never adds its second local feature (`idx == len(up_modules)` cannot
hold); here both injections fire, as the paper describes.

At inference the K samples of one policy step share C_l and C_g, and the timesteps are
known, so everything that does not depend on the noisy sample (timestep embedding, every
block's FiLM, f1 and f2) is computed once for all steps (`condition`), and each denoising
step runs only the sample's path (`forward_conditioned`); `forward` is the two in a row.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim

    def forward(self, k: torch.Tensor) -> torch.Tensor:
        """(B,) -> (B, dim)"""
        half = self.dim // 2
        freq = torch.exp(torch.arange(half, device=k.device) * -(math.log(10000.0) / (half - 1)))
        arg = k.float()[:, None] * freq[None]
        return torch.cat([arg.sin(), arg.cos()], dim=-1)


class Conv1dBlock(nn.Module):
    def __init__(self, cin, cout, kernel=5, groups=8):
        super().__init__()
        self.block = nn.Sequential(nn.Conv1d(cin, cout, kernel, padding=kernel // 2), nn.GroupNorm(groups, cout),
                                   nn.Mish())

    def forward(self, x):
        return self.block(x)


class ConditionalResidualBlock1D(nn.Module):
    """(B, cin, T), cond (B, cond_dim) -> (B, cout, T); FiLM: scale and bias from cond."""

    def __init__(self, cin, cout, cond_dim, kernel=5, groups=8):
        super().__init__()
        self.blocks = nn.ModuleList([Conv1dBlock(cin, cout, kernel, groups), Conv1dBlock(cout, cout, kernel, groups)])
        self.cond = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * cout))
        self.residual = nn.Conv1d(cin, cout, 1) if cin != cout else nn.Identity()
        self.cout = cout

    def film(self, cond):
        """(B, cond_dim) -> (B, 2 cout): FiLM scale and bias, stacked."""
        return self.cond(cond)

    def forward_film(self, x, film):
        """film (B or 1, 2 cout) from `film`: broadcast over samples that share a condition."""
        out = self.blocks[0](x)
        scale, bias = film.unsqueeze(-1).chunk(2, dim=1)
        out = self.blocks[1](torch.addcmul(bias, scale, out))
        return out + self.residual(x)

    def forward(self, x, cond):
        return self.forward_film(x, self.film(cond))


class ConditionalUnet1D(nn.Module):
    def __init__(self, input_dim: int = 2, global_cond_dim: int = 256, local_cond_dim: int = 2,
                 down_dims=(64, 128, 256), step_embed_dim: int = 128, kernel: int = 5, groups: int = 8):
        super().__init__()
        self.step_emb = nn.Sequential(SinusoidalPosEmb(step_embed_dim), nn.Linear(step_embed_dim, 4 * step_embed_dim),
                                      nn.Mish(), nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + global_cond_dim
        d = list(down_dims)
        self.local_encoder = nn.ModuleList([ConditionalResidualBlock1D(local_cond_dim, d[0], cond_dim, kernel, groups),
                                            ConditionalResidualBlock1D(local_cond_dim, d[0], cond_dim, kernel, groups)])
        dims = [input_dim] + d
        self.down = nn.ModuleList()
        for i, (cin, cout) in enumerate(zip(dims[:-1], dims[1:])):
            last = i == len(d) - 1
            self.down.append(nn.ModuleList([
                ConditionalResidualBlock1D(cin, cout, cond_dim, kernel, groups),
                ConditionalResidualBlock1D(cout, cout, cond_dim, kernel, groups),
                nn.Conv1d(cout, cout, 3, stride=2, padding=1) if not last else nn.Identity()]))
        self.mid = nn.ModuleList([ConditionalResidualBlock1D(d[-1], d[-1], cond_dim, kernel, groups),
                                  ConditionalResidualBlock1D(d[-1], d[-1], cond_dim, kernel, groups)])
        self.up = nn.ModuleList()
        for cin, cout in reversed(list(zip(d[:-1], d[1:]))):   # (d1, d2), (d0, d1)
            self.up.append(nn.ModuleList([
                ConditionalResidualBlock1D(2 * cout, cin, cond_dim, kernel, groups),
                ConditionalResidualBlock1D(cin, cin, cond_dim, kernel, groups),
                nn.ConvTranspose1d(cin, cin, 4, stride=2, padding=1)]))
        self.final = nn.Sequential(Conv1dBlock(d[0], d[0], kernel, groups), nn.Conv1d(d[0], input_dim, 1))

    def _sample_blocks(self):
        """The residual blocks on the sample's path, in the order forward_conditioned runs them."""
        blocks = [b for res1, res2, _ in self.down for b in (res1, res2)] + list(self.mid)
        return blocks + [b for res1, res2, _ in self.up for b in (res1, res2)]

    def condition(self, timestep, global_cond, local_cond):
        """What a forward pass computes without the noisy sample, per row: timestep (B,) int,
        global_cond (B, G), local_cond (B, T, L) -> (film (B, F): every block's FiLM, stacked;
        f2 (B, d0, T); f1 (B, d0, T))."""
        cond = torch.cat([self.step_emb(timestep), global_cond], dim=-1)
        loc = local_cond.transpose(1, 2)
        f2 = self.local_encoder[0](loc, cond)                       # (B, d0, T)
        f1 = self.local_encoder[1](loc, cond)
        film = torch.cat([b.film(cond) for b in self._sample_blocks()], dim=1)
        return film, f2, f1

    def forward_conditioned(self, sample, film, f2, f1):
        """sample (B, T, input_dim); film, f2, f1 from `condition`, with B rows or 1 (shared by
        all samples) -> predicted noise (B, T, input_dim)."""
        x = sample.transpose(1, 2)                                  # (B, C, T)
        offsets, o = [], 0
        for b in self._sample_blocks():
            offsets.append((o, o + 2 * b.cout))
            o += 2 * b.cout
        films = iter(film[:, a:b] for a, b in offsets)
        skips = []
        for i, (res1, res2, downsample) in enumerate(self.down):
            x = res1.forward_film(x, next(films))
            if i == 0:
                x = x + f2
            x = res2.forward_film(x, next(films))
            skips.append(x)
            x = downsample(x)
        for res in self.mid:
            x = res.forward_film(x, next(films))
        for i, (res1, res2, upsample) in enumerate(self.up):
            x = torch.cat([x, skips.pop()], dim=1)
            x = res1.forward_film(x, next(films))
            if i == len(self.up) - 1:
                x = x + F.adaptive_avg_pool1d(f1, x.shape[-1])      # f1 at the final up module's length
            x = res2.forward_film(x, next(films))
            x = upsample(x)
        return self.final(x).transpose(1, 2)

    def forward(self, sample, timestep, global_cond, local_cond):
        """sample (B, T, input_dim), timestep (B,) int, global_cond (B, G), local_cond (B, T, L)
        -> predicted noise (B, T, input_dim)."""
        return self.forward_conditioned(sample, *self.condition(timestep, global_cond, local_cond))
