"""Per-dimension min/max scaling to [-1, 1], kept as buffers inside the model (saved with its weights).

As iDP3's ``LinearNormalizer`` in mode ``limits``. A dimension whose range is below
``range_eps`` (the joints of an idle hand, say) is not scaled, only shifted so that its
centre maps to 0.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

RANGE_EPS = 1e-4


class RangeNormalizer(nn.Module):
    """x -> scale * x + offset per dimension; fit on data so that its min maps to -1 and its max to +1.

    Buffers (``dim``,) float32: ``scale``, ``offset``, ``min``, ``max``; identity until :meth:`fit`.
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        for name, value in (("scale", 1.0), ("offset", 0.0), ("min", -1.0), ("max", 1.0)):
            self.register_buffer(name, torch.full((dim,), value, dtype=torch.float32))

    def fit(self, data: npt.ArrayLike, *, range_eps: float = RANGE_EPS) -> RangeNormalizer:
        """Fit on (M, dim) samples; returns self."""
        x = np.asarray(data, dtype=np.float64).reshape(-1, self.scale.shape[0])
        lo, hi = x.min(axis=0), x.max(axis=0)
        span = hi - lo
        flat = span < range_eps
        scale = np.where(flat, 1.0, 2.0 / np.where(flat, 1.0, span))
        offset = np.where(flat, -(lo + hi) / 2, -1.0 - scale * lo)
        for name, value in (("scale", scale), ("offset", offset), ("min", lo), ("max", hi)):
            getattr(self, name).copy_(torch.as_tensor(value, dtype=torch.float32))
        return self

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.scale + self.offset

    def unnormalize(self, y: torch.Tensor) -> torch.Tensor:
        return (y - self.offset) / self.scale
