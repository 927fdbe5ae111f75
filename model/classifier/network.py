"""A PointNet binary classifier over hand and object points predicting grasp success.

The two point sets go through one shared per-point MLP; a learned embedding of the point's type
(hand or object) is added after the first layer so that the network can tell them apart; the
max-pooled feature gives one logit of success under the evaluation protocol and, with
``hold_head``, a second one: that the grasp holds in the six-direction test with the protocol's
penetration bound (its strict success). The second head shares every layer but the last, so it
costs nothing extra at inference. Inputs are in metres, in a frame centred at the object's
centroid. Besides its position, each point carries its distance to the nearest point of the other
set: a plain PointNet sees the two sets only through the max-pool and, trained on a few thousand
grasps, does not learn contact from positions alone; with the distance it does. Positions enter
in units of 10 cm and distances in cm, clipped at 3 cm, so that both are of order one. Sized for
use inside DCoG's loop on CPU: its width and the number of points are chosen by benchmark
(``bench/``), not guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

POSITION_SCALE_M = 0.1
DISTANCE_SCALE_M = 0.01
#: Beyond 3 cm a point is simply "far": the exact figure says nothing about contact.
DISTANCE_CLIP_M = 0.03


@dataclass(frozen=True)
class ClassifierConfig:
    """point_dims: the shared per-point MLP; head_dims: the MLP after max-pooling; cross_distance:
    give each point its distance to the other set (see the module docstring); hold_head: also
    predict the six-direction strict success (a second logit)."""

    point_dims: tuple[int, ...] = (32, 64, 128)
    head_dims: tuple[int, ...] = (64, 32)
    cross_distance: bool = True
    hold_head: bool = False

    @property
    def heads(self) -> int:
        return 1 + int(self.hold_head)


class GraspClassifier(nn.Module):
    def __init__(self, cfg: ClassifierConfig | None = None):
        super().__init__()
        self.cfg = cfg = cfg or ClassifierConfig()
        dims = cfg.point_dims
        self.first = nn.Conv1d(4 if cfg.cross_distance else 3, dims[0], 1)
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
        head.append(nn.Linear(prev, cfg.heads))
        self.head = nn.Sequential(*head)

    def forward(self, hand: Tensor, obj: Tensor) -> Tensor:
        """hand: (B, H, 3); obj: (B, O, 3) or (O, 3) shared -> logits (B,) of success."""
        return self.logits(hand, obj)[:, 0]

    def logits(self, hand: Tensor, obj: Tensor) -> Tensor:
        """Shapes as in :meth:`forward` -> (B, heads): column 0 success, column 1 (with the hold
        head) six-direction strict success."""
        if obj.dim() == 2:
            obj = obj.expand(hand.shape[0], -1, -1)
        x = torch.cat([hand, obj], dim=1) / POSITION_SCALE_M  # (B, H+O, 3)
        if self.cfg.cross_distance:
            near = torch.cat(cross_distances(hand, obj), dim=1).clamp(max=DISTANCE_CLIP_M) / DISTANCE_SCALE_M
            x = torch.cat([x, near[..., None]], dim=2)
        x = x.transpose(1, 2)
        kinds = torch.cat(
            [torch.zeros(hand.shape[1], dtype=torch.long), torch.ones(obj.shape[1], dtype=torch.long)]
        ).to(x.device)
        f = self.first(x) + self.kind(kinds).T[None]
        f = self.rest(f).max(dim=2).values
        return self.head(f)


def cross_distances(a: Tensor, b: Tensor) -> tuple[Tensor, Tensor]:
    """a: (B, H, 3), b: (B, O, 3) -> (each a point's distance to its nearest b point (B, H), each b
    point's to its nearest a point (B, O)).

    The pairing is found without gradients and the distances recomputed from the gathered pairs:
    the same values and gradients as a min over ``cdist``, whose backward builds the whole
    (B, H, O) gradient (most of E_net's cost in DCoG).
    """
    with torch.no_grad():
        d = torch.cdist(a, b)
        ia, ib = d.argmin(2), d.argmin(1)  # (B, H) into b, (B, O) into a
    da = (a - b.gather(1, ia[..., None].expand(-1, -1, 3))).norm(dim=-1)
    db = (b - a.gather(1, ib[..., None].expand(-1, -1, 3))).norm(dim=-1)
    return da, db


@dataclass(frozen=True)
class ClassifierEnergy:
    """E_net = −log p_net for DCoG.

    hand_ids: (H,) int64 the hand vertices the classifier reads (fixed, so the same ids serve every
    pose); obj_idx: (O,) the object points it reads, fixed once per run. Called with the hand's
    vertices at hand_ids (B, H, 3) and the whole cloud (N, 3) -> (B,). The model is frozen.
    """

    model: GraspClassifier
    hand_ids: Tensor
    obj_idx: Tensor

    def __call__(self, hand_points: Tensor, obj_points: Tensor) -> Tensor:
        return F.softplus(-self.model(hand_points, obj_points[self.obj_idx]))  # -log sigmoid(logit)


def net_energy(model: GraspClassifier, hand_idx: Tensor, obj_idx: Tensor) -> ClassifierEnergy:
    """E_net over fixed subsets of hand vertices and object points (see :class:`ClassifierEnergy`); freezes
    the model's parameters and puts it in eval mode."""
    for p in model.parameters():
        p.requires_grad_(False)
    model.eval()
    return ClassifierEnergy(model, hand_idx, obj_idx)
