"""Best-of-n: one answer among the grasps of n drawn contact maps.

Each drawn map gives one DCoG run, whose own answer is its candidate with the lowest E_pen above
the threshold (the paper's rule). Among the n answers:

- ``"classifier"``: the one the grasp classifier finds most likely to be good, p = exp(−E_net),
  read at the final hand (whether or not E_net pulled during the run);
- ``"dcog"``: DCoG's rule again, across the n answers.

Without a classifier for this hand, ``"classifier"`` falls back to ``"dcog"`` and says so.
Frames: the classifier reads metres centred at the cloud's centroid, the frame it was trained in;
results are in the caller's frame and units, and each result's ``frame`` converts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from .classifier.train import TrainedClassifier
from .dcog.grasp import GraspResult
from .dcog.optimizer import rank_candidates
from .errors import InputError

RULES = ("classifier", "dcog")
#: The rule the service's n_samples and the library use unless told otherwise.
DEFAULT_RULE = "classifier"


def classifier_probabilities(
    classifier: TrainedClassifier, points: np.ndarray, results: Sequence[GraspResult], seed: int = 0
) -> np.ndarray:
    """points: (N, 3) the cloud in the results' frame and units -> (n,) p of each result's answer."""
    frame = results[0].frame
    pts = np.asarray(points, dtype=np.float64) * frame.scale - frame.centroid_m
    hands = np.stack([r.best.vertices * r.frame.scale - r.frame.centroid_m for r in results])
    device = next(classifier.model.parameters()).device
    dtype = next(classifier.model.parameters()).dtype
    net = classifier.energy(len(pts), seed=seed)
    with torch.no_grad():
        e = net(torch.as_tensor(hands[:, classifier.hand_ids], dtype=dtype, device=device),
                torch.as_tensor(pts, dtype=dtype, device=device))  # fmt: skip
    return np.exp(-e.cpu().numpy().astype(np.float64))


def best_of(
    results: Sequence[GraspResult],
    rule: str = "classifier",
    classifier: TrainedClassifier | None = None,
    points: np.ndarray | None = None,
    pen_threshold: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, list[str]]:
    """The n results ranked, best first -> (order (n,) indices into results, notes).

    points: the cloud the results were grasped on (the classifier rule needs it)."""
    if rule not in RULES:
        raise InputError(f"rule must be one of {RULES}, got {rule!r}", "rank")
    if not results:
        raise InputError("best_of needs at least one result", "results")
    if len(results) == 1:
        return np.zeros(1, dtype=np.int64), []  # nothing to choose: no classifier pass on the job's path
    notes: list[str] = []
    if rule == "classifier" and (classifier is None or points is None):
        notes.append("no classifier for this hand: the samples are ranked by DCoG's rule")
        rule = "dcog"
    if rule == "classifier":
        p = classifier_probabilities(classifier, points, results, seed)
        return np.argsort(-p, kind="stable"), notes
    pen = np.array([r.best.energies["pen"] for r in results])
    dis = np.array([r.best.energies["dis"] for r in results])
    return rank_candidates(pen, dis, pen_threshold), notes
