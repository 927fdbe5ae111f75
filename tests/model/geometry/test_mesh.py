"""Mesh normals and volume, numpy and torch alike, on real meshes with known answers."""

import numpy as np
import pytest
import torch
import trimesh

from model.geometry.mesh import (
    face_areas,
    face_normals,
    face_normals_torch,
    signed_volume,
    signed_volume_torch,
    vertex_normals,
    vertex_normals_torch,
)


@pytest.fixture(scope="module")
def box():
    return trimesh.creation.box((0.06, 0.04, 0.1))


def test_a_box_far_from_the_origin(box):
    v, f = np.asarray(box.vertices) + [1e3, -2e3, 5e2], np.asarray(box.faces)
    assert signed_volume(v, f) == pytest.approx(0.06 * 0.04 * 0.1, rel=1e-6)
    assert signed_volume(v, f[:, ::-1]) == pytest.approx(-0.06 * 0.04 * 0.1, rel=1e-6)
    assert face_areas(v, f).sum() == pytest.approx(2 * (0.06 * 0.04 + 0.06 * 0.1 + 0.04 * 0.1), rel=1e-6)
    n = face_normals(v, f)
    centres = v[f].mean(1) - v.mean(0)
    assert np.allclose(np.linalg.norm(n, axis=1), 1) and (np.einsum("fk,fk->f", n, centres) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(face_normals(v, f, unit=False), axis=1), 2 * face_areas(v, f))
    # A corner's normal points out along its diagonal.
    vn = vertex_normals(v, f)
    corner = v - v.mean(0)
    assert (np.einsum("vk,vk->v", vn, corner) > 0.5 * np.linalg.norm(corner, axis=1)).all()


def test_a_face_without_area_has_a_zero_normal():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 1, 2], [0, 1, 3]])
    n = face_normals(v, f)
    assert (n[0] == 0).all() and np.allclose(n[1], [0, 0, 1])
    assert (vertex_normals(v, f)[2] == 0).all()  # only the flat face touches vertex 2


def test_torch_twins_agree_and_carry_gradients():
    sphere = trimesh.creation.icosphere(2, radius=0.05)
    v = np.asarray(sphere.vertices)
    f = np.asarray(sphere.faces)
    vt = torch.tensor(np.stack([v, 2 * v + 0.3]), requires_grad=True)
    ft = torch.as_tensor(f)
    np.testing.assert_allclose(face_normals_torch(vt, ft)[0].detach().numpy(), face_normals(v, f), atol=1e-12)
    np.testing.assert_allclose(vertex_normals_torch(vt, ft)[1].detach().numpy(), vertex_normals(v, f), atol=1e-12)
    vol = signed_volume_torch(vt, ft)
    np.testing.assert_allclose(vol.detach().numpy(), [signed_volume(v, f), 8 * signed_volume(v, f)], rtol=1e-12)
    assert vol[0].item() == pytest.approx(sphere.volume, rel=1e-9)
    vol.sum().backward()
    assert vt.grad is not None and torch.isfinite(vt.grad).all() and vt.grad.abs().sum() > 0
