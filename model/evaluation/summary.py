"""Aggregating grasp metrics over a test set, as the paper's tables report them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .metrics import GraspMetrics


@dataclass(frozen=True)
class MetricMeans:
    """Means over a set of grasps: volume_cm3 (cm³), depth_cm, displacement_cm (cm); count: grasps."""

    volume_cm3: float
    depth_cm: float
    displacement_cm: float
    count: int


@dataclass(frozen=True)
class MetricsSummary:
    """count: grasps; successes: how many succeeded; success_rate: successes / count (0..1);
    all: means over every grasp; successful: means over the successful grasps (the paper's
    convention), None when none succeeded."""

    count: int
    successes: int
    success_rate: float
    all: MetricMeans
    successful: MetricMeans | None


def _means(ms: Sequence[GraspMetrics]) -> MetricMeans:
    a = np.asarray([(m.volume_cm3, m.depth_cm, m.displacement_cm) for m in ms], dtype=np.float64)
    return MetricMeans(float(a[:, 0].mean()), float(a[:, 1].mean()), float(a[:, 2].mean()), len(ms))


def summarize(metrics: Sequence[GraspMetrics]) -> MetricsSummary:
    """Success rate and means over all and over successful grasps. Raises InputError when empty."""
    ms = list(metrics)
    if not ms:
        raise InputError("metrics is empty: summarize needs at least one grasp", field="metrics")
    ok = [m for m in ms if m.success]
    return MetricsSummary(len(ms), len(ok), len(ok) / len(ms), _means(ms), _means(ok) if ok else None)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z = 1.96): with tens of grasps a rate
    is uncertain by ten points or more, which a comparison between rows must not forget."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def paired_difference(a: Sequence[bool], b: Sequence[bool], z: float = 1.96) -> tuple[float, tuple[float, float]]:
    """The difference of two success rates measured on the same cases, rate(a) − rate(b), with
    Newcombe's hybrid score interval for paired proportions (1998, method 10).

    a, b: (n,) outcomes of the two methods, case by case. Two rows on the same cases share most of
    their luck (the easy and the hard objects), so their difference is far less uncertain than
    their two separate Wilson intervals suggest; comparing those overlapping intervals would call
    real differences noise. An interval that excludes 0 is a difference at this level.
    """
    x, y = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if x.shape != y.shape or x.ndim != 1:
        raise InputError(f"paired outcomes need two equal-length lists, got {x.shape} and {y.shape}", "outcomes")
    n = len(x)
    if n == 0:
        return 0.0, (-1.0, 1.0)
    both, only_a, only_b = int(np.sum(x & y)), int(np.sum(x & ~y)), int(np.sum(~x & y))
    neither = n - both - only_a - only_b
    p1, p2 = (both + only_a) / n, (both + only_b) / n
    l1, u1 = wilson_interval(both + only_a, n, z)
    l2, u2 = wilson_interval(both + only_b, n, z)
    denom = (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    phi = (both * neither - only_a * only_b) / np.sqrt(denom) if denom > 0 else 0.0
    d = p1 - p2
    lo = d - np.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    hi = d + np.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return float(d), (float(max(-1.0, lo)), float(min(1.0, hi)))
