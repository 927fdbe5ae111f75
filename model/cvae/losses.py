"""The CVAE's loss (GrainGrasp III-B): 0.5 class-weighted cross-entropy + 0.9 multiclass Dice + 0.01 KL."""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor

from .network import NUM_CLASSES

LAMBDA_CROSS, LAMBDA_DICE, LAMBDA_KL = 0.5, 0.9, 0.01


class LossTerms(NamedTuple):
    total: Tensor
    cross: Tensor
    dice: Tensor
    kl: Tensor


def class_weights(labels: Tensor, smoothing: float = 1.0, power: float = 0.7) -> Tensor:
    """(6,) weights from a batch or a dataset's labels: inverse frequency to ``power``, mean 1.

    Plain inverse frequency (power 1) weighs 'none' (about 85 % of points) some 30 times below a
    finger, and the network then labels nearly every point a finger; 0.7 puts it about 10 times
    below, as GrainGrasp's released weights (0.05 against 0.4-0.6) do.
    """
    counts = torch.bincount(labels.reshape(-1), minlength=NUM_CLASSES).to(torch.float32) + smoothing
    w = (counts.sum() / counts) ** power
    return w / w.mean()


def dice_loss(logits: Tensor, labels: Tensor, eps: float = 1.0) -> Tensor:
    """1 - mean over classes of the soft Dice coefficient. logits (B, 6, N); labels (B, N)."""
    p = logits.softmax(dim=1)
    onehot = F.one_hot(labels, NUM_CLASSES).permute(0, 2, 1).to(p.dtype)
    inter = (p * onehot).sum(dim=(0, 2))
    denom = p.sum(dim=(0, 2)) + onehot.sum(dim=(0, 2))
    return 1.0 - ((2 * inter + eps) / (denom + eps)).mean()


def kl_loss(mu: Tensor, logvar: Tensor) -> Tensor:
    """KL(N(mu, sigma^2) || N(0, I)), summed over the latent, averaged over the batch."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(dim=1)).mean()


def cvae_loss(logits: Tensor, labels: Tensor, mu: Tensor, logvar: Tensor, weights: Tensor | None = None) -> LossTerms:
    ce = F.cross_entropy(logits, labels, weight=weights)
    dice = dice_loss(logits, labels)
    kl = kl_loss(mu, logvar)
    return LossTerms(LAMBDA_CROSS * ce + LAMBDA_DICE * dice + LAMBDA_KL * kl, ce, dice, kl)
