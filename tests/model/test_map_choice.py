"""The default maps per kind of input: the proposer's for whole clouds and tables, the CVAE's with a camera."""

import numpy as np
import pytest
import trimesh

from model.errors import InputError
from model.map_choice import DEFAULT_MAPS, input_kind, resolve_source


def test_kinds_and_their_defaults():
    assert input_kind(False, False) == "whole" and input_kind(False, True) == "table"
    assert input_kind(True, False) == input_kind(True, True) == "camera"
    assert resolve_source("auto", False, False)[0] == DEFAULT_MAPS["whole"] == "geometric"
    assert resolve_source("auto", True, False) == ("cvae", [])
    source, notes = resolve_source("auto", False, True)
    assert source == "geometric" and "cloud on a table" in notes[0] and "'cvae'" in notes[0]
    assert resolve_source("cvae", False, False) == ("cvae", [])  # asked for by name: no note


def test_unknown_source():
    with pytest.raises(InputError) as e:
        resolve_source("obman", False, False)
    assert e.value.field == "source"


def test_the_pipeline_says_which_maps_it_used():
    import torch

    from model.dcog.config import DCoGConfig
    from model.hand.asset import load_hand_asset
    from model.pipeline import GraspPipeline

    torch.set_num_threads(1)
    pipe = GraspPipeline(load_hand_asset("builtin"), None, None)
    cloud = np.asarray(trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.1)), 600, seed=0)[0])
    res = pipe.run(cloud, config=DCoGConfig(iterations=4, directions=2))
    assert res.contact_source == "geometric" and any(n.startswith("maps: the geometric proposer") for n in res.notes)
