"""The GrainGrasp service: HTTP/gRPC adapters, job manager and CLI over the ``model`` package."""
