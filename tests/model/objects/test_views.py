"""What a camera sees of a mesh, and the mesh resting on a table."""

import numpy as np
import trimesh

from model.objects.views import camera_view, resting_on_table, visible_mask


def test_a_camera_sees_the_near_side_of_a_box():
    box = trimesh.creation.box((0.08, 0.08, 0.08))
    view = camera_view(box, 2000, seed=0, camera=np.array([0.5, 0.0, 0.0]))
    # Seen along -x from +x: only the +x face (x = 0.04) is in view.
    assert np.allclose(view.points[:, 0], 0.04, atol=1e-6)
    assert 0.12 < view.visible_fraction < 0.22  # one face of six, a little less at grazing angles
    corner = camera_view(box, 2000, seed=0, camera=np.array([0.4, 0.4, 0.4]))
    assert 0.4 < corner.visible_fraction < 0.55 and (corner.points.min(0) >= -0.04 - 1e-9).all()
    assert (corner.points.max(1) > 0.04 - 1e-6).all()  # every point on one of the three near faces


def test_noise_runs_along_the_ray_and_outliers_are_flagged():
    sphere = trimesh.creation.icosphere(3, radius=0.04)
    cam = np.array([0.0, 0.0, 0.4])
    clean = camera_view(sphere, 1000, seed=3, camera=cam)
    noisy = camera_view(sphere, 1000, seed=3, camera=cam, noise_m=(0.002, 0.002), outlier_fraction=0.05)
    good = ~noisy.outliers
    assert noisy.outliers.sum() == 50
    ray = (clean.points - cam) / np.linalg.norm(clean.points - cam, axis=1, keepdims=True)
    d = noisy.points - clean.points
    along = (d * ray).sum(1)
    assert 0.0015 < along[good].std() < 0.0025  # 2 mm along the ray
    assert np.abs(d[good] - along[good, None] * ray[good]).max() < 1e-9  # and nothing across it
    assert (np.abs(noisy.points[~good]) <= 0.08 + 1e-9).all()  # strays inside twice the box


def test_hidden_point_removal_keeps_what_faces_the_camera():
    sphere = trimesh.creation.icosphere(3, radius=0.05)
    v = np.asarray(sphere.vertices)
    seen = visible_mask(v, np.array([0.0, 0.0, 1.0]))
    assert (v[seen][:, 2] > -0.01).all() and seen[v[:, 2] > 0.02].mean() > 0.95


def test_resting_on_a_table_puts_the_lowest_point_at_zero():
    mesh = trimesh.creation.box((0.15, 0.03, 0.06))
    mesh.apply_transform(trimesh.transformations.rotation_matrix(0.7, [1, 1, 0]))
    rest = resting_on_table(mesh)
    assert abs(rest.bounds[0, 2]) < 1e-9 and abs(rest.bounds[:, :2].mean(0)).max() < 1e-9
    assert abs(rest.extents[2] - 0.03) < 1e-6  # it lies on its largest face
