"""Initial hands for DCoG (GrainGrasp Section IV-B): a slightly flexed open hand, several palm
directions, placed beyond the middle-finger contacts.

Everything is derived from the object cloud and its contact map, so rotating the input rotates
the initial hands with it. The thumb contacts oppose the other fingers' contacts along
o = c_fingers − c_thumb. Candidate palms approach from directions a_k perpendicular to o, spread
evenly around it, starting from o × s (s: index → pinky contacts); a hand coming from any of them
can pinch across o. A map without thumb and another finger (or with the two on top of each other)
has no such axis: then there is one approach axis, from the centroid out through the middle
finger's contacts, and the candidates differ by their roll about it.

Each candidate's palm faces −a, rolled so the thumb points towards the thumb's contacts, and is
translated so that its middle-finger region sits over the middle-finger contacts, ``offset``
beyond the object's furthest point along a.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..hand.limits import palmar_normal


@dataclass(frozen=True)
class InitialHands:
    """R0: (B, 3, 3) rotations; T0: (B, 3) where the hand's pivot goes, metres; pivot: (3,) a point
    of the articulated hand (the palm centre) about which rotations act; approach: (B, 3) unit."""

    R0: np.ndarray
    T0: np.ndarray
    pivot: np.ndarray
    approach: np.ndarray


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perp(v: np.ndarray) -> np.ndarray:
    return _unit(np.cross(v, [1.0, 0, 0]) if abs(v[0]) < 0.9 else np.cross(v, [0, 1.0, 0]))


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a to unit vector b."""
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1 + 1e-9:  # opposite: half a turn about any axis perpendicular to a
        axis = _perp(a)
        return 2 * np.outer(axis, axis) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _centroid(points: np.ndarray, labels: np.ndarray, classes) -> np.ndarray | None:
    sel = np.isin(labels, classes)
    return points[sel].mean(0) if sel.any() else None


def approach_axes(points: np.ndarray, labels: np.ndarray, directions: int) -> np.ndarray:
    """(directions, 3) unit approach axes (pointing from the object towards where the palm starts)."""
    thumb = _centroid(points, labels, [1])
    fingers = _centroid(points, labels, [2, 3, 4, 5])
    if thumb is not None and fingers is not None:
        o = fingers - thumb
        if np.linalg.norm(o) > 1e-4:
            o = _unit(o)
            index = _centroid(points, labels, [2, 3])
            pinky = _centroid(points, labels, [4, 5])
            s = (index - pinky) if index is not None and pinky is not None else np.zeros(3)
            s = s - (s @ o) * o
            if np.linalg.norm(s) < 1e-4:
                _, _, vt = np.linalg.svd(points - points.mean(0), full_matrices=False)
                s = next(v - (v @ o) * o for v in vt if np.linalg.norm(v - (v @ o) * o) > 0.3)
            a0 = _unit(np.cross(o, _unit(s)))
            return np.stack([_about(o, 2 * np.pi * k / directions) @ a0 for k in range(directions)])
    # no opposition axis: one axis through the middle finger's contacts, the candidates rolled about it
    scale = np.sqrt((points**2).sum(1).mean())
    a = None
    for classes in ([3], [1, 2, 3, 4, 5]):
        c = _centroid(points, labels, classes)
        if c is not None and np.linalg.norm(c) > 0.1 * scale:
            a = _unit(c)
            break
    if a is None:
        _, _, vt = np.linalg.svd(points - points.mean(0), full_matrices=False)
        a = vt[2]
    return np.repeat(a[None], directions, axis=0)


def initial_hands(
    points: np.ndarray,
    labels: np.ndarray,
    rest_vertices: np.ndarray,
    rest_joints: np.ndarray,
    middle_region: np.ndarray,
    thumb_tip: int,
    directions: int,
    offset_m: float,
) -> InitialHands:
    """points: (N, 3) internal frame, metres; labels: (N,); rest_vertices: (V, 3) and rest_joints:
    (16, 3) of the articulated pregrasp hand in the model frame; middle_region: vertex ids of the
    middle finger region; thumb_tip: the thumb's tip vertex id."""
    axes = approach_axes(points, labels, directions)
    same_axis = bool(np.allclose(axes, axes[0]))
    n_palm = palmar_normal(rest_joints)
    pivot = rest_joints[[0, 1, 4, 7, 10]].mean(0)
    c_mid = _centroid(points, labels, [3])
    if c_mid is None:
        c_mid = _centroid(points, labels, [1, 2, 3, 4, 5])
    thumb = _centroid(points, labels, [1])
    m_f = rest_vertices[middle_region].mean(0)
    R0, T0 = [], []
    for d, a in enumerate(axes):
        base = _rotation_between(n_palm, -a)
        thumb_dir = base @ (rest_vertices[thumb_tip] - pivot)
        thumb_dir = thumb_dir - (thumb_dir @ a) * a
        target = (thumb - c_mid) if thumb is not None else -c_mid
        target = target - (target @ a) * a
        phi = 0.0
        if np.linalg.norm(thumb_dir) > 1e-9 and np.linalg.norm(target) > 1e-9:
            u, w = _unit(thumb_dir), _unit(target)
            phi = float(np.arctan2(np.cross(u, w) @ a, u @ w))
        if same_axis:
            phi += 2 * np.pi * d / directions
        R = _about(a, phi) @ base
        # The middle finger region goes over c_mid, `offset` beyond the object's extent along a.
        goal = c_mid + (float((points @ a).max()) - float(c_mid @ a) + offset_m) * a
        T0.append(goal - R @ (m_f - pivot))
        R0.append(R)
    return InitialHands(np.stack(R0), np.stack(T0), pivot, axes)
