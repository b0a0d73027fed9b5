"""The iDP3 policy: observation encoder + conditional UNet + DDIM, with the action normaliser inside.

Shapes (B batch, To observation steps, N points, S state size, H horizon, A action size):
points (B, To, N, 3) m, world frame; state (B, To, S); actions (B, H, A) in the units of
:mod:`typetele.record.frame`. The loss is the MSE between the network's output and the
clean normalised action trajectory (``prediction_type="sample"``) over the whole horizon;
inference denoises Gaussian noise in ``inference_steps`` DDIM steps and returns actions
``To - 1 .. To - 2 + Ta`` of the horizon, unnormalised.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from typetele.policy.config import PolicyConfig
from typetele.policy.ddim import DDIMScheduler
from typetele.policy.encoder import ObservationEncoder
from typetele.policy.normalizer import RangeNormalizer
from typetele.policy.unet import ConditionalUnet1D


class DiffusionPolicy(nn.Module):
    """See the module docstring; ``forward`` computes the training loss (so DDP can wrap it)."""

    def __init__(self, config: PolicyConfig, state_dim: int, action_dim: int) -> None:
        super().__init__()
        self.config = config
        self.state_dim, self.action_dim = state_dim, action_dim
        self.encoder = ObservationEncoder(state_dim, hidden=config.pointnet_hidden, out=config.pointnet_out,
                                          stages=config.pointnet_stages, mlp=config.state_mlp)
        self.unet = ConditionalUnet1D(action_dim, config.n_obs_steps * self.encoder.out_dim,
                                      step_embed_dim=config.diffusion_step_embed_dim, down_dims=config.down_dims,
                                      kernel_size=config.kernel_size, n_groups=config.n_groups)
        self.action_normalizer = RangeNormalizer(action_dim)
        self.state_normalizer = RangeNormalizer(state_dim)
        self.scheduler = DDIMScheduler(config.train_timesteps, prediction_type=config.prediction_type,
                                       clip_sample=config.clip_sample)

    def condition(self, points: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, To, N, 3), (B, To, S) -> (B, To x F): the first To steps' features, flattened."""
        to = self.config.n_obs_steps
        b = points.shape[0]
        points, state = points[:, :to], self.state_normalizer.normalize(state[:, :to])
        features = self.encoder(points.reshape(b * to, *points.shape[2:]), state.reshape(b * to, -1))
        return features.reshape(b, -1)

    def forward(self, points: torch.Tensor, state: torch.Tensor, action: torch.Tensor, noise: torch.Tensor,
                steps: torch.Tensor) -> torch.Tensor:
        """The loss of one batch; ``noise`` (B, H, A) and ``steps`` (B,) are drawn by the caller."""
        clean = self.action_normalizer.normalize(action)
        noisy = self.scheduler.add_noise(clean, noise, steps)
        output = self.unet(noisy, steps, self.condition(points, state))
        return torch.nn.functional.mse_loss(output, self.scheduler.target(clean, noise))

    @torch.no_grad()
    def predict(self, points: torch.Tensor, state: torch.Tensor, *, generator: torch.Generator | None = None,
                denoiser: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor] | None = None,
                ) -> dict[str, torch.Tensor]:
        """``{"action": (B, Ta, A), "action_pred": (B, H, A)}`` for observations of To (or more) steps.

        A cloud of more than ``num_points`` points is randomly subsampled (the same points for each step).
        ``denoiser`` stands in for ``self.unet`` (same arguments and result), e.g. a
        :class:`~typetele.policy.unet.TracedDenoiser` of it.
        """
        denoise = denoiser or self.unet
        cfg = self.config
        if points.shape[2] > cfg.num_points:
            keep = torch.randperm(points.shape[2], generator=generator, device="cpu")[: cfg.num_points]
            points = points[:, :, keep.to(points.device)]
        cond = self.condition(points, state)
        x = torch.randn((points.shape[0], cfg.horizon, self.action_dim), generator=generator,
                        device="cpu").to(cond.device, cond.dtype)
        for t in self.scheduler.timesteps(cfg.inference_steps):
            step = torch.full((x.shape[0],), t, device=x.device, dtype=torch.long)
            x = self.scheduler.step(denoise(x, step, cond), t, x, cfg.inference_steps)
        action_pred = self.action_normalizer.unnormalize(x)
        start = cfg.n_obs_steps - 1
        return {"action": action_pred[:, start : start + cfg.n_action_steps], "action_pred": action_pred}
