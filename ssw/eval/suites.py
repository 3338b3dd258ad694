"""Evaluation suites: which scenes (generator, config, test-split seeds) each method runs on.

Paper-sized suites follow the paper's protocol (Evaluation, "In the simulator"):

- ``mapless``: a fixed target and 10 random maps with static obstacles only (Table 1);
- ``crowd``: the four crowd scenarios (crossing, towards, ahead, random) x crowd sizes 4, 8, 12,
  10 runs each (Figs. 6-left and 8);
- ``combined``: static obstacles and a crowd together, 10 runs (Fig. 6-right).

The ``-large`` variants run more scenes per group (200 maps; 50 per crowd group; 200 combined);
their first scenes are the paper-sized suite's scenes (the seeds are a superset), so a large run
extends a small one. ``crowd12-large`` runs the four size-12 crowd groups only, 200 scenes each,
so that each crowd row of 12 has the 200+ episodes a quality target needs (at 50 scenes a row's
95 % interval is about +-10 points); its first 50 per group are crowd-large's. Seeds come from
the test split (``ssw.seeding.split_seed("test", i)``), never seen in training; each group has
its own block of indices. The ``-val`` variants (100 maps; 25 per crowd group; 100 combined)
draw the same groups from the validation split instead, away from the indices the trainer's
periodic evaluation uses: they are for choosing between checkpoints, so that the test suites
stay untouched by that choice. CADRL needs the full state and cannot handle static obstacles,
so, as in the paper, it runs on the crowd suites only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ssw.seeding import split_seed

#: The crowd scenarios of the paper (Fig. 9) and its crowd sizes.
CROWD_SCENARIOS = ("crossing", "towards", "ahead", "random")
CROWD_SIZES = (4, 8, 12)
#: Methods evaluated when none are named, in report order (paper's ego, social, then baselines).
DEFAULT_METHODS = ("ego", "social", "greedy", "dwa", "cadrl")
#: Methods that only make sense among crowds (privileged, no static obstacles).
CROWD_ONLY_METHODS = ("cadrl",)
#: Test-split index blocks: each group's seeds are split_seed("test", base + i).
_GROUP_BLOCK = 10_000
#: Validation suites start here in the val split (the trainer's evaluation uses 0, 1, ...).
VAL_SUITE_OFFSET = 5_000_000


@dataclass(frozen=True)
class Group:
    """One cell of a suite: a generator config and how many scenes to run on it."""

    name: str  # e.g. "fixed-target", "crossing-8"
    generator: str  # ssw.scenarios name
    cfg: tuple[tuple[str, Any], ...]  # generator config overrides (sorted items)
    episodes: int
    seed_base: int  # test-split index of the first scene
    scenario: str = ""  # crowd scenario label for plots ("" when none)
    size: int = 0  # crowd size label for plots (0 when none)
    split: str = "test"  # the ssw.seeding split the seeds come from

    def cfg_dict(self) -> dict[str, Any]:
        return dict(self.cfg)

    def seed(self, index: int) -> int:
        return split_seed(self.split, self.seed_base + index)


@dataclass(frozen=True)
class Suite:
    """A named list of groups, with the methods that apply to it."""

    name: str
    description: str
    groups: tuple[Group, ...]
    crowd: bool  # True: crowd-only methods (CADRL) apply

    def applies_to(self, method: str) -> bool:
        return self.crowd or method not in CROWD_ONLY_METHODS

    @property
    def episodes(self) -> int:
        return sum(g.episodes for g in self.groups)


@dataclass(frozen=True)
class EpisodeSpec:
    """One scene of a suite: enough to regenerate it anywhere (pure generator)."""

    suite: str
    group: str
    index: int
    generator: str
    cfg: tuple[tuple[str, Any], ...]
    seed: int

    def cfg_dict(self) -> dict[str, Any]:
        return dict(self.cfg)


def _items(d: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted(d.items()))


def _mapless(n: int) -> tuple[Group, ...]:
    return (Group("fixed-target", "mapless", _items({"fixed_target": True}), n, 0),)


def _crowd(n: int, sizes: tuple[int, ...] = CROWD_SIZES) -> tuple[Group, ...]:
    groups = []
    for i, scen in enumerate(CROWD_SCENARIOS):
        for j, size in enumerate(CROWD_SIZES):
            if size not in sizes:
                continue
            # the block depends on (scenario, size) only, so a group's seeds are the same in
            # every suite that holds it (crowd12-large extends crowd-large's size-12 groups)
            base = (10 + i * len(CROWD_SIZES) + j) * _GROUP_BLOCK
            cfg = _items({"scenario": scen, "n_pedestrians": size})
            groups.append(Group(f"{scen}-{size}", "crowd", cfg, n, base, scen, size))
    return tuple(groups)


def _combined(n: int) -> tuple[Group, ...]:
    return (Group("combined", "combined", (), n, 100 * _GROUP_BLOCK),)


def _val(groups: tuple[Group, ...]) -> tuple[Group, ...]:
    """The same groups on validation-split seeds (see the module doc)."""
    return tuple(
        dataclasses.replace(g, seed_base=VAL_SUITE_OFFSET + g.seed_base, split="val")
        for g in groups
    )


def _build() -> dict[str, Suite]:
    return {
        s.name: s
        for s in (
            Suite("mapless", "fixed target, 10 random maps (Table 1)", _mapless(10), False),
            Suite("mapless-large", "fixed target, 200 random maps", _mapless(200), False),
            Suite(
                "crowd",
                "4 scenarios x sizes 4/8/12, 10 runs each (Figs. 6-left, 8)",
                _crowd(10),
                True,
            ),
            Suite("crowd-large", "4 scenarios x sizes 4/8/12, 50 runs each", _crowd(50), True),
            Suite(
                "crowd12-large",
                "4 scenarios x size 12, 200 runs each (200+ episodes per crowd-12 row)",
                _crowd(200, sizes=(12,)),
                True,
            ),
            Suite(
                "combined", "static obstacles + crowd, 10 runs (Fig. 6-right)", _combined(10), False
            ),
            Suite("combined-large", "static obstacles + crowd, 200 runs", _combined(200), False),
            Suite(
                "mapless-val",
                "mapless-large's groups, 100 validation maps",
                _val(_mapless(100)),
                False,
            ),
            Suite(
                "crowd-val", "crowd-large's groups, 25 validation runs each", _val(_crowd(25)), True
            ),
            Suite(
                "combined-val",
                "combined-large's groups, 100 validation runs",
                _val(_combined(100)),
                False,
            ),
        )
    }


SUITES: dict[str, Suite] = _build()
#: Suites run when none are named: the paper-sized ones.
DEFAULT_SUITES = ("mapless", "crowd", "combined")


def suite_names() -> list[str]:
    return list(SUITES)


def get_suite(name: str) -> Suite:
    """The suite called ``name``; ValueError listing the valid names otherwise."""
    try:
        return SUITES[name]
    except KeyError:
        raise ValueError(f"unknown suite {name!r}; valid: {', '.join(SUITES)}") from None


def resize(suite: Suite, episodes: int) -> Suite:
    """The same suite with ``episodes`` scenes per group (the first scenes are unchanged)."""
    if episodes < 1:
        raise ValueError(f"episodes per group must be >= 1, got {episodes}")
    groups = tuple(dataclasses.replace(g, episodes=episodes) for g in suite.groups)
    return Suite(suite.name, suite.description, groups, suite.crowd)


def episode_specs(suite: Suite) -> list[EpisodeSpec]:
    """Every scene of ``suite`` in canonical order (group order, then index)."""
    return [
        EpisodeSpec(suite.name, g.name, i, g.generator, g.cfg, g.seed(i))
        for g in suite.groups
        for i in range(g.episodes)
    ]


def custom_suite(
    name: str, generator: str, cfg: dict[str, Any] | None, episodes: int, seed_base: int = 0
) -> Suite:
    """A one-group suite on any scenario generator (tests, quick checks)."""
    group = Group(name, generator, _items(cfg or {}), episodes, seed_base)
    return Suite(name, f"{generator} x {episodes}", (group,), generator == "crowd")


def parse_list(text: str | Sequence[str] | None) -> list[str]:
    """Comma-separated (or repeated) names -> list, empty entries dropped."""
    if text is None:
        return []
    parts = [text] if isinstance(text, str) else list(text)
    return [p.strip() for part in parts for p in part.split(",") if p.strip()]
