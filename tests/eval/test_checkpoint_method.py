"""A DDPG checkpoint given by path is a method like any other, identical serial and parallel."""

from __future__ import annotations

from dataclasses import asdict

import pytest

pytest.importorskip("ssw.policies.ddpg", reason="ssw.policies.ddpg is not in this checkout")

from ssw.eval.parallel import run_tasks  # noqa: E402
from ssw.eval.records import dumps_results  # noqa: E402
from ssw.eval.runner import EpisodeTask  # noqa: E402
from ssw.eval.suites import custom_suite, episode_specs  # noqa: E402


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    import torch

    from ssw.rl.checkpoint import save_checkpoint
    from ssw.rl.networks import Actor, NetConfig

    torch.manual_seed(7)
    net = NetConfig()
    path = tmp_path_factory.mktemp("ckpt") / "random_actor.pt"
    actor = Actor(net)
    with torch.no_grad():  # a random actor that moves: a_x ~ 1 (forward), a_y from the features
        torch.nn.init.normal_(actor.out.weight, 0.0, 0.3)
        actor.out.bias.copy_(torch.tensor([1.0, 0.0]))
    payload = {"net": asdict(net), "actor": actor.state_dict(), "meta": {}}
    save_checkpoint(path, payload, "policy")
    return str(path)


def test_checkpoint_path_runs_and_two_workers_equal_serial(checkpoint):
    specs = episode_specs(custom_suite("ck", "crowd", {"n_pedestrians": 4}, 2, seed_base=60))
    tasks = [EpisodeTask(s, checkpoint) for s in specs]
    serial = run_tasks(tasks, workers=1)
    par = run_tasks(tasks, workers=2)
    assert dumps_results(par) == dumps_results(serial)
    assert all(r.method == checkpoint for r in serial)
    assert any(r.metrics.path_length_m > 0.1 for r in serial)  # the actor drove the robot


def test_missing_checkpoint_path_is_an_error_not_a_skip(tmp_path):
    from ssw.eval.pipeline import EvalConfig, evaluate

    cfg = EvalConfig(suites=("mapless",), methods=(str(tmp_path / "nope.pt"),), episodes=1)
    with pytest.raises(ValueError, match="nope.pt"):
        evaluate(cfg, tmp_path / "run", progress=False)
