"""The clients' tests run against the same real servers as the service's."""

from tests.service.conftest import start_service  # noqa: F401
