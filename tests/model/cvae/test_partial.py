"""Partial-view augmentation: a whole labelled cloud becomes a completed one-sided view of it."""

import numpy as np
import trimesh

from model.cvae.partial import LABEL_RADIUS_M, partial_example


def test_a_view_of_a_labelled_box_keeps_its_labels_where_the_surface_is():
    box = trimesh.creation.box((0.08, 0.05, 0.03))
    pts = np.asarray(trimesh.sample.sample_surface(box, 3000, seed=0)[0])
    labels = np.where(pts[:, 0] > 0.035, 1, np.where(pts[:, 0] < -0.035, 2, 0))  # thumb on +x, index on -x
    counts = []
    for seed in range(6):
        v, lab = partial_example(pts, labels, np.random.default_rng(seed))
        assert v.dtype == np.float32 and lab.dtype == np.int64 and len(v) == len(lab)
        assert 0.3 * len(pts) < len(v) < 1.1 * len(pts)  # about half seen, plus its mirror image
        # Every labelled point lies on the box near its finger's face (noise and mirroring included).
        _, gap, _ = trimesh.proximity.closest_point(box, v[lab > 0].astype(np.float64))
        assert np.percentile(gap, 95) < LABEL_RADIUS_M + 0.003
        assert (v[lab == 1][:, 0] > 0.02).all() and (v[lab == 2][:, 0] < -0.02).all()
        counts.append(((lab == 1).sum(), (lab == 2).sum()))
    # Views from random sides: both fingers' faces are labelled in most of them, seen or guessed.
    assert sum(a > 0 and b > 0 for a, b in counts) >= 4
