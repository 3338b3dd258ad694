"""Small task lists shared by the eval tests."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from ssw.eval.conditions import parse_condition
from ssw.eval.runner import EpisodeTask
from ssw.eval.suites import custom_suite, episode_specs


def small_tasks() -> list[EpisodeTask]:
    """16 quick episodes: a 4-pedestrian crowd and two maps, two baselines, some trajectories;
    then two crowd scenes of greedy under the "real" and the randomised "train_dr"
    perturbations (sensor and actuation noise drawn per episode)."""
    specs = episode_specs(custom_suite("tiny-crowd", "crowd", {"n_pedestrians": 4}, 4, 30))
    maps = episode_specs(custom_suite("tiny-maps", "mapless", {"fixed_target": True}, 2, 40))
    tasks = [
        EpisodeTask(s, m, keep="trajectory" if s.index == 0 else "path")
        for s in specs + maps
        for m in ("straight", "greedy")
    ]
    tasks += [
        EpisodeTask(s, "greedy", condition=parse_condition(p))
        for s in specs[:2]
        for p in ("real", "train_dr,ped_speed=1.2")
    ]
    return tasks


@pytest.fixture(scope="session")
def tasks():
    """A fresh copy of the small task list."""
    return small_tasks


@pytest.fixture(scope="session")
def serial_results():
    from ssw.eval.parallel import run_tasks

    return run_tasks(small_tasks(), workers=1)


@pytest.fixture
def eval_script():
    """Loader of a script in eval/ as a module (its ``main(argv)`` is what the tests call)."""

    def load(name: str):
        path = Path(__file__).resolve().parents[2] / "eval" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    return load
