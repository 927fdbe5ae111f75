"""The CVAE's weights file (``cvae.pt``): what a trained network is saved as and loaded from, for
inference and training alike."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from ..errors import InputError
from ..io.weights import check_format, load_state, read_blob, save_blob
from .compat import from_graingrasp, is_graingrasp_checkpoint
from .network import ContactCVAE, CVAEConfig

WEIGHTS_FORMAT = "graingrasp-cvae-1"


def save_weights(path: Path, model: ContactCVAE, extra: dict | None = None) -> None:
    save_blob(path, WEIGHTS_FORMAT, asdict(model.cfg), model.state_dict(), extra)


def load_weights(path: str | Path, device: str = "cpu") -> ContactCVAE:
    """A trained CVAE from ``cvae.pt`` (or a GrainGrasp PointCVAE checkpoint, :mod:`.compat`);
    clear errors for missing, truncated or foreign files."""
    blob = read_blob(path, "CVAE", device)
    if is_graingrasp_checkpoint(blob):
        return from_graingrasp(blob).to(device).eval()
    check_format(blob, WEIGHTS_FORMAT, path, "CVAE")
    try:
        model = ContactCVAE(CVAEConfig.from_dict(blob["config"]))
    except TypeError as exc:
        raise InputError(f"{Path(path).name} has an unknown CVAE config: {exc}", "weights") from None
    load_state(model, blob["state_dict"], path, "CVAE")
    return model.to(device).eval()
