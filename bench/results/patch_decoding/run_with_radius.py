"""Experiment: the grasp benchmark with CVAE maps decoded with a patch radius (metres), in-process (workers 1)."""

import sys

import torch

from model.contact.annotate import scaled_k
from model.cvae import network
from model.cvae.decoding import decode_labels

R = float(sys.argv[1])


@torch.no_grad()
def sample(self, xyz, n_samples=1, generator=None, finger_weights=(1.0,) * 5, k=None):
    logits = self.sample_logits(xyz, n_samples, generator)
    pts = xyz if xyz.dim() == 2 else xyz[0]
    return decode_labels(logits, pts, finger_weights, scaled_k(logits.shape[2]) if k is None else k, patch_radius=R)


network.ContactCVAE.sample = sample
from service.cli.main import main  # noqa: E402  (after the patch, as the experiment ran)

sys.exit(main(sys.argv[2:]))
