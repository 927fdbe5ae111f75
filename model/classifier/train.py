"""Training the grasp classifier on a data-engine run, with checkpoints and resumption.

``out_dir`` receives ``checkpoint.pt`` (resumes), ``metrics.jsonl`` (one line per epoch: losses,
accuracy, ROC AUC, and per-kind accuracy on the validation objects; with the hold head, its
accuracy and AUC on the validation grasps whose hold is known) and ``classifier.pt`` (the best
weights by validation AUC, the mean of both heads' with the hold head, with the hand vertex ids and
the object point count the network was trained on and the hand model they belong to).

The hold head's loss is binary cross-entropy over the examples with a known hold label, its
positive class re-weighted like the success head's, added to the success loss with weight 1.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader

from ..data.engine import hold_labels
from ..data.splits import grasp_files, split_by_object
from ..errors import InputError
from ..hand.asset import load_hand_asset
from ..hand.layer import HandLayer
from ..io.checkpoint import resume, save_checkpoint
from .dataset import GraspDataset, GroupBatchSampler, build_examples, group_views
from .inputs import hand_point_ids
from .network import ClassifierConfig, GraspClassifier
from .weights import save_weights


@dataclass(frozen=True)
class ClassifierTrainConfig:
    """hand_points / object_points: how many of each the network reads (chosen by
    ``bench/classifier_cost.py``); perturbed_per_positive: perturbed negatives made per kept grasp;
    data_dir: one data-engine run's folder or a list of several, pooled. The hold head learns
    six-direction strict success (:func:`~model.data.engine.hold_labels`)."""

    data_dir: str | list[str]
    out_dir: str
    epochs: int = 20
    batch_size: int = 32
    lr: float = 1e-3
    seed: int = 0
    val_fraction: float = 0.1
    threads: int = 2
    hand_points: int = 256
    object_points: int = 512
    perturbed_per_positive: int = 2
    #: Weight of the sibling ranking loss (0: none; see :func:`sibling_rank_loss`); with it, batches
    #: hold whole attempts.
    rank_weight: float = 0.0
    hand_model: str = "builtin"
    network: ClassifierConfig = field(default_factory=lambda: ClassifierConfig(hold_head=True))
    #: Probability that an attempt's grasps are judged on a completed one-sided view of its object
    #: in an epoch (:func:`~model.classifier.dataset.group_views`), of ``partial_copies`` made per
    #: attempt (seeded, remade on resumption); with it, the validation grasps are also judged on
    #: views, and the kept epoch is chosen on both.
    partial_views: float = 0.0
    partial_copies: int = 2

    def __post_init__(self) -> None:
        if not 0.0 <= self.partial_views <= 1.0:
            raise InputError(f"partial_views is a probability in [0, 1], got {self.partial_views}", "partial_views")
        if self.partial_views > 0 and self.partial_copies < 1:
            raise InputError(
                f"partial_copies must be >= 1 with partial views, got {self.partial_copies}", "partial_copies"
            )


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (the Mann-Whitney statistic, ties counted half); NaN with one class."""
    s, y = np.asarray(scores, dtype=np.float64), np.asarray(labels).astype(bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    ranks = np.empty(len(order))
    allv = np.concatenate([pos, neg])[order]
    # Average ranks over ties.
    i = 0
    while i < len(allv):
        j = i
        while j + 1 < len(allv) and allv[j + 1] == allv[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def sibling_top1(scores: np.ndarray, labels: np.ndarray, groups: np.ndarray) -> tuple[float, float, int]:
    """Best-of-n within attempts, offline: over the groups with at least two examples of known label
    (labels >= 0), the mean label of each group's top-scored example and the mean of each group's
    mean label (what a random pick gets) -> (top-1, random, groups counted); NaNs when none."""
    top, base = [], []
    for g in np.unique(groups):
        m = (groups == g) & (labels >= 0)
        if m.sum() < 2:
            continue
        top.append(labels[m][np.argmax(scores[m])])
        base.append(labels[m].mean())
    if not top:
        return float("nan"), float("nan"), 0
    return float(np.mean(top)), float(np.mean(base)), len(top)


def sibling_rank_loss(z: torch.Tensor, y: torch.Tensor, groups: torch.Tensor) -> torch.Tensor:
    """Pairwise logistic ranking within attempts: mean softplus(−(z_i − z_j)) over the pairs of one
    group with y_i > y_j (labels 0 / 1, -1 unknown and left out); 0 when the batch has no such pair.
    It asks the network what best-of-n asks of it: to order the grasps of one object."""
    pair = (groups[:, None] == groups[None, :]) & (y[:, None] > y[None, :]) & (y[None, :] >= 0)
    if not pair.any():
        return z.sum() * 0.0
    return F.softplus(-(z[:, None] - z[None, :])[pair]).mean()


def _evaluate(model: GraspClassifier, loader: DataLoader, kinds: list[str]) -> dict:
    model.eval()
    logits, labels, holds, groups = [], [], [], []
    with torch.no_grad():
        for hand, obj, y, hold, group in loader:
            logits.append(model.logits(hand, obj).numpy())
            labels.append(y.numpy())
            holds.append(hold.numpy())
            groups.append(group.numpy())
    zz, y, hold = np.concatenate(logits), np.concatenate(labels), np.concatenate(holds)
    grp = np.concatenate(groups)
    z = zz[:, 0]
    pred = z > 0
    loss = float(F.binary_cross_entropy_with_logits(torch.from_numpy(z), torch.from_numpy(y)).item())
    k = np.asarray(kinds)
    out = {
        "val_loss": loss,
        "val_accuracy": float(np.mean(pred == y.astype(bool))),
        "val_auc": roc_auc(z, y),
        "val_accuracy_by_kind": {
            kind: float(np.mean(pred[k == kind] == y[k == kind].astype(bool))) for kind in sorted(set(kinds))
        },
        "val_count_by_kind": {kind: int(np.sum(k == kind)) for kind in sorted(set(kinds))},
    }
    # Best-of-n among the grasps DCoG made from one map (its candidates), perturbed copies left out.
    judged = np.isin(k, ("kept", "failed"))
    top, rand, n = sibling_top1(z[judged], y[judged], grp[judged])
    out.update({"val_sibling_top1": top, "val_sibling_random": rand, "val_sibling_groups": n})
    if model.cfg.hold_head:
        known = hold >= 0
        zh, yh = zz[known, 1], hold[known]
        judged = known & judged
        out.update(
            {
                "val_hold_examples": int(known.sum()),
                "val_hold_accuracy": float(np.mean((zh > 0) == yh.astype(bool))) if known.any() else float("nan"),
                "val_hold_auc": roc_auc(zh, yh),
                "val_hold_auc_judged": roc_auc(zz[judged, 1], hold[judged]),
                "val_success_auc_judged": roc_auc(z[judged], y[judged]),
            }
        )
        top, rand, _ = sibling_top1(zz[judged, 1], hold[judged], grp[judged])
        out.update({"val_hold_sibling_top1": top, "val_hold_sibling_random": rand})
    return out


def selection_score(metrics: dict) -> float:
    """What picks the kept epoch: the success head's validation AUC, averaged with the hold head's
    where it has one, and with the same on one-sided views where they were judged (``view_``
    keys) and on the grasps made on camera views where there are some (``camera_`` keys); NaN
    counts as 0."""
    aucs = []
    for prefix in [p for p in ("", "view_", "camera_") if f"{p}val_auc" in metrics]:
        aucs += [metrics[f"{prefix}val_auc"]]
        aucs += [metrics[f"{prefix}val_hold_auc"]] if f"{prefix}val_hold_auc" in metrics else []
    return float(np.mean([0.0 if np.isnan(a) else a for a in aucs]))


def hold_loss(logit: torch.Tensor, hold: torch.Tensor, pos_weight: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of the hold head over the examples whose hold is known (hold >= 0);
    0 when none in the batch is."""
    known = hold >= 0
    if not known.any():
        return logit.sum() * 0.0
    return F.binary_cross_entropy_with_logits(logit[known], hold[known], pos_weight=pos_weight)


@dataclass(frozen=True)
class _Data:
    """What one training run reads: the examples, the training set, and the loaders of the
    validation set, of it seen as partial views (or None) and of its grasps made on camera views
    (or None); pos_weight / hold_pos_weight: negatives over positives, for each head's loss."""

    train_ex: list
    val_ex: list
    train_set: GraspDataset
    val_loader: DataLoader
    view_loader: DataLoader | None
    camera_loader: DataLoader | None
    pos_weight: torch.Tensor
    hold_pos_weight: torch.Tensor


def train_classifier(cfg: ClassifierTrainConfig, progress: Callable[[int, int, float], None] | None = None) -> dict:
    """Train (or resume) and return the last epoch's metrics."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(asdict(cfg), indent=1))
    asset = load_hand_asset(cfg.hand_model)
    hand_ids = hand_point_ids(asset.v_template, cfg.hand_points)
    data = _data(cfg, HandLayer(asset), hand_ids)
    model = GraspClassifier(cfg.network)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    ckpt = out / "checkpoint.pt"
    start, best = resume(ckpt, model, opt)
    g = torch.Generator().manual_seed(cfg.seed)
    metrics: dict = {}
    for epoch in range(start, cfg.epochs):
        t0 = time.perf_counter()
        data.train_set.epoch = epoch
        loss = _train_epoch(model, opt, data, cfg, g)
        metrics = {
            "epoch": epoch + 1,
            "train_loss": loss,
            "train_examples": len(data.train_ex),
            "val_examples": len(data.val_ex),
            **_validation(model, data),
        }
        metrics["seconds"] = time.perf_counter() - t0
        with open(out / "metrics.jsonl", "a") as f:
            f.write(json.dumps(metrics) + "\n")
        if selection_score(metrics) > best:
            best = selection_score(metrics)
            extra = {"epoch": epoch + 1, "val": metrics}
            save_weights(out / "classifier.pt", model, hand_ids, cfg.object_points, asset.identity(), extra)
        save_checkpoint(ckpt, model, opt, epoch + 1, best)
        if progress:
            progress(epoch + 1, cfg.epochs, metrics["train_loss"])
    return metrics


def _data(cfg: ClassifierTrainConfig, layer: HandLayer, hand_ids: np.ndarray) -> _Data:
    """The kept and failed grasps (and their perturbations) split by object into a training set
    and validation loaders; InputError when the data cannot train what ``cfg`` asks for."""
    files = grasp_files(cfg.data_dir) + grasp_files(cfg.data_dir, "negatives")
    train_files, val_files = split_by_object(files, cfg.val_fraction)
    if not train_files or not val_files:
        raise InputError(f"need grasps of several objects, got {len(train_files)}/{len(val_files)}", "data")
    holds = hold_labels(cfg.data_dir)
    n = cfg.perturbed_per_positive
    train_ex = build_examples(train_files, layer, hand_ids, n, cfg.seed, progress=True, holds=holds)
    val_ex = build_examples(val_files, layer, hand_ids, n, cfg.seed + 1, holds=holds)
    if len({e.label for e in train_ex}) < 2:
        raise InputError("the training grasps hold only one class (need kept and failed grasps)", "data")
    train_set = GraspDataset(train_ex, cfg.object_points, augment=True, seed=cfg.seed)
    val_set = GraspDataset(val_ex, cfg.object_points, seed=cfg.seed)
    view_loader = None
    if cfg.partial_views > 0:
        views = group_views(train_ex, train_set.groups, cfg.partial_copies, cfg.seed)
        train_set = GraspDataset(train_ex, cfg.object_points, True, cfg.seed, views, cfg.partial_views)
        val_views = group_views(val_ex, val_set.groups, 1, cfg.seed + 1)
        view_set = GraspDataset(val_ex, cfg.object_points, seed=cfg.seed, views=val_views, partial=1.0)
        view_loader = DataLoader(view_set, batch_size=64)
    # Grasps made on camera views, as the service makes them: the figures the view classifier is for.
    camera_val = [e for e in val_ex if e.camera]
    camera_loader = None
    if camera_val and len(camera_val) < len(val_ex):
        camera_loader = DataLoader(GraspDataset(camera_val, cfg.object_points, seed=cfg.seed), batch_size=64)
    n_pos = sum(e.label for e in train_ex)
    known = [e.hold for e in train_ex if e.hold >= 0]
    if cfg.network.hold_head and not known:
        raise InputError(
            "the hold head needs grasps judged by the six-direction hold test; this run has none "
            "(make the data with the hold test, or train with hold_head=False)",
            "data",
        )
    return _Data(
        train_ex,
        val_ex,
        train_set,
        DataLoader(val_set, batch_size=64),
        view_loader,
        camera_loader,
        torch.tensor((len(train_ex) - n_pos) / max(1, n_pos)),
        torch.tensor((len(known) - sum(known)) / max(1, sum(known))),
    )


def _train_epoch(
    model: GraspClassifier, opt: torch.optim.Optimizer, data: _Data, cfg: ClassifierTrainConfig, g: torch.Generator
) -> float:
    """One pass over the training set -> its mean loss: each head's weighted cross-entropy, plus
    the sibling ranking loss when ``cfg.rank_weight`` > 0 (batches then hold whole groups)."""
    model.train()
    train_set = data.train_set
    if cfg.rank_weight > 0:
        loader = DataLoader(train_set, batch_sampler=GroupBatchSampler(train_set.groups, cfg.batch_size, g))
    else:
        loader = DataLoader(train_set, batch_size=cfg.batch_size, shuffle=True, generator=g, drop_last=True)
    losses = []
    for hand, obj, y, hold, group in loader:
        z = model.logits(hand, obj)
        loss = F.binary_cross_entropy_with_logits(z[:, 0], y, pos_weight=data.pos_weight)
        if cfg.network.hold_head:
            loss = loss + hold_loss(z[:, 1], hold, data.hold_pos_weight)
        if cfg.rank_weight > 0:
            rank = sibling_rank_loss(z[:, 0], y, group)
            if cfg.network.hold_head:
                rank = rank + sibling_rank_loss(z[:, 1], hold, group)
            loss = loss + cfg.rank_weight * rank
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return float(np.mean(losses))


def _validation(model: GraspClassifier, data: _Data) -> dict:
    """The validation figures (:func:`_evaluate`) on the whole clouds, and with ``view_`` and
    ``camera_`` prefixes on their partial views and on the grasps made on camera views."""
    kinds = [e.kind for e in data.val_ex]
    metrics = dict(_evaluate(model, data.val_loader, kinds))
    if data.view_loader is not None:
        metrics.update({f"view_{k}": v for k, v in _evaluate(model, data.view_loader, kinds).items()})
    if data.camera_loader is not None:
        judged = _evaluate(model, data.camera_loader, [e.kind for e in data.val_ex if e.camera])
        metrics.update({f"camera_{k}": v for k, v in judged.items()})
    return metrics
