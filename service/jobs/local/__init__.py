"""The local job backend: worker processes of our own on one machine, jobs in SQLite."""

from .manager import LocalBackend

__all__ = ["LocalBackend"]
