"""DDPM noise scheduler: squared-cosine betas (Nichol & Dhariwal, 'squaredcos_cap_v2'),
epsilon prediction, clipped samples, K train/inference steps; DDIM for a deterministic
reverse pass at inference."""
from __future__ import annotations

import math

import torch


class DDPMScheduler:
    def __init__(self, num_steps: int = 10, clip_sample: float = 1.0, max_beta: float = 0.999):
        self.num_steps = num_steps
        self.clip_sample = clip_sample

        def alpha_bar(t):
            return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

        betas = [min(1 - alpha_bar((i + 1) / num_steps) / alpha_bar(i / num_steps), max_beta) for i in range(num_steps)]
        self.betas = torch.tensor(betas, dtype=torch.float32)
        self.alphas = 1.0 - self.betas
        self.alphas_cumprod = torch.cumprod(self.alphas, dim=0)
        self._coef = [self._step_coefficients(k) for k in range(num_steps)]

    def _step_coefficients(self, k):
        """Python floats for step k (a reverse step is then a few kernels, not ~15 scalar
        tensor ops): x0 = (xk - a x eps) b; mean = c x0 + d xk; sigma."""
        ab = float(self.alphas_cumprod[k])
        ab_prev = float(self.alphas_cumprod[k - 1]) if k > 0 else 1.0
        beta = float(self.betas[k])
        return (math.sqrt(1 - ab), 1 / math.sqrt(ab), math.sqrt(ab_prev) * beta / (1 - ab),
                math.sqrt(float(self.alphas[k])) * (1 - ab_prev) / (1 - ab),
                math.sqrt(max((1 - ab_prev) / (1 - ab) * beta, 1e-20)))

    def add_noise(self, x0, noise, k):
        """Forward process q(A_k | A_0): x0, noise (B, T, C), k (B,) in [0, num_steps)."""
        ab = self.alphas_cumprod.to(x0.device)[k].view(-1, *([1] * (x0.dim() - 1)))
        return ab.sqrt() * x0 + (1 - ab).sqrt() * noise

    def _x0(self, xk, eps, k):
        ab = self.alphas_cumprod[k]
        x0 = (xk - (1 - ab).sqrt() * eps) / ab.sqrt()
        return x0.clamp(-self.clip_sample, self.clip_sample) if self.clip_sample else x0

    def step(self, eps, k: int, xk, generator=None):
        """One DDPM reverse step A_k -> A_{k-1} (posterior mean + noise)."""
        a, b, c, d, sigma = self._coef[k]
        x0 = (xk - a * eps) * b
        if self.clip_sample:
            x0 = x0.clamp_(-self.clip_sample, self.clip_sample)
        mean = x0.mul_(c).add_(xk, alpha=d)
        if k == 0:
            return mean
        noise = torch.randn(xk.shape, generator=generator, dtype=xk.dtype, device=xk.device)
        return mean.add_(noise, alpha=sigma)

    def ddim_step(self, eps, k: int, xk):
        """One deterministic DDIM step A_k -> A_{k-1} (eta = 0)."""
        ab_prev = self.alphas_cumprod[k - 1] if k > 0 else torch.tensor(1.0)
        x0 = self._x0(xk, eps, k)
        eps = (xk - self.alphas_cumprod[k].sqrt() * x0) / (1 - self.alphas_cumprod[k]).sqrt()
        return ab_prev.sqrt() * x0 + (1 - ab_prev).sqrt() * eps
