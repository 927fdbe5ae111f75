"""The back-depth network: a PointNet that reads a normalised view (:mod:`.features`) and answers,
per point, the object's thickness behind it along the camera's ray.

Each point's features go through a shared MLP; the max over points is the view's shape; the head
reads each point's own feature beside that shape. The thickness is a softplus (never negative)
added to the rim-sphere guess the inputs carry, so an untrained head starts from the guess.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import Tensor, nn

from .features import N_FEATURES


@dataclass(frozen=True)
class CompletionConfig:
    """point_dims: the shared per-point MLP; global_dims: layers after it, max-pooled into the
    view's feature; head_dims: the per-point head over (point feature, view feature)."""

    point_dims: tuple[int, ...] = (64, 128)
    global_dims: tuple[int, ...] = (256,)
    head_dims: tuple[int, ...] = (256, 128, 64)

    @classmethod
    def from_dict(cls, d: dict) -> CompletionConfig:
        return cls(**{k: tuple(v) for k, v in d.items()})

    def to_dict(self) -> dict:
        return {k: list(v) for k, v in asdict(self).items()}


def _mlp(dims: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Conv1d(a, b, 1), nn.BatchNorm1d(b), nn.ReLU()]
    return nn.Sequential(*layers)


class BackDepthNet(nn.Module):
    def __init__(self, cfg: CompletionConfig | None = None):
        super().__init__()
        cfg = cfg or CompletionConfig()
        self.cfg = cfg
        self.point = _mlp([N_FEATURES, *cfg.point_dims])
        self.glob = _mlp([cfg.point_dims[-1], *cfg.global_dims])
        self.head = nn.Sequential(
            _mlp([cfg.point_dims[-1] + cfg.global_dims[-1], *cfg.head_dims]), nn.Conv1d(cfg.head_dims[-1], 1, 1)
        )

    def forward(self, features: Tensor, shape_from: Tensor | None = None) -> Tensor:
        """features: (B, N, N_FEATURES); shape_from: (B, M, N_FEATURES) the points the view's shape
        is read from (default: features) -> (B, N) thickness along each ray, units of the view's
        RMS radius."""
        x = self.point(features.transpose(1, 2))
        src = x if shape_from is None else self.point(shape_from.transpose(1, 2))
        g = self.glob(src).max(dim=2, keepdim=True).values.expand(-1, -1, x.shape[2])
        delta = self.head(torch.cat([x, g], dim=1))[:, 0]
        guess = features[..., -1]
        # softplus(guess + delta) stays >= 0 and is ~guess + delta where the guess is sure.
        return nn.functional.softplus(guess + delta, beta=8.0)
