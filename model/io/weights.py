"""Weights files of the learned parts: one ``torch.save`` dict with a format tag, the network's
config and its state_dict, plus plain-Python metadata; loaded with ``weights_only=True``."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from ..errors import InputError


def save_blob(path: str | Path, fmt: str, config: dict, state_dict: dict, extra: dict | None = None) -> None:
    """Write atomically (a killed run never leaves half a file)."""
    p = Path(path)
    tmp = p.with_suffix(".tmp")
    # Plain Python values only, so the file loads with torch.load(weights_only=True).
    extra = json.loads(json.dumps(extra or {}, default=float))
    torch.save({"format": fmt, "config": config, "state_dict": state_dict, **extra}, tmp)
    tmp.replace(p)


def read_blob(path: str | Path, what: str, device: str = "cpu") -> dict:
    """The dict in a weights file; InputError (field 'weights') when missing or unreadable."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what} weights not found: {p}", "weights")
    try:
        blob = torch.load(p, map_location=device, weights_only=True)
    except Exception as exc:
        raise InputError(f"{p.name} is not a readable weights file ({type(exc).__name__}: {exc})", "weights") from None
    if not isinstance(blob, dict):
        raise InputError(f"{p.name} is not a {what} weights file (it holds a {type(blob).__name__})", "weights")
    return blob


def check_format(blob: dict, fmt: str, path: str | Path, what: str) -> None:
    if blob.get("format") != fmt or "state_dict" not in blob or "config" not in blob:
        raise InputError(f"{Path(path).name} is not a GrainGrasp {what} weights file (format {fmt})", "weights")


def load_state(model: torch.nn.Module, state_dict: dict, path: str | Path, what: str) -> None:
    try:
        model.load_state_dict(state_dict)
    except RuntimeError as exc:
        raise InputError(
            f"{Path(path).name} does not match the {what} architecture: {str(exc).splitlines()[0]}", "weights"
        ) from None


def file_hash(path: str | Path) -> str:
    """The first 16 hex digits of a file's SHA-256: names the exact weights a run used."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
