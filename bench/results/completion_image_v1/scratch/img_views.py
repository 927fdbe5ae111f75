"""Scratch: views for an image back-depth network: every kept seen point (camera frame) and its ray's
exit depth. Same objects, poses and cameras as completion_v1's first two views per object."""

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

OUT = Path(sys.argv[1])
VIEWS = int(sys.argv[2])
WORKERS = int(sys.argv[3])


def one(args):
    import torch

    torch.set_num_threads(1)
    from model.completion.dataset import view_seed
    from model.data.engine import attempt_view, posed_object
    from model.dcog.occlusion import camera_frame
    from model.objects.views import exit_distances
    from model.pipeline import kept_points

    o, k = args
    path = OUT / f"{o.replace('/', '_')}_{k}.npz"
    if path.exists():
        return
    seed = view_seed(o, k, 0)
    mesh, _, _, _ = posed_object(o, seed, 3000)
    v, noisy = attempt_view(mesh, seed, 3000)
    kept, _ = kept_points(v.points, "m")
    seen, stray = v.points[kept], v.outliers[kept]
    _, q = camera_frame(seen, v.camera)
    far = exit_distances(mesh, v.camera, seen)
    far[stray] = np.nan
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, object_id=o, q=q.astype(np.float32), far=far.astype(np.float32), noisy=noisy)
    os.replace(tmp, path)


if __name__ == "__main__":
    from tqdm import tqdm

    from model.objects.split import object_ids

    OUT.mkdir(parents=True, exist_ok=True)
    ids = object_ids("train")
    jobs = [(o, k) for k in range(VIEWS) for o in ids]
    with ProcessPoolExecutor(WORKERS) as pool:
        for _ in tqdm(pool.map(one, jobs, chunksize=4), total=len(jobs)):
            pass
