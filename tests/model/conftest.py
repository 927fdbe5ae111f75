"""Fixtures the model's tests share: the built-in hand and its layer."""

import pytest
import torch

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer


@pytest.fixture(scope="session")
def asset():
    """The built-in right hand."""
    return load_hand_asset("builtin")


@pytest.fixture(scope="session")
def layer(asset):
    """The built-in hand's layer in float64, for values compared to a few micrometres."""
    return HandLayer(asset, dtype=torch.float64)
