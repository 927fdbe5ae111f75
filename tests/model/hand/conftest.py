"""Shared fixtures for the hand-model tests: synthetic MANO files (no MANO data) and layers on them."""

from pathlib import Path

import numpy as np
import pytest
import torch

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer

from .mano_fixtures import synthetic_mano_arrays, write_chumpy_pickle, write_plain_pickle


def npz_arrays(arrays: dict) -> dict:
    """The same arrays as an .npz would hold them: J_regressor dense, string entries dropped."""
    out = {}
    for k, v in arrays.items():
        if isinstance(v, str):
            continue
        out[k] = v.toarray() if hasattr(v, "toarray") else np.asarray(v)
    return out


@pytest.fixture(scope="session")
def mano_arrays() -> dict:
    return synthetic_mano_arrays(seed=0)


@pytest.fixture(scope="session")
def mano_files(tmp_path_factory, mano_arrays) -> dict[str, Path]:
    """Each variant in its own folder, named like the official file (smplx reads the side from it)."""
    root = tmp_path_factory.mktemp("mano")
    for sub in ("plain", "chumpy", "npz"):
        (root / sub).mkdir()
    plain = write_plain_pickle(root / "plain" / "MANO_RIGHT.pkl", mano_arrays)
    chumpy = write_chumpy_pickle(root / "chumpy" / "MANO_RIGHT.pkl", mano_arrays)
    npz = root / "npz" / "MANO_RIGHT.npz"
    np.savez(npz, **npz_arrays(mano_arrays))
    return {"plain": plain, "chumpy": chumpy, "npz": npz}


@pytest.fixture(scope="session")
def layer64(mano_files) -> HandLayer:
    return HandLayer(load_hand_asset(mano_files["plain"]), dtype=torch.float64)
