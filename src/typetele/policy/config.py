"""The policy's configuration: one frozen dataclass, its presets, and its JSON form.

The defaults are iDP3's (``config/idp3.yaml`` of Improved-3D-Diffusion-Policy): 2 observation
steps, a 16-step horizon of which 15 actions are executed, DDIM with 50 training and 10
inference steps predicting the clean action (``prediction_type="sample"``), EMA with power
0.75, AdamW at 1e-4 with a cosine schedule after a linear warm-up. Presets:

* ``ci``: tiny; overfits two short episodes in a few minutes (the test suite uses it);
* ``cpu``: 512 points, PointNet width 64, UNet 64/128/256 (about 0.6 s per step on two cores);
* ``paper``: iDP3's size, 4096 points, PointNet width 128, UNet 256/512/1024 (for a GPU).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from typetele.policy.errors import PolicyError
from typetele.policy.wrist_rotation import ROTATIONS

PREDICTION_TYPES = ("sample", "epsilon")


@dataclass(frozen=True, kw_only=True)
class PolicyConfig:
    """Everything that defines a policy and its training.

    Attributes:
        n_obs_steps: observations the policy is conditioned on (To).
        horizon: actions predicted per inference (H); divisible by 2^(levels of the UNet - 1).
        n_action_steps: actions executed per inference (Ta), from index To - 1; To + Ta - 1 <= H.
        num_points: points per cloud the encoder sees (a random subset of the stored cloud).
        pointnet_hidden, pointnet_out, pointnet_stages: the multi-stage PointNet's width, output
            size and stages.
        state_mlp: hidden and output sizes of the proprioception MLP.
        diffusion_step_embed_dim: size of the diffusion-step embedding.
        down_dims: channels of the UNet's levels.
        kernel_size, n_groups: the UNet's convolution kernel and GroupNorm groups.
        train_timesteps, inference_steps: DDIM steps in training and at inference.
        prediction_type: what the network predicts: ``sample`` (the clean action, iDP3) or ``epsilon``.
        clip_sample: clip the predicted clean action to [-1, 1] while sampling.
        normalize_state: also scale the state to [-1, 1] (iDP3 leaves it as it is).
        rotation: how the network sees the wrists' orientations: ``6d`` (two columns of the rotation
            matrix, continuous) or ``rotvec`` (the recorded rotation vectors, which jump at a half turn;
            checkpoints written before this setting existed); see :mod:`typetele.policy.wrist_rotation`.
        action_range_eps: a dimension whose range over the data is below this (m or rad) is only centred,
            not stretched to [-1, 1]. iDP3 uses 1e-4; here an idle arm's millimetre of jitter, or the
            operator's degree of wrist wobble, would then fill the whole range as noise the policy cannot
            learn (4 cm or 2.3 degrees of motion stay in metres and radians, errors in them small).
        batch_size: samples per step and process (DDP: the global batch is world size x this).
        steps: optimiser steps; ``epochs`` (when set) overrides it with epochs x batches per epoch.
        lr, betas, eps, weight_decay: AdamW.
        warmup_steps: linear warm-up of the learning rate, then a cosine decay to 0.
        ema_power, ema_max, ema_inv_gamma: the EMA's warm-up decay 1 - (1 + n / inv_gamma)^-power, <= max.
        checkpoint_every: steps between checkpoints (and the last step).
        log_every: steps between log lines.
        seed: all randomness of training derives from it and the step number.
        val_fraction: episodes held out (seeded) to report the action error on (0: none, as iDP3).
    """

    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 15
    num_points: int = 4096
    pointnet_hidden: int = 128
    pointnet_out: int = 128
    pointnet_stages: int = 4
    state_mlp: tuple[int, ...] = (64, 64)
    diffusion_step_embed_dim: int = 128
    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel_size: int = 5
    n_groups: int = 8
    train_timesteps: int = 50
    inference_steps: int = 10
    prediction_type: str = "sample"
    clip_sample: bool = True
    normalize_state: bool = False
    rotation: str = "6d"
    action_range_eps: float = 4e-2
    batch_size: int = 64
    steps: int = 20000
    epochs: int | None = 301
    lr: float = 1e-4
    betas: tuple[float, float] = (0.95, 0.999)
    eps: float = 1e-8
    weight_decay: float = 1e-6
    warmup_steps: int = 500
    ema_power: float = 0.75
    ema_max: float = 0.9999
    ema_inv_gamma: float = 1.0
    checkpoint_every: int = 1000
    log_every: int = 10
    seed: int = 42
    val_fraction: float = 0.0
    preset: str = field(default="custom", compare=False)

    def __post_init__(self) -> None:
        for name in ("n_obs_steps", "horizon", "n_action_steps", "num_points", "pointnet_hidden", "pointnet_out",
                     "pointnet_stages", "diffusion_step_embed_dim", "kernel_size", "n_groups", "train_timesteps",
                     "inference_steps", "batch_size", "steps", "checkpoint_every", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise PolicyError(f"policy config: {name} must be an integer >= 1, got {value!r}")
        object.__setattr__(self, "state_mlp", tuple(int(v) for v in self.state_mlp))
        object.__setattr__(self, "down_dims", tuple(int(v) for v in self.down_dims))
        object.__setattr__(self, "betas", tuple(float(v) for v in self.betas))
        if not self.state_mlp or min(self.state_mlp) < 1:
            raise PolicyError(f"policy config: state_mlp must be sizes >= 1, got {list(self.state_mlp)}")
        if not self.down_dims or any(d < 1 or d % self.n_groups for d in self.down_dims):
            raise PolicyError(f"policy config: down_dims {list(self.down_dims)} must be channels divisible by "
                              f"n_groups={self.n_groups}")
        multiple = 2 ** (len(self.down_dims) - 1)
        if self.horizon % multiple:
            raise PolicyError(f"policy config: horizon {self.horizon} must be divisible by {multiple} "
                              f"(the UNet halves it {len(self.down_dims) - 1} times)")
        if self.n_obs_steps + self.n_action_steps - 1 > self.horizon:
            raise PolicyError(f"policy config: n_obs_steps + n_action_steps - 1 = "
                              f"{self.n_obs_steps + self.n_action_steps - 1} exceeds horizon {self.horizon}")
        if self.kernel_size % 2 == 0:
            raise PolicyError(f"policy config: kernel_size must be odd, got {self.kernel_size}")
        if self.inference_steps > self.train_timesteps:
            raise PolicyError(f"policy config: inference_steps {self.inference_steps} exceeds train_timesteps "
                              f"{self.train_timesteps}")
        if self.prediction_type not in PREDICTION_TYPES:
            raise PolicyError(f"policy config: prediction_type {self.prediction_type!r} is not one of "
                              f"{', '.join(PREDICTION_TYPES)}")
        if self.rotation not in ROTATIONS:
            raise PolicyError(f"policy config: rotation {self.rotation!r} is not one of {', '.join(ROTATIONS)}")
        if self.epochs is not None and (not isinstance(self.epochs, int) or self.epochs < 1):
            raise PolicyError(f"policy config: epochs must be an integer >= 1 or null, got {self.epochs!r}")
        for name, low, high in (("lr", 0.0, 1.0), ("eps", 0.0, 1.0), ("ema_power", 0.0, 10.0),
                                ("action_range_eps", 0.0, 1.0),
                                ("ema_inv_gamma", 0.0, math.inf)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and low < value <= high):
                raise PolicyError(f"policy config: {name} must be in ({low:g}, {high:g}], got {value!r}")
        if not (0.0 <= self.weight_decay < 1.0 and 0.0 <= self.ema_max <= 1.0):
            raise PolicyError(f"policy config: weight_decay {self.weight_decay!r} must be in [0, 1) and ema_max "
                              f"{self.ema_max!r} in [0, 1]")
        if len(self.betas) != 2 or not all(0.0 <= b < 1.0 for b in self.betas):
            raise PolicyError(f"policy config: betas must be two numbers in [0, 1), got {list(self.betas)}")
        if not isinstance(self.warmup_steps, int) or self.warmup_steps < 0:
            raise PolicyError(f"policy config: warmup_steps must be an integer >= 0, got {self.warmup_steps!r}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise PolicyError(f"policy config: val_fraction must be in [0, 1), got {self.val_fraction!r}")

    def replace(self, **changes: Any) -> PolicyConfig:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: plain numbers, strings and lists."""
        out = dataclasses.asdict(self)
        for key, value in out.items():
            if isinstance(value, tuple):
                out[key] = list(value)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "policy config") -> PolicyConfig:
        """A config from its JSON form; an unknown key is refused (one line naming it and the valid keys)."""
        if not isinstance(data, dict):
            raise PolicyError(f"{source}: expected a JSON object of policy settings, got {type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise PolicyError(f"{source}: unknown setting(s) {', '.join(unknown)}; valid: {', '.join(sorted(known))}")
        try:
            return cls(**data)
        except TypeError as exc:
            raise PolicyError(f"{source}: {exc}") from None


#: The presets by name (see the module docstring).
PRESETS: dict[str, PolicyConfig] = {
    # two UNet levels of 64 and 128 channels: a first level narrower than the 44 action values learns the
    # wrist positions last; lr 1e-3 (not iDP3's 1e-4) so that a few hundred steps overfit two episodes
    "ci": PolicyConfig(
        num_points=64, pointnet_hidden=16, pointnet_out=16, state_mlp=(32, 32), diffusion_step_embed_dim=16,
        down_dims=(64, 128), batch_size=16, steps=500, epochs=None, lr=1e-3, warmup_steps=20,
        checkpoint_every=100, log_every=10, preset="ci",
    ),
    "cpu": PolicyConfig(
        num_points=512, pointnet_hidden=64, pointnet_out=64, state_mlp=(64, 64), diffusion_step_embed_dim=128,
        down_dims=(64, 128, 256), batch_size=64, steps=2500, epochs=None, lr=1e-4, warmup_steps=500,
        checkpoint_every=500, log_every=10, preset="cpu",
    ),
    "paper": PolicyConfig(preset="paper"),
}


def preset(name: str) -> PolicyConfig:
    """The preset called ``name`` (``ci``, ``cpu`` or ``paper``)."""
    from typetele.errors import UnknownNameError

    try:
        return PRESETS[name]
    except KeyError:
        raise UnknownNameError("policy preset", name, PRESETS) from None
