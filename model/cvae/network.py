"""The contact-map CVAE: PointNet point features, a label embedding, an encoder to N(mu, sigma^2)
and a decoder from (z repeated per point, point features) to 6-class logits per point.

Shapes: B clouds of N points, xyz in metres centred at the cloud's centroid; labels (B, N) int64 in
0..5 (0 none, 1 thumb .. 5 pinky). Sized for CPU inference (the benchmark measures it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor, nn

from ..contact.annotate import scaled_k
from .decoding import PATCH_RADIUS_M, decode_labels

NUM_CLASSES = 6


@dataclass(frozen=True)
class CVAEConfig:
    """point_dims: the shared per-point MLP (PointNet); its last width is the per-point feature.
    global_dims: per-point layers after it, max-pooled into the cloud feature that is prepended to
    every point's feature; global_relu: whether the last of them has a ReLU (GrainGrasp's has only
    BatchNorm). input_transform: a learned 3x3 + translation applied to the cloud first (PointNet's
    T-net, as GrainGrasp's released network has). emb_dim: label embedding; encoder_dims: MLP over
    (label embedding, point features) before max-pooling; latent: size of z; decoder_dims: MLP over
    (z, point features) before the 6-class head; decoder_norm: BatchNorm in it.

    The defaults are this project's CPU-sized network; :meth:`graingrasp` is the released
    GrainGrasp network, whose checkpoints :mod:`model.cvae.compat` maps onto this one.
    """

    point_dims: tuple[int, ...] = (64, 128)
    global_dims: tuple[int, ...] = (256,)
    global_relu: bool = True
    input_transform: bool = False
    emb_dim: int = 16
    encoder_dims: tuple[int, ...] = (128, 256)
    latent: int = 64
    decoder_dims: tuple[int, ...] = (256, 128, 64)
    decoder_norm: bool = True
    canonical: bool = True

    @classmethod
    def graingrasp(cls, emb_dim: int = 64, latent: int = 1024) -> CVAEConfig:
        """The architecture of GrainGrasp's released PointCVAE (its inference script's sizes)."""
        return cls(
            point_dims=(64,),
            global_dims=(128, 512),
            global_relu=False,
            input_transform=True,
            emb_dim=emb_dim,
            encoder_dims=(512, 256),
            latent=latent,
            decoder_dims=(512, 256, 128, 64),
            decoder_norm=False,
            canonical=False,
        )

    @classmethod
    def from_dict(cls, d: dict) -> CVAEConfig:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def _mlp(dims: list[int], last_act: bool = True, norm: bool = True, last_norm: bool | None = None) -> nn.Sequential:
    """1x1 convolutions; each followed by BatchNorm (norm) and ReLU, the last by ReLU only when
    last_act and by BatchNorm when last_norm (default: norm and last_act)."""
    last_norm = (norm and last_act) if last_norm is None else last_norm
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        last = i == len(dims) - 2
        layers.append(nn.Conv1d(dims[i], dims[i + 1], 1))
        if (norm and not last) or (last and last_norm):
            layers.append(nn.BatchNorm1d(dims[i + 1]))
        if not last or last_act:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


def canonical_rotation(xyz: Tensor) -> Tensor:
    """(B, N, 3) clouds -> (B, 3, 3) rotations whose rows are the principal axes (largest extent
    first), each signed by the third moment along it and the last flipped if needed so that the
    frame stays right-handed (a reflection would turn a right hand's map into a left hand's).

    Why: a PointNet sees coordinates, and our few thousand grasps cannot teach it every orientation
    of every object; in the principal frame an object's pose no longer matters (its shape does).
    """
    x = xyz - xyz.mean(dim=1, keepdim=True)
    _, _, vh = torch.linalg.svd(x.detach(), full_matrices=False)
    proj = x.detach() @ vh.transpose(1, 2)
    sign = torch.where((proj**3).sum(dim=1) < 0, -1.0, 1.0).to(x.dtype)
    r = vh * sign[..., None]
    flip = torch.where(torch.linalg.det(r) < 0, -1.0, 1.0).to(x.dtype)
    return torch.cat([r[:, :2], r[:, 2:] * flip[:, None, None]], dim=1)


class InputTransform(nn.Module):
    """PointNet's T-net: a 3x3 matrix (identity plus a learned offset) and a translation from the
    cloud itself, applied as x @ A + t. xyz: (B, N, 3) -> (B, N, 3)."""

    def __init__(self) -> None:
        super().__init__()
        self.convs = _mlp([3, 64, 128, 1024])
        self.fcs = nn.Sequential(
            nn.Linear(1024, 512),
            nn.BatchNorm1d(512),
            nn.ReLU(inplace=True),
            nn.Linear(512, 256),
            nn.BatchNorm1d(256),
            nn.ReLU(inplace=True),
            nn.Linear(256, 12),
        )
        nn.init.zeros_(self.fcs[-1].weight)  # starts as the identity
        nn.init.zeros_(self.fcs[-1].bias)

    def forward(self, xyz: Tensor) -> Tensor:
        h = self.fcs(self.convs(xyz.transpose(1, 2)).max(dim=2).values)
        a = h[:, :9].reshape(-1, 3, 3) + torch.eye(3, dtype=h.dtype, device=h.device)
        return torch.bmm(xyz, a) + h[:, None, 9:]


class PointFeatures(nn.Module):
    """Per-point features with the cloud's max-pooled feature prepended (PointNet segmentation).

    xyz: (B, N, 3) -> (B, C, N) with C = global_dims[-1] + point_dims[-1], global channels first.
    """

    def __init__(self, cfg: CVAEConfig):
        super().__init__()
        self.canonical = cfg.canonical
        self.transform = InputTransform() if cfg.input_transform else None
        self.local = _mlp([3, *cfg.point_dims])
        self.glob = _mlp([cfg.point_dims[-1], *cfg.global_dims], last_act=cfg.global_relu, last_norm=True)
        self.out_dim = cfg.point_dims[-1] + cfg.global_dims[-1]

    def forward(self, xyz: Tensor) -> Tensor:
        if self.canonical:
            xyz = (xyz - xyz.mean(dim=1, keepdim=True)) @ canonical_rotation(xyz).transpose(1, 2)
        if self.transform is not None:
            xyz = self.transform(xyz)
        f = self.local(xyz.transpose(1, 2))
        g = self.glob(f).max(dim=2, keepdim=True).values
        return torch.cat([g.expand(-1, -1, f.shape[2]), f], dim=1)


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
        self.encoder = _mlp([cfg.emb_dim + C, *cfg.encoder_dims])
        self.to_mu = nn.Linear(cfg.encoder_dims[-1], cfg.latent)
        self.to_logvar = nn.Linear(cfg.encoder_dims[-1], cfg.latent)
        self.decoder = _mlp([cfg.latent + C, *cfg.decoder_dims], norm=cfg.decoder_norm)
        self.head = nn.Conv1d(cfg.decoder_dims[-1], NUM_CLASSES, 1)

    def decode(self, feats: Tensor, z: Tensor) -> Tensor:
        """feats: (B, C, N); z: (B, latent) -> logits (B, 6, N)."""
        zz = z[:, :, None].expand(-1, -1, feats.shape[2])
        return self.head(self.decoder(torch.cat([zz, feats], dim=1)))

    def forward(self, xyz: Tensor, labels: Tensor, generator: torch.Generator | None = None) -> CVAEOutput:
        """Training pass: encode (cloud, map) to N(mu, sigma^2), sample z, decode."""
        feats = self.features(xyz)
        e = self.embed(labels).transpose(1, 2)  # (B, emb, N)
        h = self.encoder(torch.cat([e, feats], dim=1)).max(dim=2).values
        mu, logvar = self.to_mu(h), self.to_logvar(h).clamp(-20, 10)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        z = mu + eps * torch.exp(0.5 * logvar)
        return CVAEOutput(self.decode(feats, z), mu, logvar)

    @torch.no_grad()
    def sample_logits(
        self, xyz: Tensor, n_samples: int = 1, generator: torch.Generator | None = None, temperature: float = 1.0
    ) -> Tensor:
        """Inference: z ~ N(0, temperature² I). xyz: (N, 3) or (1, N, 3) -> class scores (n_samples, 6, N)."""
        if xyz.dim() == 2:
            xyz = xyz[None]
        feats = self.features(xyz).expand(n_samples, -1, -1)
        z = torch.randn(n_samples, self.cfg.latent, generator=generator, device=xyz.device, dtype=xyz.dtype)
        return self.decode(feats, z * temperature)

    @torch.no_grad()
    def sample(
        self,
        xyz: Tensor,
        n_samples: int = 1,
        generator: torch.Generator | None = None,
        finger_weights: Sequence[float] = (1.0,) * 5,
        k: int | None = None,
        patch_radius_m: float | None = PATCH_RADIUS_M,
        temperature: float = 1.0,
        allowed: np.ndarray | None = None,
    ) -> Tensor:
        """Contact maps, z ~ N(0, temperature² I): xyz (N, 3) or (1, N, 3), metres -> labels (n_samples, N) int64
        in which every finger with a non-zero weight has at least k points (default the
        annotation's K for N points), within patch_radius_m of its most likely point where the
        argmax gave it more, and the others none (:func:`model.cvae.decoding.decode_labels`;
        patch_radius_m None keeps the argmax's regions whole); allowed: (N,) bool, the points
        fingers may get (a contact region), or None for all."""
        logits = self.sample_logits(xyz, n_samples, generator, temperature)
        pts = xyz if xyz.dim() == 2 else xyz[0]
        k = scaled_k(logits.shape[2]) if k is None else k
        return decode_labels(logits, pts, finger_weights, k, patch_radius=patch_radius_m, allowed=allowed)
