"""Training examples for the CVAE: the data engine's kept grasps (``grasps/*.npz``).

Each example is a cloud (N, 3) float32 in metres, centred here at its centroid, and its labels
(N,) int64. Training applies a random rotation about the centroid (the engine already posed the
objects at random; this adds more views of each). A split by object id keeps validation objects
out of training.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from ..objects import random_rotation


class ContactMapDataset(Dataset):
    """files: grasp .npz paths; augment: random rotations (training); seed: augmentation seed;
    points: a random subset of this many points per example and epoch (None: all). Training on
    512 of the 3,000 points costs a tenth of the time and the per-point network does not
    depend on the count; validation uses every point. key: the map to learn, "labels" (the grasp's
    annotated contacts) or "proposal" (the map DCoG was given). views: per file, completed
    one-sided views of it (:mod:`model.cvae.partial`), of which one replaces the whole cloud with
    probability ``partial``."""

    def __init__(
        self,
        files: list[Path],
        augment: bool = False,
        seed: int = 0,
        points: int | None = None,
        key: str = "labels",
        views: list[list[tuple[np.ndarray, np.ndarray]]] | None = None,
        partial: float = 0.0,
    ):
        self.files = list(files)
        self.key = key
        self.points = points
        self.augment = augment
        self.seed = seed
        self.epoch = 0
        self.views = views
        self.partial = partial if views is not None else 0.0

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        rng = np.random.default_rng([self.seed, self.epoch, i])
        if self.partial > 0 and self.views[i] and rng.random() < self.partial:
            pts, lab = self.views[i][rng.integers(len(self.views[i]))]
        else:
            with np.load(self.files[i], allow_pickle=False) as z:
                pts = z["points"].astype(np.float32)
                lab = z[self.key].astype(np.int64)
        pts = pts - pts.mean(0)
        if self.points is not None and self.points < len(pts):
            keep = rng.choice(len(pts), size=self.points, replace=False)
            pts, lab = pts[keep], lab[keep]
        if self.augment:
            pts = (pts @ random_rotation(rng).T).astype(np.float32)
        return torch.from_numpy(pts), torch.from_numpy(lab)
