"""Partial-view augmentation: a whole labelled cloud becomes one camera's view of it, with its guessed back."""

import numpy as np
import trimesh

from model.cvae.partial import NOISE_M, partial_example


def test_a_view_of_a_labelled_box_keeps_its_labels_where_the_surface_is():
    box = trimesh.creation.box((0.08, 0.05, 0.03))
    pts = np.asarray(trimesh.sample.sample_surface(box, 3000, seed=0)[0])
    labels = np.where(pts[:, 0] > 0.035, 1, np.where(pts[:, 0] < -0.035, 2, 0))  # thumb on +x, index on -x
    seen_faces, backs = [], []
    for seed in range(6):
        v, lab = partial_example(pts, labels, np.random.default_rng(seed))
        assert v.dtype == np.float32 and lab.dtype == np.int64 and len(v) == len(lab)
        assert len(v) % 2 == 0
        front = len(v) // 2  # the view, then a guessed back point behind each of its points
        assert 0.1 * len(pts) < front < 0.65 * len(pts)  # one side, at most half of a convex object
        # Every labelled point lies on the box near its finger's face, within the depth noise.
        _, gap, _ = trimesh.proximity.closest_point(box, v[lab > 0].astype(np.float64))
        assert np.percentile(gap, 95) < 3 * NOISE_M[1]
        assert (v[lab == 1][:, 0] > 0.03).all() and (v[lab == 2][:, 0] < -0.03).all()
        seen_faces.append((lab[:front] > 0).any())
        backs.append((lab[front:] > 0).any())
    assert sum(seen_faces) >= 3  # random sides: some views see a finger's face
    # a back guessed well enough lands on the faces the camera could not see, and takes their labels
    assert sum(backs) >= 2
