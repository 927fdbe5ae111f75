"""DCoG energies on tiny cases: values against hand computation, gradients, Drop."""

import numpy as np
import pytest
import torch
import trimesh

from model.dcog.energies import (
    DCF_SCALE,
    DCT_SCALE,
    DIS_SCALE,
    PEN_SCALE,
    drop,
    finger_energy,
    nearest,
    penetration_energy,
    tip_energies,
)
from model.hand.lbs import vertex_normals

D = torch.float64


def test_drop_identity_mean_and_seed():
    x = torch.ones(200_000, dtype=D)
    assert torch.equal(drop(x, 0.0, None), x)
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    a, b = drop(x, 0.2, g1), drop(x, 0.2, g2)
    assert torch.equal(a, b)
    assert (a == 0).double().mean().item() == pytest.approx(0.2, abs=0.005)
    assert a.mean().item() == pytest.approx(1.0, abs=0.01)  # expectation preserved


def _one_finger(tip_pos, normal, contact):
    tips = [torch.zeros(1, 1, 3, dtype=D) for _ in range(5)]
    normals = [torch.tensor([[[0.0, 0.0, 1.0]]], dtype=D) for _ in range(5)]
    tips[1] = torch.tensor([[tip_pos]], dtype=D)
    normals[1] = torch.tensor([[normal]], dtype=D)
    contacts = [None] * 5
    contacts[1] = torch.tensor([contact, [1.0, 1.0, 1.0]], dtype=D)  # a far second point
    return tips, normals, contacts


def test_tip_energies_values():
    tips, normals, contacts = _one_finger([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.01])
    fw = torch.ones(5, dtype=D)
    t = tip_energies(tips, normals, contacts, fw, 0.0, None)
    assert t.dis.item() == pytest.approx(DIS_SCALE * 1e-4)
    assert t.dct.item() == pytest.approx(0.0, abs=1e-12)  # the normal points at the contact
    assert t.tip_sq_dist[0, 1].item() == pytest.approx(1e-4)
    # Normal pointing away: |n - u|^2 = 4.
    tips, normals, contacts = _one_finger([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.01])
    t = tip_energies(tips, normals, contacts, fw, 0.0, None)
    assert t.dct.item() == pytest.approx(DCT_SCALE * 4.0)
    # A finger weight of 0 removes it from E_dis only.
    fw0 = fw.clone()
    fw0[1] = 0
    t0 = tip_energies(tips, normals, contacts, fw0, 0.0, None)
    assert t0.dis.item() == 0.0 and t0.dct.item() == pytest.approx(t.dct.item())


def test_tip_energies_gradcheck():
    rng = torch.Generator().manual_seed(0)
    tips = [torch.randn(2, 4, 3, dtype=D, generator=rng).requires_grad_(True) for _ in range(5)]
    normals = [torch.nn.functional.normalize(torch.randn(2, 4, 3, dtype=D, generator=rng), dim=-1) for _ in range(5)]
    normals = [n.requires_grad_(True) for n in normals]
    contacts = [torch.randn(6, 3, dtype=D, generator=rng) for _ in range(4)] + [None]
    fw = torch.tensor([1.0, 0.5, 0.0, 2.0, 1.0], dtype=D)

    def f(*args):
        t = tip_energies(list(args[:5]), list(args[5:]), contacts, fw, 0.0, None)
        return t.dis + t.dct

    assert torch.autograd.gradcheck(f, (*tips, *normals))


def test_finger_energy_value_and_gradcheck():
    fv = torch.zeros(1, 2, 3, dtype=D)
    n = torch.tensor([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]], dtype=D)
    nn_pts = torch.tensor([[[0.0, 0.0, 0.02], [0.0, 0.0, 0.02]]], dtype=D)
    # first aligned (0), second orthogonal (|n-u|^2 = 2): mean 1
    assert finger_energy(fv, n, nn_pts, 0.0, None).item() == pytest.approx(DCF_SCALE * 1.0)
    x = torch.randn(2, 5, 3, dtype=D).requires_grad_(True)
    nr = torch.nn.functional.normalize(torch.randn(2, 5, 3, dtype=D), dim=-1).requires_grad_(True)
    tgt = torch.randn(2, 5, 3, dtype=D)
    assert torch.autograd.gradcheck(lambda a, b: finger_energy(a, b, tgt, 0.0, None), (x, nr))


def test_nearest_matches_bruteforce():
    q = torch.randn(3, 7, 3, dtype=D)
    t = torch.randn(11, 3, dtype=D)
    ref = ((q[:, :, None] - t[None, None]) ** 2).sum(-1).argmin(-1)
    assert torch.equal(nearest(q, t), ref)


@pytest.fixture
def cube_hand():
    """A 2 cm-radius sphere standing in for a hand: a closed, outward mesh with dense vertices."""
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.02)
    v = torch.as_tensor(m.vertices, dtype=D)[None]
    f = torch.as_tensor(m.faces)
    return v, vertex_normals(v, f)


def _pen(points, v, n):
    pts = torch.as_tensor(points, dtype=D)[None]
    idx = nearest(pts, v[0])
    return penetration_energy(pts, v, n, idx, torch.ones(idx.shape, dtype=torch.bool))


def test_penetration_zero_outside_positive_inside(cube_hand):
    v, n = cube_hand
    far = np.array([[0.1, 0.0, 0.0], [0.0, 0.05, 0.01], [-0.03, -0.03, 0.0]])
    e, k = _pen(far, v, n)
    assert e.item() == 0.0 and k.item() == 0
    inside = np.array([[0.0, 0.0, 0.001], [0.008, 0.005, -0.006]])
    e, k = _pen(inside, v, n)
    assert k.item() == 2
    # Each inside point contributes its squared distance to its nearest vertex (about 2 cm - |p|).
    vv = v[0].numpy()
    d2 = ((inside[:, None] - vv[None]) ** 2).sum(-1).min(1)
    assert e.item() == pytest.approx(PEN_SCALE * d2.sum(), rel=1e-9)
    assert np.sqrt(d2) == pytest.approx(0.02 - np.linalg.norm(inside, axis=1), abs=1.5e-3)


def test_penetration_gradient_pushes_hand_out(cube_hand):
    v, n = cube_hand
    v = v.clone().requires_grad_(True)
    p = torch.tensor([0.01, 0.008, 0.006], dtype=D)
    e, _ = _pen(p[None].numpy(), v, n.detach())
    e.sum().backward()
    # Gradient descent moves the nearest vertex towards the point, i.e. the surface past it.
    g = v.grad[0]
    k = int(torch.argmin(((v[0].detach() - p) ** 2).sum(-1)))
    step = -g[k]
    assert torch.dot(step, p - v[0, k].detach()) > 0
