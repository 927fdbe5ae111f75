"""The back-depth network's weights file (``completion.pt``) and the guess it makes of a view.

:class:`LearnedCompletion` holds a loaded network and answers, for one view's seen points, how far
from the camera each point's ray leaves the object: the drop-in for the rim-sphere guess of
:func:`model.dcog.occlusion.back_depths`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..errors import InputError
from ..io.weights import check_format, load_state, read_blob, save_blob
from .features import depths_from_thickness, turned, view_features
from .network import BackDepthNet, CompletionConfig

WEIGHTS_FORMAT = "graingrasp-completion-1"
#: The view's shape is read from this many of its points (as in training), whatever its size.
SHAPE_POINTS = 1024


def save_weights(path: str | Path, model: BackDepthNet, extra: dict | None = None) -> None:
    save_blob(path, WEIGHTS_FORMAT, model.cfg.to_dict(), model.state_dict(), extra)


class LearnedCompletion:
    """A trained back-depth network, in eval mode on ``device``. turns: how many copies of a view,
    turned about the camera axis (every other one mirrored), it reads and averages; the network
    is not exactly blind to such a turn, and the mean of its answers is steadier than one."""

    def __init__(
        self,
        model: BackDepthNet,
        device: str = "cpu",
        turns: int = 1,
    ):
        if turns < 1:
            raise InputError(f"turns is {turns}: the network reads a view at least once", "turns")
        self.model = model.to(device).eval()
        self.device = device
        self.turns = turns

    @classmethod
    def load(
        cls,
        path: str | Path,
        device: str = "cpu",
        turns: int | None = None,
    ) -> LearnedCompletion:
        """turns: None reads the file's own setting (what it was published with; 1 read if none)."""
        blob = read_blob(path, "completion network", device)
        check_format(blob, WEIGHTS_FORMAT, path, "completion network")
        try:
            model = BackDepthNet(CompletionConfig.from_dict(blob["config"]))
        except TypeError as exc:
            raise InputError(f"{Path(path).name} has an unknown completion config: {exc}", "weights") from None
        load_state(model, blob["state_dict"], path, "completion network")
        turns = int(blob.get("turns", 1)) if turns is None else turns
        return cls(model, device, turns)

    def _thickness(self, q: np.ndarray, unit_m: float, reads: int):
        """q: (N, 3) camera frame -> ((reads, N) the network's thickness (view RMS radii) on each
        of ``reads`` copies of the view turned about the camera axis, every other one mirrored,
        the view's features)."""
        vf = view_features(q, unit_m)
        x = torch.as_tensor(vf.features, device=self.device)[None]
        j = torch.arange(reads)
        x = turned(x.expand(reads, -1, -1), 2 * np.pi * j / reads, j % 2 == 1)
        # A fixed spread of points reads the shape, so the answer is the same on every call.
        ids = np.random.default_rng(0).choice(len(q), size=min(SHAPE_POINTS, len(q)), replace=False)
        with torch.no_grad():
            return self.model(x, x[:, torch.as_tensor(ids, device=self.device)]).cpu().numpy(), vf

    def back_depths(self, q: np.ndarray, unit_m: float = 1.0) -> np.ndarray:
        """q: (N, 3) seen points in the camera frame (caller units, ``unit_m`` metres each) -> (N,)
        how far from the camera each point's ray leaves the object, at least MIN_THICKNESS_M
        behind the point."""
        t, vf = self._thickness(q, unit_m, self.turns)
        return depths_from_thickness(t.mean(0), vf, unit_m)
