"""The GrainGrasp service: HTTP/gRPC adapters, job backend and CLI over the ``model`` package."""
