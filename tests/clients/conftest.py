"""The clients' tests run against the same real servers as the service's."""

from service.harness import start_service  # noqa: F401
