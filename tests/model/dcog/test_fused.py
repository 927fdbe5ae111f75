"""The fused contact terms against the plain energies: same values, same gradients into the hand."""

import pytest
import torch

from model.dcog.energies import finger_energy, penetration_energy, tip_energies
from model.dcog.fused import contact_energies

D = torch.float64


def _case(seed: int, B: int = 3, S: int = 120, T: int = 7, K: int = 9, M: int = 15, P: int = 40):
    g = torch.Generator().manual_seed(seed)
    v = torch.randn(B, S, 3, generator=g, dtype=D) * 0.05
    n = torch.nn.functional.normalize(torch.randn(B, S, 3, generator=g, dtype=D), dim=-1)
    tip_idx = torch.randint(0, S, (5, T), generator=g)
    tip_mask = torch.ones(5, T, dtype=torch.bool)
    tip_mask[1, 4:] = False  # a shorter region, padded
    tip_mask[3, 2:] = False
    contacts = torch.full((5, K, 3), 1e3, dtype=D)
    contact_mask = torch.zeros(5, K, dtype=torch.bool)
    for c, k in enumerate((K, 3, 0, 5, 1)):  # the middle finger's class is empty
        contacts[c, :k] = torch.randn(k, 3, generator=g, dtype=D) * 0.05
        contact_mask[c, :k] = True
    finger_weights = torch.tensor([1.0, 2.0, 1.0, 0.5, 0.0], dtype=D)
    finger_idx = torch.randperm(S, generator=g)[:M]
    dcf_targets = torch.randn(B, M, 3, generator=g, dtype=D) * 0.05
    pen_nearest = torch.randint(0, S, (B, P), generator=g)
    jitter = torch.randn(B, P, 3, generator=g, dtype=D) * 0.004
    pen_points = v.gather(1, pen_nearest[..., None].expand(-1, -1, 3)) + jitter
    pen_valid = torch.rand(B, P, generator=g) > 0.2
    u = torch.rand(B, 10 * T + M, generator=g, dtype=D)
    return (
        v,
        n,
        tip_idx,
        tip_mask,
        contacts,
        contact_mask,
        finger_weights,
        finger_idx,
        dcf_targets,
        pen_points,
        pen_nearest,
        pen_valid,
        u,
    )


def _plain(
    v,
    n,
    tip_idx,
    tip_mask,
    contacts,
    contact_mask,
    fw,
    finger_idx,
    dcf_targets,
    pen_points,
    pen_nearest,
    pen_valid,
    p,
    u,
):
    B, T = v.shape[0], tip_idx.shape[1]
    u_tip = None if u is None else u[:, : 10 * T].reshape(B, 2, 5, T).transpose(0, 1)
    u_dcf = None if u is None else u[:, 10 * T :]
    tips = tip_energies(v[:, tip_idx], n[:, tip_idx], tip_mask, contacts, contact_mask, fw, p, u_tip)
    dcf = finger_energy(v[:, finger_idx], n[:, finger_idx], dcf_targets, p, u_dcf)
    pen, inside = penetration_energy(pen_points, v, n, pen_nearest, pen_valid)
    return tips.dis, tips.dct, dcf, pen, inside, tips.tip_sq_dist


@pytest.mark.parametrize("seed,p", [(0, 0.2), (1, 0.0), (2, 0.5)])
def test_values_and_gradients_match_the_plain_energies(seed, p):
    *args, u = _case(seed)
    u = u if p > 0 else None
    weights = torch.tensor([[0.7], [1.3], [0.4], [2.1]], dtype=D) * torch.linspace(0.5, 1.5, args[0].shape[0], dtype=D)
    grads = []
    outs = []
    for f in (contact_energies, _plain):
        v = args[0].clone().requires_grad_(True)
        n = args[1].clone().requires_grad_(True)
        out = f(v, n, *args[2:], p, u)
        (torch.stack(out[:4]) * weights).sum().backward()
        outs.append(out)
        grads.append((v.grad, n.grad))
    fused, plain = outs
    for a, b in zip(fused, plain, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
    assert plain[3].abs().sum() > 0 and (plain[4] > 0).all()  # E_pen has points inside
    assert (plain[0] > 0).all() and (plain[2] > 0).all()
    torch.testing.assert_close(grads[0][0], grads[1][0], rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(grads[0][1], grads[1][1], rtol=1e-9, atol=1e-12)
    assert grads[0][0].abs().sum() > 0 and grads[0][1].abs().sum() > 0


def test_gradcheck():
    *args, u = _case(3, B=2, S=40, T=4, K=5, M=6, P=10)
    v, n = args[0].clone().requires_grad_(True), args[1].clone().requires_grad_(True)

    def f(v, n):
        return contact_energies(v, n, *args[2:], 0.2, u)[:4]

    assert torch.autograd.gradcheck(f, (v, n))
