"""The ObMan loader on a tiny fake ObMan written here in ObMan's layout and meta format (no real data).

Three samples: a box ShapeNet model whose ``affine_transform`` carries rotation, translation and scale
(as hassony2/obman reads it), a cylinder stored only as the ``model_normalized.pkl`` cache with a rigid
transform plus ``obj_scale`` (obman_train's reading), and the box again under another grasp. Each hand
is 778 points: thumb, index and middle tips rest 2 mm off three object faces, ring and pinky float
5 cm away, the rest of the hand further still.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from scipy.spatial.distance import pdist

from model.data.obman import (
    CAM_EXTR,
    ObmanSample,
    example_name,
    iter_obman,
    load_obman_sample,
    obman_contact_example,
    sample_seed,
    write_obman_examples,
)
from model.errors import InputError, UnsafePickleError
from model.hand.topology import FINGERS

#: A synthetic tip-region mapping over MANO's 778 vertex ids: 10 vertices per finger.
TIPS = {f: np.arange(10 * i, 10 * i + 10) for i, f in enumerate(FINGERS)}
TOUCHING = ("thumb", "index", "middle")
GAP_M = 0.002
SHAPENET_PREFIX = "/sequoia/data2/dataset/shapenet/ShapeNetCore.v2"


def _rotation(axis, angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _affine(linear: np.ndarray, t) -> np.ndarray:
    a = np.eye(4)
    a[:3, :3], a[:3, 3] = linear, t
    return a


def _box_obj(extents) -> tuple[str, np.ndarray, np.ndarray]:
    """OBJ text of a box written as 6 quads with v/vt/vn faces, its vertices and the fan triangulation."""
    h = np.asarray(extents) / 2
    v = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    for q in quads:  # outward winding
        n = np.cross(v[q[1]] - v[q[0]], v[q[2]] - v[q[0]])
        if n @ (v[q].mean(0)) < 0:
            q.reverse()
    lines = ["# fake ShapeNet model", "mtllib model_normalized.mtl", "o box"]
    lines += [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in v] + ["vt 0 0", "vn 0 0 1", "g side", "usemtl m0"]
    lines += ["f " + " ".join(f"{i + 1}/1/1" for i in q) for q in quads]
    tris = np.array([t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))], dtype=np.int64)
    return "\n".join(lines) + "\n", v, tris


def _hand(mesh: trimesh.Trimesh, seed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """778 hand vertices around a posed object (final frame) and each finger's contact centre.

    Each fingertip faces its own side of the object; the touching ones rest GAP_M off it, ring and
    pinky 5 cm off; every other vertex is at least 6 cm from the object.
    """
    rng = np.random.default_rng(seed)
    centre = mesh.vertices.mean(0)
    radius = np.linalg.norm(mesh.vertices - centre, axis=1).max()
    dirs = rng.normal(size=(778, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hand = centre + dirs * (radius + rng.uniform(0.06, 0.1, size=(778, 1)))
    contacts, used = {}, []
    big = mesh.area_faces >= 0.5 * mesh.area_faces.max()
    for f, d in zip(FINGERS, np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0]]), strict=True):
        ok = big & np.all([mesh.face_normals @ n < 0.9 for n in used] or [True], axis=0)  # a side of its own
        tri = int(np.argmax(np.where(ok, mesh.face_normals @ d, -np.inf)))
        c, n = mesh.triangles_center[tri], mesh.face_normals[tri]
        used.append(n)
        jitter = rng.uniform(-0.002, 0.002, size=(10, 3))
        jitter -= np.outer(jitter @ n, n)
        hand[TIPS[f]] = c + (GAP_M if f in TOUCHING else 0.05) * n + jitter
        contacts[f] = np.asarray(c)
    return np.asarray(hand), contacts


def _meta(class_id, sample_id, affine, obj_scale, hand_cv, **extra) -> dict:
    """A meta dict with obman_render's keys and types; the hand goes back to Blender's camera frame."""
    rng = np.random.default_rng(len(sample_id))
    hand_cv = np.asarray(hand_cv, dtype=np.float64)  # plain ndarrays only, as in ObMan (not trimesh's subclass)
    hand_pose = rng.normal(scale=0.2, size=48)
    meta = {
        "side": "right",
        "coords_2d": rng.uniform(0, 256, size=(21, 2)).astype(np.float32),
        "coords_3d": (hand_cv[:21] @ CAM_EXTR.T).astype(np.float32),
        "verts_3d": (hand_cv @ CAM_EXTR.T).astype(np.float32),
        "affine_transform": affine.astype(np.float32),
        "obj_texture": "/sequoia/textures/wood.jpg",
        "obj_path": f"{SHAPENET_PREFIX}/{class_id}/{sample_id}/models/model_normalized.obj",
        "obj_scale": obj_scale,
        "sample_id": sample_id,
        "class_id": class_id,
        "pca_pose": rng.normal(size=45),
        "grasp_quality": 0.12,
        "grasp_epsilon": 0.05,
        "grasp_volume": 0.3,
        "hand_trans": [0.01, -0.02, 0.03],
        "hand_global_rot": hand_pose[:3].tolist(),
        "hand_pose": hand_pose.tolist(),
        "z": 0.65,
        "trans": np.zeros(3, dtype=np.float32),
        "pose": np.zeros(156, dtype=np.float32),
        "shape": np.zeros(10, dtype=np.float32),
        "mano_pose": np.zeros(45, dtype=np.float32),
        "depth_min": np.float32(0.5),
        "depth_max": np.float32(0.9),
        "hand_depth_min": np.float32(0.55),
        "hand_depth_max": np.float32(0.7),
        "obj_depth_min": np.float32(0.5),
        "obj_depth_max": np.float32(0.8),
        "bg_path": "/sequoia/lsun/bg.jpg",
        "sh_coeffs": rng.normal(size=9),
        "body_tex": "/sequoia/textures/body.jpg",
        "obj_visibility_ratio": 0.8,
    }
    meta.update(extra)
    return meta


def _dump(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=3)  # Blender's Python 3 default, as obman_render wrote them


def write_fake_obman(root: Path) -> SimpleNamespace:
    obman, shapenet = root / "obman", root / "ShapeNetCore.v2"
    for sub in ("rgb", "rgb_hand", "rgb_obj", "segm", "depth"):
        (obman / "train" / sub).mkdir(parents=True)
    box_text, box_v, box_f = _box_obj([0.6, 0.4, 0.8])
    box_dir = shapenet / "02876657" / "1a2b3c" / "models"
    box_dir.mkdir(parents=True)
    (box_dir / "model_normalized.obj").write_text(box_text)
    cyl = trimesh.creation.cylinder(radius=0.3, height=0.9, sections=24)
    _dump(
        shapenet / "03797390" / "4d5e6f" / "models" / "model_normalized.pkl",
        {"vertices": np.asarray(cyl.vertices, np.float32), "faces": np.asarray(cyl.faces)},
    )
    cyl_v = np.asarray(cyl.vertices, np.float32).astype(np.float64)
    specs = {
        # index: (class, sample, vertices, faces (None: the cylinder's), obj_scale, rotation, translation,
        #         whether affine_transform carries the scale)
        "00000000": ("02876657", "1a2b3c", box_v, box_f, 0.15, _rotation([1, 2, 3], 0.7), [0.02, -0.01, -0.65], True),
        "00000001": ("03797390", "4d5e6f", cyl_v, None, 0.2, _rotation([0, 1, 1], -1.1), [-0.03, 0.02, -0.72], False),
        "00000002": ("02876657", "1a2b3c", box_v, box_f, 0.12, _rotation([3, -1, 0], 2.0), [0.0, 0.04, -0.55], True),
    }
    expected = {}
    for idx in ("00000002", "00000000", "00000001"):  # written out of order: the loader sorts
        class_id, sample_id, v, f, scale, rot, t, baked = specs[idx]
        affine = _affine(scale * rot if baked else rot, t)
        # float32 as stored; the loader reads the stored matrix, so the expectation does too
        stored = affine.astype(np.float32).astype(np.float64)
        full = stored if baked else stored @ np.diag([scale, scale, scale, 1.0])
        scene = (v @ full[:3, :3].T + full[:3, 3]) @ CAM_EXTR.T
        faces = f if f is not None else np.asarray(cyl.faces)
        hand, contacts = _hand(trimesh.Trimesh(scene, faces, process=False), seed=int(idx))
        _dump(obman / "train" / "meta" / f"{idx}.pkl", _meta(class_id, sample_id, affine, scale, hand))
        (obman / "train" / "rgb" / f"{idx}.jpg").write_bytes(b"")
        hand32 = (hand @ CAM_EXTR.T).astype(np.float32).astype(np.float64) @ CAM_EXTR.T
        expected[idx] = SimpleNamespace(
            vertices=scene,
            faces=faces,
            raw=v,
            hand=hand32,
            contacts=contacts,
            scale=scale,
            class_id=class_id,
            sample_id=sample_id,
        )
    return SimpleNamespace(obman=obman, shapenet=shapenet, expected=expected)


@pytest.fixture(scope="module")
def fake(tmp_path_factory) -> SimpleNamespace:
    return write_fake_obman(tmp_path_factory.mktemp("obman"))


def test_samples_in_index_order_and_the_hands_frame(fake):
    samples = list(iter_obman(fake.obman, fake.shapenet, "train"))
    assert [s.index for s in samples] == ["00000000", "00000001", "00000002"]
    assert [s.index for s in iter_obman(fake.obman, fake.shapenet, "train", limit=2)] == ["00000000", "00000001"]
    for s in samples:
        e = fake.expected[s.index]
        assert isinstance(s, ObmanSample) and s.split == "train" and s.side == "right"
        assert (s.class_id, s.sample_id) == (e.class_id, e.sample_id)
        assert s.object_id == f"obman/{e.class_id}/{e.sample_id}"
        assert s.object_vertices.dtype == np.float64 and s.object_faces.dtype == np.int64
        assert s.hand_vertices.shape == (778, 3) and s.hand_vertices.dtype == np.float64
        # the stored mesh through affine_transform (and obj_scale where the transform has none), then cam_extr
        np.testing.assert_allclose(s.object_vertices, e.vertices, atol=1e-9)
        np.testing.assert_array_equal(s.object_faces, e.faces)
        np.testing.assert_allclose(s.hand_vertices, e.hand, atol=1e-9)
        np.testing.assert_allclose(s.hand_joints, e.hand[:21], atol=1e-9)
        assert s.hand_pose.shape == (48,) and s.hand_trans.shape == (3,) and s.pca_pose.shape == (45,)
        assert s.obj_scale == pytest.approx(e.scale)
        # metres, OpenCV camera frame: object in front of the camera (z > 0), hand-sized
        assert 0.5 < s.object_vertices[:, 2].mean() < 0.8
        assert 0.05 < np.ptp(s.object_vertices, axis=0).max() < 0.3
        gap = trimesh.proximity.closest_point(
            trimesh.Trimesh(s.object_vertices, s.object_faces, process=False), s.hand_vertices[TIPS["thumb"]]
        )[1]
        assert np.all(gap < 0.004)  # the fake thumb rests on the object: frames agree
    box, cyl = samples[0], samples[1]
    assert box.mesh_path.name == "model_normalized.obj" and cyl.mesh_path.name == "model_normalized.pkl"
    # scale baked into the transform (box, 0.15) or applied from obj_scale (cylinder, 0.2): distances in metres
    for s in (box, cyl):
        e = fake.expected[s.index]
        np.testing.assert_allclose(pdist(s.object_vertices), e.scale * pdist(e.raw), atol=1e-6)


def test_contact_labels_follow_the_touching_tips(fake):
    sample = load_obman_sample(fake.obman / "train" / "meta" / "00000000.pkl", fake.shapenet, "train")
    pts, labels = obman_contact_example(sample, TIPS, points=3000, seed=0)
    assert pts.shape == (3000, 3) and pts.dtype == np.float32 and labels.shape == (3000,) and labels.dtype == np.uint8
    assert set(np.unique(labels)) == {0, 1, 2, 3}  # ring and pinky are 5 cm off: no labels
    contacts = fake.expected["00000000"].contacts
    d = {f: np.linalg.norm(pts - contacts[f], axis=1) for f in TOUCHING}
    for c, f in enumerate(TOUCHING, start=1):
        assert d[f][labels == c].max() < 0.03  # a finger's points sit around its contact
        assert labels[np.argmin(d[f])] == c
        assert (labels == c).sum() >= 50
    assert np.all(labels[np.min(np.stack(list(d.values())), axis=0) > 0.05] == 0)
    # deterministic in the seed; without the distance cut every tip claims points (the paper's rule)
    np.testing.assert_array_equal(obman_contact_example(sample, TIPS, seed=0)[0], pts)
    _, uncut = obman_contact_example(sample, TIPS, seed=0, max_distance=None)
    assert set(np.unique(uncut)) == {0, 1, 2, 3, 4, 5}


def test_write_examples_resumes_and_feeds_the_cvae_dataset(fake, tmp_path):
    from model.cvae.dataset import ContactMapDataset
    from model.data.splits import grasp_files, object_of

    calls = []
    out = tmp_path / "data"
    summary = write_obman_examples(
        fake.obman, fake.shapenet, "train", out, TIPS, progress=lambda i, n: calls.append((i, n))
    )
    assert summary["total"] == 3 and summary["written"] == 3 and summary["skipped"] == 0 and summary["empty"] == 0
    assert calls == [(1, 3), (2, 3), (3, 3)]
    files = grasp_files(out)
    assert [f.name for f in files] == [example_name("train", i) for i in ("00000000", "00000001", "00000002")]
    assert summary["files"] == [str(f.relative_to(out)) for f in files]
    for f in files:
        idx = f.stem.rsplit("_", 1)[1]
        e = fake.expected[idx]
        with np.load(f, allow_pickle=False) as z:
            assert z["points"].dtype == np.float32 and z["points"].shape == (3000, 3)
            assert z["labels"].dtype == np.uint8 and z["labels"].shape == (3000,) and z["labels"].max() <= 5
            assert str(z["object_id"]) == f"obman/{e.class_id}/{e.sample_id}" and bool(z["success"])
            assert str(z["split"]) == "train" and str(z["index"]) == idx
            sample = load_obman_sample(fake.obman / "train" / "meta" / f"{idx}.pkl", fake.shapenet, "train")
            pts, labels = obman_contact_example(sample, TIPS, seed=sample_seed(0, "train", idx))
            np.testing.assert_array_equal(z["points"], pts)
            np.testing.assert_array_equal(z["labels"], labels)
    assert object_of(files[0]) == object_of(files[2]) != object_of(files[1])  # one ShapeNet model, two grasps
    pts, lab = ContactMapDataset(files)[0]
    assert tuple(pts.shape) == (3000, 3) and tuple(lab.shape) == (3000,)

    # resume: nothing rewritten; a deleted file and a stale partial file are redone cleanly
    mtimes = [f.stat().st_mtime_ns for f in files]
    again = write_obman_examples(fake.obman, fake.shapenet, "train", out, TIPS)
    assert again["written"] == 0 and again["skipped"] == 3
    assert [f.stat().st_mtime_ns for f in files] == mtimes
    with np.load(files[1]) as z:
        before = {k: z[k] for k in z.files}
    files[1].unlink()
    (files[1].parent / (files[1].name + ".tmp")).write_bytes(b"half a file")
    third = write_obman_examples(fake.obman, fake.shapenet, "train", out, TIPS)
    assert third["written"] == 1 and third["skipped"] == 2
    with np.load(files[1]) as z:
        assert sorted(z.files) == sorted(before) and all(np.array_equal(z[k], v) for k, v in before.items())
    assert not list(out.glob("grasps/*.tmp"))
    assert write_obman_examples(fake.obman, fake.shapenet, "train", tmp_path / "two", TIPS, limit=2)["total"] == 2


def _bad_root(tmp_path: Path, meta: dict) -> Path:
    """An ObMan root whose only sample is ``meta``, as meta/00000005.pkl."""
    root = tmp_path / "bad"
    _dump(root / "train" / "meta" / "00000005.pkl", meta)
    return root


def _good_meta(fake, **changes) -> dict:
    e = fake.expected["00000000"]
    meta = _meta(e.class_id, e.sample_id, np.eye(4), 0.15, e.hand)
    meta.update(changes)
    return meta


def _raises(fn, field: str, *needles: str) -> InputError:
    with pytest.raises(InputError) as info:
        fn()
    assert info.value.field == field, (info.value.field, str(info.value))
    for n in needles:
        assert n in str(info.value), (n, str(info.value))
    return info.value


def test_errors_name_the_field_and_the_path(fake, tmp_path):
    _raises(lambda: iter_obman(tmp_path / "nowhere", fake.shapenet, "train"), "obman_root", str(tmp_path / "nowhere"))
    _raises(lambda: iter_obman(fake.obman, fake.shapenet, "val"), "split", str(fake.obman / "val"))
    _raises(lambda: iter_obman(fake.obman, fake.shapenet, "dev"), "split", "train, val, test")
    _raises(lambda: iter_obman(fake.obman.parent, fake.shapenet, "train"), "split", "did you mean")
    _raises(lambda: iter_obman(fake.obman, tmp_path / "noshapenet", "train"), "shapenet_root", "noshapenet")
    zipped = tmp_path / "ShapeNetCore.v2.zip"
    zipped.write_bytes(b"PK")
    _raises(lambda: iter_obman(fake.obman, zipped, "train"), "shapenet_root", "unzip")

    meta = _good_meta(fake)
    del meta["affine_transform"]
    root = _bad_root(tmp_path / "a", meta)
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "meta", "'affine_transform'", "00000005.pkl")

    root = _bad_root(tmp_path / "b", _good_meta(fake, class_id="02876657", sample_id="notdownloaded"))
    missing = fake.shapenet / "02876657" / "notdownloaded" / "models" / "model_normalized.obj"
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "shapenet_root", str(missing))

    root = _bad_root(tmp_path / "c", _good_meta(fake, side="left"))
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "side", "right", "00000005.pkl")
    root = _bad_root(tmp_path / "d", _good_meta(fake, verts_3d=np.zeros((100, 3), np.float32)))
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "meta", "'verts_3d'", "(778, 3)")
    root = _bad_root(tmp_path / "e", _good_meta(fake, class_id="../../etc"))
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "meta", "'class_id'")
    root = _bad_root(tmp_path / "f", _good_meta(fake, affine_transform=np.diag([1.0, 1.0, -1.0, 1.0])))
    _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "meta", "mirrors")
    (tmp_path / "g" / "train" / "meta").mkdir(parents=True)
    (tmp_path / "g" / "train" / "meta" / "00000000.pkl").write_bytes(b"\x80\x03}q\x00")  # truncated
    _raises(lambda: list(iter_obman(tmp_path / "g", fake.shapenet, "train")), "meta", "not a readable pickle")

    sample = next(iter_obman(fake.obman, fake.shapenet, "train"))
    _raises(lambda: obman_contact_example(sample, {f: TIPS[f] for f in FINGERS[:4]}), "tips", "pinky")
    _raises(lambda: obman_contact_example(sample, dict(TIPS, thumb=np.array([800]))), "tips", "778")
    _raises(lambda: write_obman_examples(fake.obman, fake.shapenet, "train", tmp_path / "o", {}), "tips")
    assert not (tmp_path / "o").exists()  # refused before any work


class _Payload:
    def __init__(self, fn, *args):
        self.fn, self.args = fn, args

    def __reduce__(self):
        return self.fn, self.args


@pytest.mark.parametrize("kind", ["os.system", "builtins.exec", "numpy.save"])
def test_malicious_meta_pickle_is_refused_and_never_runs(fake, tmp_path, kind):
    marker = tmp_path / "pwned.npy"
    payload = {
        "os.system": _Payload(os.system, f"touch {marker}"),
        "builtins.exec": _Payload(exec, f"open({str(marker)!r}, 'w').close()"),
        "numpy.save": _Payload(np.save, str(marker), np.zeros(1)),
    }[kind]
    root = _bad_root(tmp_path, _good_meta(fake, obj_texture=payload))
    err = _raises(lambda: list(iter_obman(root, fake.shapenet, "train")), "meta", "unsafe pickle refused", "00000005")
    assert isinstance(err.__cause__, UnsafePickleError)
    assert not marker.exists()
