"""Training examples for the CVAE: the data engine's kept grasps (``grasps/*.npz``).

Each example is a cloud (N, 3) float32 in metres, centred here at its centroid, and its labels
(N,) int64. Training applies a random rotation about the centroid (the engine already posed the
objects at random; this adds more views of each). A split by object id keeps validation objects
out of training.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from ..errors import InputError


def grasp_files(data_dir: str | Path) -> list[Path]:
    files = sorted(Path(data_dir).glob("grasps/*.npz"))
    if not files:
        raise InputError(f"no grasps found under {data_dir}/grasps (run `graingrasp data make` first)", "data")
    return files


def object_of(path: Path) -> str:
    with np.load(path, allow_pickle=False) as z:
        return str(z["object_id"])


def split_by_object(files: list[Path], val_fraction: float = 0.1) -> tuple[list[Path], list[Path]]:
    """Deterministic split: an object's grasps all go to validation or all to training."""
    train, val = [], []
    for f in files:
        h = int.from_bytes(hashlib.sha256(object_of(f).encode()).digest()[:4], "little") / 2**32
        (val if h < val_fraction else train).append(f)
    return train, val


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class ContactMapDataset(Dataset):
    """files: grasp .npz paths; augment: random rotations (training); seed: augmentation seed."""

    def __init__(self, files: list[Path], augment: bool = False, seed: int = 0):
        self.files = list(files)
        self.augment = augment
        self.seed = seed
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        with np.load(self.files[i], allow_pickle=False) as z:
            pts = z["points"].astype(np.float32)
            lab = z["labels"].astype(np.int64)
        pts = pts - pts.mean(0)
        if self.augment:
            rng = np.random.default_rng([self.seed, self.epoch, i])
            pts = (pts @ _rotation(rng).T).astype(np.float32)
        return torch.from_numpy(pts), torch.from_numpy(lab)
