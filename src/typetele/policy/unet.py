"""The denoiser: a 1-D UNet over the action horizon, conditioned by FiLM on the step and the observations.

Shapes: the noisy action trajectory is (B, H, A); the condition is the diffusion
step's sinusoidal embedding (through a small MLP) concatenated with the flattened
observation features (B, To x F). Every residual block modulates its first
convolution's output per channel with a scale and a bias computed from that
condition (FiLM). The down path halves the horizon between levels, the up path
doubles it back with skip connections from the deeper levels (the first level's output
feeds no skip, as in Diffusion Policy), so H must be divisible by 2^(levels - 1).
"""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any

import torch
from torch import nn
from torch.nn import functional


class StepEmbedding(nn.Module):
    """Diffusion step (B,) -> (B, dim): sinusoidal features at geometric frequencies."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, step: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        scale = math.log(10000) / max(half - 1, 1)
        freqs = torch.exp(torch.arange(half, device=step.device, dtype=torch.float32) * -scale)
        angles = step.to(torch.float32)[:, None] * freqs[None, :]
        embedding = torch.cat([angles.sin(), angles.cos()], dim=-1)
        if self.dim % 2:
            embedding = torch.nn.functional.pad(embedding, (0, 1))
        return embedding


class Conv1d(nn.Conv1d):
    """``nn.Conv1d``; a stride-1 zero-padded convolution of a batch of one runs as one matrix product.

    PyTorch takes its slow im2col path for so small an input (a rollout's batch of one); the product is
    the same sum and, traced (:class:`TracedDenoiser`), some 40% faster a denoising step on one CPU thread.
    Larger batches (training) take PyTorch's own convolution. Weights and their names are ``nn.Conv1d``'s.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if (x.shape[0] != 1 or self.stride != (1,) or self.dilation != (1,) or self.groups != 1
                or self.padding_mode != "zeros" or isinstance(self.padding, str)):
            return super().forward(x)
        k, pad = self.kernel_size[0], self.padding[0]
        if k == 1 and pad == 0:
            out = torch.matmul(self.weight[:, :, 0], x)  # (1, C_out, L)
        else:
            columns = functional.pad(x, (pad, pad)).unfold(2, k, 1)  # (1, C_in, L, k)
            columns = columns.permute(0, 2, 1, 3).reshape(1, columns.shape[2], -1)  # (1, L, C_in x k)
            out = torch.matmul(columns, self.weight.reshape(self.out_channels, -1).t()).transpose(1, 2)
        return out if self.bias is None else out + self.bias[:, None]


class ConvBlock(nn.Module):
    """Conv1d (same length) -> GroupNorm -> Mish."""

    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.net = nn.Sequential(Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out),
                                 nn.Mish())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class FiLMResidualBlock(nn.Module):
    """Two conv blocks; the first's output is FiLM-modulated by the condition; a 1x1 residual path."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.first = ConvBlock(c_in, c_out, kernel, groups)
        self.second = ConvBlock(c_out, c_out, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))
        self.skip = Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        h = self.first(x)
        scale, bias = self.film(cond).reshape(-1, 2, self.c_out, 1).unbind(dim=1)
        h = self.second(scale * h + bias)
        return h + self.skip(x)


class ConditionalUnet1D(nn.Module):
    """(B, H, A) noisy actions, (B,) steps, (B, G) global condition -> (B, H, A) prediction."""

    def __init__(self, action_dim: int, global_cond_dim: int, *, step_embed_dim: int = 128,
                 down_dims: tuple[int, ...] = (256, 512, 1024), kernel_size: int = 5, n_groups: int = 8) -> None:
        super().__init__()
        self.step_encoder = nn.Sequential(StepEmbedding(step_embed_dim), nn.Linear(step_embed_dim, 4 * step_embed_dim),
                                          nn.Mish(), nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + global_cond_dim
        dims = [action_dim, *down_dims]
        pairs = list(itertools.pairwise(dims))
        k, g = kernel_size, n_groups
        self.down = nn.ModuleList()
        for i, (c_in, c_out) in enumerate(pairs):
            last = i == len(pairs) - 1
            self.down.append(nn.ModuleList([
                FiLMResidualBlock(c_in, c_out, cond_dim, k, g), FiLMResidualBlock(c_out, c_out, cond_dim, k, g),
                nn.Identity() if last else nn.Conv1d(c_out, c_out, 3, stride=2, padding=1)]))
        self.mid = nn.ModuleList([FiLMResidualBlock(dims[-1], dims[-1], cond_dim, k, g) for _ in range(2)])
        self.up = nn.ModuleList()
        for c_in, c_out in reversed(pairs[1:]):  # every level but the first doubles the horizon back
            self.up.append(nn.ModuleList([
                FiLMResidualBlock(2 * c_out, c_in, cond_dim, k, g), FiLMResidualBlock(c_in, c_in, cond_dim, k, g),
                nn.ConvTranspose1d(c_in, c_in, 4, stride=2, padding=1)]))
        self.final = nn.Sequential(ConvBlock(down_dims[0], down_dims[0], k, g), Conv1d(down_dims[0], action_dim, 1))
        self.levels = len(down_dims)

    def forward(self, sample: torch.Tensor, step: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        if sample.shape[1] % 2 ** (self.levels - 1):
            raise ValueError(f"horizon {sample.shape[1]} is not divisible by {2 ** (self.levels - 1)}")
        if step.ndim == 0:
            step = step.expand(sample.shape[0])
        cond = torch.cat([self.step_encoder(step), global_cond], dim=-1)
        x = sample.transpose(1, 2)  # (B, A, H)
        skips = []
        for block_a, block_b, downsample in self.down:  # type: ignore[misc]
            x = block_b(block_a(x, cond), cond)
            skips.append(x)
            x = downsample(x)
        for block in self.mid:
            x = block(x, cond)
        for block_a, block_b, upsample in self.up:  # type: ignore[misc]
            x = torch.cat([x, skips.pop()], dim=1)
            x = upsample(block_b(block_a(x, cond), cond))
        return self.final(x).transpose(1, 2)


class TracedDenoiser:
    """Calls a :class:`ConditionalUnet1D` at inference through TorchScript traces of it, one per input shape.

    A rollout calls the UNet ten times a chunk on a batch of one, where Python's per-operation overhead is
    most of the time; a trace runs the same operations without it. The traces share the UNet's parameters
    (they are not frozen), so weights loaded into it later are used. With gradients on or the UNet in
    training mode, and where tracing fails, the UNet is called as it is.
    """

    def __init__(self, unet: ConditionalUnet1D) -> None:
        self.unet = unet
        self._traces: dict[tuple[Any, ...], Any] = {}

    def __call__(self, sample: torch.Tensor, step: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        if torch.is_grad_enabled() or self.unet.training:
            return self.unet(sample, step, global_cond)
        key = (tuple(sample.shape), tuple(step.shape), tuple(global_cond.shape), sample.dtype, sample.device)
        if key not in self._traces:
            try:
                with warnings.catch_warnings():
                    # the horizon check is a constant of a trace; TorchScript is deprecated in favour of
                    # torch.compile, which takes minutes to compile this UNet on a CPU and runs it no faster
                    warnings.simplefilter("ignore", torch.jit.TracerWarning)
                    warnings.simplefilter("ignore", DeprecationWarning)
                    self._traces[key] = torch.jit.trace(self.unet, (sample, step, global_cond), check_trace=False)
            except Exception as exc:  # any failure to trace leaves the UNet as it is
                warnings.warn(f"tracing the UNet failed ({exc}); it runs untraced", RuntimeWarning, stacklevel=2)
                self._traces[key] = self.unet
        return self._traces[key](sample, step, global_cond)
