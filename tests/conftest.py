"""Shared test helpers: the project's own command line and free ports."""

import os
import subprocess

import numpy as np
import pytest
import trimesh

from tests.harness import REPO, free_port, graingrasp_cmd


def run_cli(*args: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run(
        graingrasp_cmd() + list(args), capture_output=True, text=True, timeout=timeout, env=full_env, cwd=REPO
    )


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture(scope="session")
def box_cloud() -> np.ndarray:
    """(500, 3) float64 metres: the surface of a 6 x 5 x 8 cm box, a graspable real object."""
    mesh = trimesh.creation.box((0.06, 0.05, 0.08))
    pts, _ = trimesh.sample.sample_surface(mesh, 500, seed=0)
    return np.asarray(pts, dtype=np.float64)


@pytest.fixture(scope="session")
def box_stl() -> bytes:
    """The same box as an STL file, in millimetres."""
    return trimesh.creation.box((60.0, 50.0, 80.0)).export(file_type="stl")
