"""Shared fixtures for the evaluation tests: the built-in hand at rest and objects placed against it.

The rest hand points its fingers along +x with the palm facing -z; gravity in the protocol is +y,
so an object under the palm that nothing grips slides or falls along +y.
"""

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from model.evaluation import EvaluationConfig
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer

#: The built-in hand's palm has a flat patch at z = -1.5 cm, exactly on a plane of voxel centres
#: (they sit at multiples of the pitch); a point on a surface is neither inside nor outside, so the
#: test hand is moved off that lattice.
HAND_OFFSET_M = (0.0012, -0.0007, 0.0013)
#: The free fall of an unheld object in the protocol's 35 steps, as pybullet integrates it (cm).
FREE_FALL_CM = 10.684157


@pytest.fixture(scope="session")
def vhacd_cache(tmp_path_factory) -> Path:
    """One V-HACD cache for the session, so each object is decomposed once."""
    return tmp_path_factory.mktemp("vhacd")


@pytest.fixture(scope="session")
def config(vhacd_cache) -> EvaluationConfig:
    return EvaluationConfig(cache_dir=vhacd_cache)


@pytest.fixture(scope="session")
def hand() -> tuple[np.ndarray, np.ndarray]:
    """The built-in hand at rest, moved by HAND_OFFSET_M: ((V, 3) float64 metres, (F, 3) int64)."""
    asset = load_hand_asset("builtin")
    out = HandLayer(asset, dtype=torch.float64)(hand_pose=torch.zeros(1, 45), transl=torch.tensor([HAND_OFFSET_M]))
    return out.vertices[0].numpy().copy(), np.asarray(asset.faces, dtype=np.int64)


def palm_box(hand_vertices: np.ndarray, gap_m: float, size=(0.08, 0.08, 0.04)) -> trimesh.Trimesh:
    """A box under the palm whose top face is gap_m below the hand's lowest point (negative: the
    hand is pushed that far into it)."""
    box = trimesh.creation.box(size)
    zmin = float(hand_vertices[:, 2].min())
    box.apply_translation((0.06, 0.0, zmin - gap_m - size[2] / 2))
    return box


def plates(half_gap_m: float, thickness_m: float = 0.01, size_m: float = 0.08) -> trimesh.Trimesh:
    """Two static plates facing each other across x = 0, their inner faces at x = ±half_gap_m, as
    one mesh (a stand-in "hand" that pinches)."""
    parts = []
    for s in (-1, 1):
        p = trimesh.creation.box((thickness_m, size_m, size_m))
        p.apply_translation((s * (half_gap_m + thickness_m / 2), 0, 0))
        parts.append(p)
    return trimesh.util.concatenate(parts)


def double_sided(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """ObMan-style double-sided copy: the vertices stored twice, the second copy wound backwards."""
    v = np.concatenate([mesh.vertices, mesh.vertices])
    f = np.concatenate([mesh.faces, mesh.faces[:, ::-1] + len(mesh.vertices)])
    return v, f
