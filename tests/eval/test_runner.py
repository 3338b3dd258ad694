"""The episode runner on the real 2D env: records, what policies see, clipping, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.eval.runner import EpisodeTask, make_env, run_episode, run_task
from ssw.eval.suites import custom_suite, episode_specs
from ssw.metrics import episode_metrics
from ssw.policies.straight import StraightPolicy
from ssw.scenarios import generate
from ssw.seeding import split_seed
from ssw.task.reward import ego_reward, social_violations
from ssw.types import Outcome, WorldState


@pytest.fixture(scope="module")
def crowd_env():
    env = make_env("crowd")
    yield env
    env.close()


def crowd_scene(i: int = 0, n: int = 8, scenario: str = "towards"):
    return generate(
        "crowd", split_seed("test", 500 + i), {"n_pedestrians": n, "scenario": scenario}
    )


class Spy:
    """Drives straight and remembers what it was shown."""

    name = "spy"

    def __init__(self, privileged: bool, cmd=None):
        self.privileged = privileged
        self.inner = StraightPolicy()
        self.seen: list[dict] = []
        self.cmd = cmd
        self.resets = 0

    def reset(self, scene_info):
        self.resets += 1
        self.inner.reset(scene_info)

    def act(self, obs):
        self.seen.append(obs)
        return self.inner.act(obs) if self.cmd is None else np.asarray(self.cmd, dtype=float)


def test_record_is_consistent_with_the_env_and_the_metrics(crowd_env):
    scene = crowd_scene(0)
    rec = run_episode(crowd_env, StraightPolicy(), scene, "straight")
    assert rec.outcome is not Outcome.RUNNING
    assert len(rec.states) == rec.steps + 1 == len(rec.commands) + 1
    assert rec.states[0].t == 0.0
    assert rec.duration_s == pytest.approx(rec.steps * scene.dt)
    # the metrics' per-step ego flags (from the states) are the env's flags
    flags = [ego_reward(s)[1] for s in rec.states[1:]]
    assert flags == rec.extra["ego_violation"].tolist()
    assert [social_violations(s)[0] for s in rec.states[1:]] == rec.social_violations.tolist()
    assert rec.social_violations.sum() > 0  # walking at a towards crowd: some violations
    m = episode_metrics(rec)
    assert m.ego_violation_steps == int(np.sum(flags))
    assert set(rec.reward_terms) == {"r_ego", "r_social", "r_goal"}
    assert all(len(v) == rec.steps for v in rec.reward_terms.values())


def test_only_privileged_policies_get_the_state(crowd_env):
    scene = crowd_scene(1)
    plain, priv = Spy(False), Spy(True)
    run_episode(crowd_env, plain, scene)
    run_episode(crowd_env, priv, scene)
    assert plain.resets == priv.resets == 1
    assert all(set(o) == {"scan", "goal", "raw_scan"} for o in plain.seen)
    assert all(isinstance(o["state"], WorldState) for o in priv.seen)
    assert plain.seen[0]["raw_scan"].shape == (1081,)
    assert plain.seen[0]["scan"].shape == (40, 216)
    # the state shown at step k is the state after k commands
    assert priv.seen[3]["state"].t == pytest.approx(3 * scene.dt)


def test_commands_are_clipped_and_bad_ones_rejected(crowd_env):
    rec = run_episode(crowd_env, Spy(False, cmd=(5.0, -10.0)), crowd_scene(2), "fast")
    assert np.all(rec.commands == np.array([2.0, -4.0]))
    with pytest.raises(ValueError, match="'nan'.*finite"):
        run_episode(crowd_env, Spy(False, cmd=(np.nan, 0.0)), crowd_scene(2), "nan")


def test_a_task_is_deterministic_and_keeps_what_it_is_asked(tmp_path):
    spec = episode_specs(custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 1, seed_base=9))[0]
    a = run_task(EpisodeTask(spec, "greedy", keep="trajectory"))
    b = run_task(EpisodeTask(spec, "greedy", keep="trajectory"))
    assert a.to_dict() == b.to_dict()
    assert a.trajectory is not None and a.scene is not None
    n_states = a.metrics.steps + 1
    assert len(a.trajectory.robot) == n_states
    assert len(a.trajectory.ped_t) == len(range(0, n_states, 4)) + (1 if (n_states - 1) % 4 else 0)
    c = run_task(EpisodeTask(spec, "greedy"))
    assert c.trajectory is None and c.metrics == a.metrics
    np.testing.assert_array_equal(c.path[-1], a.trajectory.robot[-1, :2])


def test_task_errors_name_the_episode():
    spec = episode_specs(custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 1))[0]
    with pytest.raises(RuntimeError, match=r"tiny/tiny#0 .*bogus.*unknown policy"):
        run_task(EpisodeTask(spec, "bogus"))


def test_a_stored_result_replays_to_the_same_episode(tmp_path):
    from ssw.eval.records import read_results, write_results
    from ssw.eval.runner import replay, task_of

    spec = episode_specs(custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 1, seed_base=3))[0]
    task = EpisodeTask(spec, "greedy")  # perturbed replays: test_conditions.py
    res = run_task(task)
    write_results(tmp_path / "r.jsonl", [res])
    (back,) = read_results(tmp_path / "r.jsonl")
    assert task_of(back) == task
    rec = replay(back)
    assert episode_metrics(rec) == res.metrics
