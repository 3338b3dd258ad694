"""Seed streams and RNG helpers (DESIGN.md §6).

Scene seeds are plain integers so a ``(generator, seed)`` pair names a scene. The three splits
use disjoint integer ranges, so a test scene can never be a training scene:
train = [0, 1e9), validation = [1e9, 2e9), test = [2e9, 3e9).
"""

from __future__ import annotations

import numpy as np

SPLIT_OFFSETS = {"train": 0, "val": 1_000_000_000, "test": 2_000_000_000}
SPLIT_SIZE = 1_000_000_000


def split_seed(split: str, index: int) -> int:
    """The ``index``-th scene seed of a split ("train", "val" or "test")."""
    if split not in SPLIT_OFFSETS:
        raise ValueError(f"unknown split {split!r}; valid: {', '.join(SPLIT_OFFSETS)}")
    if not 0 <= index < SPLIT_SIZE:
        raise ValueError(f"split index must be in [0, {SPLIT_SIZE}), got {index}")
    return SPLIT_OFFSETS[split] + index


def seed_split(seed: int) -> str:
    """Which split a scene seed belongs to."""
    for name, off in SPLIT_OFFSETS.items():
        if off <= seed < off + SPLIT_SIZE:
            return name
    raise ValueError(f"seed {seed} is outside every split")


def scene_rng(seed: int) -> np.random.Generator:
    """The generator a scenario uses for scene ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)))


def spawn(rng: np.random.Generator, n: int) -> list[np.random.Generator]:
    """n independent child generators (via the bit generator's SeedSequence)."""
    return [
        np.random.Generator(type(rng.bit_generator)(s)) for s in rng.bit_generator.seed_seq.spawn(n)
    ]
