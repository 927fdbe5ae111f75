"""The system tools some tests drive for real (a headless Chromium, chromedriver, docker-compose,
redis-server). Where one is missing such a test skips with the install command, unless
GRAINGRASP_NO_SKIPS is set: ``make test`` installs the tools (``.ci/system-deps``) and sets it,
so there a missing tool fails the run instead of quietly skipping what it should test."""

from __future__ import annotations

import os
import shutil

import pytest

NO_SKIPS = "GRAINGRASP_NO_SKIPS"


def have(tool: str) -> bool:
    """An absolute path must be an executable file; a bare name must be on PATH."""
    if os.path.isabs(tool):
        return os.path.isfile(tool) and os.access(tool, os.X_OK)
    return shutil.which(tool) is not None


def require(*tools: str, package: str) -> None:
    """Skip (or, under GRAINGRASP_NO_SKIPS, fail) unless every tool is there."""
    missing = [t for t in tools if not have(t)]
    if not missing:
        return
    msg = f"needs {', '.join(missing)} (Debian, as root: apt-get install {package})"
    if os.environ.get(NO_SKIPS):
        pytest.fail(f"{msg}; {NO_SKIPS} is set, so this is a failure, not a skip", pytrace=False)
    pytest.skip(msg)
