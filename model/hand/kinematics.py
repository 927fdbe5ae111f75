"""Forward kinematics from axis-angle joint rotations, with a hand-written backward.

The kinematic chain of a hand is tiny (B x 16 joints of 3x3 matrices), so autograd's version of
Rodrigues' formula and the chain costs per-op dispatch, not arithmetic: about 120 small ops for a
forward and backward, a large share of DCoG's skinning time. Here the chain runs one
batched step per tree level, in numpy (a few microseconds an op where torch's dispatch costs
several times that), and its gradient is written out:

- the chain, Q_c = Q_p R_c and t_c = t_p + Q_p (j_c − j_p), is differentiated level by level from
  the leaves, each joint passing Q_pᵀ·gQ_c to its own rotation and gQ_c R_cᵀ + gt_c (j_c − j_p)ᵀ,
  gt_c to its parent;
- Rodrigues' formula R = exp([ω]×) uses its right Jacobian, dR = R [J_r(ω) dω]×, so that for a
  gradient G on R, ∂L/∂ω = J_r(ω)ᵀ vee(RᵀG − GᵀR) with
  J_r(ω)ᵀ u = u + (1 − cos θ)/θ² ω×u + (θ − sin θ)/θ³ ω×(ω×u), Taylor series below 1e-4 rad.

Frames: everything in the hand model's rest frame, any length unit; the root rotates about the
rest root joint (as MANO's ``global_orient`` does), optionally after a fixed rotation ``root_pre``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch
from torch import Tensor

from .lbs import joint_levels


class _Tree:
    """A tree's joints in level order (root, then each depth in turn), so that every level is a
    contiguous slice and its parents a slice of the level above: per level, how its parents are
    found (``"same"``: one to one, ``"root"``: all the single joint above, else an index tensor)."""

    def __init__(self, parents: tuple[int, ...]):
        levels = joint_levels(list(parents))
        self.order = [j for lvl in levels for j in lvl]
        self.inverse = [0] * len(parents)
        for k, j in enumerate(self.order):
            self.inverse[j] = k
        self.slices, self.links = [], []
        start = 0
        for d, lvl in enumerate(levels):
            self.slices.append(slice(start, start + len(lvl)))
            start += len(lvl)
            if d == 0:
                self.links.append(None)
                continue
            above = levels[d - 1]
            pos = [above.index(parents[j]) for j in lvl]
            if len(above) == 1:
                self.links.append("root")
            elif pos == list(range(len(lvl))) and len(above) == len(lvl):
                self.links.append("same")
            else:
                self.links.append(pos)
        self.parent_of = [-1] + [self.inverse[parents[j]] for j in self.order[1:]]


@lru_cache(maxsize=8)
def _tree(parents: tuple[int, ...]) -> _Tree:
    return _Tree(parents)


def _from_above(x: np.ndarray, link, n: int) -> np.ndarray:
    """The parents' rows (B, n, ...) of a level from the level above x (B, m, ...)."""
    if link == "same":
        return x
    if link == "root":
        return np.broadcast_to(x, (x.shape[0], n, *x.shape[2:]))
    return x[:, link]


def _to_above(g: np.ndarray, link, m: int) -> np.ndarray:
    """Gradients (B, n, ...) of a level's parents, summed into the level above (B, m, ...)."""
    if link == "same":
        return g
    if link == "root":
        return g.sum(1, keepdims=True)
    out = np.zeros((g.shape[0], m, *g.shape[2:]), dtype=g.dtype)
    np.add.at(out, (slice(None), link), g)
    return out


def _T(x: np.ndarray) -> np.ndarray:
    return np.swapaxes(x, -1, -2)


def _rodrigues(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w: (..., 3) -> (R (..., 3, 3), a2 (..., 1), a3 (..., 1)) with a2 = (1 − cos θ)/θ² and
    a3 = (θ − sin θ)/θ³, the coefficients of the right Jacobian's transpose."""
    theta2 = (w * w).sum(-1, keepdims=True)
    small = theta2 < 1e-8
    safe2 = np.where(small, 1.0, theta2).astype(w.dtype)
    theta = np.sqrt(safe2)
    s, c = np.sin(theta), np.cos(theta)
    a = np.where(small, 1.0 - theta2 / 6.0, s / theta)
    a2 = np.where(small, 0.5 - theta2 / 24.0, (1.0 - c) / safe2)
    a3 = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (theta - s) / (safe2 * theta))
    x, y, z = np.moveaxis(w * a, -1, 0)
    o = np.zeros_like(x)
    aK = np.stack([o, -z, y, z, o, -x, -y, x, o], axis=-1).reshape(w.shape[:-1] + (3, 3))  # a [w]x
    # R = (1 - a2 theta^2) I + a [w]x + a2 w w^T
    R = aK + (1.0 - a2 * theta2)[..., None] * np.eye(3, dtype=w.dtype) + (a2 * w)[..., :, None] * w[..., None, :]
    return R, a2, a3


class _Chain(torch.autograd.Function):
    """The chain in numpy on the host whatever the device: (B, 16, 3, 3) matrices are far below
    what a kernel launch or torch's per-op dispatch pays for, and the inputs and outputs cross to
    the device once per call."""

    @staticmethod
    def forward(ctx, rotvecs: Tensor, root_pre: Tensor | None, joints: Tensor, parents: tuple[int, ...]):
        tree = _tree(parents)
        w = rotvecs.detach().cpu().numpy()[:, tree.order]
        jl = joints.detach().cpu().numpy()[tree.order]
        pre = None if root_pre is None else root_pre.detach().cpu().numpy()
        rel = jl.copy()
        rel[1:] = jl[1:] - jl[tree.parent_of[1:]]
        R, a2, a3 = _rodrigues(w)
        Qs, ts = [], []
        for sl, link in zip(tree.slices, tree.links, strict=True):
            Rl = R[:, sl]
            if link is None:
                Q = Rl if pre is None else pre[:, None] @ Rl
                t = np.broadcast_to(jl[sl], (w.shape[0], *jl[sl].shape))
            else:
                n = sl.stop - sl.start
                Qp, tp = _from_above(Qs[-1], link, n), _from_above(ts[-1], link, n)
                Q = Qp @ Rl
                t = tp + (Qp @ rel[sl, :, None])[..., 0]
            Qs.append(Q)
            ts.append(t)
        Q, t = np.concatenate(Qs, 1), np.concatenate(ts, 1)
        A = np.concatenate([Q, (t - (Q @ jl[:, :, None])[..., 0])[..., None]], axis=-1)  # (B, J, 3, 4)
        ctx.saved = (w, pre, jl, rel, R, Q, a2, a3)
        ctx.tree, ctx.device, ctx.dtype = tree, rotvecs.device, rotvecs.dtype
        dev = rotvecs.device
        return torch.from_numpy(A[:, tree.inverse]).to(dev), torch.from_numpy(R[:, tree.inverse]).to(dev)

    @staticmethod
    def backward(ctx, gA: Tensor | None, gR_local: Tensor | None):
        w, pre, jl, rel, R, Q, a2, a3 = ctx.saved
        tree = ctx.tree
        if gA is None:
            gQ_all, gt_all = np.zeros_like(Q), np.zeros_like(w)
        else:
            gA = gA.detach().cpu().numpy()[:, tree.order]
            gt_all = gA[..., 3]  # (B, J, 3)
            gQ_all = gA[..., :3] - gt_all[..., :, None] * jl[None, :, None, :]
        gRs = []
        gQ_next = gt_next = None  # the gradients the level below passes up
        for d in range(len(tree.slices) - 1, -1, -1):
            sl, link = tree.slices[d], tree.links[d]
            gQ, gt = gQ_all[:, sl], gt_all[:, sl]
            if gQ_next is not None:
                gQ, gt = gQ + gQ_next, gt + gt_next
            Rl = R[:, sl]
            if link is None:
                gRs.append(gQ if pre is None else _T(pre[:, None]) @ gQ)
                break
            above = tree.slices[d - 1]
            m = above.stop - above.start
            Qp = _from_above(Q[:, above], link, sl.stop - sl.start)
            gRs.append(_T(Qp) @ gQ)
            up = gQ @ _T(Rl) + gt[..., :, None] * rel[sl][None, :, None, :]
            gQ_next, gt_next = _to_above(up, link, m), _to_above(gt, link, m)
        gR = np.concatenate(gRs[::-1], 1)
        if gR_local is not None:
            gR = gR + gR_local.detach().cpu().numpy()[:, tree.order]
        # Rodrigues: dL/dw = J_r(w)^T vee(R^T G - G^T R).
        M = _T(R) @ gR
        u = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
        wu = np.cross(w, u)
        g = u + a2 * wu + a3 * np.cross(w, wu)
        return torch.from_numpy(np.ascontiguousarray(g[:, tree.inverse])).to(ctx.device, ctx.dtype), None, None, None


def chain_transforms(
    rotvecs: Tensor, joints: Tensor, parents: tuple[int, ...], root_pre: Tensor | None = None
) -> tuple[Tensor, Tensor]:
    """Forward kinematics of a kinematic tree.

    rotvecs: (B, J, 3) axis-angle local joint rotations (radians; the root's is the global
    rotation about the rest root joint); joints: (J, 3) rest joints; parents: parents[0] == -1 and
    parents[j] < j; root_pre: (B, 3, 3) a fixed rotation applied after the root's own (the root's
    global rotation is root_pre exp(ω_0)), or None.

    Returns (A (B, J, 3, 4), the transforms that carry a rest point attached to joint j to its posed
    position, A x = Q_j (x − j_j) + t_j; local rotations R (B, J, 3, 3)). Differentiable in
    ``rotvecs`` only (the other inputs are constants of a fixed-shape hand).
    """
    return _Chain.apply(rotvecs, root_pre, joints, tuple(parents))
