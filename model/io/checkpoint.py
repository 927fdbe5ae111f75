"""A training run's checkpoint: the network's, optimizer's and (where there is one) learning-rate
scheduler's state, the epochs done and the best validation score so far. It is written atomically
after every epoch, so that a run killed at any moment resumes from its last whole epoch."""

from __future__ import annotations

from pathlib import Path

import torch


def resume(
    path: str | Path, model: torch.nn.Module, optimizer: torch.optim.Optimizer, scheduler=None
) -> tuple[int, float]:
    """Load the checkpoint at ``path`` into model, optimizer and scheduler -> (epochs done, best
    score); (0, -1.0) and nothing loaded when there is none."""
    p = Path(path)
    if not p.exists():
        return 0, -1.0
    state = torch.load(p, weights_only=False)
    model.load_state_dict(state["model"])
    optimizer.load_state_dict(state["optimizer"])
    if scheduler is not None:
        scheduler.load_state_dict(state["scheduler"])
    return int(state["epoch"]), float(state["best"])


def save_checkpoint(
    path: str | Path, model: torch.nn.Module, optimizer: torch.optim.Optimizer, epoch: int, best: float, scheduler=None
) -> None:
    """Write the state after ``epoch`` epochs (a temporary file, then renamed over ``path``)."""
    p = Path(path)
    state = {"model": model.state_dict(), "optimizer": optimizer.state_dict(), "epoch": epoch, "best": best}
    if scheduler is not None:
        state["scheduler"] = scheduler.state_dict()
    tmp = p.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(p)
