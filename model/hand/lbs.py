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


def skinned_normals(transforms: Tensor, rest_normals: Tensor) -> Tensor:
    """Rest normals carried by the blended skinning rotations, renormalised.

    transforms: (B, V, 3, 4) from :func:`lbs`; rest_normals: (V, 3) -> (B, V, 3) unit vectors. Exact
    on rigidly moving parts, an approximation in blend zones and under pose correctives; several
    times cheaper than :func:`model.geometry.mesh.vertex_normals_torch` with its gradient.
    """
    n = (transforms[..., :3] * rest_normals[:, None, :]).sum(-1)
    return n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)


class _BlendApply(torch.autograd.Function):
    """Blended per-vertex transforms applied to points and to rest normals, with a hand-written
    backward: autograd's version of these dozen broadcast products allocates a full-size gradient
    per slice, a large share of DCoG's skinning time.

    Layout is coordinates-major (structure of arrays), so every product runs over contiguous rows
    of S vertices: T (B, 4, 3, S) with T[:, k] the k-th column of each vertex's 3x4 transform;
    p (B, 3, S) points; r (3, S) rest normals (constant). -> (v = Σ_k T_k p_k + T_3, unit
    n = m / |m| with m = Σ_k T_k r_k), both (B, 3, S).
    """

    @staticmethod
    def forward(ctx, T: Tensor, p: Tensor, r: Tensor) -> tuple[Tensor, Tensor]:
        t0, t1, t2, t3 = T.unbind(1)
        v = torch.addcmul(torch.addcmul(torch.addcmul(t3, t0, p[:, 0:1]), t1, p[:, 1:2]), t2, p[:, 2:3])
        m = torch.addcmul(torch.addcmul(t0 * r[0], t1, r[1]), t2, r[2])
        inv = torch.rsqrt((m * m).sum(1, keepdim=True).clamp_min(1e-24))
        n = m * inv
        ctx.save_for_backward(T, p, r, n, inv)
        return v, n

    @staticmethod
    def backward(ctx, gv: Tensor, gn: Tensor) -> tuple[Tensor, Tensor, None]:
        T, p, r, n, inv = ctx.saved_tensors
        gm = (gn - n * (n * gn).sum(1, keepdim=True)) * inv  # through m / |m|
        gT = torch.empty_like(T)
        torch.add(gv[:, None] * p[:, :, None], gm[:, None] * r[None, :, None], out=gT[:, :3])
        gT[:, 3] = gv
        gp = (T[:, :3] * gv[:, None]).sum(2) if ctx.needs_input_grad[1] else None
        return gT, gp, None


def lbs_fixed_shape(
    transforms: Tensor,
    local_rots: Tensor,
    v_shaped: Tensor,
    posedirs: Tensor | None,
    weights_t: Tensor,
    rest_normals: Tensor,
) -> tuple[Tensor, Tensor]:
    """Skinning of a fixed-shape hand at any subset of its vertices, with skinned normals.

    With the shape fixed the rest joints are constants, so the shape blend and the joint regression
    (which need every vertex) are done once by the caller, and the kinematic chain by
    :func:`model.hand.kinematics.chain_transforms`; each call then costs only the chosen vertices.
    The per-vertex arrays are coordinates-major (see :class:`_BlendApply`): transforms: (B, J, 3, 4)
    the chain's joint transforms; local_rots: (B, J, 3, 3) the local joint rotations (read by the
    pose correctives); v_shaped: (3, S) the shaped rest vertices of the subset; posedirs: (P, 3*S)
    their pose correctives, x rows then y then z, or None for a model without any (the built-in
    hand's are all zero, and at (6, 135) x (135, 3*2194) the product and its gradient would be a
    sizeable part of a DCoG iteration spent on nothing); weights_t: (J, S); rest_normals: (3, S).
    Returns (vertices (B, S, 3), unit normals (B, S, 3)), as transposed views of (B, 3, S) arrays:
    the vertices :func:`lbs` gives for those ids and the normals of :func:`skinned_normals`.
    """
    B, J = transforms.shape[:2]
    S = v_shaped.shape[1]
    # (B*12, J) @ (J, S): one matrix product blends every vertex's transform, columns-major.
    T = (transforms.permute(0, 3, 2, 1).reshape(B * 12, J) @ weights_t).view(B, 4, 3, S)
    if posedirs is None:
        p = v_shaped.expand(B, 3, S)
    else:
        eye = torch.eye(3, dtype=local_rots.dtype, device=local_rots.device)
        pose_feature = (local_rots[:, 1:] - eye).reshape(B, -1)
        p = torch.addmm(v_shaped.reshape(1, -1), pose_feature, posedirs).view(B, 3, S)
    v, n = _BlendApply.apply(T, p, rest_normals)
    return v.transpose(1, 2), n.transpose(1, 2)
