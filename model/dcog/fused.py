"""E_dis, E_dct, E_dcf and E_pen as one autograd node with a hand-written gradient.

The terms of :mod:`model.dcog.energies` are about 60 small tensor ops a step whose backward the
autograd engine replays node by node; on one core that bookkeeping costs more than the
arithmetic. Here the forward computes each term and, alongside, its gradient with respect to the
vertices and normals it reads (the sites: tip regions, E_dcf's finger vertices, E_pen's nearest
vertices); the backward only scales those by the incoming gradient of each candidate's term and
adds them into (B, S, 3). Values and gradients are those of the plain functions (tested against
them), so :mod:`model.dcog.energies` stays the readable statement of the formulas.

Gradients, with d = O − X the vector from a hand vertex X to its target object point O:

- |d|² (E_dis, E_pen with d = X − O): ∂/∂X = ∓2d;
- |N − u(d)|² (E_dct, E_dcf), u(d) = d / |d|: ∂/∂N = 2(N − u), and ∂/∂X = −∂/∂d with
  ∂/∂d = −(2/|d|)(r − u (u·r)), r = N − u (the projection of r off u, through u's Jacobian).

Drop's mask and E_pen's inside test carry no gradient (piecewise constant), as in autograd.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor

from .energies import DCF_SCALE, DCT_SCALE, DIS_SCALE, PEN_SCALE

EPS = 1e-9


class ContactTerms(NamedTuple):
    """(B,) each: E_dis, E_dct, E_dcf, E_pen; inside (B,) penetrating points; tip_sq_dist (B, 5) m²."""

    dis: Tensor
    dct: Tensor
    dcf: Tensor
    pen: Tensor
    inside: Tensor
    tip_sq_dist: Tensor


def _keep(p: float, u: Tensor | None, like: Tensor) -> Tensor | float:
    """Drop's factor per element: (u >= p) / (1 − p), or 1 without Drop."""
    if p <= 0 or u is None:
        return 1.0
    return (u >= p).to(like.dtype) / (1.0 - p)


def _align(normals: Tensor, d: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """|N − u(d)|² (…,) and its gradients with respect to N and to the hand vertex X (…, 3)."""
    length = d.norm(dim=-1, keepdim=True)
    inv = 1.0 / length.clamp_min(EPS)
    u = d * inv
    r = normals - u
    value = (r * r).sum(-1)
    # u's Jacobian is (I − u uᵀ)/|d| above EPS and I/EPS below (the clamp's branch).
    proj = torch.where(length > EPS, r - u * (u * r).sum(-1, keepdim=True), r)
    return value, 2.0 * r, 2.0 * inv * proj  # ∂/∂X = −∂/∂d = +(2/|d|)(r − u(u·r))


class _Contact(torch.autograd.Function):
    @staticmethod
    def forward(
        ctx, v, n, tip_idx, tip_w, contacts_k, dct_w, finger_idx, dcf_targets, dcf_w, pen_idx, pen_points, pen_valid
    ):
        B, S, _ = v.shape
        flat_tips = tip_idx.reshape(-1)
        tips = v[:, flat_tips].view(B, *tip_idx.shape, 3)
        d = contacts_k - tips  # (B, 5, T, 3)
        d2 = (d * d).sum(-1)
        dis = DIS_SCALE * (tip_w * d2).sum((1, 2))
        a_tip, g_tn, g_tx = _align(n[:, flat_tips].view(B, *tip_idx.shape, 3), d)
        dct = DCT_SCALE * (dct_w * a_tip).sum((1, 2))
        fv = v[:, finger_idx]
        a_f, g_fn, g_fx = _align(n[:, finger_idx], dcf_targets - fv)
        dcf = DCF_SCALE * (dcf_w * a_f).sum(1)
        gi = pen_idx.unsqueeze(-1).expand(-1, -1, 3)
        h = v.gather(1, gi)
        dp = h - pen_points
        inside = ((dp * n.gather(1, gi)).sum(-1) > 0) & pen_valid
        pen = PEN_SCALE * ((dp * dp).sum(-1) * inside).sum(1)
        # Per-site gradients of each candidate's term, scaled by its incoming gradient in backward.
        tw = (DIS_SCALE * tip_w)[..., None]
        ctx.g_tip_dis = (-2.0 * tw * d).reshape(B, -1, 3)
        ctx.g_tip_dct = (DCT_SCALE * dct_w[..., None] * g_tx).reshape(B, -1, 3)
        ctx.g_tip_n = (DCT_SCALE * dct_w[..., None] * g_tn).reshape(B, -1, 3)
        ctx.g_f_v = DCF_SCALE * dcf_w[..., None] * g_fx
        ctx.g_f_n = DCF_SCALE * dcf_w[..., None] * g_fn
        ctx.g_pen = 2.0 * PEN_SCALE * dp * inside[..., None]
        ctx.flat_tips, ctx.finger_idx, ctx.gi, ctx.shape = flat_tips, finger_idx, gi, (B, S)
        count = inside.sum(1)
        ctx.mark_non_differentiable(count, d2)
        return dis, dct, dcf, pen, count, d2

    @staticmethod
    def backward(ctx, g_dis, g_dct, g_dcf, g_pen, *_):
        B, S = ctx.shape
        gv = g_dis.new_zeros(B, S, 3)
        gn = g_dis.new_zeros(B, S, 3)
        col = (slice(None), None, None)
        # E_dis and E_dct share the tip sites: their gradients combine before one scatter.
        gv.index_add_(1, ctx.flat_tips, ctx.g_tip_dis * g_dis[col] + ctx.g_tip_dct * g_dct[col])
        gn.index_add_(1, ctx.flat_tips, ctx.g_tip_n * g_dct[col])
        gv.index_add_(1, ctx.finger_idx, ctx.g_f_v * g_dcf[col])
        gn.index_add_(1, ctx.finger_idx, ctx.g_f_n * g_dcf[col])
        gv.scatter_add_(1, ctx.gi, ctx.g_pen * g_pen[col])
        return gv, gn, *([None] * 10)


def contact_energies(
    v: Tensor,
    n: Tensor,
    tip_idx: Tensor,
    tip_mask: Tensor,
    contacts: Tensor,
    contact_mask: Tensor,
    finger_weights: Tensor,
    finger_idx: Tensor,
    dcf_targets: Tensor,
    pen_points: Tensor,
    pen_nearest: Tensor,
    pen_valid: Tensor,
    drop_p: float,
    u: Tensor | None,
) -> ContactTerms:
    """The values of :func:`~model.dcog.energies.tip_energies`, :func:`~model.dcog.energies.finger_energy`
    and :func:`~model.dcog.energies.penetration_energy`, with their gradients into v and n.

    v, n: (B, S, 3) posed vertices and unit normals; tip_idx / tip_mask: (5, T); contacts /
    contact_mask: (5, K, 3) / (5, K); finger_weights: (5,); finger_idx: (M,); dcf_targets: (B, M, 3);
    pen_points / pen_nearest / pen_valid: (B, M', 3) / (B, M') / (B, M'); u: (B, 10 T + M) Drop's
    uniform samples (None: no Drop), laid out as in :func:`model.dcog.objective.energies`.
    """
    B, T = v.shape[0], tip_idx.shape[1]
    u_tip = None if u is None else u[:, : 10 * T].reshape(B, 2, 5, T).transpose(0, 1)
    u_dcf = None if u is None else u[:, 10 * T :]
    with torch.no_grad():
        # Padding points sit far away, so they are never the nearest.
        q = v[:, tip_idx.reshape(-1)].view(B, 5, T, 3).transpose(0, 1).reshape(5, B * T, 3)
        k = torch.cdist(q, contacts).argmin(-1).reshape(5, B, T).transpose(0, 1)  # (B, 5, T)
        finger = torch.arange(5, device=v.device)[None, :, None]
        contacts_k = contacts[finger, k]
        valid = (tip_mask & contact_mask.any(1)[:, None]).to(v.dtype)  # (5, T)
        per_tip = valid / tip_mask.sum(1, keepdim=True).clamp_min(1)  # the mean over each finger's tips
        keep_tip = (
            _keep(drop_p, None if u_tip is None else u_tip[0], v),
            _keep(drop_p, None if u_tip is None else u_tip[1], v),
        )
        tip_w = keep_tip[0] * per_tip * finger_weights[:, None] + v.new_zeros(B, 1, 1)
        dct_w = keep_tip[1] * per_tip + v.new_zeros(B, 1, 1)
        dcf_w = _keep(drop_p, u_dcf, v) / finger_idx.shape[0] + v.new_zeros(B, 1)
    dis, dct, dcf, pen, inside, d2 = _Contact.apply(
        v, n, tip_idx, tip_w, contacts_k, dct_w, finger_idx, dcf_targets, dcf_w, pen_nearest, pen_points, pen_valid
    )
    return ContactTerms(dis, dct, dcf, pen, inside, (d2 * per_tip).sum(-1))
