"""Training examples for the grasp classifier, from a data-engine run.

Positives are the kept grasps (``grasps/``: they passed the evaluation protocol). Negatives are the
grasps DCoG made that failed it (``negatives/``) and, per positive, perturbed copies that are
failures by construction: the hand moved 2-4 cm in a random direction, or its fingers opened
half-way to the flat hand. Hands are posed once,
at construction, with the hand layer; each example then is (hand points (H, 3), object points
(O, 3), label, hold label) in metres, centred at the object cloud's centroid, rotated at random for
training.

The hold label is the grasp's six-direction strict success (penetration under the protocol's bound
and the object held against gravity along each of ±x, ±y, ±z): 1 or 0 where the run recorded the
hold test, -1 (unknown, left out of the hold loss) where it did not. A perturbed copy fails the
protocol by construction, so it fails the stricter test too: 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset
from tqdm import tqdm

from ..data.engine import grasp_hold_label
from ..errors import InputError
from ..hand.layer import HandLayer
from ..objects import random_rotation

#: The perturbations that make failures by construction. No turn of the hand about the object: on
#: round objects a turned grasp is often as good as the original, so calling it a failure is noise.
PERTURBATIONS = ("shift", "open")


@dataclass(frozen=True)
class Example:
    """hand: (H, 3) float32; points: (N, 3) float32, both centred at the cloud's centroid; label 1
    for success; kind: 'kept', 'failed' or a perturbation name; object_id; hold: 1 / 0 for
    six-direction strict success, -1 unknown; group: the attempt it came from (its candidates
    and their perturbed copies share one posed object), from the file name; camera: the grasp
    was made on one camera's view of the object (``points`` is that view with its guessed back,
    :mod:`model.data.engine` view "camera"), so it is shown as it is, never viewed again."""

    hand: np.ndarray
    points: np.ndarray
    label: int
    kind: str
    object_id: str
    hold: int = -1
    group: str = ""
    camera: bool = False


def attempt_group(path: Path) -> str:
    """The attempt a grasp file belongs to: the data engine names them ``<attempt>_r<rank>.npz``."""
    stem = path.name.removesuffix(".npz")
    return f"{path.parent.parent}/{stem.rsplit('_r', 1)[0]}"


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def build_examples(
    files: list[Path],
    layer: HandLayer,
    hand_ids: np.ndarray,
    perturbed_per_positive: int = 2,
    seed: int = 0,
    progress: bool = False,
    holds: dict[str, int] | None = None,
) -> list[Example]:
    """Pose every grasp file's hand and make the perturbed negatives. files: grasp ``.npz`` paths
    (kept or failed, told apart by their ``success``); holds: :func:`~model.data.engine.hold_labels` of their run,
    for files that do not carry their own hold label."""
    rng = np.random.default_rng(seed)
    out: list[Example] = []
    for f in tqdm(files, desc="posing hands", unit="grasp", disable=not progress):
        with np.load(f, allow_pickle=False) as z:
            if "hand_pose" not in z.files:
                raise InputError(
                    f"{f.name} holds no MANO parameters (ObMan examples carry only maps): the classifier trains on "
                    "`graingrasp data make` runs",
                    "data",
                )
            pts = z["points"].astype(np.float64)
            mano = {k: z[k].astype(np.float32) for k in ("global_orient", "hand_pose", "betas", "transl")}
            ok, oid = bool(z["success"]), str(z["object_id"])
            hold = grasp_hold_label(z, f, holds)
            camera = "camera" in z.files
        c = pts.mean(0)
        poses = [mano["hand_pose"]]
        kinds = ["kept" if ok else "failed"]
        picks = rng.choice(len(PERTURBATIONS), size=perturbed_per_positive) if ok else []
        for p in picks:
            kinds.append(PERTURBATIONS[p])
            poses.append(mano["hand_pose"] * rng.uniform(0.4, 0.6) if PERTURBATIONS[p] == "open" else poses[0])
        n = len(poses)
        with torch.no_grad():
            v = (
                layer(
                    global_orient=torch.from_numpy(np.repeat(mano["global_orient"][None], n, 0)),
                    hand_pose=torch.from_numpy(np.stack(poses)),
                    betas=torch.from_numpy(np.repeat(mano["betas"][None], n, 0)),
                    transl=torch.from_numpy(np.repeat(mano["transl"][None], n, 0)),
                    return_normals=False,
                )
                .vertices.double()
                .numpy()[:, hand_ids]
            )
        for h, kind in zip(v, kinds, strict=True):
            h = h - c
            if kind == "shift":
                h = h + _unit(rng) * rng.uniform(0.02, 0.04)
            label = int(kind == "kept")
            out.append(
                Example(
                    h.astype(np.float32),
                    (pts - c).astype(np.float32),
                    label,
                    kind,
                    oid,
                    hold if kind in ("kept", "failed") else 0,
                    attempt_group(f),
                    camera,
                )
            )
    return out


class GraspDataset(Dataset):
    """examples -> (hand (H, 3), object (O, 3), label float32, hold label float32 (-1 unknown),
    group index int64 (examples of one attempt share it: :attr:`groups`));
    augment: a random rotation of the whole grasp and a fresh random subset of O object points per
    epoch; views: per group index, completed one-sided views of its object (:func:`group_views`),
    of which one replaces the whole cloud with probability ``partial``, the same one for every
    grasp of the attempt in an epoch (so that they are compared on one view), hand and view
    re-centred at the view's centroid as the service centres them. The labels stay: they are the
    grasp's outcome on the real object, which a view only shows less of."""

    def __init__(
        self,
        examples: list[Example],
        object_points: int,
        augment: bool = False,
        seed: int = 0,
        views: dict[int, list[np.ndarray]] | None = None,
        partial: float = 0.0,
    ):
        self.examples = examples
        self.object_points = object_points
        self.augment = augment
        self.seed = seed
        self.epoch = 0
        ids: dict[str, int] = {}
        self.groups = np.array([ids.setdefault(e.group, len(ids)) for e in examples], dtype=np.int64)
        self.views = views
        self.partial = partial if views is not None else 0.0

    def __len__(self) -> int:
        return len(self.examples)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, ...]:
        e = self.examples[i]
        epoch = self.epoch if self.augment else 0
        rng = np.random.default_rng([self.seed, epoch, i])
        hand, points = e.hand, e.points
        g = int(self.groups[i])
        if self.partial > 0 and self.views.get(g):
            pick = np.random.default_rng([self.seed, epoch, VIEW_STREAM, g])
            if pick.random() < self.partial:
                view = self.views[g][pick.integers(len(self.views[g]))]
                c = view.mean(0)
                hand, points = hand - c, view - c
        ids = rng.choice(len(points), size=min(self.object_points, len(points)), replace=False)
        obj = points[ids]
        if self.augment:
            R = random_rotation(rng).astype(np.float32)
            hand, obj = hand @ R.T, obj @ R.T
        return (
            torch.from_numpy(np.ascontiguousarray(hand)),
            torch.from_numpy(obj),
            torch.tensor(float(e.label)),
            torch.tensor(float(e.hold)),
            torch.tensor(int(self.groups[i])),
        )


#: Seeds the per-attempt choice of view apart from the per-example subset and rotation.
VIEW_STREAM = 7_100_003


def group_views(examples: list[Example], groups: np.ndarray, copies: int, seed: int) -> dict[int, list[np.ndarray]]:
    """``copies`` completed one-sided views of each attempt's object (:func:`model.cvae.partial.
    partial_example`: what a random camera sees, with depth noise and strays, and the back guessed
    along its rays), seeded by the attempt's group index -> {group index: [(M, 3) float32, ...]},
    in the examples' frame (centred at the whole cloud's centroid). Attempts made on a camera's
    view already are one (``Example.camera``) and get none."""
    from ..cvae.partial import partial_example

    first: dict[int, int] = {}
    for i, g in enumerate(groups.tolist()):
        if not examples[i].camera:
            first.setdefault(g, i)
    out: dict[int, list[np.ndarray]] = {}
    for g, i in tqdm(sorted(first.items()), desc="partial views", unit="attempt"):
        pts = examples[i].points
        blank = np.zeros(len(pts), dtype=np.int64)
        out[g] = [partial_example(pts, blank, np.random.default_rng([seed, g, c]))[0] for c in range(copies)]
    return out


class GroupBatchSampler:
    """Batches of whole attempts, so that a ranking loss can compare an attempt's grasps with each
    other: attempts in a fresh random order each pass, packed until a batch has at least
    ``batch_size`` examples. groups: (n,) the group index of each example."""

    def __init__(self, groups: np.ndarray, batch_size: int, generator: torch.Generator):
        self.members = [np.flatnonzero(groups == g) for g in np.unique(groups)]
        self.batch_size = batch_size
        self.generator = generator

    def __iter__(self):
        batch: list[int] = []
        for g in torch.randperm(len(self.members), generator=self.generator).tolist():
            batch += self.members[g].tolist()
            if len(batch) >= self.batch_size:
                yield batch
                batch = []
        if len(batch) > 1:
            yield batch

    def __len__(self) -> int:
        return max(1, sum(len(m) for m in self.members) // self.batch_size)
