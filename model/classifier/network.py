"""A PointNet binary classifier over hand and object points predicting grasp success.

The two point sets go through one shared per-point MLP; a learned embedding of the point's type
(hand or object) is added after the first layer so that the network can tell them apart; the
max-pooled feature gives one logit. Inputs are in metres, in a frame centred at the object's
centroid. Sized for use inside DCoG's loop on CPU: its width and the number of points are chosen by
benchmark (``bench/``), not guessed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn


@dataclass(frozen=True)
class ClassifierConfig:
    """point_dims: the shared per-point MLP; head_dims: the MLP after max-pooling."""

    point_dims: tuple[int, ...] = (64, 128, 256)
    head_dims: tuple[int, ...] = (128, 64)


class GraspClassifier(nn.Module):
    def __init__(self, cfg: ClassifierConfig | None = None):
        super().__init__()
        self.cfg = cfg = cfg or ClassifierConfig()
        dims = cfg.point_dims
        self.first = nn.Conv1d(3, dims[0], 1)
        self.kind = nn.Embedding(2, dims[0])  # 0 hand, 1 object
        layers: list[nn.Module] = []
        for a, b in zip(dims[:-1], dims[1:], strict=True):
            layers += [nn.ReLU(inplace=True), nn.Conv1d(a, b, 1)]
        self.rest = nn.Sequential(*layers)
        head: list[nn.Module] = []
        prev = dims[-1]
        for h in cfg.head_dims:
            head += [nn.Linear(prev, h), nn.ReLU(inplace=True)]
            prev = h
        head.append(nn.Linear(prev, 1))
        self.head = nn.Sequential(*head)

    def forward(self, hand: Tensor, obj: Tensor) -> Tensor:
        """hand: (B, H, 3); obj: (B, O, 3) or (O, 3) shared -> logits (B,) of success."""
        if obj.dim() == 2:
            obj = obj.expand(hand.shape[0], -1, -1)
        x = torch.cat([hand, obj], dim=1).transpose(1, 2)  # (B, 3, H+O)
        kinds = torch.cat(
            [torch.zeros(hand.shape[1], dtype=torch.long), torch.ones(obj.shape[1], dtype=torch.long)]
        ).to(x.device)
        f = self.first(x) + self.kind(kinds).T[None]
        f = self.rest(f).max(dim=2).values
        return self.head(f)[:, 0]


def net_energy(model: GraspClassifier, hand_idx: Tensor, obj_idx: Tensor) -> Callable[[Tensor, Tensor], Tensor]:
    """E_net = −log p_net for DCoG: hand vertices (B, V, 3) and object points (N, 3) -> (B,).

    hand_idx / obj_idx: fixed subsets of vertices and points fed to the network (chosen once per
    run, so the network sees the same points every iteration). The model's parameters are frozen.
    """
    for p in model.parameters():
        p.requires_grad_(False)
    model.eval()

    def energy(hand_vertices: Tensor, obj_points: Tensor) -> Tensor:
        return F.softplus(-model(hand_vertices[:, hand_idx], obj_points[obj_idx]))  # -log sigmoid(logit)

    return energy
