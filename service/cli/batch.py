"""``graingrasp grasp DIR_OR_GLOB --out OUT_DIR``: a grasp of every mesh and ``.npy`` in a folder or glob.

Inputs are grasped in parallel, on local worker processes (each loads the models once) or as jobs
on ``--server``. Each result is written to ``OUT_DIR/<name>.json`` (and ``<name>.npz`` with
``--format npz``) through a temporary file and a rename, so a result on disk is always whole: a
run started again skips every input whose result is there, and a killed run loses only the inputs
in flight. An input that fails gets ``<name>.error.json`` instead and is tried again next time.
``summary.json`` and ``summary.csv`` list every input, done or not, after each run.

The ``.npz`` holds MANO parameters as smplx and manopth load them: ``global_orient`` (K, 3),
``hand_pose`` (K, 45) absolute axis-angle (``flat_hand_mean=True``), ``betas`` (K, 10),
``transl`` (K, 3) metres, one row per grasp (K = the grasps returned), with the hand model's
``hand_model_name``, ``hand_model_hash`` and ``side``, and ``vertices`` (K, V, 3) in the input's
units.
"""

from __future__ import annotations

import argparse
import csv
import glob
import io
import json
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from model.errors import GrainGraspError, InputError
from model.io.cloud import MESH_SUFFIXES

from ..settings import Settings

BATCH_SUFFIXES = (".npy", *MESH_SUFFIXES)
FORMATS = ("json", "npz")
SUMMARY_FIELDS = (
    "input",
    "result",
    "status",
    "error",
    "side",
    "grasps",
    "hold_probability",
    "classifier_probability",
    "pen",
    "success",
    "strict_success",
    "epsilon",
    "seconds",
)


def is_batch(text: str) -> bool:
    """A folder or a glob pattern (not one file)."""
    return Path(text).is_dir() or any(c in text for c in "*?[")


def batch_inputs(text: str) -> list[Path]:
    """The meshes and .npy files a folder holds (not its subfolders), or a glob matches (``**``
    recursive), sorted. Raises InputError when there are none."""
    if Path(text).is_dir():
        found = [p for p in sorted(Path(text).iterdir()) if p.is_file()]
    else:
        found = [Path(p) for p in sorted(glob.glob(text, recursive=True)) if Path(p).is_file()]
    inputs = [p for p in found if p.suffix.lower() in BATCH_SUFFIXES]
    if not inputs:
        raise InputError(f"{text}: no {', '.join(BATCH_SUFFIXES)} files to grasp", "input")
    return inputs


def result_names(inputs: list[Path]) -> list[str]:
    """Each input's result name: its stem, or its file name where two inputs share a stem."""
    stems = [p.stem for p in inputs]
    return [p.stem if stems.count(p.stem) == 1 else p.name for p in inputs]


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def npz_bytes(result: dict) -> bytes:
    """The result's grasps as smplx/manopth MANO inputs (module docstring)."""
    grasps = result.get("grasps") or [dict(mano=result["mano"], vertices=result.get("vertices"))]
    mano = {k: np.stack([np.asarray(g["mano"][k], dtype=np.float32) for g in grasps]) for k in result["mano"]}
    extra = {}
    if all(g.get("vertices") is not None for g in grasps):
        extra["vertices"] = np.stack([np.asarray(g["vertices"], dtype=np.float32) for g in grasps])
    hand = result["hand_model"]
    buf = io.BytesIO()
    np.savez(
        buf,
        **mano,
        **extra,
        hand_model_name=np.array(hand["name"]),
        hand_model_hash=np.array(hand["hash"]),
        side=np.array(hand.get("side", "right")),
        flat_hand_mean=np.array(True),
        units=np.array(result["units"]),
    )
    return buf.getvalue()


def _save(out: Path, name: str, result: dict, fmt: str) -> None:
    """The JSON result, then (with npz) the .npz: the file a resumed run checks is written last."""
    _write_atomic(out / f"{name}.json", json.dumps(result).encode())
    if fmt == "npz":
        _write_atomic(out / f"{name}.npz", npz_bytes(result))
    (out / f"{name}.error.json").unlink(missing_ok=True)


def _failed(out: Path, name: str, path: Path, exc: Exception) -> None:
    field = getattr(exc, "field", None)
    body = {"input": str(path), "error": type(exc).__name__, "detail": str(exc), "field": field}
    _write_atomic(out / f"{name}.error.json", json.dumps(body).encode())


# ---------------------------------------------------------------- local workers
_WORKER: dict = {}


def _init_local(args: argparse.Namespace, threads: int) -> None:
    import torch

    from .options import local_pipeline, parse_finger_weights

    torch.set_num_threads(threads)
    settings = Settings()
    _WORKER.update(
        args=args, settings=settings, pipe=local_pipeline(args, settings), fw=parse_finger_weights(args.finger_weights)
    )


def _grasp_local(job: tuple[str, str, str]) -> tuple[str, str | None]:
    """(input path, result name, out dir) -> (name, error or None); writes the result itself."""
    from ..jobs.execute import run_grasp_job
    from .options import local_spec

    path, name, out = job
    w = _WORKER
    t0 = time.perf_counter()
    try:
        spec = local_spec(w["args"], path, w["fw"], None, w["settings"])
        result = run_grasp_job(w["pipe"], spec, source=w["args"].maps)
    except GrainGraspError as exc:
        _failed(Path(out), name, Path(path), exc)
        return name, str(exc)
    result["input"] = str(path)
    result.setdefault("timings", {})["wall_s"] = time.perf_counter() - t0
    _save(Path(out), name, result, w["args"].format)
    return name, None


# ---------------------------------------------------------------- a server
def _grasp_remote(args: argparse.Namespace, path: Path, name: str, out: Path) -> tuple[str, str | None]:
    from graingrasp_client import GraspClientError

    from .options import client, remote_options

    t0 = time.perf_counter()
    try:
        options = remote_options(args)
        with client(args) as gc:
            res = gc.grasp(path, **options, faces=False, timeout=args.timeout)
    except (GraspClientError, GrainGraspError) as exc:
        _failed(out, name, path, exc)
        return name, str(exc)
    result = {k: v for k, v in res.to_dict().items() if k != "faces"}
    result["input"] = str(path)
    result.setdefault("timings", {})["wall_s"] = time.perf_counter() - t0
    _save(out, name, result, args.format)
    return name, None


# ---------------------------------------------------------------- the run
def run_batch(args: argparse.Namespace) -> int:
    """Grasp every input not done yet; write the summary; 0 when every input has its result."""
    from tqdm import tqdm

    from model.compute import DCOG_THREADS, free_threads, usable_cores

    if args.format not in FORMATS:
        raise InputError(f"--format must be one of {FORMATS}, got {args.format!r}", "format")
    for flag in ("contact_map", "intrinsics", "hand_obj"):
        if getattr(args, flag, None):
            raise InputError(f"--{flag.replace('_', '-')} is for one input, not a folder or glob", flag)
    inputs = batch_inputs(args.input)
    names = result_names(inputs)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file: with a folder or glob it names the results' folder", "out")
    out.mkdir(parents=True, exist_ok=True)
    todo = [(p, n) for p, n in zip(inputs, names, strict=True) if not (out / f"{n}.{args.format}").exists()]
    print(f"{len(inputs)} inputs, {len(inputs) - len(todo)} already done, {len(todo)} to grasp")
    bar = tqdm(total=len(todo), desc="grasps", unit="input")
    failed = 0
    if todo and args.server:
        with ThreadPoolExecutor(max(1, args.workers or 2)) as pool:
            for _, err in pool.map(lambda job: _grasp_remote(args, *job, out), todo):
                failed += err is not None
                bar.update(1)
    elif todo:
        import multiprocessing as mp

        workers = max(1, min(args.workers or usable_cores(), len(todo)))
        threads = args.threads or free_threads(workers, most=DCOG_THREADS)
        jobs = [(str(p), n, str(out)) for p, n in todo]
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers, initializer=_init_local, initargs=(_picklable(args), threads)) as pool:
            for _, err in pool.imap_unordered(_grasp_local, jobs):
                failed += err is not None
                bar.update(1)
    bar.close()
    rows = write_summary(out, inputs, names, args.format)
    done = sum(r["status"] == "done" for r in rows)
    print(f"wrote {out}: {done} of {len(inputs)} inputs grasped, {failed} failed this run (summary.json, summary.csv)")
    return 0 if done == len(inputs) else 1


def _picklable(args: argparse.Namespace) -> argparse.Namespace:
    return argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "func"})


def summary_row(path: Path, name: str, out: Path, fmt: str) -> dict:
    """One input's line: its result's figures when done, the error when it failed, else pending."""
    row = dict.fromkeys(SUMMARY_FIELDS)
    row.update(input=str(path), status="pending")
    result_file = out / f"{name}.json"
    if (out / f"{name}.{fmt}").exists() and result_file.exists():
        r = json.loads(result_file.read_text())
        best = r["candidates"][0]
        e = r.get("evaluation") or {}
        row.update(
            result=f"{name}.{fmt}",
            status="done",
            side=r["hand_model"].get("side", "right"),
            grasps=len(r.get("grasps") or [r["mano"]]),
            hold_probability=best.get("hold_probability"),
            classifier_probability=best.get("classifier_probability"),
            pen=best["energies"]["pen"],
            success=e.get("success"),
            strict_success=e.get("strict_success"),
            epsilon=e.get("epsilon"),
            seconds=r.get("timings", {}).get("wall_s"),
        )
    elif (out / f"{name}.error.json").exists():
        err = json.loads((out / f"{name}.error.json").read_text())
        row.update(status="failed", error=f"{err['error']}: {err['detail']}")
    return row


def write_summary(out: Path, inputs: list[Path], names: list[str], fmt: str) -> list[dict]:
    rows = [summary_row(p, n, out, fmt) for p, n in zip(inputs, names, strict=True)]
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "failed", "pending")}
    _write_atomic(out / "summary.json", json.dumps({"inputs": len(rows), **counts, "rows": rows}, indent=1).encode())
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS)
    w.writeheader()
    w.writerows(rows)
    _write_atomic(out / "summary.csv", buf.getvalue().encode())
    return rows
