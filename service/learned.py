"""The pipeline a service process runs, as its settings name it: loaded once per process."""

from __future__ import annotations

from model.pipeline import GraspPipeline

from .settings import Settings


def load_pipeline(settings: Settings) -> GraspPipeline:
    """The settings' hand and weights (``pipeline.weights`` describes the files); raises the
    loaders' InputError for a bad weights file or hand model."""
    from .hand_models import cached_hand_asset

    return GraspPipeline.from_weights(
        cached_hand_asset(settings.mano_model),
        settings.cvae_weights,
        settings.classifier_weights,
        device=settings.device,
        left=cached_hand_asset(settings.mano_left_model, "left") if settings.mano_left_model else None,
        view_classifier=settings.view_classifier_weights,
        completion=settings.completion_weights,
        shape_prior=settings.shape_prior,
    )
