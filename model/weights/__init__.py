"""The weights shipped inside the package, produced by this project's own commands (MODEL_CARD.md
says which, on what data, with what validation figures). Nothing is downloaded at run time."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

WEIGHTS_DIR = Path(__file__).parent
#: classifier_view: the classifier for one-sided clouds seen from a known camera (completed along
#: its rays), optional: without it those clouds get the whole-cloud one.
#: completion: the network that guesses such a cloud's unseen back, optional: without it the
#: rim-sphere guess (model.dcog.occlusion.back_depths).
SHIPPED = {
    "cvae": "cvae.pt",
    "classifier": "classifier.pt",
    "classifier_view": "classifier_view.pt",
    "completion": "completion.pt",
}
OPTIONAL = ("classifier_view", "completion")


@dataclass(frozen=True)
class WeightsInfo:
    """One loaded weights file. part: 'cvae' or 'classifier'; source: 'shipped' or the path given;
    file: its name; sha256: the first 16 hex digits of its bytes; parameters: the network's count."""

    part: str
    source: str
    file: str
    sha256: str
    parameters: int


def describe_weights(part: str, source: str, path: Path, module) -> WeightsInfo:
    """module: the torch module loaded from ``path`` (its parameters are counted)."""
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    return WeightsInfo(part, source, Path(path).name, digest, sum(p.numel() for p in module.parameters()))


def resolve_weights(spec: str | None, part: str) -> Path | None:
    """A weights setting as users give it: 'shipped' (this package's), a path, or 'none' / None (no
    weights); 'shipped' for an optional part this install lacks is None."""
    if spec is None or spec == "none":
        return None
    if spec == "shipped" and part in OPTIONAL and not (WEIGHTS_DIR / SHIPPED[part]).is_file():
        return None
    return shipped_weights(part) if spec == "shipped" else Path(spec)


def shipped_weights(part: str) -> Path:
    """Path of a shipped weights file ('cvae' or 'classifier'); InputError when this install lacks it."""
    if part not in SHIPPED:
        raise InputError(f"unknown learned part {part!r}; expected one of {sorted(SHIPPED)}", "part")
    p = WEIGHTS_DIR / SHIPPED[part]
    if not p.is_file():
        raise InputError(f"this install ships no {part} weights ({p} is missing); reinstall the package", "weights")
    return p
