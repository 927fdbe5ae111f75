"""Loading the learned parts once per process, from the settings, and describing them."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from model.classifier.weights import load_weights as load_classifier
from model.cvae.weights import load_weights as load_cvae
from model.hand.asset import HandAsset
from model.pipeline import GraspPipeline
from model.weights import resolve_weights

from .settings import Settings


@dataclass(frozen=True)
class WeightsInfo:
    """part: 'cvae' or 'classifier'; source: 'shipped' or the path given; sha256: first 16 hex digits."""

    part: str
    source: str
    file: str
    sha256: str
    parameters: int


def _info(part: str, spec: str, path: Path, module) -> WeightsInfo:
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return WeightsInfo(part, spec, path.name, digest, sum(p.numel() for p in module.parameters()))


def load_pipeline(settings: Settings, asset: HandAsset) -> tuple[GraspPipeline, list[WeightsInfo]]:
    """The pipeline the service runs; raises the loaders' InputError for a bad weights file."""
    info = []
    cvae = clf = None
    cp = resolve_weights(settings.cvae_weights, "cvae")
    if cp is not None:
        cvae = load_cvae(cp, settings.device)
        info.append(_info("cvae", settings.cvae_weights, cp, cvae))
    kp = resolve_weights(settings.classifier_weights, "classifier")
    if kp is not None:
        clf = load_classifier(kp, settings.device)
        info.append(_info("classifier", settings.classifier_weights, kp, clf.model))
    return GraspPipeline(asset, cvae, clf, device=settings.device), info
