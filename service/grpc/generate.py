"""Regenerates the committed gRPC code from ``graingrasp.proto``: ``python -m service.grpc.generate``
(or ``make proto``). Needs grpcio-tools, pinned in the test extra to the release that generated the
committed files, so that regenerating them is a no-op unless the proto changed.

The proto is compiled with the repository root as its include path, so its descriptor is named
``service/grpc/graingrasp.proto`` and the generated stub imports ``from service.grpc import
graingrasp_pb2`` (a package import, not a top-level module).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PROTO = Path("service/grpc/graingrasp.proto")
#: What protoc writes, relative to its output root.
PROTOC_WRITES = tuple(PROTO.with_name(PROTO.stem + s) for s in ("_pb2.py", "_pb2.pyi", "_pb2_grpc.py"))
#: The client SDK's copies of the messages (it may not import service/): byte-identical, so both
#: register the same descriptor and can live in one process.
CLIENT_COPIES = {
    Path("clients/python/graingrasp_client/graingrasp_pb2.py"): PROTOC_WRITES[0],
    Path("clients/python/graingrasp_client/graingrasp_pb2.pyi"): PROTOC_WRITES[1],
}
GENERATED = PROTOC_WRITES + tuple(CLIENT_COPIES)


def generate(out_root: Path = REPO) -> list[Path]:
    """Write the messages (+ type stubs) and the service stubs under ``out_root``/service/grpc/, and
    the client's copies of the messages under ``out_root``/clients/python/graingrasp_client/.

    Returns the paths written; raises RuntimeError with protoc's exit status if it fails."""
    from grpc_tools import protoc

    out_root = Path(out_root).resolve()
    (out_root / PROTO.parent).mkdir(parents=True, exist_ok=True)
    args = [
        "grpc_tools.protoc",
        f"-I{REPO}",
        f"--python_out={out_root}",
        f"--pyi_out={out_root}",
        f"--grpc_python_out={out_root}",
        str(REPO / PROTO),
    ]
    status = protoc.main(args)
    if status != 0:
        raise RuntimeError(f"protoc failed with status {status} on {PROTO}")
    for copy, original in CLIENT_COPIES.items():
        (out_root / copy).parent.mkdir(parents=True, exist_ok=True)
        (out_root / copy).write_bytes((out_root / original).read_bytes())
    return [out_root / p for p in GENERATED]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m service.grpc.generate", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=REPO, help="output root (default: the repository, in place)")
    args = p.parse_args(argv)
    for path in generate(args.out):
        sys.stdout.write(f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
