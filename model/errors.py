"""The exception hierarchy of the model package.

Every error a caller can cause derives from :class:`GrainGraspError`; the service maps these to
problem+json (HTTP 4xx) and gRPC status codes in one place. Messages are one line and say what was
expected.
"""


class GrainGraspError(Exception):
    """Base class of every error raised on purpose by this project."""


class InputError(GrainGraspError, ValueError):
    """An argument has the wrong shape, dtype, range or content.

    ``field`` names the offending argument so that adapters can point at it.
    """

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


class HandModelError(GrainGraspError):
    """A hand model file is missing, malformed or not in MANO format."""


class UnsafePickleError(HandModelError):
    """A pickle asked for a global outside the allow-list; nothing in it was executed."""


class ConvexDecompositionError(GrainGraspError):
    """V-HACD failed or produced no hull for a mesh (the evaluation's simulation needs one)."""
