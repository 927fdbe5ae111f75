"""Which grasp files a run trains on and which it validates on: a split by object, never by grasp."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..errors import InputError


def grasp_files(data_dir: str | Path, folder: str = "grasps") -> list[Path]:
    """The ``.npz`` grasp files under ``data_dir/folder`` (sorted), or an error saying how to make them."""
    files = sorted(Path(data_dir).glob(f"{folder}/*.npz"))
    files = [f for f in files if not f.name.endswith(".tmp.npz")]
    if not files and folder == "grasps":
        raise InputError(f"no grasps found under {data_dir}/grasps (run `graingrasp data make` first)", "data")
    return files


def object_of(path: Path) -> str:
    with np.load(path, allow_pickle=False) as z:
        return str(z["object_id"])


def is_validation_object(object_id: str, val_fraction: float) -> bool:
    """A stable hash of the id decides, so every run and every model agrees on the split."""
    return int.from_bytes(hashlib.sha256(object_id.encode()).digest()[:4], "little") / 2**32 < val_fraction


def split_by_object(files: list[Path], val_fraction: float = 0.1) -> tuple[list[Path], list[Path]]:
    """Deterministic split: an object's grasps all go to validation or all to training."""
    train, val = [], []
    for f in files:
        (val if is_validation_object(object_of(f), val_fraction) else train).append(f)
    return train, val
