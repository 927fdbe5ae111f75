"""Which contact maps a grasp uses when the caller does not say: per kind of input, the source
that does better on real household objects.

The paper's idea is that learned per-finger maps beat a hand-written rule. Where the shipped CVAE
is not ahead of the geometric proposer on the real-object test split for a kind of input, that
kind's default is the proposer's maps, with the same DCoG and the same ranking; the result's
``contact_map.source`` and a note say which was used. ``/contact_maps`` always draws from the
CVAE. Whole clouds, and clouds on a table (a support plane) without a camera, default to the
proposer. A camera's one-sided view, on a table or not, defaults to the CVAE: there the two
sources are level, and the CVAE path carries the view's completion. The figures behind these
defaults are in docs/results.md.
"""

from __future__ import annotations

from .errors import InputError

#: The kinds of input a grasp request can be, and their default map source.
DEFAULT_MAPS = {"whole": "geometric", "camera": "cvae", "table": "geometric"}
CHOICES = ("auto", "cvae", "geometric")


def input_kind(has_camera: bool, has_plane: bool) -> str:
    """'camera' for a one-sided view with its camera (with or without a table), 'table' for a
    cloud with a support plane, else 'whole'."""
    if has_camera:
        return "camera"
    return "table" if has_plane else "whole"


def resolve_source(source: str, has_camera: bool, has_plane: bool) -> tuple[str, list[str]]:
    """(the map source to draw from, notes): ``source`` itself unless it is 'auto'."""
    if source not in CHOICES:
        raise InputError(f"map source must be one of {CHOICES}, got {source!r}", "source")
    if source != "auto":
        return source, []
    kind = input_kind(has_camera, has_plane)
    chosen = DEFAULT_MAPS[kind]
    if chosen == "cvae":
        return chosen, []
    return chosen, [
        f"maps: the geometric proposer, the default for a {'whole cloud' if kind == 'whole' else 'cloud on a table'} "
        "while it is ahead of the CVAE on real objects (ask for source 'cvae' for the learned maps)"
    ]
