"""The capsule model of the hand: silent on a clean curl, loud on fingers spread into each other."""

import numpy as np
import pytest
import torch

from model.hand import HandLayer, load_hand_asset
from model.hand.collision import capsule_overlap, hand_capsules, segment_distance
from model.hand.limits import angle_frames, from_anatomical
from model.hand.topology import FINGER_JOINTS


@pytest.fixture(scope="module")
def hand():
    asset = load_hand_asset("builtin")
    return asset, HandLayer(asset), hand_capsules(asset)


def _pose(asset, flexion=0.0, spread=0.0):
    a = torch.zeros(1, 15, 3)
    for f, joints in FINGER_JOINTS.items():
        for j in joints:
            a[0, j - 1, 0] = flexion
        if f != "middle":
            a[0, joints[0] - 1, 1] = spread
    return from_anatomical(a, torch.as_tensor(angle_frames(asset.rest_joints()), dtype=torch.float32))


def _overlap_mm(hand, **pose):
    asset, layer, caps = hand
    v = layer(hand_pose=_pose(asset, **pose)).vertices
    ov = capsule_overlap(caps.ends(v), torch.as_tensor(caps.radii, dtype=v.dtype), torch.as_tensor(caps.pairs))
    return float(ov.max()) * 1e3


def test_the_model_has_a_capsule_per_bone_with_finger_sized_radii(hand):
    caps = hand[2]
    assert len(caps.part) == 19 and len(caps.pairs) == 130
    fingers = [r for p, r in zip(caps.part, caps.radii, strict=True) if not p.startswith(("palm", "thumb/1"))]
    assert 0.005 < min(fingers) and max(fingers) < 0.011  # a finger is about 16 mm thick


def test_flat_and_curled_hands_do_not_collide(hand):
    assert _overlap_mm(hand) == 0.0
    assert _overlap_mm(hand, flexion=0.9) == 0.0
    assert _overlap_mm(hand, flexion=1.2) == 0.0


def test_fingers_spread_into_each_other_collide(hand):
    assert _overlap_mm(hand, spread=0.3) > 5.0
    assert _overlap_mm(hand, spread=0.6) > 12.0


def test_segment_distance_cases():
    t = torch.tensor
    # parallel, crossing, end to end, and a point-like segment
    assert float(segment_distance(t([0.0, 0, 0]), t([1.0, 0, 0]), t([0.0, 1, 0]), t([1.0, 1, 0]))) == pytest.approx(1.0)
    assert float(segment_distance(t([0.0, 0, 0]), t([1.0, 0, 0]), t([0.5, -1, 2]), t([0.5, 1, 2]))) == pytest.approx(
        2.0
    )
    assert float(segment_distance(t([0.0, 0, 0]), t([1.0, 0, 0]), t([2.0, 0, 0]), t([3.0, 0, 0]))) == pytest.approx(1.0)
    assert float(segment_distance(t([0.0, 0, 0]), t([0.0, 0, 0]), t([0.0, 3, 4]), t([0.0, 3, 4]))) == pytest.approx(5.0)
    assert np.isfinite(segment_distance(t([0.0, 0, 0]), t([1.0, 0, 0]), t([0.5, 0, 0]), t([0.7, 0, 0])).item())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_fused_energy_equals_the_plain_functions_and_their_gradient(hand, seed):
    """capsule_energy's value and hand-written gradient against autograd through capsule_overlap,
    on random poses whose fingers collide."""
    from model.hand.collision import capsule_energy, end_points

    asset, layer, caps = hand
    torch.manual_seed(seed)
    v0 = layer(hand_pose=torch.randn(4, 45, dtype=torch.float64) * 0.5).vertices.double()
    ids, w = (torch.as_tensor(x) for x in caps.sparse_ends())
    w = w.double()
    radii, pairs = torch.as_tensor(caps.radii, dtype=torch.float64), torch.as_tensor(caps.pairs)
    plain_v = v0.clone().requires_grad_(True)
    plain = (capsule_overlap(end_points(plain_v, ids, w), radii, pairs) ** 2).sum(1)
    (plain * torch.arange(1.0, 5.0, dtype=torch.float64)).sum().backward()
    fused_v = v0.clone().requires_grad_(True)
    fused = capsule_energy(fused_v, ids, w, radii, pairs)
    (fused * torch.arange(1.0, 5.0, dtype=torch.float64)).sum().backward()
    assert int((plain > 0).sum()) >= 2  # hands that collide: the gradient is tested
    torch.testing.assert_close(fused, plain, rtol=1e-10, atol=1e-14)
    torch.testing.assert_close(fused_v.grad, plain_v.grad, rtol=1e-7, atol=1e-10)
