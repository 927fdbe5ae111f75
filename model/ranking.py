"""Choosing answers: one candidate of a DCoG run, and one run among the grasps of n drawn maps.

Within one run (:func:`choose_answer`), DCoG's own answer is the candidate with the lowest E_pen
above the threshold (the paper's rule, ``"dcog"``). With ``"hold"`` the classifier's hold head
chooses instead, among the candidates that ran every iteration (successive halving's survivors:
a hand pruned a fifth of the way through is not a finished grasp), because the hold head is
trained to predict the six-direction hold test that DCoG's rule does not see. Among the
survivors, those that the naturalness verdict calls natural, judged on the cloud itself, go
first: a grasp that holds but no person would make is not the answer to give.

Among the n runs' answers (:func:`best_of`):

- ``"classifier"``: the one the grasp classifier finds most likely to be good, p = exp(−E_net),
  read at the final hand (whether or not E_net pulled during the run);
- ``"hold"``: the one its hold head finds most likely to pass the six-direction hold test with the
  protocol's penetration bound (strict success);
- ``"dcog"``: DCoG's rule again, across the n answers.

Without a classifier for this hand, ``"classifier"`` and ``"hold"`` fall back to ``"dcog"``, and
``"hold"`` with a classifier that has no hold head falls back to ``"classifier"``; each says so.
Frames: the classifier reads metres centred at the cloud's centroid, the frame it was trained in;
results are in the caller's frame and units, and each result's ``frame`` converts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import torch

from .classifier.weights import TrainedClassifier
from .dcog.generate import DCoGRun
from .dcog.optimizer import rank_candidates
from .errors import InputError
from .evaluation.naturalness import NaturalnessConfig, naturalness
from .geometry.mesh import vertex_normals
from .hand.asset import HandAsset
from .hand.regions import HandRegions

RULES = ("classifier", "hold", "dcog")
#: Two grasps are distinct when their fingertips lie this far apart on average (metres).
MIN_DISTINCT_M = 0.02
MAX_GRASPS = 16
#: The rule the service's n_samples and the library use unless told otherwise: the hold head, which
#: picks the draw most likely to hold in all six directions (strict success).
DEFAULT_RULE = "hold"
ANSWER_RULES = ("hold", "dcog")
#: How the library chooses one run's answer unless told otherwise (the module's docstring says why).
DEFAULT_ANSWER = "hold"


def first_natural(
    result: DCoGRun, order: Sequence[int], asset: HandAsset, regions: HandRegions, points: np.ndarray
) -> int | None:
    """The first of ``order`` (indices into result.candidates) that the naturalness verdict
    (:func:`model.evaluation.naturalness.naturalness`) calls natural, judged on the cloud itself;
    None when none is. Candidates are judged in that order and the search stops at the first
    natural one (about 0.1 s each on one core). points: (N, 3) the cloud in the result's frame and
    units; ``asset`` is the right hand the run posed. With no mesh, the nearest cloud point stands
    for the surface and there are no normals; a finger touches within the verdict's 5 mm or the
    cloud's median spacing, whichever is larger, so that a sparse cloud of a large box still reads
    a finger on its face as touching."""
    from scipy.spatial import cKDTree

    f = result.frame
    cloud = np.asarray(points, dtype=np.float64) * f.scale
    spacing_mm = float(np.median(cKDTree(cloud).query(cloud, k=2)[0][:, 1])) * 1e3
    config = NaturalnessConfig(contact_mm=max(NaturalnessConfig.contact_mm, spacing_mm))
    for i in order:
        c = result.candidates[i]
        v = np.asarray(c.vertices, dtype=np.float64) * f.scale
        verdict = naturalness(
            v, vertex_normals(v, asset.faces), np.asarray(c.mano.hand_pose), asset, regions, cloud, None, config
        )
        if verdict.natural:
            return int(i)
    return None


def choose_answer(
    result: DCoGRun,
    rule: str,
    classifier: TrainedClassifier | None,
    points: np.ndarray,
    seed: int = 0,
    hand: tuple[HandAsset, HandRegions] | None = None,
) -> tuple[DCoGRun, list[str]]:
    """The run with its candidates re-ranked by ``rule`` -> (result, notes).

    "hold": the survivors (``pruned_at`` None) by the hold head's probability, best first, except
    that the most likely natural one answers (:func:`first_natural`, when ``hand``, the right hand
    the run posed and its regions, is given); then the pruned ones in DCoG's order. Without a
    classifier with a hold head for this hand, DCoG's order stays and a note says so. "dcog": the result as
    it is. points: (N, 3) the cloud in the result's frame and units."""
    if rule not in ANSWER_RULES:
        raise InputError(f"answer rule must be one of {ANSWER_RULES}, got {rule!r}", "answer")
    if rule == "dcog" or len(result.candidates) == 1:
        return result, []
    if classifier is None or not classifier.model.cfg.hold_head:
        why = "no classifier for this hand" if classifier is None else "the classifier has no hold head"
        return result, [f"{why}: the answer is DCoG's (the lowest E_pen)"]
    alive = [i for i, c in enumerate(result.candidates) if c.pruned_at is None]
    if len(alive) < 2:
        natural = None if hand is None else first_natural(result, [0], *hand, points) is not None
        return replace(result, answer_rule="hold", answer_natural=natural), []
    survivors = replace(result, candidates=[result.candidates[i] for i in alive])
    p = candidate_probabilities(classifier, points, survivors, seed, "hold")
    likely = [int(i) for i in np.argsort(-p, kind="stable")]
    answer = None if hand is None else first_natural(survivors, likely, *hand, points)
    if answer is not None:
        likely = [answer] + [i for i in likely if i != answer]
    order = [alive[i] for i in likely] + [i for i, c in enumerate(result.candidates) if c.pruned_at is not None]
    cands = [replace(result.candidates[i], rank=r) for r, i in enumerate(order)]
    natural = None if hand is None else answer is not None
    return replace(result, candidates=cands, answer_rule="hold", answer_natural=natural), []


def maps_at_most(n_samples: int, map_given: bool, camera: bool, answer: str = DEFAULT_ANSWER) -> int:
    """How many maps a request may grasp: ``n_samples``, or 2 where one drawn map of a whole
    cloud (no camera) is answered by the hold rule, which may draw a second
    (:func:`wants_second_map`). Progress counts this many maps' iterations from the start."""
    return 2 if n_samples == 1 and not map_given and not camera and answer == "hold" else n_samples


def wants_second_map(run: DCoGRun) -> bool:
    """Whether a single-map request should draw a second map: the run's answer was judged on
    the cloud (the hold rule, with a classifier that has a hold head) and is not natural, and
    the cloud is of the whole surface (a camera view's verdict reads a guessed back). Where the
    first map gives no natural grasp, most often a thumb opposing no finger or four fingers
    without the thumb, another draw of the map usually does."""
    return run.answer_natural is False and run.seen is None


def second_map_order(first: DCoGRun, second: DCoGRun) -> list[int]:
    """The two runs of a retried single-map request, the answering one first -> indices: the
    second map's run answers when its answer is natural, else the first's stands."""
    return [1, 0] if second.answer_natural else [0, 1]


def classifier_probabilities(
    classifier: TrainedClassifier,
    points: np.ndarray,
    results: Sequence[DCoGRun],
    seed: int = 0,
    head: str = "success",
) -> np.ndarray:
    """points: (N, 3) the cloud in the results' frame and units -> (n,) p of each result's answer:
    of success under the protocol (head "success", exp(−E_net)) or of six-direction strict success
    (head "hold", which needs a classifier with the hold head)."""
    frame = results[0].frame
    hands = np.stack([r.best.vertices * r.frame.scale - r.frame.centroid_m for r in results])
    return _probabilities(
        classifier, np.asarray(points, dtype=np.float64) * frame.scale - frame.centroid_m, hands, seed, head
    )


def candidate_probabilities(
    classifier: TrainedClassifier, points: np.ndarray, result: DCoGRun, seed: int = 0, head: str = "success"
) -> np.ndarray:
    """points: (N, 3) the cloud in the result's frame and units -> (C,) p of each of the result's
    candidates (heads as in :func:`classifier_probabilities`), read at its final hand whether or
    not E_net pulled during the run."""
    f = result.frame
    hands = np.stack([c.vertices * f.scale - f.centroid_m for c in result.candidates])
    return _probabilities(classifier, np.asarray(points, dtype=np.float64) * f.scale - f.centroid_m, hands, seed, head)


def _probabilities(
    classifier: TrainedClassifier, pts: np.ndarray, hands: np.ndarray, seed: int, head: str
) -> np.ndarray:
    """pts: (N, 3), hands: (n, V, 3), metres centred at the cloud's centroid -> (n,) p."""
    if head not in ("success", "hold"):
        raise InputError(f"head must be 'success' or 'hold', got {head!r}", "head")
    if head == "hold" and not classifier.model.cfg.hold_head:
        raise InputError("this classifier has no hold head: retrain it with hold_head=True", "head")
    device = next(classifier.model.parameters()).device
    dtype = next(classifier.model.parameters()).dtype
    net = classifier.energy(len(pts), seed=seed)
    hand_t = torch.as_tensor(hands[:, classifier.hand_ids], dtype=dtype, device=device)
    pts_t = torch.as_tensor(pts, dtype=dtype, device=device)
    with torch.no_grad():
        if head == "success":
            return np.exp(-net(hand_t, pts_t).cpu().numpy().astype(np.float64))
        logit = classifier.model.logits(hand_t, pts_t[net.obj_idx])[:, 1]
    return torch.sigmoid(logit.double()).cpu().numpy()


def best_of(
    results: Sequence[DCoGRun],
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
    if rule in ("classifier", "hold") and (classifier is None or points is None):
        notes.append("no classifier for this hand: the samples are ranked by DCoG's rule")
        rule = "dcog"
    if rule == "hold" and not classifier.model.cfg.hold_head:
        notes.append("the classifier has no hold head: the samples are ranked by its success probability")
        rule = "classifier"
    if rule in ("classifier", "hold"):
        p = classifier_probabilities(classifier, points, results, seed, "success" if rule == "classifier" else "hold")
        return np.argsort(-p, kind="stable"), notes
    pen = np.array([r.best.energies["pen"] for r in results])
    dis = np.array([r.best.energies["dis"] for r in results])
    return rank_candidates(pen, dis, pen_threshold), notes


def distinct_grasps(
    tips: np.ndarray, scores: Sequence[float | None], finished: Sequence[bool], k: int, min_distance: float
) -> list[int]:
    """Up to ``k`` pairwise distinct grasps among candidates in ranked order, the first (the
    answer) always among them -> their indices, best first.

    tips: (C, 5, 3) each candidate's fingertips; scores: (C,) the classifier's score of each
    (None: unscored, keep the ranked order); finished: (C,) False for hands successive halving
    stopped early, which come last; min_distance: two grasps are distinct when their mean
    fingertip distance is at least this (tips' units). Greedy: after the answer, candidates by
    score, best first, each taken if it is distinct from every one taken."""
    if k < 1:
        raise InputError(f"n_grasps must be >= 1, got {k}", "n_grasps")
    t = np.asarray(tips, dtype=np.float64)
    order = sorted(
        range(1, len(t)),
        key=lambda i: (not finished[i], -(scores[i] if scores[i] is not None else -np.inf), i),
    )
    chosen = [0]
    for i in order:
        if len(chosen) == k:
            break
        if all(np.linalg.norm(t[i] - t[j], axis=1).mean() >= min_distance for j in chosen):
            chosen.append(i)
    return chosen
