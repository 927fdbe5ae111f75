"""Contact maps of a CVAE against the annotated maps of held-out grasps: per-class Dice and IoU.

Three readings, each pooled over every point of every grasp: ``prior`` (one map sampled with
z ~ N(0, I), what the service returns), ``best_of_n`` (of n prior samples, the one with the best
mean contact Dice for that grasp: a grasp is one of several good ones, so a multimodal model is
fairly judged by whether one of its samples finds it) and ``reconstruction`` (z from the encoder,
which sees the true map: an upper bound).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from .dataset import ContactMapDataset
from .losses import cvae_loss
from .metrics import CLASS_NAMES, per_class_scores
from .network import ContactCVAE

CONTACT = CLASS_NAMES[1:]


def mean_contact_dice(scores: dict) -> float:
    return float(np.nanmean([scores[c]["dice"] for c in CONTACT]))


def _grasp_dice(pred: np.ndarray, true: np.ndarray) -> float:
    vals = []
    for c in range(1, 6):
        a, b = pred == c, true == c
        tot = a.sum() + b.sum()
        if tot:
            vals.append(2 * np.sum(a & b) / tot)
    return float(np.mean(vals)) if vals else 1.0


def score_maps(
    model: ContactCVAE, loader: DataLoader, n: int = 4, seed: int = 0, weights: torch.Tensor | None = None
) -> dict:
    """Scores of ``model`` on the (cloud, labels) batches of ``loader``; see the module docstring."""
    model.eval()
    g = torch.Generator().manual_seed(seed)
    losses, prior, best, recon, truth = [], [], [], [], []
    with torch.no_grad():
        for xyz, lab in loader:
            out = model(xyz, lab, g)
            if weights is not None:
                losses.append(cvae_loss(out.logits, lab, out.mu, out.logvar, weights).total.item())
            recon.append(out.logits.argmax(1).numpy())
            for x, t in zip(xyz, lab.numpy(), strict=True):
                s = model.sample(x, n, g).numpy()
                prior.append(s[0])
                best.append(s[int(np.argmax([_grasp_dice(m, t) for m in s]))])
            truth.append(lab.numpy())
    t = np.concatenate(truth)
    out = {
        "grasps": int(len(t)),
        "prior": per_class_scores(np.stack(prior), t),
        f"best_of_{n}": per_class_scores(np.stack(best), t),
        "reconstruction": per_class_scores(np.concatenate(recon), t),
    }
    out["prior_mean_contact_dice"] = mean_contact_dice(out["prior"])
    out[f"best_of_{n}_mean_contact_dice"] = mean_contact_dice(out[f"best_of_{n}"])
    out["recon_mean_contact_dice"] = mean_contact_dice(out["reconstruction"])
    if losses:
        out["val_loss"] = float(np.mean(losses))
    return out


def score_map_files(model: ContactCVAE, files: list[Path], n: int = 4, seed: int = 0, batch_size: int = 16) -> dict:
    return score_maps(model, DataLoader(ContactMapDataset(files), batch_size=batch_size), n, seed)
