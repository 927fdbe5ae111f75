"""Decoding class scores into maps in which every requested finger has points."""

import numpy as np
import pytest
import torch

from model.cvae.decoding import decode_labels
from model.cvae.network import ContactCVAE, CVAEConfig
from model.errors import InputError


def scores(N: int, winners: dict[int, list[int]], seed: int = 0) -> torch.Tensor:
    """(1, 6, N) scores where class 0 wins everywhere except at the given points."""
    g = torch.Generator().manual_seed(seed)
    lo = torch.randn(1, 6, N, generator=g) * 0.1
    lo[:, 0] += 5.0
    for c, ids in winners.items():
        lo[0, c, ids] += 10.0
    return lo


def test_a_finger_the_argmax_misses_gets_a_patch_at_its_most_likely_point():
    xyz = torch.linspace(0, 1, 40)[:, None] * torch.tensor([1.0, 0.0, 0.0])  # points on a line
    lo = scores(40, {1: list(range(0, 6))})
    lo[0, 3, 20] += 4.0  # middle finger: most likely at point 20, still below "none" there
    lab = decode_labels(lo, xyz, (1, 0, 1, 0, 0), k=5)[0]
    assert (lab[:6] == 1).all()  # the thumb had 6 >= k argmax points: kept as they were
    middle = torch.nonzero(lab == 3)[:, 0].tolist()
    assert middle == [18, 19, 20, 21, 22]  # the 5 points nearest to point 20
    assert not ((lab == 2) | (lab == 4) | (lab == 5)).any()  # weight 0: no points


def test_a_finger_with_weight_zero_loses_its_argmax_points():
    xyz = torch.randn(30, 3)
    lo = scores(30, {2: [3, 4, 5, 6, 7, 8]})
    lab = decode_labels(lo, xyz, (1, 0, 1, 1, 1), k=4)[0]
    assert not (lab == 2).any()
    for c in (1, 3, 4, 5):
        assert (lab == c).sum() == 4


def test_a_finger_with_more_than_k_gives_up_points_but_never_below_k():
    xyz = torch.randn(12, 3)
    lo = scores(12, {1: [0, 1, 2, 3, 4, 5, 6, 7, 8]})  # the thumb has 9, three points are "none"
    lab = decode_labels(lo, xyz, (1, 1, 1, 1, 1), k=2)[0].numpy()
    counts = np.bincount(lab, minlength=6)
    assert counts[2:].tolist() == [2, 2, 2, 2] and counts[1] >= 2
    assert counts[1] + counts[0] == 4
    # An argmax that labels everything as one finger still yields every finger.
    everything = scores(12, {5: list(range(12))})
    counts = np.bincount(decode_labels(everything, xyz, (1, 1, 1, 1, 1), k=2)[0].numpy(), minlength=6)
    assert counts[1:].tolist() == [2, 2, 2, 2, 4]


def test_batched_and_errors():
    xyz = torch.randn(2, 50, 3)
    lab = decode_labels(torch.randn(2, 6, 50), xyz, (1, 1, 1, 1, 1), k=3)
    assert lab.shape == (2, 50)
    for b in range(2):
        assert (np.bincount(lab[b].numpy(), minlength=6)[1:] >= 3).all()
    with pytest.raises(InputError, match="logits"):
        decode_labels(torch.randn(2, 5, 50), xyz, (1,) * 5, 3)
    with pytest.raises(InputError, match="finger_weights"):
        decode_labels(torch.randn(2, 6, 50), xyz, (1,) * 4, 3)


def test_cvae_samples_give_every_weighted_finger_the_annotation_k():
    torch.manual_seed(0)
    net = ContactCVAE(CVAEConfig(encoder_dims=(32,), decoder_dims=(32,), latent=8, emb_dim=8)).eval()
    xyz = torch.randn(600, 3) * 0.04
    maps = net.sample(xyz, 4, torch.Generator().manual_seed(1))
    for m in maps.numpy():
        assert (np.bincount(m, minlength=6)[1:] >= 10).all()  # K = 50 per 3,000 points
    maps = net.sample(xyz, 2, torch.Generator().manual_seed(1), finger_weights=(1, 1, 0, 0, 0))
    assert not np.isin(maps.numpy(), [3, 4, 5]).any()


def test_a_patch_radius_keeps_each_finger_near_its_most_likely_point():
    xyz = torch.linspace(0, 1, 40)[:, None] * torch.tensor([1.0, 0.0, 0.0])  # 40 points on a line of length 1
    lo = scores(40, {1: list(range(0, 8)) + [30, 31, 32]})  # the thumb's argmax: two blobs
    lo[0, 1, 2] += 3.0  # its most likely point is in the first
    lab = decode_labels(lo, xyz, (1, 0, 0, 0, 0), k=3, patch_radius=0.08)[0]
    # Within 0.08 of point 2 (at 0.051): points 0..5; the second blob goes back to "none".
    assert torch.nonzero(lab == 1)[:, 0].tolist() == [0, 1, 2, 3, 4, 5]
    # A radius so small that only the anchor stays: the top-up refills the thumb to k, in the
    # first blob (where its next most likely points are), not the second.
    lab = decode_labels(lo, xyz, (1, 0, 0, 0, 0), k=3, patch_radius=1e-6)[0]
    kept = torch.nonzero(lab == 1)[:, 0].tolist()
    assert len(kept) == 3 and 2 in kept and max(kept) <= 7
    # No radius: the argmax as it was.
    lab = decode_labels(lo, xyz, (1, 0, 0, 0, 0), k=3)[0]
    assert torch.nonzero(lab == 1)[:, 0].tolist() == list(range(8)) + [30, 31, 32]


def test_sampled_maps_keep_each_finger_within_the_patch_radius():
    from model.cvae.decoding import PATCH_RADIUS_M

    torch.manual_seed(0)
    net = ContactCVAE(CVAEConfig(encoder_dims=(32,), decoder_dims=(32,), latent=8, emb_dim=8)).eval()
    xyz = torch.randn(600, 3) * 0.04  # a blob some 16 cm across, in metres
    whole = net.sample(xyz, 3, generator=torch.Generator().manual_seed(0), patch_radius_m=None)
    maps = net.sample(xyz, 3, generator=torch.Generator().manual_seed(0))
    spread = []
    for lab, full in zip(maps, whole, strict=True):
        for c in range(1, 6):
            own, k = xyz[lab == c], 10  # k for 600 points
            assert len(own) >= k
            if len(own) > k:  # no top-up: every point is an argmax point within the radius of one
                assert torch.cdist(own, own).max() <= 2 * PATCH_RADIUS_M + 1e-6
            spread.append(torch.cdist(xyz[full == c], xyz[full == c]).max() if (full == c).any() else 0)
    assert max(spread) > 2 * PATCH_RADIUS_M  # without the radius this random network smears wider
