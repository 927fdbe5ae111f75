"""The CVAE network and its loss terms on tiny inputs."""

import pytest
import torch
import torch.nn.functional as F

from model.cvae.losses import class_weights, cvae_loss, dice_loss, kl_loss
from model.cvae.network import ContactCVAE, CVAEConfig

SMALL = CVAEConfig(
    point_dims=(16, 32), global_dims=(32,), emb_dim=4, encoder_dims=(32, 32), latent=8, decoder_dims=(32, 16)
)


def test_shapes_and_sampling():
    torch.manual_seed(0)
    net = ContactCVAE(SMALL)
    xyz = torch.randn(2, 300, 3) * 0.05
    lab = torch.randint(0, 6, (2, 300))
    out = net(xyz, lab)
    assert out.logits.shape == (2, 6, 300) and out.mu.shape == (2, 8) and out.logvar.shape == (2, 8)
    net.eval()
    s = net.sample(xyz[0], n_samples=4, generator=torch.Generator().manual_seed(1))
    assert s.shape == (4, 300) and s.dtype == torch.int64 and s.min() >= 0 and s.max() <= 5


def test_sampling_deterministic_under_seed_and_diverse_across_z():
    torch.manual_seed(0)
    net = ContactCVAE(SMALL).eval()
    xyz = torch.randn(500, 3) * 0.05
    a = net.sample(xyz, 3, torch.Generator().manual_seed(5))
    b = net.sample(xyz, 3, torch.Generator().manual_seed(5))
    assert torch.equal(a, b)
    # different z give different logits (the maps may coincide for an untrained net's argmax)
    feats = net.features(xyz[None])
    l1 = net.decode(feats, torch.zeros(1, 8))
    l2 = net.decode(feats, torch.ones(1, 8))
    assert not torch.allclose(l1, l2)


def test_the_sampling_temperature_scales_z():
    torch.manual_seed(0)
    net = ContactCVAE(SMALL).eval()
    xyz = torch.randn(400, 3) * 0.05

    def g() -> torch.Generator:
        return torch.Generator().manual_seed(3)

    feats = net.features(xyz[None]).expand(2, -1, -1)
    z = torch.randn(2, 8, generator=g())
    # z ~ N(0, t² I): the same draw, scaled; t = 0 is the prior's mode for every sample.
    torch.testing.assert_close(net.sample_logits(xyz, 2, g(), temperature=1.5), net.decode(feats, 1.5 * z))
    torch.testing.assert_close(net.sample_logits(xyz, 2, g()), net.decode(feats, z))
    cold = net.sample(xyz, 3, g(), temperature=0.0)
    assert torch.equal(cold[0], cold[1]) and torch.equal(cold[1], cold[2])


def test_dice_zero_for_perfect_and_high_for_wrong():
    lab = torch.tensor([[0, 1, 2, 3, 4, 5, 0, 0]])
    perfect = F.one_hot(lab, 6).permute(0, 2, 1).float() * 100
    assert dice_loss(perfect, lab).item() == pytest.approx(0.0, abs=1e-6)
    wrong = F.one_hot((lab + 1) % 6, 6).permute(0, 2, 1).float() * 100
    assert dice_loss(wrong, lab).item() > 0.6  # smoothing eps=1 keeps tiny classes off 1.0


def test_kl_zero_for_standard_normal_and_positive_otherwise():
    assert kl_loss(torch.zeros(3, 8), torch.zeros(3, 8)).item() == pytest.approx(0.0)
    mu = torch.ones(1, 2)
    assert kl_loss(mu, torch.zeros(1, 2)).item() == pytest.approx(1.0)  # 0.5 * sum(mu^2)


def test_total_loss_weights_and_class_weights():
    lab = torch.tensor([[0, 0, 0, 0, 1, 2]])
    w = class_weights(lab)
    assert w[0] < w[1] and w.mean().item() == pytest.approx(1.0)
    # Inverse frequency to the power 0.7 (counts smoothed by 1): none 5, thumb 2, ring 1.
    assert (w[1] / w[0]).item() == pytest.approx((5 / 2) ** 0.7) and (w[4] / w[1]).item() == pytest.approx(2**0.7)
    logits = torch.randn(1, 6, 6)
    t = cvae_loss(logits, lab, torch.zeros(1, 4), torch.zeros(1, 4), w)
    assert t.cross.item() == pytest.approx(F.cross_entropy(logits, lab, weight=w).item())
    assert t.total.item() == pytest.approx(0.5 * t.cross.item() + 0.9 * t.dice.item() + 0.01 * t.kl.item())


def test_a_few_steps_fit_a_fixed_map():
    """Overfitting one cloud proves gradients reach every part."""
    torch.manual_seed(0)
    net = ContactCVAE(SMALL)
    xyz = torch.randn(1, 200, 3) * 0.05
    lab = (xyz[0, :, 0] > 0.03).long()[None] * 3
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    first = None
    for _ in range(60):
        out = net(xyz, lab, torch.Generator().manual_seed(0))
        loss = cvae_loss(out.logits, lab, out.mu, out.logvar).total
        first = loss.item() if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < 0.5 * first


def test_canonical_frame_makes_maps_independent_of_the_pose():
    from model.cvae.network import canonical_rotation
    from model.objects import random_rotation

    torch.manual_seed(0)
    x = torch.randn(1, 400, 3) * torch.tensor([0.05, 0.03, 0.01])
    x = x + torch.tensor([3.0, 2.0, 8.0]) * x**2  # skewed along every axis: third moments fix the signs
    R = canonical_rotation(x)[0]
    assert torch.allclose(R @ R.T, torch.eye(3), atol=1e-5) and torch.linalg.det(R) > 0
    net = ContactCVAE(SMALL).eval()
    for seed in range(3):
        Q = torch.tensor(random_rotation(seed), dtype=torch.float32)
        a = net.sample(x[0], 2, torch.Generator().manual_seed(5))
        b = net.sample(x[0] @ Q.T + 0.2, 2, torch.Generator().manual_seed(5))
        assert torch.equal(a, b)
    plain = ContactCVAE(CVAEConfig(**{**SMALL.__dict__, "canonical": False})).eval()
    Q = torch.tensor(random_rotation(0), dtype=torch.float32)
    assert not torch.allclose(plain.features(x), plain.features(x @ Q.T))
