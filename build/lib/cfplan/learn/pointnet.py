"""PointNet++ (set abstraction: farthest-point sampling, ball query, shared MLP, max pool)
in plain torch, regressing the planner's 36 (normalised) gains from a point cloud and the
task (start and goal points). CPU and CUDA, no compiled extensions.

Shapes: points (B, N, 3), task (B, 6) -> (B, 36).
"""

from __future__ import annotations

import torch
from torch import nn

from cfplan.config import NetworkConfig


def farthest_point_sample(xyz: torch.Tensor, n: int) -> torch.Tensor:
    """Indices (B, n) of a farthest-point sample of xyz (B, N, 3). It starts at the point
    farthest from the centroid, so the sample does not depend on the order of the points
    (the network is permutation invariant) and needs no RNG."""
    B, N, _ = xyz.shape
    idx = torch.zeros(B, n, dtype=torch.long, device=xyz.device)
    dist = torch.full((B, N), float("inf"), device=xyz.device)
    farthest = ((xyz - xyz.mean(1, keepdim=True)) ** 2).sum(-1).argmax(-1)
    batch = torch.arange(B, device=xyz.device)
    for i in range(n):
        idx[:, i] = farthest
        centre = xyz[batch, farthest].unsqueeze(1)  # (B, 1, 3)
        dist = torch.minimum(dist, ((xyz - centre) ** 2).sum(-1))
        farthest = dist.argmax(-1)
    return idx


def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, k: int) -> torch.Tensor:
    """Indices (B, S, k) of up to k points of xyz (B, N, 3) within radius of each centre
    (B, S, 3), nearest first; slots without a neighbour repeat the nearest point."""
    d2 = torch.cdist(centres, xyz) ** 2  # (B, S, N)
    k = min(k, xyz.shape[1])
    near_d, near_i = torch.topk(d2, k, dim=-1, largest=False)
    first = near_i[..., :1].expand_as(near_i)
    return torch.where(near_d <= radius * radius, near_i, first)


def gather(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """points (B, N, C) indexed by idx (B, ...) -> (B, ..., C)."""
    B = points.shape[0]
    flat = idx.reshape(B, -1)
    out = torch.gather(points, 1, flat.unsqueeze(-1).expand(-1, -1, points.shape[-1]))
    return out.reshape(*idx.shape, points.shape[-1])


def shared_mlp(channels: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for c_in, c_out in zip(channels[:-1], channels[1:], strict=True):
        layers += [nn.Conv2d(c_in, c_out, 1), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """Sample `npoint` centres, group neighbours within each radius (one radius: single
    scale; several: multi-scale grouping), run a shared MLP on local coordinates and
    features, max-pool. npoint None: one global group."""

    def __init__(
        self, npoint: int | None, radii: list[float], nsample: int, c_in: int, mlp: list[int]
    ):
        super().__init__()
        self.npoint, self.radii, self.nsample = npoint, radii, nsample
        self.mlps = nn.ModuleList(shared_mlp([c_in + 3, *mlp]) for _ in radii)
        self.c_out = mlp[-1] * len(radii)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None):
        if self.npoint is None:  # global: every point in one group around the origin
            grouped = xyz.unsqueeze(1)
            if feats is not None:
                grouped = torch.cat([grouped, feats.unsqueeze(1)], -1)
            out = self.mlps[0](grouped.permute(0, 3, 2, 1)).amax(dim=2)  # (B, C, 1)
            return xyz.new_zeros(xyz.shape[0], 1, 3), out.squeeze(-1).unsqueeze(1)
        centres = gather(xyz, farthest_point_sample(xyz, self.npoint))  # (B, S, 3)
        outs = []
        for radius, mlp in zip(self.radii, self.mlps, strict=True):
            idx = ball_query(xyz, centres, radius, self.nsample)  # (B, S, k)
            local = (gather(xyz, idx) - centres.unsqueeze(2)) / radius
            if feats is not None:
                local = torch.cat([local, gather(feats, idx)], -1)
            h = mlp(local.permute(0, 3, 2, 1))  # (B, C, k, S)
            outs.append(h.amax(dim=2))  # (B, C, S)
        return centres, torch.cat(outs, 1).transpose(1, 2)  # (B, S, C)


class PointNet2Regressor(nn.Module):
    """Two local set-abstraction levels, one global level, then an MLP head that also sees
    the task (start and goal points)."""

    def __init__(self, cfg: NetworkConfig, task_dim: int | None = None, out_dim: int | None = None):
        """task_dim, out_dim: the head's extra inputs and outputs (default: the config's);
        the critic (learn.critic) feeds the gains too and scores them."""
        super().__init__()
        self.cfg = cfg
        self.sa1 = SetAbstraction(
            cfg.sa1_points, list(cfg.sa1_radii), cfg.sa1_samples, 0, list(cfg.sa1_mlp)
        )
        self.sa2 = SetAbstraction(
            cfg.sa2_points, list(cfg.sa2_radii), cfg.sa2_samples, self.sa1.c_out, list(cfg.sa2_mlp)
        )
        self.sa3 = SetAbstraction(None, [1.0], 0, self.sa2.c_out, list(cfg.global_mlp))
        layers: list[nn.Module] = []
        width = self.sa3.c_out + (cfg.task_dim if task_dim is None else task_dim)
        for h in cfg.head:
            layers += [
                nn.Linear(width, h),
                nn.BatchNorm1d(h),
                nn.ReLU(inplace=True),
                nn.Dropout(cfg.dropout),
            ]
            width = h
        layers.append(nn.Linear(width, cfg.out_dim if out_dim is None else out_dim))
        self.head = nn.Sequential(*layers)

    def encode(self, points: torch.Tensor) -> torch.Tensor:
        """(B, P, 3) -> the global scene feature (B, C)."""
        xyz, feats = self.sa1(points, None)
        xyz, feats = self.sa2(xyz, feats)
        _, feats = self.sa3(xyz, feats)
        return feats.squeeze(1)

    def forward(self, points: torch.Tensor, task: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.encode(points), task], -1))
