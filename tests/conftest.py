"""Shared test helpers: the project's own command line and free ports."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def graingrasp_cmd() -> list[str]:
    """The installed console script when present (it proves the entry point), else the module."""
    script = Path(sys.executable).parent / "graingrasp"
    return [str(script)] if script.exists() else [sys.executable, "-m", "service.cli.main"]


def run_cli(*args: str, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run(
        graingrasp_cmd() + list(args), capture_output=True, text=True, timeout=timeout, env=full_env, cwd=REPO
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def port() -> int:
    return free_port()
