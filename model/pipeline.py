"""GrainGrasp end to end: contact maps from the CVAE, then DCoG with E_net from the classifier.

A :class:`GraspPipeline` holds the state that is loaded once (the hand layer, its regions, the
CVAE, the classifier) and offers the two operations of the service: per-fingertip contact maps
for a cloud, and grasps. Clouds cross this boundary in the caller's frame and units (``units``);
inside, everything is metres in a frame centred at the cloud's centroid, which is the frame the
networks were trained in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from .classifier.weights import TrainedClassifier
from .contact.proposer import propose_contacts
from .cvae.network import ContactCVAE
from .dcog.config import DCoGConfig
from .dcog.grasp import GraspResult, generate_grasp
from .dcog.inputs import validate_cloud
from .dcog.object_size import object_size, size_notes
from .errors import InputError
from .hand.asset import HandAsset
from .hand.layer import HandLayer
from .hand.regions import hand_regions
from .hand.topology import FINGERS
from .ranking import DEFAULT_ANSWER, choose_answer

MAP_SOURCES = ("cvae", "geometric")
MAX_MAP_SAMPLES = 32
ALL_FINGERS = (1.0, 1.0, 1.0, 1.0, 1.0)


@dataclass
class ContactMaps:
    """labels: (S, N) int64, 0 none, 1 thumb .. 5 pinky, one row per sample z; source: 'cvae' or
    'geometric'; seed: the seed the samples came from."""

    labels: np.ndarray
    source: str
    seed: int
    notes: list[str] = field(default_factory=list)


def fingers_present(labels: np.ndarray) -> tuple[bool, ...]:
    counts = np.bincount(np.asarray(labels, dtype=np.int64), minlength=6)
    return tuple(bool(counts[c] > 0) for c in range(1, 6))


def weights_for_map(labels: np.ndarray, finger_weights: tuple[float, ...]) -> tuple[tuple[float, ...], list[str]]:
    """A predicted map decides which fingers take part: a finger it gives no points gets weight 0."""
    present = fingers_present(labels)
    w = tuple(float(x) if p else 0.0 for x, p in zip(finger_weights, present, strict=True))
    dropped = [f for f, x, p in zip(FINGERS, finger_weights, present, strict=True) if x > 0 and not p]
    notes = [f"the contact map gives no points to {', '.join(dropped)}: weight 0"] if dropped else []
    return w, notes


class GraspPipeline:
    """asset: the hand; cvae / classifier: trained parts (None: geometric maps / no E_net);
    device, dtype: where and in what precision the hand and networks run."""

    def __init__(
        self,
        asset: HandAsset,
        cvae: ContactCVAE | None = None,
        classifier: TrainedClassifier | None = None,
        device: str = "cpu",
        dtype: torch.dtype = torch.float32,
    ):
        self.asset = asset
        self.device = device
        self.layer = HandLayer(asset, dtype=dtype).to(device)
        self.regions = hand_regions(asset)
        self.cvae = None if cvae is None else cvae.to(device).eval()
        self.notes: list[str] = []
        self.classifier = classifier
        if classifier is not None and classifier.hand_model.get("hash") != asset.hash:
            # Its input is a fixed set of hand vertex ids: meaningless on another mesh.
            self.notes.append(
                f"E_net is off: the classifier was trained for hand {classifier.hand_model.get('name')!r} "
                f"({classifier.hand_model.get('hash')}), this is {asset.name!r} ({asset.hash})"
            )
            self.classifier = None
        if self.classifier is not None:
            self.classifier.model.to(device)

    def contact_maps(
        self,
        points: np.ndarray,
        units: str = "m",
        n_samples: int = 1,
        seed: int = 0,
        source: str = "cvae",
        finger_weights: tuple[float, ...] = ALL_FINGERS,
        temperature: float = 1.0,
    ) -> ContactMaps:
        """Per-fingertip contact maps for a cloud (N, 3) in ``units``: ``n_samples`` draws of
        z ~ N(0, temperature² I). Every finger with a non-zero weight (thumb..pinky) gets points in
        every map, the others none."""
        if source not in MAP_SOURCES:
            raise InputError(f"map source must be one of {MAP_SOURCES}, got {source!r}", "source")
        if not 1 <= n_samples <= MAX_MAP_SAMPLES:
            raise InputError(f"n_samples must be in 1..{MAX_MAP_SAMPLES}, got {n_samples}", "n_samples")
        if len(finger_weights) != 5 or not all(np.isfinite(w) and w >= 0 for w in finger_weights):
            raise InputError(
                f"finger_weights needs 5 finite values >= 0, got {tuple(finger_weights)}", "finger_weights"
            )
        if not (np.isfinite(temperature) and temperature >= 0):
            raise InputError(f"temperature must be finite and >= 0, got {temperature}", "temperature")
        if not any(w > 0 for w in finger_weights):
            raise InputError("finger_weights are all 0: no finger would touch the object", "finger_weights")
        pts, _ = validate_cloud(points, units)
        notes = size_notes(object_size(pts))
        if source == "geometric" or self.cvae is None:
            notes += [] if source == "geometric" else ["no CVAE loaded: geometric contact proposer"]
            labels = np.stack([propose_contacts(pts, seed=seed + s) for s in range(n_samples)])
            for c, w in enumerate(finger_weights, start=1):
                if w <= 0:
                    labels[labels == c] = 0
            return ContactMaps(labels, "geometric", seed, notes)
        dtype = next(self.cvae.parameters()).dtype
        xyz = torch.as_tensor(pts, dtype=dtype, device=self.device)
        g = torch.Generator(device=self.device).manual_seed(seed)
        labels = self.cvae.sample(xyz, n_samples, generator=g, finger_weights=finger_weights, temperature=temperature)
        labels = labels.cpu().numpy()
        return ContactMaps(labels.astype(np.int64), "cvae", seed, notes)

    def grasp(
        self,
        points: np.ndarray,
        units: str = "m",
        config: DCoGConfig | None = None,
        contact_map: np.ndarray | None = None,
        source: str = "cvae",
        use_net: bool = True,
        progress=None,
        answer: str = DEFAULT_ANSWER,
    ) -> GraspResult:
        """One grasp: the given map, or one sampled from ``source`` with ``config.seed`` that gives
        every finger with a non-zero weight its points; E_net when a classifier for this hand is
        loaded and ``use_net``; the answer among DCoG's candidates chosen by ``answer``
        (:func:`model.ranking.choose_answer`: "hold", the classifier's hold head, or "dcog")."""
        config = config or DCoGConfig()
        notes = list(self.notes)
        if contact_map is None:
            maps = self.contact_maps(points, units, 1, config.seed, source, config.finger_weights)
            labels, map_source = maps.labels[0], maps.source
            notes += maps.notes
        else:
            labels, map_source = contact_map, "given"
        net = None
        if use_net and self.classifier is not None and config.weights.net > 0:
            net = self.classifier.energy(len(labels), seed=config.seed)
        res = generate_grasp(
            self.layer, self.regions, points, labels, config=config, units=units, net_energy=net, progress=progress
        )
        res, answer_notes = choose_answer(res, answer, self.classifier, points, config.seed)
        notes += answer_notes
        res.contact_source = map_source
        if use_net and config.weights.net > 0 and net is None and self.classifier is None and not self.notes:
            notes.append("E_net is off: no classifier loaded")
        res.notes = list(dict.fromkeys(notes + res.notes))  # the size notes come from both steps
        return res
