"""DDIM (deterministic, eta = 0) with the squared-cosine noise schedule, as iDP3 configures diffusers' scheduler.

Training noises a clean trajectory to a random step ``t`` of ``T`` (50):
``x_t = sqrt(abar_t) x_0 + sqrt(1 - abar_t) eps``. Inference starts from Gaussian
noise and takes ``S`` (10) steps at ``t = T/S * (S-1), ..., T/S, 0``; each step turns the
network's output into a clean estimate ``x_0`` (the output itself for
``prediction_type="sample"``), clips it to [-1, 1], and moves to the previous step
along the implied noise: ``x_prev = sqrt(abar_prev) x_0 + sqrt(1 - abar_prev) eps``
with ``abar`` = 1 after the last step.
"""

from __future__ import annotations

import math

import torch


def squared_cosine_betas(steps: int, max_beta: float = 0.999) -> torch.Tensor:
    """(steps,) float64 betas of the cosine schedule: 1 - abar((i+1)/T) / abar(i/T), capped at ``max_beta``."""

    def abar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return torch.tensor([min(1 - abar((i + 1) / steps) / abar(i / steps), max_beta) for i in range(steps)],
                        dtype=torch.float64)


class DDIMScheduler:
    """The noise schedule, the forward noising and the deterministic reverse steps.

    Args:
        train_timesteps: T, the steps of the forward process.
        prediction_type: ``sample`` (the network predicts x_0) or ``epsilon`` (the noise).
        clip_sample: clip the x_0 estimate to [-1, 1] in each reverse step.
    """

    def __init__(self, train_timesteps: int = 50, *, prediction_type: str = "sample", clip_sample: bool = True) -> None:
        self.train_timesteps = train_timesteps
        self.prediction_type = prediction_type
        self.clip_sample = clip_sample
        self.alphas_cumprod = torch.cumprod(1.0 - squared_cosine_betas(train_timesteps), dim=0)

    def add_noise(self, clean: torch.Tensor, noise: torch.Tensor, steps: torch.Tensor) -> torch.Tensor:
        """x_t of (B, ...) ``clean`` for (B,) integer ``steps``."""
        abar = self.alphas_cumprod.to(clean.device)[steps].to(clean.dtype)
        shape = (-1,) + (1,) * (clean.ndim - 1)
        return abar.sqrt().reshape(shape) * clean + (1 - abar).sqrt().reshape(shape) * noise

    def timesteps(self, inference_steps: int) -> list[int]:
        """The steps of inference, descending: multiples of T // S from (S - 1) * T // S down to 0."""
        ratio = self.train_timesteps // inference_steps
        return [k * ratio for k in reversed(range(inference_steps))]

    def target(self, clean: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """What the network is trained to output."""
        return clean if self.prediction_type == "sample" else noise

    def step(self, output: torch.Tensor, t: int, sample: torch.Tensor, inference_steps: int) -> torch.Tensor:
        """x_{t - T/S} from x_t = ``sample`` and the network's ``output`` at step ``t``."""
        abar = self.alphas_cumprod
        prev = t - self.train_timesteps // inference_steps
        a_t = float(abar[t])
        a_prev = float(abar[prev]) if prev >= 0 else 1.0
        if self.prediction_type == "sample":
            clean = output
            noise = (sample - math.sqrt(a_t) * clean) / math.sqrt(1 - a_t)
        else:
            noise = output
            clean = (sample - math.sqrt(1 - a_t) * noise) / math.sqrt(a_t)
        if self.clip_sample:
            clean = clean.clamp(-1.0, 1.0)
        return math.sqrt(a_prev) * clean + math.sqrt(1 - a_prev) * noise
