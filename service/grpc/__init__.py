"""The gRPC server (package ``graingrasp.v1``): the HTTP API's operations over the same job backend.

``graingrasp.proto`` is the contract; ``graingrasp_pb2*.py`` are generated from it by
``python -m service.grpc.generate`` and committed (a test checks that they are current).
"""
