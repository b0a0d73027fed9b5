"""iDP3's observation encoder: a multi-stage PointNet on xyz and an MLP on the proprioceptive state.

The PointNet has no normalisation layers (iDP3's choice for real, noisy clouds): a shared
1x1 convolution lifts each point to ``hidden`` channels, then each of ``stages`` stages
applies a 1x1 convolution, concatenates every point's feature with the max over all
points and mixes the pair back to ``hidden`` channels. The stages' outputs, concatenated,
go through a last 1x1 convolution and a max over the points: one ``out``-d vector per cloud.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class MultiStagePointNet(nn.Module):
    """(B, N, 3) points in metres -> (B, out) features."""

    def __init__(self, hidden: int = 128, out: int = 128, stages: int = 4) -> None:
        super().__init__()
        self.lift = nn.Conv1d(3, hidden, kernel_size=1)
        self.local = nn.ModuleList(nn.Conv1d(hidden, hidden, kernel_size=1) for _ in range(stages))
        self.mix = nn.ModuleList(nn.Conv1d(2 * hidden, hidden, kernel_size=1) for _ in range(stages))
        self.head = nn.Conv1d(hidden * stages, out, kernel_size=1)
        self.out_dim = out

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        # Each 1x1 convolution is applied as a matrix product on (B, N, C) points (one large GEMM, about twice
        # as fast on a CPU as the convolution), with the convolutions' own weights. Two identities save the
        # rest: the mix of [x, max] is W_x x + W_max max (the max's product is per cloud, not per point), and
        # the head of the concatenated stages is the sum of each stage's product with its slice of weights.
        hidden = self.lift.out_channels
        x = torch.relu(F.linear(points, self.lift.weight[..., 0], self.lift.bias))  # (B, N, hidden)
        head = self.head.weight[..., 0]
        features = self.head.bias
        for k, (local, mix) in enumerate(zip(self.local, self.mix, strict=True)):
            x = torch.relu(F.linear(x, local.weight[..., 0], local.bias))
            pooled = x.amax(dim=1, keepdim=True)  # (B, 1, hidden)
            weight = mix.weight[..., 0]
            x = torch.relu(F.linear(x, weight[:, :hidden], mix.bias) + F.linear(pooled, weight[:, hidden:]))
            features = features + F.linear(x, head[:, k * hidden:(k + 1) * hidden])
        return features.amax(dim=1)


def state_mlp(state_dim: int, sizes: tuple[int, ...]) -> nn.Sequential:
    """Linear + ReLU for each hidden size, then a linear layer to the last size (no output activation)."""
    layers: list[nn.Module] = []
    width = state_dim
    for size in sizes[:-1]:
        layers += [nn.Linear(width, size), nn.ReLU()]
        width = size
    layers.append(nn.Linear(width, sizes[-1]))
    return nn.Sequential(*layers)


class ObservationEncoder(nn.Module):
    """One observation step -> its feature: PointNet(cloud) concatenated with MLP(state).

    Input: points (B, N, 3) m and state (B, S); output (B, pointnet_out + state_mlp[-1]).
    """

    def __init__(self, state_dim: int, *, hidden: int, out: int, stages: int, mlp: tuple[int, ...]) -> None:
        super().__init__()
        self.pointnet = MultiStagePointNet(hidden, out, stages)
        self.state = state_mlp(state_dim, mlp)
        self.out_dim = out + mlp[-1]

    def forward(self, points: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.pointnet(points[..., :3]), self.state(state)], dim=-1)
