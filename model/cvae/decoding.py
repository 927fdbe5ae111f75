"""From the CVAE's per-point class scores to a contact map in which every requested finger has points.

A per-point argmax lets a rare class vanish: a draw can give some finger no point at all, and DCoG
then has to drop that finger. Decoding here keeps the argmax where
it gives a finger enough points and otherwise tops the finger up with the points the network
finds most likely for it:

- a finger whose weight is 0 gets no points (its argmax points become "none");
- a finger with a non-zero weight and fewer than ``k`` argmax points gets a patch: the available
  point the network finds most likely for it, and the available points nearest to that one, until
  it has ``k``. Available are the points labelled "none" and those of another finger that has more
  than ``k`` (it gives up its points nearest the patch, never going below ``k``), so a map in which
  the argmax labels almost everything still yields every finger. Fingers are topped up thumb
  first.

Before any top-up, each finger keeps only its argmax points within ``patch_radius`` of its most
likely point (:data:`PATCH_RADIUS_M`, 2 cm, in the library): the network smears a finger's class
over a stripe or splits it into two blobs, wider than the annotated training maps' regions, and a
fingertip can go to one place only.

``k`` is the annotation's K (:func:`model.contact.annotate.scaled_k`, 50 per 3,000 points), the
size of one tip vertex's neighbourhood in the training maps. A patch, not the k most likely points:
those can lie scattered over the object, where the geometric proposer's regions and the training
maps lie within 1-2 cm, and a scattered region gives a fingertip no one place to go. Labels:
0 none, 1 thumb .. 5 pinky.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from ..errors import InputError

#: A fingertip's contact region: the 90th percentile of the annotated training patches' radius,
#: metres.
PATCH_RADIUS_M = 0.02


def decode_labels(
    logits: Tensor,
    xyz: Tensor,
    finger_weights: Sequence[float],
    k: int,
    patch_radius: float | None = None,
    allowed: np.ndarray | None = None,
) -> Tensor:
    """logits: (B, 6, N) class scores; xyz: (N, 3) or (B, N, 3) the cloud (any unit);
    finger_weights: 5 values (thumb..pinky), 0 removes a finger; k: the fewest points a weighted
    finger ends with (fewer only if fewer are unlabelled); patch_radius: if given (xyz's unit), a
    finger keeps only its argmax points within this distance of its most likely one, before any
    top-up; allowed: (N,) bool, the only points a finger may get (a contact region: the network's
    distribution is renormalised over them), or None for all -> labels (B, N) int64."""
    if logits.dim() != 3 or logits.shape[1] != 6:
        raise InputError(f"logits must be (B, 6, N), got {tuple(logits.shape)}", "logits")
    if len(finger_weights) != 5:
        raise InputError(f"finger_weights needs 5 values, got {len(finger_weights)}", "finger_weights")
    if k < 1:
        raise InputError(f"k must be >= 1, got {k}", "k")
    if allowed is not None:
        allowed = np.asarray(allowed, dtype=bool)
        if allowed.shape != (logits.shape[2],):
            raise InputError(f"allowed must be ({logits.shape[2]},) bool, got {allowed.shape}", "allowed")
        # Outside the region only "none" is possible; inside, the fingers' scores are untouched, so
        # each point's distribution is the network's given that it may be touched.
        blocked = torch.as_tensor(~allowed, device=logits.device)
        logits = logits.clone()
        logits[:, 1:, blocked] = float("-inf")
    labels = logits.argmax(1)
    for c, w in enumerate(finger_weights, start=1):
        if w <= 0:
            labels[labels == c] = 0
    # Across points, a finger's raw score is not comparable (each point's scores share an
    # arbitrary offset); its log-probability is.
    logp = torch.log_softmax(logits, dim=1).cpu().numpy()
    B, N = labels.shape
    pts = (xyz.expand(B, N, 3) if xyz.dim() == 2 else xyz).detach().cpu().numpy()
    out = labels.cpu().numpy()
    if patch_radius is not None:
        for b in range(B):
            for c in range(1, 6):
                own = np.flatnonzero(out[b] == c)
                if len(own):
                    anchor = own[np.argmax(logp[b, c, own])]
                    far = np.square(pts[b, own] - pts[b, anchor]).sum(-1) > patch_radius**2
                    out[b, own[far]] = 0
    for b in range(B):
        lab, count = out[b], np.bincount(out[b], minlength=6)
        for c, w in enumerate(finger_weights, start=1):
            if w <= 0 or count[c] >= k:
                continue
            avail = (lab == 0) | ((lab != c) & (count[lab] > k))
            if allowed is not None:
                avail &= allowed
            if not avail.any():
                continue
            seed = np.flatnonzero(avail)[np.argmax(logp[b, c, avail])]
            d = np.square(pts[b] - pts[b, seed]).sum(-1)
            for i in np.flatnonzero(avail)[np.argsort(d[avail], kind="stable")]:
                if count[c] >= k:
                    break
                if lab[i] != 0 and count[lab[i]] <= k:  # that finger is down to k
                    continue
                count[lab[i]] -= 1
                lab[i] = c
                count[c] += 1
    return torch.as_tensor(out, device=logits.device)
