"""An exponential moving average of the weights, with iDP3's warm-up of the decay."""

from __future__ import annotations

import copy

import torch
from torch import nn


def ema_decay(update: int, *, power: float = 0.75, inv_gamma: float = 1.0, max_decay: float = 0.9999) -> float:
    """Decay of update number ``update`` (1 for the first): 1 - (1 + n / inv_gamma)^-power with n = update - 1,
    in [0, ``max_decay``]; 0 for the first update (the average starts as a copy)."""
    n = update - 1
    if n <= 0:
        return 0.0
    return min(max(1.0 - (1.0 + n / inv_gamma) ** -power, 0.0), max_decay)


class EMA:
    """Keeps ``model``'s averaged copy in :attr:`averaged` (buffers, such as the normaliser, are copied)."""

    def __init__(self, model: nn.Module, *, power: float = 0.75, inv_gamma: float = 1.0,
                 max_decay: float = 0.9999) -> None:
        self.averaged = copy.deepcopy(model).eval().requires_grad_(False)
        self.power, self.inv_gamma, self.max_decay = power, inv_gamma, max_decay
        self.updates = 0
        self.decay = 0.0

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        """Move the average towards ``model``'s current weights."""
        self.updates += 1
        self.decay = ema_decay(self.updates, power=self.power, inv_gamma=self.inv_gamma, max_decay=self.max_decay)
        for avg, param in zip(self.averaged.parameters(), model.parameters(), strict=True):
            avg.mul_(self.decay).add_(param.detach(), alpha=1.0 - self.decay)
        for avg, buf in zip(self.averaged.buffers(), model.buffers(), strict=True):
            avg.copy_(buf)
