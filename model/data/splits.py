"""Which grasp files a run trains on and which it validates on: a split by object, never by grasp."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError


def data_dirs(data_dir: str | Path | Sequence[str | Path]) -> list[Path]:
    """One data-engine run or several (a training set may pool runs, e.g. a self-training round's
    with the runs before it) as a list of folders."""
    return [Path(data_dir)] if isinstance(data_dir, (str, Path)) else [Path(d) for d in data_dir]


def grasp_files(data_dir: str | Path | Sequence[str | Path], folder: str = "grasps") -> list[Path]:
    """The ``.npz`` grasp files under ``data_dir/folder`` (sorted, run by run), or an error saying
    how to make them. data_dir: one run's folder or several."""
    files = []
    for d in data_dirs(data_dir):
        found = [f for f in sorted(d.glob(f"{folder}/*.npz")) if not f.name.endswith(".tmp.npz")]
        if not found and folder == "grasps":
            raise InputError(f"no grasps found under {d}/grasps (run `graingrasp data make` first)", "data")
        files += found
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
