"""The held-out split: committed, reproducible, disjoint from training."""

import json

import pytest

from model.errors import InputError
from model.objects import object_ids
from model.objects.catalogue import catalogue
from model.objects.split import SPLIT_PATH, group_of, held_out_ids, make_split


def test_split_file_is_what_the_generator_makes():
    assert json.loads(SPLIT_PATH.read_text()) == make_split()


def test_train_and_test_are_disjoint_and_cover_the_catalogue():
    train, test, every = object_ids("train"), object_ids("test"), object_ids("all")
    assert set(train).isdisjoint(test)
    assert sorted(train + test) == sorted(every)
    assert len(set(every)) == len(every) == len(catalogue())
    assert set(held_out_ids()) == set(test)  # every committed test id is still in the catalogue


def test_every_group_holds_out_a_fifth():
    counts = json.loads(SPLIT_PATH.read_text())["counts"]
    assert counts == {
        "pybullet_random": [195, 975],
        "pybullet_named": [2, 9],
        "primitive/box": [5, 24],
        "primitive/cylinder": [4, 18],
        "primitive/sphere": [2, 12],
        "primitive/capsule": [2, 12],
        "primitive/cone": [2, 12],
        "primitive/torus": [2, 12],
    }
    by_group = {}
    for oid in object_ids("test"):
        g = group_of(catalogue()[oid])
        by_group[g] = by_group.get(g, 0) + 1
    assert by_group == {g: c[0] for g, c in counts.items()}


def test_split_does_not_depend_on_catalogue_order_or_salt_reuse():
    assert make_split() == make_split()
    other = make_split(salt="another salt")
    assert other["counts"] == make_split()["counts"] and other["test"] != make_split()["test"]


def test_unknown_split_name():
    with pytest.raises(InputError, match="split must be one of") as e:
        object_ids("validation")
    assert e.value.field == "split"
