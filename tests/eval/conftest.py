"""Small task lists shared by the eval tests."""

from __future__ import annotations

import pytest

from ssw.eval.runner import EpisodeTask
from ssw.eval.suites import custom_suite, episode_specs


def small_tasks() -> list[EpisodeTask]:
    """12 quick episodes: a 4-pedestrian crowd and two maps, two baselines, some trajectories."""
    specs = episode_specs(custom_suite("tiny-crowd", "crowd", {"n_pedestrians": 4}, 4, 30))
    specs += episode_specs(custom_suite("tiny-maps", "mapless", {"fixed_target": True}, 2, 40))
    return [
        EpisodeTask(s, m, keep="trajectory" if s.index == 0 else "path")
        for s in specs
        for m in ("straight", "greedy")
    ]


@pytest.fixture(scope="session")
def tasks():
    """A fresh copy of the small task list."""
    return small_tasks


@pytest.fixture(scope="session")
def serial_results():
    from ssw.eval.parallel import run_tasks

    return run_tasks(small_tasks(), workers=1)
