"""Statistical outlier removal: a clean surface keeps every point, stray points go."""

import numpy as np
import trimesh

from model.geometry.outliers import outlier_mask


def test_a_clean_surface_keeps_every_point_and_strays_go():
    for mesh in (trimesh.creation.box((0.09, 0.05, 0.03)), trimesh.creation.cylinder(0.02, 0.15)):
        pts = np.asarray(trimesh.sample.sample_surface(mesh, 3000, seed=1)[0])
        assert not outlier_mask(pts).any()
        rng = np.random.default_rng(0)
        lo, hi = mesh.bounds
        strays = (lo + hi) / 2 + (rng.random((150, 3)) - 0.5) * 2 * (hi - lo)  # 5 % inside twice the box
        mask = outlier_mask(np.concatenate([pts, strays]))
        assert not mask[:3000].any() and mask[3000:].mean() > 0.7  # strays that land on the surface stay
        assert not outlier_mask(pts * 1000.0).any()  # the same in millimetres: no unit in the rule


def test_a_tiny_cloud_is_left_as_it_is():
    assert not outlier_mask(np.random.default_rng(0).random((5, 3))).any()
