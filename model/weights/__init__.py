"""The weights shipped inside the package, produced by this project's own commands (MODEL_CARD.md
says which, on what data, with what validation figures). Nothing is downloaded at run time."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

WEIGHTS_DIR = Path(__file__).parent
SHIPPED = {"cvae": "cvae.pt", "classifier": "classifier.pt"}


def resolve_weights(spec: str | None, part: str) -> Path | None:
    """A weights setting as users give it: 'shipped' (this package's), a path, or 'none' / None (no weights)."""
    if spec is None or spec == "none":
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
