"""Linear blend skinning for MANO-format hand models, as pure batched functions.

Frames and units: everything is in the hand model's canonical frame, metres. ``global_orient``
rotates about the *rest* root joint of the shaped hand, exactly as the official MANO does::

    v = R (v0 - j0) + j0 + transl

Shapes: B batch, V vertices, J joints (16 for MANO), S shape coefficients.
"""

import torch
from torch import Tensor

from .rotations import axis_angle_to_matrix


def blend_shapes(betas: Tensor, shapedirs: Tensor) -> Tensor:
    """Shape offsets.

    betas: (B, S); shapedirs: (V, 3, S) -> (B, V, 3).
    """
    return torch.einsum("bs,vks->bvk", betas, shapedirs)


def regress_joints(J_regressor: Tensor, vertices: Tensor) -> Tensor:
    """Joints as fixed linear combinations of vertices.

    J_regressor: (J, V) dense; vertices: (B, V, 3) -> (B, J, 3).
    """
    return torch.einsum("jv,bvk->bjk", J_regressor, vertices)


def joint_levels(parents: list[int]) -> list[list[int]]:
    """Joints grouped by depth in the tree (root first); each level's parents lie in the level above."""
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    return [[j for j in range(len(parents)) if depth[j] == d] for d in range(max(depth) + 1)]


def rigid_transforms(rot_mats: Tensor, joints: Tensor, parents: list[int]) -> tuple[Tensor, Tensor]:
    """Forward kinematics.

    rot_mats: (B, J, 3, 3) local rotations; joints: (B, J, 3) rest joints; parents: length J with
    parents[0] == -1 and parents[j] < j.

    Returns (posed_joints (B, J, 3), A (B, J, 4, 4)) where A maps a rest-pose point attached to joint
    j to its posed position (the rest joint offset already removed).
    """
    B, J = joints.shape[:2]
    rel = torch.cat([joints[:, :1], joints[:, 1:] - joints[:, parents[1:]]], dim=1)
    # One batched step per tree level (4 for MANO) instead of one per joint: the chain is a large
    # share of DCoG's per-iteration cost.
    levels = joint_levels(parents)
    R_prev, t_prev = rot_mats[:, :1], rel[:, :1]
    Rs, ts, order = [R_prev], [t_prev], [0]
    where = {0: 0}
    for lvl in levels[1:]:
        pidx = [where[parents[j]] for j in lvl]
        Rp, tp = R_prev[:, pidx], t_prev[:, pidx]
        R_prev = Rp @ rot_mats[:, lvl]
        t_prev = tp + (Rp @ rel[:, lvl, :, None])[..., 0]
        where = {j: k for k, j in enumerate(lvl)}
        Rs.append(R_prev)
        ts.append(t_prev)
        order.extend(lvl)
    inv = [0] * J
    for k, j in enumerate(order):
        inv[j] = k
    R = torch.cat(Rs, dim=1)[:, inv]  # (B, J, 3, 3)
    t = torch.cat(ts, dim=1)[:, inv]  # (B, J, 3) posed joint positions
    # Remove the rest joint: A x = R (x - j_rest) + t.
    t_rel = t - (R @ joints[..., None])[..., 0]
    bottom = torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=R.dtype, device=R.device).expand(B, J, 1, 4)
    A = torch.cat([torch.cat([R, t_rel[..., None]], dim=-1), bottom], dim=-2)
    return t, A


def lbs(
    betas: Tensor,
    pose: Tensor,
    v_template: Tensor,
    shapedirs: Tensor,
    posedirs: Tensor,
    J_regressor: Tensor,
    parents: list[int],
    weights: Tensor,
    pose2rot: bool = True,
    return_transforms: bool = False,
) -> tuple[Tensor, ...]:
    """MANO-style skinning.

    betas: (B, S); pose: (B, J*3) axis-angle (or (B, J, 3, 3) matrices with ``pose2rot=False``);
    v_template: (V, 3); shapedirs: (V, 3, S); posedirs: (P, V*3) with P = (J-1)*9 (rows over the
    flattened ``R - I`` of the non-root joints); J_regressor: (J, V); weights: (V, J).

    Returns (vertices (B, V, 3), joints (B, J, 3)), both before translation, and with
    ``return_transforms`` the per-vertex blended transforms (B, V, 3, 4) as well.
    """
    B = betas.shape[0]
    v_shaped = v_template[None] + blend_shapes(betas, shapedirs)
    J = regress_joints(J_regressor, v_shaped)
    if pose2rot:
        rot = axis_angle_to_matrix(pose.reshape(B, -1, 3))
    else:
        rot = pose.reshape(B, -1, 3, 3)
    eye = torch.eye(3, dtype=rot.dtype, device=rot.device)
    pose_feature = (rot[:, 1:] - eye).reshape(B, -1)
    v_posed = v_shaped + (pose_feature @ posedirs).reshape(B, -1, 3)
    joints, A = rigid_transforms(rot, J, parents)
    T = torch.einsum("vj,bjmn->bvmn", weights, A[:, :, :3, :])  # (B, V, 3, 4)
    # Broadcast multiply-sum, not a matmul: B*V 3x3 products are too small for bmm to pay off.
    verts = (T[..., :3] * v_posed[..., None, :]).sum(-1) + T[..., 3]
    if return_transforms:
        return verts, joints, T
    return verts, joints


def vertex_normals(vertices: Tensor, faces: Tensor) -> Tensor:
    """Area-weighted unit vertex normals, differentiable.

    vertices: (B, V, 3); faces: (F, 3) int64 -> (B, V, 3) unit vectors (outward for an
    outward-oriented mesh). A vertex with no incident area gets a zero vector.
    """
    v0 = vertices[:, faces[:, 0]]
    v1 = vertices[:, faces[:, 1]]
    v2 = vertices[:, faces[:, 2]]
    fn = torch.cross(v1 - v0, v2 - v0, dim=-1)  # (B, F, 3), length = 2 * area
    n = torch.zeros_like(vertices)
    for k in range(3):
        n = n.index_add(1, faces[:, k], fn)
    norm = n.norm(dim=-1, keepdim=True)
    return n / norm.clamp_min(1e-12)


def skinned_normals(transforms: Tensor, rest_normals: Tensor) -> Tensor:
    """Rest normals carried by the blended skinning rotations, renormalised.

    transforms: (B, V, 3, 4) from :func:`lbs`; rest_normals: (V, 3) -> (B, V, 3) unit vectors. Exact
    on rigidly moving parts, an approximation in blend zones and under pose correctives; several
    times cheaper than :func:`vertex_normals` with its gradient.
    """
    n = (transforms[..., :3] * rest_normals[:, None, :]).sum(-1)
    return n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def apply_affine(T: Tensor, x: Tensor, translate: bool = True) -> Tensor:
    """T[..., :3] @ x (+ T[..., 3]) for per-vertex transforms T (..., 3, 4) and points x (..., 3),
    as three column products: a broadcast multiply and sum over a last axis of 3 reduces badly."""
    out = T[..., 0] * x[..., 0:1] + T[..., 1] * x[..., 1:2] + T[..., 2] * x[..., 2:3]
    return out + T[..., 3] if translate else out


def lbs_fixed_shape(
    rot_mats: Tensor,
    v_shaped: Tensor,
    posedirs: Tensor,
    joints: Tensor,
    parents: list[int],
    weights: Tensor,
    rest_normals: Tensor,
) -> tuple[Tensor, Tensor]:
    """Skinning of a fixed-shape hand at any subset of its vertices, with skinned normals.

    With the shape fixed the rest joints are constants, so the shape blend and the joint regression
    (which need every vertex) are done once by the caller; each call then costs only the kinematic
    chain and the chosen vertices. rot_mats: (B, J, 3, 3) local joint rotations (the root's is the
    global rotation about the rest root joint); v_shaped: (S, 3) the shaped rest vertices of the
    subset; posedirs: (P, S*3) their pose correctives; joints: (J, 3) rest joints of the shaped
    hand; weights: (S, J); rest_normals: (S, 3). Returns (vertices (B, S, 3), unit normals
    (B, S, 3)): the vertices :func:`lbs` gives for those ids, the normals of
    :func:`skinned_normals`.
    """
    B = rot_mats.shape[0]
    _, A = rigid_transforms(rot_mats, joints.expand(B, -1, -1), parents)
    eye = torch.eye(3, dtype=rot_mats.dtype, device=rot_mats.device)
    pose_feature = (rot_mats[:, 1:] - eye).reshape(B, -1)
    J = A.shape[1]
    # (S, J) @ (J, B*12): one matrix product blends every vertex's transform.
    T = (weights @ A[:, :, :3, :].permute(1, 0, 2, 3).reshape(J, -1)).reshape(-1, B, 3, 4).transpose(0, 1)
    v_posed = v_shaped + (pose_feature @ posedirs).reshape(B, -1, 3)
    n = apply_affine(T, rest_normals, translate=False)
    return apply_affine(T, v_posed), n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)
