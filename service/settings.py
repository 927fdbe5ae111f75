"""The one settings object of the service, read from environment variables (prefix GRAINGRASP_)
and CLI flags at start-up, then passed explicitly to everything that needs it."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GRAINGRASP_", extra="ignore")

    #: "builtin" (the open hand shipped with the package) or a path to MANO_RIGHT.pkl / .npz.
    mano_model: str = Field(default="builtin", description="hand model: 'builtin' or a MANO_RIGHT.pkl path")
    #: torch device for the models, e.g. "cpu" or "cuda" / "cuda:0".
    device: str = "cpu"
    #: CVAE weights: "shipped" (inside the package), a path, or "none" (geometric contact maps).
    cvae_weights: str = "shipped"
    #: Grasp-classifier weights behind E_net: "shipped", a path, or "none" (E_net off).
    classifier_weights: str = "shipped"
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
