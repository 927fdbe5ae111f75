"""DCoG energies on tiny cases: values against hand computation, gradients, Drop."""

import numpy as np
import pytest
import torch
import trimesh

from model.dcog.config import PAPER_NET_WEIGHT, EnergyWeights
from model.dcog.energies import (
    DCF_SCALE,
    DCT_SCALE,
    DIS_SCALE,
    PEN_SCALE,
    TERMS,
    Energies,
    drop,
    finger_energy,
    nearest,
    penetration_energy,
    tip_energies,
    total_energy,
)
from model.geometry.mesh import vertex_normals_torch

D = torch.float64


def test_drop_identity_mean_and_seed():
    x = torch.ones(200_000, dtype=D)
    assert torch.equal(drop(x, 0.0, None), x) and torch.equal(drop(x, 0.2, None), x)
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    a = drop(x, 0.2, torch.rand(x.shape, generator=g1, dtype=D))
    b = drop(x, 0.2, torch.rand(x.shape, generator=g2, dtype=D))
    assert torch.equal(a, b)
    assert (a == 0).double().mean().item() == pytest.approx(0.2, abs=0.005)
    assert a.mean().item() == pytest.approx(1.0, abs=0.01)  # expectation preserved


def _padded(tips, normals, contacts):
    """Lists per finger -> the padded batch tip_energies takes."""
    T = max(t.shape[1] for t in tips)
    B = tips[0].shape[0]
    tv = torch.zeros(B, 5, T, 3, dtype=D)
    tn = torch.zeros(B, 5, T, 3, dtype=D)
    tm = torch.zeros(5, T, dtype=torch.bool)
    for c, (t, n) in enumerate(zip(tips, normals, strict=True)):
        tv[:, c, : t.shape[1]], tn[:, c, : t.shape[1]], tm[c, : t.shape[1]] = t, n, True
    K = max([len(o) for o in contacts if o is not None] + [1])
    cp = torch.full((5, K, 3), 1e3, dtype=D)
    cm = torch.zeros(5, K, dtype=torch.bool)
    for c, o in enumerate(contacts):
        if o is not None:
            cp[c, : len(o)], cm[c, : len(o)] = o, True
    return tv, tn, tm, cp, cm


def _reference(tips, normals, contacts, fw):
    """E_dis and E_dct finger by finger, written out as the formula reads."""
    dis = dct = 0.0
    for c, (t, n, o) in enumerate(zip(tips, normals, contacts, strict=True)):
        if o is None:
            continue
        d2 = ((t[:, :, None] - o[None, None]) ** 2).sum(-1)
        k = d2.argmin(-1)
        nn = o[k]
        dis = dis + fw[c] * ((nn - t) ** 2).sum(-1).mean(1)
        u = (nn - t) / (nn - t).norm(dim=-1, keepdim=True)
        dct = dct + ((n - u) ** 2).sum(-1).mean(1)
    return DIS_SCALE * dis, DCT_SCALE * dct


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
    t = tip_energies(*_padded(tips, normals, contacts), fw, 0.0)
    assert t.dis.item() == pytest.approx(DIS_SCALE * 1e-4)
    assert t.dct.item() == pytest.approx(0.0, abs=1e-12)  # the normal points at the contact
    assert t.tip_sq_dist[0, 1].item() == pytest.approx(1e-4)
    # Normal pointing away: |n - u|^2 = 4.
    tips, normals, contacts = _one_finger([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.01])
    t = tip_energies(*_padded(tips, normals, contacts), fw, 0.0)
    assert t.dct.item() == pytest.approx(DCT_SCALE * 4.0)
    # A finger weight of 0 removes it from E_dis only.
    fw0 = fw.clone()
    fw0[1] = 0
    t0 = tip_energies(*_padded(tips, normals, contacts), fw0, 0.0)
    assert t0.dis.item() == 0.0 and t0.dct.item() == pytest.approx(t.dct.item())


def test_tip_energies_match_the_per_finger_formula_with_ragged_regions():
    rng = torch.Generator().manual_seed(1)
    sizes, counts = (4, 2, 5, 3, 1), (6, 0, 3, 9, 2)
    tips = [torch.randn(3, m, 3, dtype=D, generator=rng) * 0.05 for m in sizes]
    normals = [torch.nn.functional.normalize(torch.randn(3, m, 3, dtype=D, generator=rng), dim=-1) for m in sizes]
    contacts = [torch.randn(k, 3, dtype=D, generator=rng) * 0.05 if k else None for k in counts]
    fw = torch.tensor([1.0, 0.5, 0.0, 2.0, 1.0], dtype=D)
    t = tip_energies(*_padded(tips, normals, contacts), fw, 0.0)
    dis, dct = _reference(tips, normals, contacts, fw)
    assert torch.allclose(t.dis, dis) and torch.allclose(t.dct, dct)
    assert torch.all(t.tip_sq_dist[:, 1] == 0)  # the finger without contacts


def test_tip_energies_gradcheck():
    rng = torch.Generator().manual_seed(0)
    tv = torch.randn(2, 5, 4, 3, dtype=D, generator=rng).requires_grad_(True)
    tn = torch.nn.functional.normalize(torch.randn(2, 5, 4, 3, dtype=D, generator=rng), dim=-1).requires_grad_(True)
    mask = torch.ones(5, 4, dtype=torch.bool)
    mask[2, 3] = False
    cp = torch.randn(5, 6, 3, dtype=D, generator=rng)
    cm = torch.ones(5, 6, dtype=torch.bool)
    cm[4] = False
    fw = torch.tensor([1.0, 0.5, 0.0, 2.0, 1.0], dtype=D)

    def f(a, b):
        t = tip_energies(a, b, mask, cp, cm, fw, 0.0)
        return t.dis + t.dct

    assert torch.autograd.gradcheck(f, (tv, tn))


def test_total_energy_is_the_papers_schedule():
    """E = i·λ_dis·E_dis + (i_s − i + 1)·λ_dc·(λ_dct·E_dct + λ_dcf·E_dcf) + λ_net·E_net + λ_pen·E_pen
    + λ_limit·E_limit + λ_scene·E_scene, written out with the paper's λ values (and ours)."""
    vals = {k: torch.tensor([0.3 + j, 2.0 * j], dtype=D) for j, k in enumerate(TERMS)}
    e = Energies(**vals, inside=torch.zeros(2), tip_sq_dist=torch.zeros(2, 5))
    assert EnergyWeights().net == 0.0  # E_net is off by default (it did not pay on the benchmark)
    w = EnergyWeights(net=PAPER_NET_WEIGHT)
    assert (w.dis, w.dct, w.dcf, w.dc, w.net, w.pen) == (0.5, 0.8, 0.6, 1.0, 0.6, 10.0)
    for i in (1, 150, 300):
        want = (
            i * 0.5 * vals["dis"]
            + (300 - i + 1) * 1.0 * (0.8 * vals["dct"] + 0.6 * vals["dcf"])
            + 0.6 * vals["net"]
            + 10.0 * vals["pen"]
            + 10.0 * vals["limit"]
            + 10.0 * vals["scene"]
        )
        assert torch.allclose(total_energy(e, w, i, 300), want)
    no_dc = EnergyWeights(dc=0.0, net=PAPER_NET_WEIGHT)
    assert torch.allclose(
        total_energy(e, no_dc, 1, 300), total_energy(e, w, 1, 300) - 300 * (0.8 * vals["dct"] + 0.6 * vals["dcf"])
    )


def test_finger_energy_value_and_gradcheck():
    fv = torch.zeros(1, 2, 3, dtype=D)
    n = torch.tensor([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]], dtype=D)
    nn_pts = torch.tensor([[[0.0, 0.0, 0.02], [0.0, 0.0, 0.02]]], dtype=D)
    # first aligned (0), second orthogonal (|n-u|^2 = 2): mean 1
    assert finger_energy(fv, n, nn_pts, 0.0).item() == pytest.approx(DCF_SCALE * 1.0)
    x = torch.randn(2, 5, 3, dtype=D).requires_grad_(True)
    nr = torch.nn.functional.normalize(torch.randn(2, 5, 3, dtype=D), dim=-1).requires_grad_(True)
    tgt = torch.randn(2, 5, 3, dtype=D)
    assert torch.autograd.gradcheck(lambda a, b: finger_energy(a, b, tgt, 0.0), (x, nr))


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
    return v, vertex_normals_torch(v, f)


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
