"""ssw.seeding: disjoint train / val / test seed streams and RNG helpers."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.seeding import SPLIT_OFFSETS, SPLIT_SIZE, scene_rng, seed_split, spawn, split_seed


def test_split_ranges_are_disjoint_and_contiguous():
    assert split_seed("train", 0) == 0
    assert split_seed("val", 0) == 1_000_000_000
    assert split_seed("test", 0) == 2_000_000_000
    assert split_seed("test", SPLIT_SIZE - 1) == 2_999_999_999
    ranges = sorted((off, off + SPLIT_SIZE) for off in SPLIT_OFFSETS.values())
    for (_, hi), (lo, _) in zip(ranges, ranges[1:], strict=False):
        assert hi <= lo
    seeds = {s: {split_seed(s, i) for i in range(0, 10_000, 7)} for s in SPLIT_OFFSETS}
    assert not seeds["train"] & seeds["val"]
    assert not seeds["train"] & seeds["test"]
    assert not seeds["val"] & seeds["test"]


@pytest.mark.parametrize("split", ["train", "val", "test"])
@pytest.mark.parametrize("index", [0, 1, 12345, SPLIT_SIZE - 1])
def test_seed_split_inverts_split_seed(split, index):
    assert seed_split(split_seed(split, index)) == split


def test_bad_split_arguments():
    with pytest.raises(ValueError, match="unknown split 'dev'; valid: train, val, test"):
        split_seed("dev", 0)
    with pytest.raises(ValueError, match=r"split index must be in \[0, 1000000000\), got -1"):
        split_seed("train", -1)
    with pytest.raises(ValueError, match="got 1000000000"):
        split_seed("val", SPLIT_SIZE)
    with pytest.raises(ValueError, match="outside every split"):
        seed_split(3 * SPLIT_SIZE)
    with pytest.raises(ValueError, match="outside every split"):
        seed_split(-1)


def test_scene_rng_is_deterministic_and_seed_dependent():
    a = scene_rng(42).random(5)
    assert np.array_equal(a, scene_rng(42).random(5))
    assert not np.array_equal(a, scene_rng(43).random(5))
    # the documented construction
    assert np.array_equal(a, np.random.default_rng(np.random.SeedSequence(42)).random(5))


def test_spawn_children_are_independent_and_reproducible():
    kids = spawn(scene_rng(7), 3)
    draws = [k.random(4) for k in kids]
    again = [k.random(4) for k in spawn(scene_rng(7), 3)]
    for d, e in zip(draws, again, strict=True):
        assert np.array_equal(d, e)
    assert not np.array_equal(draws[0], draws[1])
    assert not np.array_equal(draws[1], draws[2])
