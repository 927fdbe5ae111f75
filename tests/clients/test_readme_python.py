"""The README's Python quickstart, run as it is against a real server (only the ports change)."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import trimesh

from tests.harness import REPO


def _quickstart() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S)
    (block,) = [b for b in blocks if "GraspClient(" in b]
    return block


def test_the_readme_quickstart_runs(tmp_path, start_service):
    s = start_service()
    trimesh.creation.cylinder(radius=35.0, height=90.0, sections=48).export(tmp_path / "mug.obj")
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.08)), 400, seed=0)
    np.save(tmp_path / "cloud.npy", np.asarray(pts))
    # One side of the box (what a camera at -y sees), standing on the table z = 0.
    on_table = np.asarray(pts) + [0.0, 0.0, 0.04]
    np.save(tmp_path / "view.npy", on_table[on_table[:, 1] < 0.0])
    code = _quickstart().replace("127.0.0.1:8000", f"127.0.0.1:{s.port}").replace("127.0.0.1:50051", s.grpc_target)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("builtin (45,) [") and lines[1] == "(4, 400)"
    assert float(lines[2]) >= -0.002  # metres: at most 2 mm into the table
    # Progress over gRPC: fractions in order, ending at 100 %.
    fractions = [int(x.rstrip("%")) for x in lines[3:]]
    assert fractions and fractions == sorted(fractions) and fractions[-1] == 100
    hand = trimesh.load(tmp_path / "hand.obj", process=False)
    assert 100 < np.ptp(hand.vertices, axis=0).max() < 250  # millimetres, like the mesh
