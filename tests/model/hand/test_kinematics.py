"""The kinematic chain's hand-written gradient and the fixed-shape subset skinning built on it,
against autograd through the plain formulas, on the built-in hand and a synthetic MANO file (whose
pose correctives are non-zero, unlike the built-in hand's)."""

import numpy as np
import pytest
import torch

from model.hand.asset import load_hand_asset
from model.hand.kinematics import chain_transforms
from model.hand.layer import HandLayer
from model.hand.lbs import rigid_transforms
from model.hand.rotations import axis_angle_to_matrix

F64 = torch.float64


@pytest.fixture(scope="module")
def builtin() -> HandLayer:
    return HandLayer(load_hand_asset("builtin"), dtype=F64)


@pytest.fixture(scope="module")
def mano(mano_files) -> HandLayer:
    return HandLayer(load_hand_asset(mano_files["npz"]), dtype=F64)


def rotvecs(B: int, seed: int) -> torch.Tensor:
    """Random joint rotations, with the cases Rodrigues' formula treats apart: exactly zero, below
    the Taylor threshold, and near pi."""
    g = torch.Generator().manual_seed(seed)
    w = torch.randn(B, 16, 3, generator=g, dtype=F64) * 0.6
    w[0, 3] = 0.0
    w[1, 5] = torch.tensor([1e-6, -2e-6, 5e-7], dtype=F64)
    w[2, 8] = torch.tensor([0.0, 3.1, 0.0], dtype=F64)
    return w


@pytest.mark.parametrize("pre", [False, True])
def test_chain_matches_the_plain_chain(builtin, pre):
    w = rotvecs(4, 0)
    joints = builtin.subset(np.arange(5)).joints
    parents = tuple(builtin.parents)
    root_pre = axis_angle_to_matrix(torch.randn(4, 3, dtype=F64)) if pre else None
    A, R = chain_transforms(w, joints, parents, root_pre)
    rot = axis_angle_to_matrix(w)
    ref_rot = rot.clone()
    if pre:
        ref_rot[:, 0] = root_pre @ rot[:, 0]
    _, A_ref = rigid_transforms(ref_rot, joints.expand(4, -1, -1), list(parents))
    torch.testing.assert_close(A, A_ref[:, :, :3], rtol=0, atol=1e-12)
    torch.testing.assert_close(R, rot, rtol=0, atol=1e-12)


@pytest.mark.parametrize("pre", [False, True])
def test_chain_gradient_is_exact(builtin, pre):
    w = rotvecs(3, 1).requires_grad_(True)
    joints = builtin.subset(np.arange(5)).joints
    root_pre = axis_angle_to_matrix(torch.randn(3, 3, dtype=F64)) if pre else None
    parents = tuple(builtin.parents)
    assert torch.autograd.gradcheck(lambda x: chain_transforms(x, joints, parents, root_pre), (w,))
    # Either output alone (the other's gradient arrives as None).
    assert torch.autograd.gradcheck(lambda x: chain_transforms(x, joints, parents, root_pre)[0], (w,))
    assert torch.autograd.gradcheck(lambda x: chain_transforms(x, joints, parents, root_pre)[1], (w,))


@pytest.mark.parametrize("hand", ["builtin", "mano"])
def test_subset_skinning_equals_the_layer(hand, request):
    layer = request.getfixturevalue(hand)
    ids = np.array([5, 0, 100, layer.num_vertices - 1, 33])
    skin = layer.subset(ids)
    assert (skin.posedirs is None) == (hand == "builtin")  # the built-in hand has no pose correctives
    g = torch.Generator().manual_seed(2)
    pose = torch.randn(4, 45, generator=g, dtype=F64) * 0.4
    root = torch.randn(4, 3, generator=g, dtype=F64)
    v, n, R = skin(pose, root)
    out = layer(global_orient=root, hand_pose=pose, normals="skinned")
    torch.testing.assert_close(v, out.vertices[:, ids], rtol=0, atol=1e-12)
    torch.testing.assert_close(n, out.normals[:, ids], rtol=0, atol=1e-12)
    torch.testing.assert_close(R, axis_angle_to_matrix(root), rtol=0, atol=1e-12)
    pre = axis_angle_to_matrix(torch.randn(4, 3, generator=g, dtype=F64))
    v2, _, R2 = skin(pose, root, pre)
    torch.testing.assert_close(R2, pre @ axis_angle_to_matrix(root), rtol=0, atol=1e-12)
    j0 = skin.joints[0]
    torch.testing.assert_close(v2, (v - j0) @ pre.transpose(1, 2) + j0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("hand", ["builtin", "mano"])
def test_subset_skinning_gradient_is_exact(hand, request):
    layer = request.getfixturevalue(hand)
    skin = layer.subset(np.array([1, 40, 300, layer.num_vertices - 2]))
    g = torch.Generator().manual_seed(3)
    pose = (torch.randn(2, 45, generator=g, dtype=F64) * 0.4).requires_grad_(True)
    root = (torch.randn(2, 3, generator=g, dtype=F64)).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda p, r: skin(p, r), (pose, root))
