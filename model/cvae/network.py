"""The contact-map CVAE: PointNet point features, a label embedding, an encoder to N(mu, sigma^2)
and a decoder from (z repeated per point, point features) to 6-class logits per point.

Shapes: B clouds of N points, xyz in metres centred at the cloud's centroid; labels (B, N) int64 in
0..5 (0 none, 1 thumb .. 5 pinky). Sized for CPU inference (the benchmark measures it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor, nn

NUM_CLASSES = 6


@dataclass(frozen=True)
class CVAEConfig:
    """point_dims: widths of the shared per-point MLP (PointNet); global_dim: the max-pooled
    cloud feature appended to every point; emb_dim: label embedding; encoder_dims: MLP over
    (point feature, label embedding) before max-pooling; latent: size of z; decoder_dims: MLP
    over (z, point feature) before the 6-class head."""

    point_dims: tuple[int, ...] = (64, 128)
    global_dim: int = 256
    emb_dim: int = 16
    encoder_dims: tuple[int, ...] = (128, 256)
    latent: int = 64
    decoder_dims: tuple[int, ...] = (256, 128, 64)


def _mlp(dims: list[int], last_act: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Conv1d(dims[i], dims[i + 1], 1))
        if i < len(dims) - 2 or last_act:
            layers += [nn.BatchNorm1d(dims[i + 1]), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class PointFeatures(nn.Module):
    """Per-point features with the cloud's max-pooled feature appended (PointNet segmentation).

    xyz: (B, N, 3) -> (B, C, N) with C = point_dims[-1] + global_dim.
    """

    def __init__(self, cfg: CVAEConfig):
        super().__init__()
        self.local = _mlp([3, *cfg.point_dims])
        self.glob = _mlp([cfg.point_dims[-1], cfg.global_dim])
        self.out_dim = cfg.point_dims[-1] + cfg.global_dim

    def forward(self, xyz: Tensor) -> Tensor:
        f = self.local(xyz.transpose(1, 2))
        g = self.glob(f).max(dim=2, keepdim=True).values
        return torch.cat([f, g.expand(-1, -1, f.shape[2])], dim=1)


class CVAEOutput(NamedTuple):
    """logits: (B, 6, N); mu, logvar: (B, latent)."""

    logits: Tensor
    mu: Tensor
    logvar: Tensor


class ContactCVAE(nn.Module):
    def __init__(self, cfg: CVAEConfig | None = None):
        super().__init__()
        self.cfg = cfg = cfg or CVAEConfig()
        self.features = PointFeatures(cfg)
        C = self.features.out_dim
        self.embed = nn.Embedding(NUM_CLASSES, cfg.emb_dim)
        self.encoder = _mlp([C + cfg.emb_dim, *cfg.encoder_dims])
        self.to_mu = nn.Linear(cfg.encoder_dims[-1], cfg.latent)
        self.to_logvar = nn.Linear(cfg.encoder_dims[-1], cfg.latent)
        self.decoder = _mlp([C + cfg.latent, *cfg.decoder_dims])
        self.head = nn.Conv1d(cfg.decoder_dims[-1], NUM_CLASSES, 1)

    def decode(self, feats: Tensor, z: Tensor) -> Tensor:
        """feats: (B, C, N); z: (B, latent) -> logits (B, 6, N)."""
        zz = z[:, :, None].expand(-1, -1, feats.shape[2])
        return self.head(self.decoder(torch.cat([feats, zz], dim=1)))

    def forward(self, xyz: Tensor, labels: Tensor, generator: torch.Generator | None = None) -> CVAEOutput:
        """Training pass: encode (cloud, map) to N(mu, sigma^2), sample z, decode."""
        feats = self.features(xyz)
        e = self.embed(labels).transpose(1, 2)  # (B, emb, N)
        h = self.encoder(torch.cat([feats, e], dim=1)).max(dim=2).values
        mu, logvar = self.to_mu(h), self.to_logvar(h).clamp(-20, 10)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        z = mu + eps * torch.exp(0.5 * logvar)
        return CVAEOutput(self.decode(feats, z), mu, logvar)

    @torch.no_grad()
    def sample(self, xyz: Tensor, n_samples: int = 1, generator: torch.Generator | None = None) -> Tensor:
        """Inference: z ~ N(0, I). xyz: (N, 3) or (1, N, 3) -> labels (n_samples, N) int64."""
        if xyz.dim() == 2:
            xyz = xyz[None]
        feats = self.features(xyz).expand(n_samples, -1, -1)
        z = torch.randn(n_samples, self.cfg.latent, generator=generator, device=xyz.device, dtype=xyz.dtype)
        return self.decode(feats, z).argmax(dim=1)
