"""The grasp classifier: shapes, the hand/object embedding, and E_net's gradient into the hand."""

import torch
import torch.nn.functional as F

from model.classifier.network import ClassifierConfig, GraspClassifier, cross_distances, net_energy

SMALL = ClassifierConfig(point_dims=(16, 32), head_dims=(16,))


def test_shapes_and_shared_object():
    torch.manual_seed(0)
    net = GraspClassifier(SMALL)
    hand, obj = torch.randn(3, 50, 3), torch.randn(80, 3)
    assert net(hand, obj).shape == (3,)
    assert torch.allclose(net(hand, obj), net(hand, obj.expand(3, -1, -1)))


def test_embedding_tells_hand_from_object():
    torch.manual_seed(0)
    net = GraspClassifier(SMALL)
    a, b = torch.randn(1, 40, 3), torch.randn(1, 40, 3)
    assert not torch.allclose(net(a, b[0]), net(b, a[0]))


def test_net_energy_is_minus_log_p_and_moves_the_hand():
    torch.manual_seed(0)
    net = GraspClassifier(SMALL)
    v = torch.randn(2, 100, 3, requires_grad=True)
    o = torch.randn(200, 3)
    hi, oi = torch.arange(0, 100, 2), torch.arange(0, 200, 4)
    term = net_energy(net, hi, oi)
    assert torch.equal(term.hand_ids, hi)
    e = term(v[:, hi], o)
    p = torch.sigmoid(net(v[:, hi], o[oi]))
    assert torch.allclose(e, -torch.log(p), atol=1e-6)
    e.sum().backward()
    assert v.grad[:, hi].abs().sum() > 0 and v.grad[:, 1::2].abs().sum() == 0
    assert not any(q.requires_grad for q in net.parameters())
    assert torch.allclose(F.softplus(torch.tensor(0.0)), torch.log(torch.tensor(2.0)))


def test_cross_distance_feature_sees_contact():
    """Moving the hand away from the object changes the distance channel, hence the output."""
    torch.manual_seed(0)
    net = GraspClassifier(SMALL)
    hand, obj = torch.randn(1, 30, 3) * 0.02, torch.randn(60, 3) * 0.02
    assert net.first.in_channels == 4
    far = net(hand + torch.tensor([0.0, 0.0, 0.05]), obj - obj.mean(0))
    # A pure translation of both sets together leaves distances alone but moves positions: a
    # network of positions only could not separate these two cases as cleanly.
    assert not torch.allclose(net(hand, obj), far)
    plain = GraspClassifier(ClassifierConfig(point_dims=(16, 32), head_dims=(16,), cross_distance=False))
    assert plain.first.in_channels == 3


def test_cross_distances_equal_the_minimum_of_cdist_with_its_gradient():
    g = torch.Generator().manual_seed(0)
    a = torch.randn(3, 40, 3, generator=g, dtype=torch.float64, requires_grad=True)
    b = torch.randn(3, 70, 3, generator=g, dtype=torch.float64, requires_grad=True)
    da, db = cross_distances(a, b)
    d = torch.cdist(a, b)
    ra, rb = d.min(2).values, d.min(1).values
    torch.testing.assert_close(da, ra, rtol=0, atol=1e-12)
    torch.testing.assert_close(db, rb, rtol=0, atol=1e-12)
    wa, wb = torch.randn(3, 40, generator=g, dtype=torch.float64), torch.randn(3, 70, generator=g, dtype=torch.float64)
    got = torch.autograd.grad((da * wa).sum() + (db * wb).sum(), (a, b))
    want = torch.autograd.grad((ra * wa).sum() + (rb * wb).sum(), (a, b))
    for x, y in zip(got, want, strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=1e-12)
