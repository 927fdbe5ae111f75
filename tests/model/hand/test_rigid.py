"""Rigid motions <-> MANO (global_orient, transl), checked through the layer, and rotation round trips."""

import math

import pytest
import torch
from scipy.spatial.transform import Rotation

from model.hand.rigid import apply_rigid, mano_to_rigid, rigid_to_mano
from model.hand.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    quaternion_to_axis_angle,
    skew,
)

F64 = torch.float64


def _unit(v):
    v = torch.as_tensor(v, dtype=F64)
    return v / v.norm(dim=-1, keepdim=True)


def _axes(n, seed):
    g = torch.Generator().manual_seed(seed)
    return _unit(torch.randn(n, 3, generator=g, dtype=F64))


def _test_rotations() -> torch.Tensor:
    """Random rotations plus the hard cases: identity, tiny angles and (near) 180 degrees."""
    rand = torch.as_tensor(Rotation.random(8, random_state=0).as_matrix(), dtype=F64)
    angles = torch.tensor(
        [0.0, 1e-9, 1e-5, math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9, math.pi, math.pi], dtype=F64
    )
    axes = _axes(len(angles), 1)
    axes[-1] = _unit([0.0, 0.0, 1.0])  # exactly 180 degrees about a coordinate axis
    special = axis_angle_to_matrix(axes * angles[:, None])
    return torch.cat([rand, special])


def _shape_pose(n, seed):
    g = torch.Generator().manual_seed(seed)
    hp = torch.randn(n, 45, generator=g, dtype=F64) * 0.5
    betas = torch.randn(n, 10, generator=g, dtype=F64)
    return hp, betas


def test_rigid_to_mano_round_trip_through_layer(layer64):
    R = _test_rotations()
    B = R.shape[0]
    g = torch.Generator().manual_seed(2)
    t = torch.randn(B, 3, generator=g, dtype=F64) * 0.3
    hp, betas = _shape_pose(B, 3)
    root = layer64.root_joint(betas)
    assert root.shape == (B, 3)

    v_art = layer64(torch.zeros(B, 3, dtype=F64), hp, betas, None).vertices
    go, transl = rigid_to_mano(R, t, root)
    assert go.shape == (B, 3) and transl.shape == (B, 3)
    assert (go.norm(dim=-1) <= math.pi + 1e-9).all()
    out = layer64(go, hp, betas, transl)
    expected = v_art @ R.transpose(1, 2) + t[:, None]
    torch.testing.assert_close(out.vertices, expected, rtol=0, atol=1e-6)
    # The joints move rigidly too.
    j_art = layer64(torch.zeros(B, 3, dtype=F64), hp, betas).joints
    torch.testing.assert_close(out.joints, j_art @ R.transpose(1, 2) + t[:, None], rtol=0, atol=1e-6)


def test_root_joint_is_the_fixed_point_of_global_orient(layer64):
    hp, betas = _shape_pose(3, 4)
    root = layer64.root_joint(betas)
    go = _axes(3, 5) * 1.3
    out = layer64(go, hp, betas)
    # Joint 0 (wrist) is the rest root joint, and global_orient rotates about it.
    torch.testing.assert_close(out.joints[:, 0], root, rtol=0, atol=1e-12)
    # Default root_joint is the mean-shape one.
    torch.testing.assert_close(layer64.root_joint()[0], layer64.J_regressor[0] @ layer64.v_template, rtol=0, atol=1e-12)
    torch.testing.assert_close(
        layer64.root_joint(betas[:, :4]),
        layer64.root_joint(torch.cat([betas[:, :4], torch.zeros(3, 6, dtype=F64)], -1)),
        rtol=0,
        atol=0,
    )


def test_mano_to_rigid_matches_layer(layer64):
    hp, betas = _shape_pose(4, 6)
    g = torch.Generator().manual_seed(7)
    go = torch.randn(4, 3, generator=g, dtype=F64)
    transl = torch.randn(4, 3, generator=g, dtype=F64) * 0.2
    root = layer64.root_joint(betas)
    R, t = mano_to_rigid(go, transl, root)
    v_art = layer64(None, hp, betas).vertices
    torch.testing.assert_close(
        layer64(go, hp, betas, transl).vertices, v_art @ R.transpose(1, 2) + t[:, None], rtol=0, atol=1e-9
    )


def test_mano_to_rigid_inverts_rigid_to_mano():
    R = _test_rotations()
    B = R.shape[0]
    g = torch.Generator().manual_seed(8)
    t = torch.randn(B, 3, generator=g, dtype=F64)
    root = torch.randn(B, 3, generator=g, dtype=F64) * 0.1
    R2, t2 = mano_to_rigid(*rigid_to_mano(R, t, root), root)
    torch.testing.assert_close(R2, R, rtol=0, atol=1e-9)
    torch.testing.assert_close(t2, t, rtol=0, atol=1e-9)

    # And the other way, for angles below pi (where axis-angle is unique).
    go = _axes(B, 9) * torch.linspace(0.0, math.pi - 1e-4, B, dtype=F64)[:, None]
    transl = torch.randn(B, 3, generator=g, dtype=F64)
    go2, transl2 = rigid_to_mano(*mano_to_rigid(go, transl, root), root)
    torch.testing.assert_close(go2, go, rtol=0, atol=1e-9)
    torch.testing.assert_close(transl2, transl, rtol=0, atol=1e-9)


def test_apply_rigid_moves_the_posed_hand(layer64):
    B = 6
    hp, betas = _shape_pose(B, 10)
    g = torch.Generator().manual_seed(11)
    go = torch.randn(B, 3, generator=g, dtype=F64)
    transl = torch.randn(B, 3, generator=g, dtype=F64) * 0.2
    root = layer64.root_joint(betas)
    M = _test_rotations()[[0, 1, 2, 11, 13, 14]]  # includes near-180 and exactly-180 motions
    d = torch.randn(B, 3, generator=g, dtype=F64) * 0.3
    v0 = layer64(go, hp, betas, transl).vertices
    go2, transl2 = apply_rigid(M, d, go, transl, root)
    v1 = layer64(go2, hp, betas, transl2).vertices
    torch.testing.assert_close(v1, v0 @ M.transpose(1, 2) + d[:, None], rtol=0, atol=1e-6)


def test_apply_rigid_composes():
    B = 5
    g = torch.Generator().manual_seed(12)
    root = torch.randn(B, 3, generator=g, dtype=F64) * 0.1
    go = torch.randn(B, 3, generator=g, dtype=F64)
    transl = torch.randn(B, 3, generator=g, dtype=F64)
    R1 = torch.as_tensor(Rotation.random(B, random_state=1).as_matrix(), dtype=F64)
    R2 = torch.as_tensor(Rotation.random(B, random_state=2).as_matrix(), dtype=F64)
    t1 = torch.randn(B, 3, generator=g, dtype=F64)
    t2 = torch.randn(B, 3, generator=g, dtype=F64)
    step = apply_rigid(R2, t2, *apply_rigid(R1, t1, go, transl, root), root)
    once = apply_rigid(R2 @ R1, (R2 @ t1[..., None])[..., 0] + t2, go, transl, root)
    Ra, ta = mano_to_rigid(*step, root)
    Rb, tb = mano_to_rigid(*once, root)
    torch.testing.assert_close(Ra, Rb, rtol=0, atol=1e-9)
    torch.testing.assert_close(ta, tb, rtol=0, atol=1e-9)
    # Final rigid motion is (R2 R1 Rg, R2 (R1 tg + t1) + t2).
    Rg, tg = mano_to_rigid(go, transl, root)
    torch.testing.assert_close(Ra, R2 @ R1 @ Rg, rtol=0, atol=1e-9)
    torch.testing.assert_close(
        ta, (R2 @ ((R1 @ tg[..., None])[..., 0] + t1)[..., None])[..., 0] + t2, rtol=0, atol=1e-9
    )
    # The identity motion changes nothing.
    I = torch.eye(3, dtype=F64).expand(B, 3, 3)
    go_i, tr_i = apply_rigid(I, torch.zeros(B, 3, dtype=F64), go, transl, root)
    torch.testing.assert_close(mano_to_rigid(go_i, tr_i, root)[0], Rg, rtol=0, atol=1e-12)
    torch.testing.assert_close(tr_i, transl, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# rotations
# ---------------------------------------------------------------------------------------------

ROUND_TRIP_ANGLES = [
    1e-12,
    1e-8,
    1e-5,
    9.9e-5,
    1.01e-4,
    1e-3,
    0.1,
    1.0,
    2.0,
    3.0,
    math.pi - 1e-3,
    math.pi - 1e-6,
    math.pi - 1e-8,
]


@pytest.mark.parametrize("angle", ROUND_TRIP_ANGLES)
def test_matrix_to_axis_angle_inverts_axis_angle_to_matrix(angle):
    axes = torch.cat([_axes(20, 13), torch.eye(3, dtype=F64), -torch.eye(3, dtype=F64)])
    r = axes * angle
    back = matrix_to_axis_angle(axis_angle_to_matrix(r))
    # Shepperd's method keeps the error relative to the angle, near 0 and near pi alike.
    err = (back - r).norm(dim=-1) / angle
    assert err.max() < 1e-12, err.max()
    # float32 stays at float32 precision (pi - 1e-8 rounds to pi there, where the sign is free).
    back32 = matrix_to_axis_angle(axis_angle_to_matrix(r.float()))
    assert back32.dtype == torch.float32
    err32 = (back32.double() - r).norm(dim=-1)
    if angle > math.pi - 1e-7:
        err32 = torch.minimum(err32, (back32.double() + r).norm(dim=-1))
    assert err32.max() < 2e-6


def test_axis_angle_to_matrix_matches_scipy():
    r = torch.cat([_axes(10, 14) * torch.linspace(0, math.pi, 10, dtype=F64)[:, None], torch.zeros(1, 3, dtype=F64)])
    R = axis_angle_to_matrix(r)
    ref = torch.as_tensor(Rotation.from_rotvec(r.numpy()).as_matrix(), dtype=F64)
    torch.testing.assert_close(R, ref, rtol=0, atol=1e-12)
    torch.testing.assert_close(R @ R.transpose(-1, -2), torch.eye(3, dtype=F64).expand_as(R), rtol=0, atol=1e-12)
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(len(r), dtype=F64), rtol=0, atol=1e-12)


def test_matrix_to_axis_angle_at_exactly_180_degrees():
    axes = torch.cat([_axes(10, 15), torch.eye(3, dtype=F64)])
    R = axis_angle_to_matrix(axes * math.pi)
    r = matrix_to_axis_angle(R)
    torch.testing.assert_close(r.norm(dim=-1), torch.full((len(r),), math.pi, dtype=F64), rtol=0, atol=1e-7)
    # The axis is defined only up to sign at pi; the rotation must be reproduced.
    torch.testing.assert_close(axis_angle_to_matrix(r), R, rtol=0, atol=1e-12)
    assert torch.minimum((r - axes * math.pi).norm(dim=-1), (r + axes * math.pi).norm(dim=-1)).max() < 1e-7


def test_matrix_to_axis_angle_matches_scipy_on_random_rotations():
    Rm = Rotation.random(200, random_state=16)
    r = matrix_to_axis_angle(torch.as_tensor(Rm.as_matrix(), dtype=F64))
    torch.testing.assert_close(r, torch.as_tensor(Rm.as_rotvec(), dtype=F64), rtol=0, atol=1e-9)


def test_quaternion_conventions():
    r = _axes(6, 17) * 1.2
    q = matrix_to_quaternion(axis_angle_to_matrix(r))
    assert (q[:, 0] >= 0).all()
    torch.testing.assert_close(q.norm(dim=-1), torch.ones(6, dtype=F64), rtol=0, atol=1e-12)
    torch.testing.assert_close(q[:, 0], torch.full((6,), math.cos(0.6), dtype=F64), rtol=0, atol=1e-12)
    torch.testing.assert_close(quaternion_to_axis_angle(-q), r, rtol=0, atol=1e-12)  # sign-insensitive


def test_batch_shapes_and_skew():
    r = torch.randn(2, 3, 4, 3, dtype=F64)
    R = axis_angle_to_matrix(r)
    assert R.shape == (2, 3, 4, 3, 3)
    assert matrix_to_axis_angle(R).shape == (2, 3, 4, 3)
    u = torch.randn(2, 3, 4, 3, dtype=F64)
    torch.testing.assert_close((skew(r) @ u[..., None])[..., 0], torch.cross(r, u, dim=-1), rtol=0, atol=1e-12)
