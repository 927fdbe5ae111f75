"""Shared fixtures for the object-catalogue tests."""

import pytest


@pytest.fixture(scope="session")
def pybullet_root():
    """The pybullet_data folder; the tests that read pybullet meshes skip without pybullet."""
    pytest.importorskip("pybullet_data")
    from model.objects.pybullet_source import data_root

    return data_root()
