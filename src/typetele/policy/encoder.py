"""iDP3's observation encoder: a multi-stage PointNet on xyz and an MLP on the proprioceptive state.

The PointNet has no normalisation layers (iDP3's choice for real, noisy clouds): a shared
1x1 convolution lifts each point to ``hidden`` channels, then each of ``stages`` stages
applies a 1x1 convolution, concatenates every point's feature with the max over all
points and mixes the pair back to ``hidden`` channels. The stages' outputs, concatenated,
go through a last 1x1 convolution and a max over the points: one ``out``-d vector per cloud.
"""

from __future__ import annotations

import torch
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
        x = torch.relu(self.lift(points.transpose(1, 2)))  # (B, hidden, N)
        stage_outputs = []
        for local, mix in zip(self.local, self.mix, strict=True):
            x = torch.relu(local(x))
            pooled = x.amax(dim=-1, keepdim=True).expand_as(x)
            x = torch.relu(mix(torch.cat([x, pooled], dim=1)))
            stage_outputs.append(x)
        return self.head(torch.cat(stage_outputs, dim=1)).amax(dim=-1)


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
