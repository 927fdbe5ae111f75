"""A stateless, batched, differentiable MANO-format hand layer.

The layer holds only the model's fixed arrays (as buffers); every pose, shape and translation
comes through :meth:`HandLayer.forward`, so one instance can be shared by concurrent jobs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor, nn

from ..errors import InputError
from ..geometry.mesh import vertex_normals, vertex_normals_torch
from .asset import HandAsset
from .kinematics import chain_transforms
from .lbs import lbs, lbs_fixed_shape, skinned_normals
from .topology import FINGERS


class HandOutput(NamedTuple):
    """Posed hands, all in the caller's frame (model frame moved by global_orient/transl), metres.

    vertices: (B, V, 3); joints: (B, 16, 3) in MANO order; keypoints: (B, 21, 3), the 16 joints
    then the fingertips in FINGERS order (thumb, index, middle, ring, pinky); normals: (B, V, 3)
    unit outward vertex normals, or None; full_pose: (B, 48) absolute axis-angle (global_orient then
    the 45 hand values, the mean already added), the pose that reproduces these vertices with
    ``flat_hand_mean=True``.
    """

    vertices: Tensor
    joints: Tensor
    keypoints: Tensor
    normals: Tensor | None
    full_pose: Tensor


@dataclass(frozen=True)
class SubsetSkinning:
    """A fixed-shape hand skinned at a subset of its vertices only (see :meth:`HandLayer.subset`).

    ids: (S,) int64 the vertex ids, in this order; the rest are the layer's arrays restricted to
    them, coordinates-major as :func:`lbs_fixed_shape` takes them (v_shaped (3, S); posedirs
    (P, 3*S), None when the model's pose correctives are all zero; weights_t (J, S); rest_normals
    (3, S)), and the shaped rest joints (J, 3). Stateless: safe to share between concurrent jobs.
    """

    ids: Tensor
    v_shaped: Tensor
    posedirs: Tensor | None
    joints: Tensor
    weights_t: Tensor
    rest_normals: Tensor
    parents: tuple[int, ...]

    def __call__(
        self, hand_pose: Tensor, root_rotvec: Tensor | None = None, root_pre: Tensor | None = None
    ) -> tuple[Tensor, Tensor, Tensor]:
        """hand_pose: (B, 45) absolute axis-angle (flat-hand convention); root_rotvec: (B, 3) the
        axis-angle rotation about the rest root joint (default none); root_pre: (B, 3, 3) a fixed
        rotation applied after it (default identity) -> (vertices (B, S, 3) metres, model frame, no
        translation; skinned unit normals (B, S, 3); the root's rotation root_pre exp(root_rotvec)
        (B, 3, 3))."""
        B = hand_pose.shape[0]
        root = hand_pose.new_zeros(B, 1, 3) if root_rotvec is None else root_rotvec[:, None]
        A, R = chain_transforms(
            torch.cat([root, hand_pose.reshape(B, -1, 3)], dim=1), self.joints, self.parents, root_pre
        )
        v, n = lbs_fixed_shape(A, R, self.v_shaped, self.posedirs, self.weights_t, self.rest_normals)
        return v, n, A[:, 0, :, :3]


class HandLayer(nn.Module):
    """MANO-format skinning for one :class:`HandAsset`.

    dtype: float32 by default. Move it with ``.to(device)`` like any module.
    """

    def __init__(self, asset: HandAsset, dtype: torch.dtype = torch.float32):
        super().__init__()
        self.asset = asset
        self.name = asset.name
        self.hash = asset.hash
        self.identity = asset.identity
        V = asset.num_vertices
        P = asset.posedirs.shape[-1]

        def buf(name: str, a: np.ndarray, dt: torch.dtype = dtype) -> None:
            self.register_buffer(name, torch.as_tensor(np.ascontiguousarray(a), dtype=dt), persistent=False)

        buf("v_template", asset.v_template)
        buf("shapedirs", asset.shapedirs)
        buf("posedirs", asset.posedirs.reshape(V * 3, P).T)
        buf("J_regressor", asset.J_regressor)
        buf("lbs_weights", asset.weights)
        buf("hands_components", asset.hands_components)
        buf("hands_mean", asset.hands_mean)
        buf("faces", asset.faces, torch.int64)
        buf("tip_vertex_ids", asset.tip_vertex_ids, torch.int64)
        buf("rest_normals", vertex_normals(asset.v_template, asset.faces))
        self.parents = [int(p) for p in asset.parents]
        self.num_betas = int(asset.shapedirs.shape[-1])
        self.finger_names = FINGERS

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    def hand_pose_to_axis_angle(self, hand_pose: Tensor, *, pca: bool = False, flat_hand_mean: bool = True) -> Tensor:
        """Absolute 45-d axis-angle articulation.

        hand_pose: (B, 45) axis-angle, or (B, k) PCA coefficients (k <= 45) with ``pca=True``.
        With ``flat_hand_mean=False`` the model's mean pose is added (MANO's default convention).
        """
        if pca:
            k = hand_pose.shape[-1]
            if not 1 <= k <= 45:
                raise InputError(f"PCA hand_pose needs 1..45 coefficients, got {k}", field="hand_pose")
            aa = hand_pose @ self.hands_components[:k]
        else:
            if hand_pose.shape[-1] != 45:
                raise InputError(f"axis-angle hand_pose must be (B, 45), got {tuple(hand_pose.shape)}", "hand_pose")
            aa = hand_pose
        return aa if flat_hand_mean else aa + self.hands_mean

    def root_joint(self, betas: Tensor | None = None, batch_size: int = 1) -> Tensor:
        """(B, 3) rest root joint of the shaped hand: the centre ``global_orient`` rotates about."""
        if betas is None:
            betas = self.v_template.new_zeros(batch_size, self.num_betas)
        v = self.v_template[None] + torch.einsum("bs,vks->bvk", self._pad_betas(betas), self.shapedirs)
        return torch.einsum("v,bvk->bk", self.J_regressor[0], v)

    def subset(self, vertex_ids: np.ndarray | Tensor, betas: Tensor | None = None) -> SubsetSkinning:
        """Skinning restricted to ``vertex_ids`` (S,) for a hand whose shape (``betas`` (1, S') or
        None for the mean shape) stays fixed: an optimizer that reads only some vertices pays for
        those only. Its vertices equal ``forward(hand_pose=...)`` at those ids."""
        ids = torch.as_tensor(vertex_ids, dtype=torch.int64, device=self.v_template.device)
        b = self.v_template.new_zeros(1, self.num_betas) if betas is None else self._pad_betas(betas)
        v = self.v_template + torch.einsum("s,vks->vk", b[0], self.shapedirs)
        cols = (ids[None, :] * 3 + torch.arange(3, device=ids.device)[:, None]).reshape(-1)  # x ids, y ids, z ids
        return SubsetSkinning(
            ids=ids,
            v_shaped=v[ids].T.contiguous(),
            posedirs=self.posedirs[:, cols].contiguous() if bool(self.posedirs.any()) else None,
            joints=torch.einsum("jv,vk->jk", self.J_regressor, v),
            weights_t=self.lbs_weights[ids].T.contiguous(),
            rest_normals=self.rest_normals[ids].T.contiguous(),
            parents=tuple(self.parents),
        )

    def _pad_betas(self, betas: Tensor) -> Tensor:
        S = self.num_betas
        if betas.shape[-1] > S:
            raise InputError(f"this hand model has {S} shape coefficients, got {betas.shape[-1]}", "betas")
        if betas.shape[-1] < S:
            betas = torch.cat([betas, betas.new_zeros(betas.shape[0], S - betas.shape[-1])], dim=-1)
        return betas

    def forward(
        self,
        global_orient: Tensor | None = None,
        hand_pose: Tensor | None = None,
        betas: Tensor | None = None,
        transl: Tensor | None = None,
        *,
        pca: bool = False,
        flat_hand_mean: bool = True,
        return_normals: bool = True,
        normals: str = "mesh",
    ) -> HandOutput:
        """Pose the hand.

        global_orient: (B, 3) axis-angle about the rest root joint; hand_pose: (B, 45) axis-angle
        or (B, k) PCA coefficients with ``pca=True``; betas: (B, S') with S' <= S (missing ones are
        zero); transl: (B, 3) metres. Absent inputs are zero; B comes from the first given.
        """
        ref = self.v_template
        # Inputs follow the layer's dtype and device, so a float32 pose works on a float64 layer.
        global_orient, hand_pose, betas, transl = (
            None if t is None else torch.as_tensor(t).to(device=ref.device, dtype=ref.dtype)
            for t in (global_orient, hand_pose, betas, transl)
        )
        given = [t for t in (global_orient, hand_pose, betas, transl) if t is not None]
        B = given[0].shape[0] if given and given[0].ndim > 0 else 1
        if B == 0:
            raise InputError("batch size is 0: pass at least one hand", field="global_orient")
        for name, t, width in (("global_orient", global_orient, 3), ("transl", transl, 3)):
            if t is not None and (t.ndim != 2 or t.shape != (B, width)):
                raise InputError(f"{name} must be ({B}, {width}), got {tuple(t.shape)}", field=name)
        if global_orient is None:
            global_orient = ref.new_zeros(B, 3)
        if hand_pose is None:
            hand_pose = ref.new_zeros(B, 45)
            pca = False
        if betas is None:
            betas = ref.new_zeros(B, self.num_betas)
        for name, t in (("hand_pose", hand_pose), ("betas", betas)):
            if t.ndim != 2 or t.shape[0] != B:
                raise InputError(f"{name} must be ({B}, n), got {tuple(t.shape)}", field=name)
        aa = self.hand_pose_to_axis_angle(hand_pose, pca=pca, flat_hand_mean=flat_hand_mean)
        full_pose = torch.cat([global_orient, aa], dim=-1)
        if normals not in ("mesh", "skinned"):
            raise InputError(f"normals must be 'mesh' or 'skinned', got {normals!r}", field="normals")
        verts, joints, T = lbs(
            self._pad_betas(betas),
            full_pose,
            self.v_template,
            self.shapedirs,
            self.posedirs,
            self.J_regressor,
            self.parents,
            self.lbs_weights,
            return_transforms=True,
        )
        if transl is not None:
            verts = verts + transl[:, None]
            joints = joints + transl[:, None]
        keypoints = torch.cat([joints, verts[:, self.tip_vertex_ids]], dim=1)
        n = None
        if return_normals:
            n = vertex_normals_torch(verts, self.faces) if normals == "mesh" else skinned_normals(T, self.rest_normals)
        return HandOutput(verts, joints, keypoints, n, full_pose)
