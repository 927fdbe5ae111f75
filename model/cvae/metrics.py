"""Per-class Dice and IoU of predicted contact maps against annotated ones."""

from __future__ import annotations

import numpy as np

from .network import NUM_CLASSES

CLASS_NAMES = ("none", "thumb", "index", "middle", "ring", "pinky")


def per_class_scores(pred: np.ndarray, true: np.ndarray) -> dict[str, dict[str, float]]:
    """pred, true: (..., N) int labels. Returns {class: {dice, iou}} over all points given; a class
    absent from both scores NaN (not 1)."""
    p, t = np.asarray(pred).ravel(), np.asarray(true).ravel()
    out = {}
    for c, name in enumerate(CLASS_NAMES[:NUM_CLASSES]):
        a, b = p == c, t == c
        inter, union, tot = np.sum(a & b), np.sum(a | b), a.sum() + b.sum()
        out[name] = {
            "dice": float(2 * inter / tot) if tot else float("nan"),
            "iou": float(inter / union) if union else float("nan"),
        }
    return out
