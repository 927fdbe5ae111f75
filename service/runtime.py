"""What one service process holds while it runs: settings, the hand and learned parts (for
/contact_maps and /info), the job backend with its workers, and metrics. Both the HTTP app and
the gRPC server are given the same Runtime."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import numpy as np

from model.hand.asset import HandAsset
from model.pipeline import ContactMaps, GraspPipeline
from model.weights import WeightsInfo

from .jobs.base import JobBackend
from .jobs.local import LocalBackend
from .jobs.spec import check_points, scene_from
from .learned import load_pipeline
from .metrics import ServiceMetrics
from .settings import Settings


@dataclass
class Runtime:
    settings: Settings
    hand: HandAsset
    pipeline: GraspPipeline
    weights: list[WeightsInfo]
    backend: JobBackend
    metrics: ServiceMetrics
    _maps_lock: asyncio.Lock = field(default_factory=asyncio.Lock)

    @classmethod
    def load(cls, settings: Settings) -> Runtime:
        """Load the models in this process (raises for a bad hand or weights file); workers not started."""
        pipeline = load_pipeline(settings)
        metrics = ServiceMetrics()
        return cls(settings, pipeline.asset, pipeline, pipeline.weights, make_backend(settings, metrics), metrics)

    def faces(self, result: dict | None = None) -> np.ndarray:
        """(F, 3) the triangles of the hand a result is for (its ``hand_model.side``; right without one)."""
        side = ((result or {}).get("hand_model") or {}).get("side", "right")
        return self.pipeline.hand(side).faces

    async def start(self) -> None:
        await self.backend.start()

    async def stop(self) -> None:
        await self.backend.stop()

    async def contact_maps(
        self,
        points: np.ndarray,
        units: str,
        n_samples: int,
        seed: int,
        camera=None,
        remove_outliers: bool = True,
        contact_region=None,
        avoid_region=None,
        hand: str = "right",
    ) -> ContactMaps:
        """CVAE samples in this process (milliseconds), one request at a time, off the event loop.
        The camera, regions, outlier choice and hand are what
        :meth:`model.pipeline.GraspPipeline.contact_maps` reads (its ``cloud`` and ``hand``)."""
        from model.cloud_options import CloudOptions
        from model.errors import InputError

        if not 1 <= n_samples <= self.settings.max_samples:
            raise InputError(f"n_samples must be in 1..{self.settings.max_samples}, got {n_samples}", "n_samples")

        def run() -> ContactMaps:
            pts = check_points(points, units, self.settings)
            scene_from(camera).check(pts, units)
            cloud = CloudOptions(scene_from(camera), contact_region, avoid_region, remove_outliers)
            return self.pipeline.contact_maps(pts, units, n_samples, seed, hand=hand, cloud=cloud)

        async with self._maps_lock:
            return await asyncio.to_thread(run)


def make_backend(settings: Settings, metrics=None) -> JobBackend:
    """Celery when a broker URL is set, else the local pool."""
    if settings.broker_url:
        # Celery and its Redis client load only where a broker is configured.
        from .jobs.celery.manager import CeleryBackend

        return CeleryBackend(settings, metrics=metrics)
    return LocalBackend(settings, metrics=metrics)
