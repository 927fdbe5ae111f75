"""Training the back-depth network on :mod:`.dataset`'s views.

The loss is the pinball loss of the thickness behind each point with a known truth, in units of the
view's RMS radius; at the default quantile 0.5 it is the mean absolute error, a median predictor,
as wrong too deep (fingers float) as too shallow (fingers sink). Views are split by object with the
split every model here uses (:func:`model.data.splits.is_validation_object`); each batch turns
every view by a random angle about the camera's axis and mirrors half of them, which changes
nothing the camera could tell.
The kept epoch is the one of lowest validation loss; ``log.jsonl`` has every epoch's figures.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from ..data.splits import is_validation_object
from ..errors import InputError
from .dataset import load_views
from .features import turned
from .network import BackDepthNet, CompletionConfig, neighbours
from .weights import save_weights


@dataclass(frozen=True)
class CompletionTrainConfig:
    epochs: int = 40
    batch_size: int = 16
    lr: float = 1e-3
    val_fraction: float = 0.1
    seed: int = 0
    #: The quantile of the thickness the network learns (pinball loss); 0.5 is the median (L1).
    #: Above it, a back guessed too shallow (fingertips sink into the object) costs more than one
    #: guessed as much too deep (they float).
    quantile: float = 0.5

    def __post_init__(self):
        if not 0.0 < self.quantile < 1.0:
            raise InputError(f"quantile is {self.quantile}: give one strictly between 0 and 1", "quantile")


def _turn(x: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    """x: (B, N, 7) features -> the same views turned about the camera axis, half mirrored in x."""
    B = x.shape[0]
    return turned(x, torch.rand(B, generator=g) * 2 * np.pi, torch.rand(B, generator=g) < 0.5)


def _neighbourhoods(x: torch.Tensor, k: int) -> torch.Tensor | None:
    """x: (V, N, 7) views -> (V, N, k) each point's neighbours (None when k is 0). Turning a view
    about the camera axis keeps them, so they are found once."""
    if not k:
        return None
    return torch.cat([neighbours(x[i : i + 64, :, :3], x[i : i + 64, :, :3], k) for i in range(0, len(x), 64)])


def pinball(pred: torch.Tensor, truth: torch.Tensor, q: float) -> torch.Tensor:
    """pred, truth: (...) thickness -> (...) the quantile-q loss, twice the usual so that q = 0.5 is |error|."""
    r = truth - pred
    return 2 * torch.maximum(q * r, (q - 1) * r)


def _errors(
    model: BackDepthNet, x: torch.Tensor, t: torch.Tensor, nb: torch.Tensor | None, q: float
) -> tuple[float, float, float]:
    """-> (mean |error| of the network, its mean loss at quantile q, mean |error| of the rim-sphere
    guess), RMS-radius units, known rays only."""
    model.eval()
    with torch.no_grad():
        pred = torch.cat(
            [model(x[i : i + 64], nb=None if nb is None else nb[i : i + 64]) for i in range(0, len(x), 64)]
        )
    known = torch.isfinite(t)
    return (
        float((pred - t).abs()[known].mean()),
        float(pinball(pred, t, q)[known].mean()),
        float((x[..., -1] - t).abs()[known].mean()),
    )


def train_completion(
    data_dirs: list[str | Path],
    out_dir: str | Path,
    cfg: CompletionTrainConfig | None = None,
    net: CompletionConfig | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> dict:
    """Train, keep the best epoch as ``out_dir/best.pt``; returns the summary (also ``summary.json``).
    cfg, net: the defaults of CompletionTrainConfig and CompletionConfig when None."""
    cfg, net = cfg or CompletionTrainConfig(), net or CompletionConfig()
    views = [v for d in data_dirs for v in load_views(d)]
    n = min(len(v["thickness"]) for v in views)
    val = [v for v in views if is_validation_object(v["object_id"], cfg.val_fraction)]
    train = [v for v in views if not is_validation_object(v["object_id"], cfg.val_fraction)]
    if not train or not val:
        raise InputError(f"{len(train)} training and {len(val)} validation views: both are needed", "data")

    def stack(vs):
        x = torch.as_tensor(np.stack([v["features"][:n] for v in vs]))
        t = torch.as_tensor(np.stack([v["thickness"][:n] for v in vs]))
        return x, t

    xt, tt = stack(train)
    xv, tv = stack(val)
    nbt, nbv = _neighbourhoods(xt, net.local_k), _neighbourhoods(xv, net.local_k)
    torch.manual_seed(cfg.seed)
    g = torch.Generator().manual_seed(cfg.seed)
    model = BackDepthNet(net)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.epochs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = (out / "log.jsonl").open("w")
    best = {"val_loss": float("inf")}
    t0 = time.perf_counter()
    for epoch in range(1, cfg.epochs + 1):
        model.train()
        order = torch.randperm(len(xt), generator=g)
        losses = []
        for i in range(0, len(order) - cfg.batch_size + 1, cfg.batch_size):
            idx = order[i : i + cfg.batch_size]
            x, t = _turn(xt[idx], g), tt[idx]
            known = torch.isfinite(t)
            pred = model(x, nb=None if nbt is None else nbt[idx])
            loss = pinball(pred, t.nan_to_num(), cfg.quantile)[known].mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        sched.step()
        err, val_loss, guess = _errors(model, xv, tv, nbv, cfg.quantile)
        row = {
            "epoch": epoch,
            "train_loss": float(np.mean(losses)),
            "val_error": err,
            "val_loss": val_loss,
            "val_guess_error": guess,
            "seconds": time.perf_counter() - t0,
        }
        log.write(json.dumps(row) + "\n")
        log.flush()
        if val_loss < best["val_loss"]:
            best = row
            save_weights(out / "best.pt", model, {"epoch": epoch, "val_error": err, "train": asdict(cfg)})
        if progress:
            progress(epoch, cfg.epochs, row)
    summary = {
        "train_views": len(train),
        "val_views": len(val),
        "points_per_view": n,
        "best": best,
        "config": asdict(cfg),
        "network": net.to_dict(),
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary
