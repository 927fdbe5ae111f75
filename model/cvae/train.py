"""Training the contact-map CVAE on the data engine's grasps, with checkpoints and resumption.

``out_dir`` receives ``checkpoint.pt`` (model, optimizer, epoch: resumes), ``metrics.jsonl`` (one
line per epoch: losses, per-class Dice/IoU on the validation objects, see
:mod:`model.cvae.evaluate`) and ``cvae.pt`` (the best weights by the mean contact-class Dice of
the best of ``val_samples`` prior samples, with their config).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from ..data.splits import grasp_files, split_by_object
from ..errors import InputError
from ..io.checkpoint import resume, save_checkpoint
from .dataset import ContactMapDataset
from .evaluate import score_maps
from .losses import class_weights, cvae_loss
from .network import ContactCVAE, CVAEConfig
from .weights import save_weights


@dataclass(frozen=True)
class CVAETrainConfig:
    """data_dir: one data-engine run's folder or a list of several, pooled; val_limit: score at
    most this many validation grasps each epoch, evenly spaced over them in file order (None: all;
    scoring costs about half a training step per grasp, so tens of thousands of grasps need it);
    holding_only: train and validate on the kept grasps known to hold in all six directions (strict
    success), leaving out those that only pass the protocol and those of runs without the hold test;
    target: what the CVAE learns to draw, "contacts" (the grasp's annotated fingertip contacts, the
    paper's target) or "proposal" (the map DCoG was given when it made the grasp, one example per
    attempt, from the attempt's answer: the rank-0 candidate). DCoG does not return to the map it
    was given (a grasp's own contacts, fed back, make worse grasps: the "only opt." row), so the
    proposal that led to a good answer is the map to learn when the maps are for DCoG."""

    data_dir: str | list[str]
    out_dir: str
    epochs: int = 40
    batch_size: int = 16
    lr: float = 5e-4
    seed: int = 0
    val_fraction: float = 0.1
    threads: int = 2
    train_points: int | None = 512
    val_samples: int = 4
    val_limit: int | None = None
    holding_only: bool = False
    keep_every: int = 0
    target: str = "contacts"
    #: The probability that a training example is replaced by a completed one-sided view of it
    #: (:mod:`model.cvae.partial`), of ``partial_copies`` made per example before training.
    partial_views: float = 0.0
    partial_copies: int = 2
    network: CVAEConfig = field(default_factory=CVAEConfig)


TARGETS = ("contacts", "proposal")


def answer_files(files: list[Path]) -> list[Path]:
    """The grasp files of DCoG's answers (rank 0): one per attempt, the one its map is judged by."""
    out = []
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            if int(z["rank"]) == 0:
                out.append(f)
    if not out:
        raise InputError("no kept grasp in these runs is an attempt's answer (rank 0)", "data")
    return out


def holding_files(files: list[Path], data_dir) -> list[Path]:
    """The grasp files whose grasp holds in all six directions (the file's own label, or its run's
    log for files written before the label was)."""
    from ..data.engine import grasp_hold_label, hold_labels

    logged = hold_labels(data_dir)
    out = []
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            if grasp_hold_label(z, f, logged) == 1:
                out.append(f)
    if not out:
        raise InputError("no grasp in these runs is known to hold in all six directions (holding_only)", "data")
    return out


def train_cvae(cfg: CVAETrainConfig, progress: Callable[[int, int, float], None] | None = None) -> dict:
    """Train (or resume) and return the last epoch's metrics."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(asdict(cfg), indent=1))
    train_set, val_set = _datasets(cfg, out)
    weights = class_weights(torch.cat([train_set[i][1] for i in range(len(train_set))]))
    model = ContactCVAE(cfg.network)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    # Halve the rate at 30, 60, 80 and 90 % of the epochs (GrainGrasp's released schedule).
    sched = torch.optim.lr_scheduler.MultiStepLR(
        opt, milestones=[max(1, round(cfg.epochs * x)) for x in (0.3, 0.6, 0.8, 0.9)], gamma=0.5
    )
    ckpt = out / "checkpoint.pt"
    start, best = resume(ckpt, model, opt, sched)
    g = torch.Generator().manual_seed(cfg.seed)
    val_loader = DataLoader(val_set, batch_size=cfg.batch_size)
    metrics: dict = {}
    for epoch in range(start, cfg.epochs):
        t0 = time.perf_counter()
        train_set.epoch = epoch
        loader = DataLoader(
            train_set, batch_size=cfg.batch_size, shuffle=True, generator=g, drop_last=len(train_set) > cfg.batch_size
        )
        metrics = {"epoch": epoch + 1, **_train_epoch(model, loader, opt, weights, g)}
        sched.step()
        metrics["lr"] = sched.get_last_lr()[0]
        metrics.update(score_maps(model, val_loader, cfg.val_samples, cfg.seed, weights))
        metrics["seconds"] = time.perf_counter() - t0
        with open(out / "metrics.jsonl", "a") as f:
            f.write(json.dumps(metrics) + "\n")
        # Best of n, not one prior sample: a network that ignores z scores well on one sample and
        # gives one map per object; best of n rewards maps that cover the grasps' modes.
        score = metrics[f"best_of_{cfg.val_samples}_mean_contact_dice"]
        if score > best:
            best = score
            save_weights(out / "cvae.pt", model, {"epoch": epoch + 1, "val": metrics})
        if cfg.keep_every and (epoch + 1) % cfg.keep_every == 0:
            save_weights(out / f"epoch_{epoch + 1:03d}.pt", model, {"epoch": epoch + 1, "val": metrics})
        save_checkpoint(ckpt, model, opt, epoch + 1, best, sched)
        if progress:
            progress(epoch + 1, cfg.epochs, metrics["train_loss"])
    return metrics


def _datasets(cfg: CVAETrainConfig, out: Path) -> tuple[ContactMapDataset, ContactMapDataset]:
    """The training set (augmented, with partial views when asked for) and the validation set,
    split by object; InputError when the data does not hold several objects."""
    if cfg.target not in TARGETS:
        raise InputError(f"target must be one of {TARGETS}, got {cfg.target!r}", "target")
    files = grasp_files(cfg.data_dir)
    if cfg.target == "proposal":
        files = answer_files(files)
    if cfg.holding_only:
        files = holding_files(files, cfg.data_dir)
    train_files, val_files = split_by_object(files, cfg.val_fraction)
    if not train_files or not val_files:
        raise InputError(
            f"need grasps of several objects for a train/validation split, got {len(train_files)}/{len(val_files)}",
            "data",
        )
    key = "labels" if cfg.target == "contacts" else "proposal"
    views = _partial_views(train_files, key, cfg, out) if cfg.partial_views > 0 else None
    train_set = ContactMapDataset(
        train_files,
        augment=True,
        seed=cfg.seed,
        points=cfg.train_points,
        key=key,
        views=views,
        partial=cfg.partial_views,
    )
    if cfg.val_limit is not None and len(val_files) > cfg.val_limit:
        val_files = [val_files[i] for i in np.linspace(0, len(val_files) - 1, cfg.val_limit).round().astype(int)]
    return train_set, ContactMapDataset(val_files, key=key)


def _train_epoch(
    model: ContactCVAE, loader: DataLoader, opt: torch.optim.Optimizer, weights: torch.Tensor, g: torch.Generator
) -> dict[str, float]:
    """One pass over the training set -> the mean of each loss term."""
    model.train()
    terms = []
    for xyz, lab in loader:
        o = model(xyz, lab, g)
        loss = cvae_loss(o.logits, lab, o.mu, o.logvar, weights)
        opt.zero_grad(set_to_none=True)
        loss.total.backward()
        opt.step()
        terms.append([loss.total.item(), loss.cross.item(), loss.dice.item(), loss.kl.item()])
    tm = np.mean(terms, axis=0)
    return {"train_loss": float(tm[0]), "cross": float(tm[1]), "dice": float(tm[2]), "kl": float(tm[3])}


def _partial_views(
    files: list[Path], key: str, cfg: CVAETrainConfig, out: Path
) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """``cfg.partial_copies`` completed one-sided views of each file's cloud, made once (seeded)
    and kept in ``out/partial_views.npz`` so that a resumed run reads them back."""
    from tqdm import tqdm

    from .partial import partial_example

    cache = out / "partial_views.npz"
    names = [f"{i}_{c}" for i in range(len(files)) for c in range(cfg.partial_copies)]
    if cache.exists():
        with np.load(cache, allow_pickle=False) as z:
            if all(f"p{n}" in z for n in names):
                return [
                    [(z[f"p{i}_{c}"], z[f"l{i}_{c}"]) for c in range(cfg.partial_copies)] for i in range(len(files))
                ]
    views, arrays = [], {}
    for i, f in enumerate(tqdm(files, desc="partial views", unit="grasp")):
        with np.load(f, allow_pickle=False) as z:
            pts, lab = z["points"], z[key].astype(np.int64)
        mine = []
        for c in range(cfg.partial_copies):
            p, l = partial_example(pts, lab, np.random.default_rng([cfg.seed, i, c]))
            mine.append((p, l))
            arrays[f"p{i}_{c}"], arrays[f"l{i}_{c}"] = p, l
        views.append(mine)
    np.savez(cache, **arrays)
    return views
