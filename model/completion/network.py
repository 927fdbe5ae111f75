"""The back-depth network: a PointNet that reads a normalised view (:mod:`.features`) and answers,
per point, the object's thickness behind it along the camera's ray.

Each point's features go through a shared MLP; the max over points is the view's shape; the head
reads each point's own feature beside that shape. The thickness is a softplus (never negative)
added to the rim-sphere guess the inputs carry, so an untrained head starts from the guess.

With ``local_k`` > 0 each point also reads its neighbourhood, as an edge convolution does: an MLP
over (its features, each of its ``local_k`` nearest shape points' offset from it), max-pooled over
those neighbours. A handle's far side, a box's edge or a rim's lip is a local pattern that one
view-wide maximum blurs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import Tensor, nn

from .features import N_FEATURES


@dataclass(frozen=True)
class CompletionConfig:
    """point_dims: the shared per-point MLP; global_dims: layers after it, max-pooled into the
    view's feature; head_dims: the per-point head over (point feature, [local feature,] view
    feature); local_k: neighbours each point reads (0: none); local_dims: the edge layer's width,
    then the per-point layers after its max over the neighbours."""

    point_dims: tuple[int, ...] = (64, 128)
    global_dims: tuple[int, ...] = (256,)
    head_dims: tuple[int, ...] = (256, 128, 64)
    local_k: int = 0
    local_dims: tuple[int, ...] = (64, 128)

    @classmethod
    def from_dict(cls, d: dict) -> CompletionConfig:
        return cls(**{k: (v if isinstance(v, int) else tuple(v)) for k, v in d.items()})

    def to_dict(self) -> dict:
        return {k: (v if isinstance(v, int) else list(v)) for k, v in asdict(self).items()}


def _mlp(dims: list[int], conv=nn.Conv1d, norm=nn.BatchNorm1d) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(dims[:-1], dims[1:], strict=True):
        layers += [conv(a, b, 1), norm(b), nn.ReLU()]
    return nn.Sequential(*layers)


def neighbours(query: Tensor, ref: Tensor, k: int) -> Tensor:
    """query: (B, N, 3), ref: (B, M, 3) -> (B, N, k) indices into ref of each query point's k
    nearest ref points, the point itself (or an exact duplicate) left out, so that a point reads
    the same neighbourhood whether or not it is one of the shape's points. Needs M > k."""
    d = torch.cdist(query, ref)
    d = d.masked_fill(d < 1e-7, float("inf"))
    return d.topk(k, dim=2, largest=False).indices


class BackDepthNet(nn.Module):
    def __init__(self, cfg: CompletionConfig | None = None):
        super().__init__()
        cfg = cfg or CompletionConfig()
        self.cfg = cfg
        self.point = _mlp([N_FEATURES, *cfg.point_dims])
        self.glob = _mlp([cfg.point_dims[-1], *cfg.global_dims])
        local = cfg.local_dims[-1] if cfg.local_k else 0
        if cfg.local_k:
            # The edge layer W [c, n - c], max-pooled over the neighbours n before its nonlinearity,
            # is (W_c - W_n) c + max_n W_n n: one pass over the points and a gather, not an MLP
            # per edge, which would cost several times as much per training step.
            d0 = cfg.local_dims[0]
            self.edge_centre = nn.Conv1d(N_FEATURES, d0, 1)
            self.edge_nb = nn.Conv1d(N_FEATURES, d0, 1, bias=False)
            self.edge = nn.Sequential(nn.BatchNorm1d(d0), nn.ReLU(), *_mlp(list(cfg.local_dims)))
        self.head = nn.Sequential(
            _mlp([cfg.point_dims[-1] + local + cfg.global_dims[-1], *cfg.head_dims]),
            nn.Conv1d(cfg.head_dims[-1], 1, 1),
        )

    def _local(self, features: Tensor, ref: Tensor, idx: Tensor | None) -> Tensor:
        """features: (B, N, F), ref: (B, M, F), idx: (B, N, k) or None -> (B, local_dims[-1], N)."""
        if idx is None:
            idx = neighbours(features[..., :3], ref[..., :3], min(self.cfg.local_k, ref.shape[1] - 1))
        B, N, k = idx.shape
        f = features.transpose(1, 2)
        centre = self.edge_centre(f) - self.edge_nb(f)
        nb = self.edge_nb(ref.transpose(1, 2))
        nb = torch.gather(nb, 2, idx.reshape(B, 1, N * k).expand(-1, nb.shape[1], -1)).reshape(B, -1, N, k)
        return self.edge(centre + nb.max(dim=3).values)

    def forward(self, features: Tensor, shape_from: Tensor | None = None, nb: Tensor | None = None) -> Tensor:
        """features: (B, N, N_FEATURES); shape_from: (B, M, N_FEATURES) the points the view's shape
        and neighbourhoods are read from (default: features); nb: (B, N, local_k) those
        neighbourhoods as :func:`neighbours` finds them, when known (training reuses them) -> (B, N)
        thickness along each ray, units of the view's RMS radius."""
        x = self.point(features.transpose(1, 2))
        src = x if shape_from is None else self.point(shape_from.transpose(1, 2))
        g = self.glob(src).max(dim=2, keepdim=True).values.expand(-1, -1, x.shape[2])
        parts = [x, g]
        if self.cfg.local_k:
            parts.insert(1, self._local(features, features if shape_from is None else shape_from, nb))
        delta = self.head(torch.cat(parts, dim=1))[:, 0]
        guess = features[..., -1]
        # softplus(guess + delta) stays >= 0 and is ~guess + delta where the guess is sure.
        return nn.functional.softplus(guess + delta, beta=8.0)
