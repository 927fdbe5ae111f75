"""Generate the built-in open right hand, a MANO-format asset, deterministically.

    python -m model.hand.builtin_generator [--out model/hand/assets/builtin_right_hand.npz]

The hand is built from published anthropometry, not from MANO:

* Bone lengths are the mean metacarpal and phalanx lengths of adult hands measured on radiographs
  by Buryanov & Kotiuk, "Proportions of hand segments", Int. J. Morphol. 28(3):755-758, 2010.
* Overall size: wrist-crease-to-middle-fingertip length about 18 cm and breadth across the
  metacarpal heads about 8 cm, in the range of adult hand anthropometry surveys (for example the
  1988 US Army ANSUR survey, hand length 17-20 cm and breadth 7.5-9 cm for the middle of the
  population). The carpal offset of 25 mm from the wrist joint to the metacarpal bases and the
  finger radii are our choices, set so that these totals come out.

The surface is the zero level set of a signed distance function (a rounded palm slab, a wrist
stub, a thenar pad and tapered capsules per phalanx, joined by smooth minima), meshed by marching
cubes, then relaxed tangentially and projected back onto the level set so that vertices are evenly
spaced. Skinning weights blend along each finger's bone chain with smooth ramps at the joints.

Frame and units of the result: metres; x from the wrist towards the middle fingertip, y towards the
thumb (radial), z dorsal (the palm faces -z); the wrist joint is at the origin.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import nnls

from .asset import BUILTIN_FILE
from .topology import FINGER_JOINTS, FINGERS, MANO_PARENTS

MM = 1e-3

# Buryanov & Kotiuk 2010, mean lengths in mm (metacarpal, proximal, middle, distal phalanx).
BONE_LENGTHS_MM = {
    "thumb": (46.22, 31.57, None, 21.67),
    "index": (68.12, 39.78, 22.38, 15.82),
    "middle": (64.60, 44.63, 26.33, 17.40),
    "ring": (58.00, 41.37, 25.65, 17.30),
    "pinky": (53.69, 32.74, 18.11, 15.96),
}
SOURCES = [
    "Buryanov A, Kotiuk V. Proportions of hand segments. Int J Morphol 28(3):755-758, 2010 (bone lengths).",
    "Gordon CC et al. 1988 Anthropometric Survey of US Army Personnel (ANSUR), 1989 (hand length/breadth range).",
    "AAOS. Joint Motion: Method of Measuring and Recording, 1965; Hume MC et al., J Hand Surg 15A:240-243, "
    "1990 (joint ranges of motion).",
]
# Soft tissue beyond the tip of the distal phalanx (mm).
PULP_MM = 3.0
CARPAL_OFFSET_MM = 25.0


@dataclass(frozen=True)
class FingerSpec:
    mcp_yz: tuple[float, float]  # y, z of the metacarpal head (mm)
    splay_deg: float  # direction in the palm plane, from +x towards +y
    radii_mm: tuple[float, float, float, float]  # at MCP, PIP, DIP and the tip


FINGER_SPECS = {
    "index": FingerSpec((28.0, 0.0), 7.0, (9.4, 8.5, 7.6, 6.7)),
    "middle": FingerSpec((7.0, 0.5), 0.5, (9.6, 8.7, 7.8, 6.9)),
    "ring": FingerSpec((-12.5, 0.0), -6.5, (9.0, 8.2, 7.3, 6.5)),
    "pinky": FingerSpec((-30.5, -1.0), -14.0, (8.0, 7.2, 6.5, 5.8)),
}
# Metacarpal base (mm) positions: x = CARPAL_OFFSET_MM, with these y.
FINGER_BASE_Y = {"index": 16.0, "middle": 5.0, "ring": -6.0, "pinky": -16.0}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def skeleton_mm() -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Rest joints (16, 3) in MANO order, per-finger tip points, and per-finger radii, in mm."""
    J = np.zeros((16, 3))
    tips: dict[str, np.ndarray] = {}
    radii: dict[str, np.ndarray] = {}
    for f in ("index", "middle", "ring", "pinky"):
        spec = FINGER_SPECS[f]
        mc, pp, mp, dp = BONE_LENGTHS_MM[f]
        base = np.array([CARPAL_OFFSET_MM, FINGER_BASE_Y[f], 0.0])
        head_dir = np.array([mc, spec.mcp_yz[0] - base[1], spec.mcp_yz[1]])
        mcp = base + mc * _unit(head_dir)
        a = np.deg2rad(spec.splay_deg)
        d = np.array([np.cos(a), np.sin(a), 0.0])
        j1, j2, j3 = FINGER_JOINTS[f]
        J[j1] = mcp
        J[j2] = mcp + pp * d
        J[j3] = J[j2] + mp * d
        tips[f] = J[j3] + (dp + PULP_MM) * d
        radii[f] = np.array(spec.radii_mm)
    # Thumb: carpometacarpal joint in the thenar region, pointing radially and a little palmar.
    mc, pp, _, dp = BONE_LENGTHS_MM["thumb"]
    cmc = np.array([20.0, 18.0, -7.0])
    d1 = _unit(np.array([np.cos(np.deg2rad(42)), np.sin(np.deg2rad(42)), -0.16]))
    d2 = _unit(np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30)), -0.06]))
    J[13] = cmc
    J[14] = cmc + mc * d1
    J[15] = J[14] + pp * d2
    tips["thumb"] = J[15] + (dp + PULP_MM) * d2
    radii["thumb"] = np.array([12.0, 9.8, 9.2, 8.2])
    return J, tips, radii


# ----------------------------------------------------------------------------- signed distances


def _smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def _capsule(p: np.ndarray, a: np.ndarray, b: np.ndarray, ra: float, rb: float) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    c = a + t[:, None] * ab
    return np.linalg.norm(p - c, axis=1) - (ra + t * (rb - ra))


def _polygon_sdf2(q: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Signed distance in 2D to a closed polygon (negative inside). q: (N, 2); poly: (M, 2)."""
    d = np.full(len(q), np.inf)
    inside = np.zeros(len(q), dtype=bool)
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        e = b - a
        w = q - a
        t = np.clip((w @ e) / (e @ e), 0, 1)
        d = np.minimum(d, np.linalg.norm(w - t[:, None] * e, axis=1))
        cond = (a[1] > q[:, 1]) != (b[1] > q[:, 1])
        xcross = a[0] + (q[:, 1] - a[1]) * e[0] / np.where(e[1] == 0, 1e-12, e[1])
        inside ^= cond & (q[:, 0] < xcross)
    return np.where(inside, -d, d)


# Palm outline (mm), inset by the rounding radius; the surface lies PALM_ROUND_MM outside it.
PALM_POLY = np.array(
    [[2.0, -25.0], [2.0, 21.0], [38.0, 29.0], [80.0, 30.0], [87.0, 8.0], [83.0, -13.0], [74.0, -31.0], [44.0, -34.0]]
)
PALM_ROUND_MM = 8.5
PALM_HALF_THICK_MM = 5.5  # plus the rounding: about 28 mm thick


def _palm(p: np.ndarray) -> np.ndarray:
    d2 = _polygon_sdf2(p[:, :2], PALM_POLY)
    wz = np.abs(p[:, 2] + 1.0) - PALM_HALF_THICK_MM
    w = np.stack([d2, wz], 1)
    return np.minimum(w.max(1), 0) + np.linalg.norm(np.maximum(w, 0), axis=1) - PALM_ROUND_MM


def _wrist(p: np.ndarray) -> np.ndarray:
    # An elliptic stub from the wrist joint back 14 mm, closing the hand.
    c = p - np.array([-4.0, -2.0, 0.0])
    q = np.stack([c[:, 1] / 27.0, c[:, 2] / 16.0], 1)
    r = (np.linalg.norm(q, axis=1) - 1.0) * 16.0
    x = np.abs(c[:, 0]) - 10.0
    w = np.stack([r, x], 1)
    return np.minimum(w.max(1), 0) + np.linalg.norm(np.maximum(w, 0), axis=1) - 4.0


WEB_BLEND_MM = 4.0


def finger_parts(J: np.ndarray, tips: dict, radii: dict) -> dict[str, list]:
    """Per finger, its three segments as (joint index, start, end, r_start, r_end), mm."""
    parts = {}
    for f in FINGERS:
        j1, j2, j3 = FINGER_JOINTS[f]
        r = radii[f]
        parts[f] = [
            (j1, J[j1], J[j2], r[0], r[1]),
            (j2, J[j2], J[j3], r[1], r[2]),
            (j3, J[j3], tips[f] - (tips[f] - J[j3]) / np.linalg.norm(tips[f] - J[j3]) * r[3], r[2], r[3]),
        ]
    return parts


def hand_sdf(p: np.ndarray, J: np.ndarray, tips: dict, radii: dict) -> np.ndarray:
    """Signed distance (mm, negative inside) of the built-in hand at points p (N, 3) mm."""
    body = _smin(_palm(p), _wrist(p), 6.0)
    parts = finger_parts(J, tips, radii)
    # Thenar pad along the thumb metacarpal, fused broadly into the palm.
    _, a, b, ra, rb = parts["thumb"][0]
    body = _smin(body, _capsule(p, a, b, ra, rb), 11.0)
    fingers = None
    for f in ("index", "middle", "ring", "pinky"):
        caps = [_capsule(p, a, b, ra, rb) for _, a, b, ra, rb in parts[f]]
        d = caps[0]
        for c in caps[1:]:
            d = _smin(d, c, 2.0)
        # Neighbouring fingers blend into each other where they are close: the interdigital webs,
        # rounded instead of a crease narrower than the mesh.
        fingers = d if fingers is None else _smin(fingers, d, WEB_BLEND_MM)
    body = _smin(body, fingers, 5.0)
    thumb = _smin(*[_capsule(p, a, b, ra, rb) for _, a, b, ra, rb in parts["thumb"][1:]], 2.0)
    return _smin(body, thumb, 7.0)


# ----------------------------------------------------------------------------- meshing


def _mesh_from_sdf(sdf, lo: np.ndarray, hi: np.ndarray, pitch: float):
    from skimage.measure import marching_cubes

    axes = [np.arange(lo[i], hi[i] + pitch, pitch) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    vol = sdf(grid).reshape(len(axes[0]), len(axes[1]), len(axes[2]))
    verts, faces, _, _ = marching_cubes(vol, level=0.0, spacing=(pitch, pitch, pitch))
    verts = verts + lo
    # marching_cubes orients faces towards increasing values (outside): flip to outward normals if needed.
    return verts, faces.astype(np.int64)


def _project(sdf, v: np.ndarray, steps: int = 3, h: float = 0.05) -> np.ndarray:
    for _ in range(steps):
        d = sdf(v)
        g = np.stack([(sdf(v + h * e) - sdf(v - h * e)) / (2 * h) for e in np.eye(3)], 1)
        v = v - (d / np.maximum((g * g).sum(1), 1e-9))[:, None] * g
    return v


def _relax(sdf, v: np.ndarray, faces: np.ndarray, iters: int) -> np.ndarray:
    import trimesh

    nbrs = trimesh.Trimesh(v, faces, process=False).vertex_neighbors
    idx = np.concatenate([np.asarray(n) for n in nbrs])
    owner = np.repeat(np.arange(len(v)), [len(n) for n in nbrs])
    deg = np.bincount(owner, minlength=len(v))[:, None]
    for _ in range(iters):
        c = np.zeros_like(v)
        np.add.at(c, owner, v[idx])
        c /= deg
        n = trimesh.Trimesh(v, faces, process=False).vertex_normals
        delta = c - v
        delta -= (delta * n).sum(1, keepdims=True) * n
        v = _project(sdf, v + 0.6 * delta, steps=2)
    return v


def _unfold(v: np.ndarray, faces: np.ndarray, max_iters: int = 50) -> np.ndarray:
    """Smooth away folds: where a face turns against its vertices' normals or two faces meet at a
    sharp crease (the notch where a finger web ends), move those vertices to their neighbours'
    centroid until none is left. Moves them off the level set by a fraction of a millimetre."""
    import trimesh

    nbrs = trimesh.Trimesh(v, faces, process=False).vertex_neighbors
    for _ in range(max_iters):
        m = trimesh.Trimesh(v, faces, process=False)
        vn = m.vertex_normals
        fold = (m.face_normals[:, None, :] * vn[faces]).sum(-1).min(1) < 0.3
        sharp = m.face_adjacency[np.degrees(m.face_adjacency_angles) > 100].ravel()
        bad = np.unique(np.concatenate([faces[fold].ravel(), faces[sharp].ravel()]))
        if len(bad) == 0:
            break
        v = v.copy()
        v[bad] = 0.3 * v[bad] + 0.7 * np.stack([v[nbrs[i]].mean(0) for i in bad])
    return v


# ----------------------------------------------------------------------------- skinning


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


# Half-widths (mm) of the blend zone around each finger joint: proximal, middle, distal.
BLEND_MM = {"thumb": (16.0, 9.0, 6.0), "default": (9.0, 6.0, 5.0)}


def _chain_coordinate(v: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length (mm) of each vertex's projection onto the polyline pts (K, 3), and its distance.

    Points before the first node get negative arc lengths (extrapolated along the first segment).
    """
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    starts = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]])
    best_s = np.zeros(len(v))
    best_d = np.full(len(v), np.inf)
    for k in range(len(pts) - 1):
        a, b = pts[k], pts[k + 1]
        e = (b - a) / seg_len[k]
        t = (v - a) @ e
        lo = -np.inf if k == 0 else 0.0
        hi = np.inf if k == len(pts) - 2 else seg_len[k]
        tc = np.clip(t, lo, hi)
        d = np.linalg.norm(v - (a + tc[:, None] * e), axis=1)
        better = d < best_d
        best_d = np.where(better, d, best_d)
        best_s = np.where(better, starts[k] + tc, best_s)
    return best_s, best_d


def skinning_weights(v: np.ndarray, J: np.ndarray, tips: dict, radii: dict, faces: np.ndarray) -> np.ndarray:
    """(V, 16) weights: each vertex follows its finger's bone chain, blended smoothly at joints."""
    parts = finger_parts(J, tips, radii)
    # Which finger (or the palm) each vertex belongs to: the part whose surface is nearest.
    part_d = {}
    for f in FINGERS:
        segs = parts[f][1:] if f == "thumb" else parts[f]
        part_d[f] = np.min([_capsule(v, a, b, ra, rb) for _, a, b, ra, rb in segs], axis=0)
    D = np.stack([part_d[f] for f in FINGERS], 1)
    # Palm vertices take the chain of the nearest metacarpal head (the thumb: its whole metacarpal).
    head_d = np.stack(
        [
            _capsule(v, J[13], J[14], 0.0, 0.0) if f == "thumb" else np.linalg.norm(v - J[FINGER_JOINTS[f][0]], axis=1)
            for f in FINGERS
        ],
        1,
    )
    on_finger = D.min(1) < np.minimum(_palm(v), _wrist(v)) - 0.5
    chain = np.where(on_finger, D.argmin(1), head_d.argmin(1))
    W = np.zeros((len(v), 16))
    for ci, f in enumerate(FINGERS):
        sel = chain == ci
        j = FINGER_JOINTS[f]
        pts = np.stack([J[j[0]], J[j[1]], J[j[2]], tips[f]])
        s, _ = _chain_coordinate(v[sel], pts)
        nodes = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))[:2]])
        widths = BLEND_MM["thumb" if f == "thumb" else "default"]
        # ramp_k = how far past joint k the vertex is (0 before, 1 after the blend zone).
        ramps = [_smoothstep((s - nodes[k] + widths[k]) / (2 * widths[k])) for k in range(3)]
        W[sel, 0] = 1 - ramps[0]
        W[sel, j[0]] = ramps[0] - ramps[1]
        W[sel, j[1]] = ramps[1] - ramps[2]
        W[sel, j[2]] = ramps[2]
    # A little diffusion over the mesh removes kinks where the chain choice changes (finger webs).
    nb = [[] for _ in range(len(v))]
    for a, b in np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]):
        nb[a].append(b)
    owner = np.repeat(np.arange(len(v)), [len(n) for n in nb])
    idx = np.concatenate([np.asarray(n, dtype=np.int64) for n in nb])
    deg = np.bincount(owner, minlength=len(v))[:, None]
    for _ in range(3):
        acc = np.zeros_like(W)
        np.add.at(acc, owner, W[idx])
        W = 0.5 * W + 0.5 * acc / deg
    W[W < 1e-4] = 0.0
    return W / W.sum(1, keepdims=True)


def joint_regressor(v: np.ndarray, J: np.ndarray, tips: dict) -> np.ndarray:
    """(16, V) non-negative rows summing to 1 that reproduce the rest joints from the vertices.

    Each joint is a convex combination of the vertices on a thin slab through it, perpendicular to
    its bone, so the regressed joints follow the surface when the shape changes.
    """
    R = np.zeros((16, len(v)))
    child = {p: c for c, p in list(enumerate(MANO_PARENTS))[::-1] if p >= 0}
    for f in FINGERS:
        child[FINGER_JOINTS[f][2]] = -1
    for j in range(16):
        if j == 0:
            axis = np.array([1.0, 0.0, 0.0])
            reach = 45.0
        else:
            c = child.get(j, -1)
            end = J[c] if c >= 0 else next(tips[f] for f in FINGERS if FINGER_JOINTS[f][2] == j)
            axis = (end - J[j]) / np.linalg.norm(end - J[j])
            reach = 16.0 if j != 13 else 40.0
        for slab in (1.5, 2.5, 4.0, 6.0):
            dist = np.abs((v - J[j]) @ axis)
            sel = np.where((dist < slab) & (np.linalg.norm(v - J[j], axis=1) < reach))[0]
            if len(sel) < 4:
                continue
            A = np.vstack([v[sel].T, 1e3 * np.ones(len(sel))])
            b = np.concatenate([J[j], [1e3]])
            w, res = nnls(A, b)
            if res < 1e-6:
                break
        else:
            raise RuntimeError(f"could not regress joint {j} exactly (residual {res:.3g} mm)")
        R[j, sel] = w / w.sum()
    return R


# ----------------------------------------------------------------------------- shape space


def shape_dirs(v: np.ndarray, W: np.ndarray, J: np.ndarray, tips: dict) -> np.ndarray:
    """(V, 3, 10): beta_0 scales the hand about the wrist (+5 % per unit), beta_1 lengthens the
    fingers (+6 % per unit), the other eight have no effect."""
    S = np.zeros((len(v), 3, 10))
    S[:, :, 0] = 0.05 * (v - J[0])
    stretch = 0.06
    disp = np.zeros_like(v)
    for f in FINGERS:
        j = FINGER_JOINTS[f]
        pts = [J[j[0]], J[j[1]], J[j[2]], tips[f]]
        shift = np.zeros(3)
        for k in range(3):
            e = pts[k + 1] - pts[k]
            L = np.linalg.norm(e)
            d = e / L
            along = np.clip((v - pts[k]) @ d, 0.0, L)
            disp += W[:, j[k], None] * (shift + stretch * along[:, None] * d)
            shift = shift + stretch * L * d
    S[:, :, 1] = disp
    return S


def generate(pitch_mm: float = 5.0, relax_iters: int = 12) -> dict[str, np.ndarray]:
    """Build every array of the built-in hand asset (MANO key names, metres)."""
    import trimesh

    J, tips, radii = skeleton_mm()

    def sdf(p):
        return hand_sdf(p, J, tips, radii)

    # An irrational-looking offset keeps grid points off the level set (no zero-length MC edges).
    lo = np.array([-30.0, -55.0, -45.0]) + 0.37 * np.array([1.0, 0.77, 0.53])
    hi = np.array([200.0, 95.0, 35.0])
    v, faces = _mesh_from_sdf(sdf, lo, hi, pitch_mm)
    mesh = trimesh.Trimesh(v, faces, process=True)
    mesh.remove_unreferenced_vertices()
    parts = mesh.split(only_watertight=False)
    mesh = max(parts, key=lambda m: len(m.vertices))
    if mesh.volume < 0:
        mesh.invert()
    v = _unfold(_relax(sdf, np.asarray(mesh.vertices), np.asarray(mesh.faces), relax_iters), np.asarray(mesh.faces))
    mesh = trimesh.Trimesh(v, mesh.faces, process=False)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    W = skinning_weights(v, J, tips, radii, faces)
    Jr = joint_regressor(v, J, tips)
    sd = shape_dirs(v, W, J, tips)
    # Fingertip keypoints: the vertex furthest along the distal bone, per finger.
    tip_ids = []
    for f in FINGERS:
        j3 = FINGER_JOINTS[f][2]
        d = (tips[f] - J[j3]) / np.linalg.norm(tips[f] - J[j3])
        score = (v - J[j3]) @ d - 0.5 * np.linalg.norm(np.cross(v - J[j3], d), axis=1)
        tip_ids.append(int(np.argmax(np.where(W[:, j3] > 0.5, score, -np.inf))))
    # A relaxed mean pose (MANO's hands_mean is also a gently curled hand); flexion about each
    # finger's flexion axis, degrees: MCP 12, PIP 18, DIP 10; thumb a little towards the palm.
    from .limits import anatomical_frames

    frames = anatomical_frames(J * MM)
    mean = np.zeros((15, 3))
    flex = {
        1: 12,
        2: 18,
        3: 10,
        4: 12,
        5: 18,
        6: 10,
        7: 14,
        8: 18,
        9: 10,
        10: 13,
        11: 18,
        12: 10,
        13: 5,
        14: 10,
        15: 10,
    }
    for j, deg in flex.items():
        mean[j - 1] = np.deg2rad(deg) * frames[j - 1][0]
    meta = {
        "generator": "model.hand.builtin_generator",
        "pitch_mm": pitch_mm,
        "relax_iters": relax_iters,
        "frame": "metres; x wrist->middle fingertip, y radial (thumb side), z dorsal; palm faces -z",
        "sources": SOURCES,
        "shape_space": "beta_0 overall size (+5 %/unit), beta_1 finger length (+6 %/unit), beta_2..9 no effect",
        "pose_correctives": "none (posedirs are zero)",
        "pca": "identity basis: PCA coefficient k is axis-angle component k",
    }
    kin = np.stack([np.array(MANO_PARENTS), np.arange(16)]).astype(np.int64)
    kin[0, 0] = -1
    return {
        "v_template": v * MM,
        "f": faces,
        "weights": W,
        "J_regressor": Jr,
        "kintree_table": kin,
        "shapedirs": sd * MM,
        "posedirs": np.zeros((len(v), 3, 135)),
        "hands_components": np.eye(45),
        "hands_mean": mean.reshape(45),
        "tip_vertex_ids": np.array(tip_ids, dtype=np.int64),
        "meta_json": np.array(json.dumps(meta)),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "assets" / BUILTIN_FILE))
    ap.add_argument("--pitch-mm", type=float, default=5.0)
    args = ap.parse_args(argv)
    arrays = generate(args.pitch_mm)
    np.savez_compressed(args.out, **arrays)
    print(f"wrote {args.out}: {len(arrays['v_template'])} vertices, {len(arrays['f'])} faces")


if __name__ == "__main__":
    main()
