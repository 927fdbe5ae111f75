"""The classifier's weights file (``classifier.pt``) and what loading it gives: the network with the
hand vertex ids and object point count it reads, for inference (E_net, ranking) and training."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from ..errors import InputError
from ..io.weights import check_format, load_state, read_blob, save_blob
from .inputs import object_point_ids
from .network import ClassifierConfig, GraspClassifier, net_energy

WEIGHTS_FORMAT = "graingrasp-classifier-1"


@dataclass
class TrainedClassifier:
    """A loaded classifier with what it reads: hand vertex ids (H,) and an object point count, for
    the hand model named by ``hand_model`` (``{"name", "hash"}``)."""

    model: GraspClassifier
    hand_ids: np.ndarray
    object_points: int
    hand_model: dict

    def energy(self, num_points: int, seed: int = 0):
        """E_net for DCoG over a cloud of ``num_points`` points (its subset fixed by ``seed``)."""
        device = next(self.model.parameters()).device
        obj_ids = torch.as_tensor(object_point_ids(num_points, self.object_points, seed), device=device)
        return net_energy(self.model, torch.as_tensor(self.hand_ids, device=device), obj_ids)


def save_weights(
    path: Path,
    model: GraspClassifier,
    hand_ids: np.ndarray,
    object_points: int,
    hand_model: dict,
    extra: dict | None = None,
) -> None:
    meta = {"hand_ids": hand_ids.tolist(), "object_points": object_points, "hand_model": hand_model, **(extra or {})}
    save_blob(path, WEIGHTS_FORMAT, asdict(model.cfg), model.state_dict(), meta)


def load_weights(path: str | Path, device: str = "cpu") -> TrainedClassifier:
    blob = read_blob(path, "classifier", device)
    check_format(blob, WEIGHTS_FORMAT, path, "classifier")
    try:
        cfg = ClassifierConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in blob["config"].items()})
        hand_ids = np.asarray(blob["hand_ids"], dtype=np.int64)
        object_points, hand_model = int(blob["object_points"]), dict(blob["hand_model"])
    except (TypeError, KeyError) as exc:
        raise InputError(f"{Path(path).name} lacks classifier metadata ({exc})", "weights") from None
    model = GraspClassifier(cfg)
    load_state(model, blob["state_dict"], path, "classifier")
    return TrainedClassifier(model.to(device).eval(), hand_ids, object_points, hand_model)
