"""The one settings object of the service, read from environment variables (prefix GRAINGRASP_)
and CLI flags at start-up, then passed explicitly to everything that needs it.

Every field's default is the documented default (docs/service.md lists them all).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict
from typing_extensions import Annotated

from model.completion.shape_prior import DEFAULT_SHAPE_PRIOR
from model.compute import DCOG_THREADS
from model.dcog.inputs import MAX_POINTS, MIN_POINTS


def _default_store() -> str:
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return str(Path(base) / "graingrasp" / "jobs.sqlite3")


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GRAINGRASP_", extra="ignore")

    # --- models ---
    #: "builtin" (the open hand shipped with the package) or a path to MANO_RIGHT.pkl / .npz.
    mano_model: str = Field(default="builtin", description="hand model: 'builtin' or a MANO_RIGHT.pkl path")
    #: The left hand: "" (the right hand mirrored) or a path to MANO_LEFT.pkl / .npz.
    mano_left_model: str = Field(default="", description="left hand: '' (the right one mirrored) or MANO_LEFT.pkl")
    #: torch device for the models, e.g. "cpu" or "cuda" / "cuda:0".
    device: str = "cpu"
    #: CVAE weights: "shipped" (inside the package), a path, or "none" (geometric contact maps).
    cvae_weights: str = "shipped"
    #: Grasp-classifier weights behind E_net: "shipped", a path, or "none" (E_net off).
    classifier_weights: str = "shipped"
    #: Classifier weights for one-sided clouds with a camera: "shipped" (if the package has them),
    #: a path, or "none" (the classifier's).
    view_classifier_weights: str = "shipped"
    #: The guess of a camera view's unseen back: "shipped" (if the package has it), a path, or
    #: "none" (the rim-sphere guess).
    completion_weights: str = "shipped"
    #: With a camera, a sphere, cylinder or box fitted to the view stands in for its back where one
    #: explains it ("rays": the rays' exits from it), the completion elsewhere
    #: (model.completion.shape_prior); "off": the completion alone.
    shape_prior: Literal["off", "rays"] = DEFAULT_SHAPE_PRIOR

    # --- network ---
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    #: gRPC port; 0 turns the gRPC server off.
    grpc_port: int = Field(default=50051, ge=0, le=65535)

    # --- workers and jobs ---
    #: Worker processes running DCoG. Default: one per core.
    workers: int = Field(default_factory=lambda: max(1, os.cpu_count() or 1), ge=1, le=64)
    #: torch threads per worker; 0 means cores // workers (at least 1), so workers x threads <= cores.
    threads_per_worker: int = Field(default=0, ge=0, le=64)
    #: Jobs waiting for a worker beyond which POST /grasp answers 429.
    queue_depth: int = Field(default=32, ge=1, le=100_000)
    #: Wall-clock limit of one job (all its samples) once a worker has started it.
    job_timeout_s: float = Field(default=600.0, gt=0)
    #: How long finished jobs (and their results) are kept.
    result_ttl_s: float = Field(default=24 * 3600.0, gt=0)
    #: The SQLite file holding accepted jobs and results; ":memory:" keeps nothing across restarts.
    job_store: str = Field(default_factory=_default_store)
    #: How many times a job is started in all when its worker dies under it (2: retried once).
    max_attempts: int = Field(default=2, ge=1, le=10)

    #: Celery's broker (and result backend), e.g. redis://host:6379/0; empty: the local pool.
    broker_url: str = ""
    #: Prefix of the job records and heartbeats in Redis (one per deployment sharing a Redis).
    redis_prefix: str = "graingrasp"
    #: A Celery worker process is replaced after this many jobs (memory stays bounded).
    worker_max_jobs: int = Field(default=200, ge=1)

    # --- limits on requests ---
    max_body_bytes: int = Field(default=64 * 1024 * 1024, ge=1024)
    min_points: int = Field(default=MIN_POINTS, ge=MIN_POINTS)
    max_points: int = Field(default=50_000, ge=MIN_POINTS, le=MAX_POINTS)
    #: Points sampled from an uploaded mesh.
    mesh_samples: int = Field(default=3000, ge=MIN_POINTS)
    max_mesh_faces: int = Field(default=500_000, ge=1)
    max_iterations: int = Field(default=5000, ge=1, le=5000)
    max_directions: int = Field(default=32, ge=1, le=64)
    max_samples: int = Field(default=16, ge=1, le=32)
    #: Longest ?wait= a request may block for.
    max_wait_s: float = Field(default=600.0, ge=0)

    #: A request body that does not arrive within this long (a stalled or slow-drip client) gets 408.
    body_timeout_s: float = Field(default=30.0, gt=0)
    #: Jobs one API key may have waiting at once (0: no per-key bound; the queue bound still holds).
    max_queued_per_key: int = Field(default=0, ge=0)

    # --- access ---
    #: API keys (sent in the X-API-Key header); empty turns authentication off. From the
    #: environment: comma-separated.
    api_keys: Annotated[list[str], NoDecode] = Field(default_factory=list)
    #: Origins allowed to call the API from a browser (CORS); empty: closed, same-origin only.
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)
    #: Log lines as JSON objects (True) or plain text.
    json_logs: bool = True

    @model_validator(mode="before")
    @classmethod
    def _split_keys(cls, data):
        for name in ("api_keys", "cors_origins"):
            if isinstance(data, dict) and isinstance(data.get(name), str):
                data = dict(data, **{name: [k.strip() for k in data[name].split(",") if k.strip()]})
        return data

    @property
    def torch_threads(self) -> int:
        """Threads for each worker's torch: the setting, or the cores shared out among workers, at
        most the threads a DCoG job can use (:data:`model.compute.DCOG_THREADS`)."""
        if self.threads_per_worker:
            return self.threads_per_worker
        return max(1, min(DCOG_THREADS, (os.cpu_count() or 1) // self.workers))
