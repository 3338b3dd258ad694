"""Training loop: resume after a kill continues exactly; config loading; run directory files."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from ssw.config import ConfigError
from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.checkpoint import load_checkpoint
from ssw.rl.config import load_train_config
from ssw.rl.model_card import export_policy
from ssw.rl.trainer import train

TINY = [
    'env.id="ssw/Empty-v0"',
    "env.generator_cfg={time_limit_s=1.5}",  # 30-step episodes
    "net.conv_channels=4",
    "net.trunk_dim=16",
    "net.hidden_dim=16",
    "total_steps=240",
    "warmup_steps=60",
    "min_buffer=32",
    "batch_size=16",
    "buffer_size=2000",
    "checkpoint_every=100",
    "eval.every_steps=100",
    "eval.episodes=2",
    "log_every=50",
    "num_threads=1",
    "n_step=2",
]


def _weights(ckpt: dict) -> list[torch.Tensor]:
    d = ckpt["ddpg"]
    return [t for k in ("actor", "critic", "actor_target", "critic_target") for t in d[k].values()]


def _adam(ckpt: dict) -> list[torch.Tensor]:
    out = []
    for k in ("actor_opt", "critic_opt"):
        for st in ckpt["ddpg"][k]["state"].values():
            out += [st["step"], st["exp_avg"], st["exp_avg_sq"]]
    return out


def test_resume_after_a_kill_continues_exactly(tmp_path):
    cfg = load_train_config(None, TINY)
    train(cfg, tmp_path / "a", progress=False)
    train(cfg, tmp_path / "b", progress=False, stop_at=170)  # "killed" at step 170
    mid = load_checkpoint(tmp_path / "b" / "checkpoint.pt", kind="train")
    assert 100 <= mid["counters"]["step"] < 170  # last checkpoint: first episode end >= 100
    assert mid["counters"]["updates"] > 0
    n_adam = mid["ddpg"]["critic_opt"]["state"][0]["step"]
    assert float(n_adam) == mid["counters"]["updates"]  # the optimiser state is in it
    train(cfg, tmp_path / "b", resume=True, progress=False)
    a = load_checkpoint(tmp_path / "a" / "checkpoint.pt", kind="train")
    b = load_checkpoint(tmp_path / "b" / "checkpoint.pt", kind="train")
    assert a["counters"]["step"] == b["counters"]["step"] == 240
    assert a["counters"]["updates"] == b["counters"]["updates"]
    assert a["counters"]["episodes"] == b["counters"]["episodes"]
    for x, y in zip(_weights(a) + _adam(a), _weights(b) + _adam(b), strict=True):
        assert torch.equal(x, y)
    assert a["history"]["eval"] == b["history"]["eval"]
    # a complete run resumes to a no-op
    train(cfg, tmp_path / "b", resume=True, progress=False)
    assert load_checkpoint(tmp_path / "b" / "checkpoint.pt")["counters"] == b["counters"]


def test_run_directory_and_export(tmp_path):
    cfg = load_train_config(None, [*TINY, "total_steps=130", "save_buffer=false"])
    run = tmp_path / "run"
    train(cfg, run, progress=False)
    for name in (
        "config.json",
        "checkpoint.pt",
        "policy_last.pt",
        "policy_best.pt",
        "progress.json",
    ):
        assert (run / name).is_file(), name
    assert not (run / "replay.npz").exists()
    assert list((run / "tb").iterdir())
    resolved = json.loads((run / "config.json").read_text())
    assert resolved["total_steps"] == 130 and resolved["env"]["id"] == "ssw/Empty-v0"
    progress = json.loads((run / "progress.json").read_text())
    assert progress["counters"]["step"] == 130 and progress["eval"]
    out = tmp_path / "assets" / "ego"
    export_policy(run, out, "last")
    card = json.loads((out / "model_card.json").read_text())
    assert card["checkpoint_env_steps"] == 130 and card["config"]["total_steps"] == 130
    assert card["git_commit"] and (out / "learning_curve.png").stat().st_size > 1000
    pol = DDPGPolicy.load(out / "policy.pt")
    obs = {
        "scan": np.full((40, 216), 5.0, np.float32),
        "goal": np.array([3, 0.5, 0, 0], np.float32),
    }
    assert pol.act(obs).shape == (2,)
    # a chosen snapshot of the run (here a copy of its best policy) instead of best / last
    snap = tmp_path / "snap_at_best.pt"
    shutil.copyfile(run / "policy_best.pt", snap)
    export_policy(run, tmp_path / "assets" / "snap", "last", checkpoint=snap)
    card = json.loads((tmp_path / "assets" / "snap" / "model_card.json").read_text())
    best = load_checkpoint(run / "policy_best.pt")
    assert card["source"] == str(snap)
    assert card["checkpoint_env_steps"] == best["meta"]["env_steps"]
    with pytest.raises((OSError, ValueError), match="missing.pt"):
        export_policy(run, tmp_path / "assets" / "x", checkpoint=tmp_path / "missing.pt")
    assert not (tmp_path / "assets" / "x").exists()
    with pytest.raises(ValueError, match="use --resume"):
        train(cfg, run, progress=False)


def test_init_from_a_checkpoint(tmp_path):
    cfg = load_train_config(None, [*TINY, "total_steps=70", "eval.every_steps=0"])
    train(cfg, tmp_path / "ego", progress=False)
    ego = load_checkpoint(tmp_path / "ego" / "policy_last.pt")
    social = load_train_config(
        None,
        [
            *TINY,
            "total_steps=1",
            "eval.every_steps=0",
            'env.reward="social"',
            'policy="social"',
            f'init="{tmp_path / "ego" / "policy_last.pt"}"',
        ],
    )
    train(social, tmp_path / "social", progress=False)  # 1 step: no update yet
    s = load_checkpoint(tmp_path / "social" / "policy_last.pt")
    for k in ego["actor"]:
        assert torch.equal(ego["actor"][k], s["actor"][k])
    # the social card records what it was initialised from, and the lineage's totals
    export_policy(tmp_path / "social", tmp_path / "card", "last")
    card = json.loads((tmp_path / "card" / "model_card.json").read_text())
    (parent,) = card["initialised_from"]
    assert parent["env_steps"] == 70 and parent["policy"] == "ego"
    assert card["lineage_env_steps"] == 70 + card["checkpoint_env_steps"]
    # a fine-tune shipped over the file it started from: that path is not counted again
    shutil.copy(tmp_path / "social" / "policy_last.pt", tmp_path / "ego" / "policy_last.pt")
    export_policy(tmp_path / "social", tmp_path / "card2", "last")
    card = json.loads((tmp_path / "card2" / "model_card.json").read_text())
    assert card["initialised_from"] == [
        {
            "checkpoint": str(tmp_path / "ego" / "policy_last.pt"),
            "available": False,
            "overwritten": True,
        }
    ]
    assert "lineage_env_steps" not in card


def test_config_overrides_and_errors(tmp_path):
    cfg = load_train_config(
        None, ["ddpg.actor_lr=3e-4", "net.conv_kernel=[4, 16]", 'noise.kind="ou"']
    )
    assert cfg.ddpg.actor_lr == 3e-4 and cfg.net.conv_kernel == (4, 16) and cfg.noise.kind == "ou"
    with pytest.raises(ConfigError, match="ddpg.acter_lr: unknown key"):
        load_train_config(None, ["ddpg.acter_lr=1"])
    bad = tmp_path / "bad.toml"
    bad.write_text("total_step = 5\n")
    with pytest.raises(ConfigError, match="bad.toml: total_step: unknown key"):
        load_train_config(bad)
    with pytest.raises(ConfigError, match="batch_size"):
        load_train_config(None, ["batch_size=0"])
    cfg = load_train_config(None, ["terminal_oversample=0.25", "terminal_window=6"])
    assert (cfg.terminal_oversample, cfg.terminal_window) == (0.25, 6)
    with pytest.raises(ConfigError, match="terminal_oversample"):
        load_train_config(None, ["terminal_oversample=1.0"])
    with pytest.raises(ConfigError, match="terminal_window"):
        load_train_config(None, ["terminal_window=0"])


def test_domain_randomisation_reaches_the_training_env_only(tmp_path):
    from ssw.envs.perturb import parse_perturb
    from ssw.rl.trainer import make_env

    cfg = load_train_config(None, [*TINY, 'env.perturb="train_dr"'])
    train_env = make_env(cfg, "train")
    val_env = make_env(cfg, "val")
    want = parse_perturb("train_dr")
    assert want.randomised and train_env.unwrapped.perturb == want
    assert not val_env.unwrapped.perturb.active  # evaluation stays unperturbed
    # the perturbation changes what the robot sees: same seed, different first scan
    mapless = [*TINY, 'env.id="ssw/Mapless-v0"', "env.generator_cfg={}"]
    plain = make_env(load_train_config(None, mapless), "train")
    biased = [*mapless, 'env.perturb="range_bias_m=0.2"']
    noisy = make_env(load_train_config(None, biased), "train")
    a, _ = plain.reset(seed=3)
    b, _ = noisy.reset(seed=3)
    hit = a["scan"][-1] < 9.5  # beams with a return
    assert hit.any()
    np.testing.assert_allclose(b["scan"][-1][hit] - a["scan"][-1][hit], 0.2, atol=0.05)
    # a run trains with it and records it in its resolved config
    run = tmp_path / "dr"
    train(
        load_train_config(None, [*TINY, "total_steps=80", 'env.perturb="train_dr"']),
        run,
        progress=False,
    )
    assert json.loads((run / "config.json").read_text())["env"]["perturb"] == "train_dr"
    with pytest.raises(ConfigError, match="env.perturb: unknown perturbation preset 'nosuch'"):
        load_train_config(None, [*TINY, 'env.perturb="nosuch"'])


def test_reward_constants_reach_the_training_env_only():
    from ssw.rl.trainer import make_env

    base = [*TINY, 'env.id="ssw/Crowd-v0"', 'env.reward="social"', "env.generator_cfg={}"]
    cfg = load_train_config(None, [*base, "env.reward_cfg={social_scale=1.0}"])
    assert make_env(cfg, "train").unwrapped.reward_cfg.social_scale == 1.0
    assert make_env(cfg, "val").unwrapped.reward_cfg.social_scale == 0.1  # the paper's
    # same scene, same actions: R_s is 10x the paper's on every step with a violation
    r_s = []
    for cfg_i in (load_train_config(None, base), cfg):
        env = make_env(cfg_i, "train")
        env.reset(seed=0)
        steps = []
        for _ in range(80):
            _, _, term, trunc, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
            steps.append(info["r_social"])
            if term or trunc:
                break
        r_s.append(np.array(steps))
    hit = r_s[0] != 0.0
    assert hit.sum() >= 5 and len(r_s[0]) == len(r_s[1])
    np.testing.assert_allclose(r_s[1][hit], 10.0 * r_s[0][hit], rtol=1e-9)
    with pytest.raises(ConfigError, match=r"env.reward_cfg: unknown key\(s\) \['socal_scale'\]"):
        load_train_config(None, ["env.reward_cfg={socal_scale=1.0}"])
    with pytest.raises(ConfigError, match="RewardConfig.ego_margin_m must be > 0"):
        load_train_config(None, ["env.reward_cfg={ego_margin_m=0.0}"])


def test_robot_acceleration_limits_reach_the_training_env_only():
    from ssw.rl.trainer import make_env

    base = [*TINY, 'env.id="ssw/Mapless-v0"', "env.generator_cfg={}", 'net.action_mode="vw"']
    limited = [*base, "env.robot_cfg={max_acc_v=4.9, max_acc_w=10.0}"]
    got = []
    for over in (base, limited):
        env = make_env(load_train_config(None, over), "train")
        env.reset(seed=0)
        got.append([])
        for _ in range(2):  # full speed and turn rate asked from rest
            env.step(np.array([2.0, 4.0], dtype=np.float32))
            got[-1].append(env.unwrapped.world.state().velocity.tolist())
    # (v, omega) grow by max_acc * dt (0.05 s) per step: 20 / 25 by default, 4.9 / 10 here
    np.testing.assert_allclose(got[0], [[1.0, 1.25], [2.0, 2.5]], atol=1e-9)
    np.testing.assert_allclose(got[1], [[0.245, 0.5], [0.49, 1.0]], atol=1e-9)
    val = make_env(load_train_config(None, limited), "val").unwrapped.robot
    assert (val.max_acc_v, val.max_acc_w) == (20.0, 25.0)  # evaluation keeps the defaults
    with pytest.raises(ConfigError, match="env.robot_cfg: unknown key 'max_v'"):
        load_train_config(None, ["env.robot_cfg={max_v=3.0}"])
    with pytest.raises(ConfigError, match=r"env.robot_cfg.max_acc_w must be a number > 0, got 0"):
        load_train_config(None, ["env.robot_cfg={max_acc_w=0}"])


def test_resume_may_change_the_thread_count_only(tmp_path):
    cfg = load_train_config(None, TINY)
    train(cfg, tmp_path / "r", progress=False, stop_at=170)
    more = load_train_config(None, [*TINY, "total_steps=150", "num_threads=2", "batch_size=8"])
    train(more, tmp_path / "r", resume=True, progress=False)
    done = json.loads((tmp_path / "r" / "config.json").read_text())
    assert done["num_threads"] == 2 and done["total_steps"] == 150
    assert done["batch_size"] == 16  # everything else is the run's own config


def test_actor_warmup_trains_the_critic_first(tmp_path):
    cfg = load_train_config(None, [*TINY, "total_steps=100", "eval.every_steps=0"])
    train(cfg, tmp_path / "ego", progress=False)
    init = tmp_path / "ego" / "policy_last.pt"
    ego = load_checkpoint(init)
    held = [*TINY, "total_steps=100", "eval.every_steps=0", f'init="{init}"']
    train(
        load_train_config(None, [*held, "actor_warmup_updates=1000"]),
        tmp_path / "a",
        progress=False,
    )
    a = load_checkpoint(tmp_path / "a" / "policy_last.pt")
    assert a["meta"]["updates"] > 0
    for k in ego["actor"]:  # every update so far was critic-only
        assert torch.equal(ego["actor"][k], a["actor"][k])
    assert any(not torch.equal(ego["critic"][k], a["critic"][k]) for k in ego["critic"])
    train(load_train_config(None, held), tmp_path / "b", progress=False)
    b = load_checkpoint(tmp_path / "b" / "policy_last.pt")
    assert any(not torch.equal(ego["actor"][k], b["actor"][k]) for k in ego["actor"])


def test_model_card_embeds_a_perturbation_sweep(tmp_path):
    import csv

    from ssw.rl.model_card import read_robustness

    sweep = tmp_path / "sweep"
    sweep.mkdir()
    cols = ["suite", "group", "method", "perturbation", "n_episodes", "success_rate",
            "collision_rate", "ego_score", "social_score"]  # fmt: skip
    rows = [
        ["crowd", "crossing-4", "ego", "none", "10", "0.6", "0.4", "80", "60"],
        ["crowd", "all", "ego", "none", "120", "0.5", "0.45", "81.5", "58.25"],
        ["crowd", "all", "ego", "dropout", "120", "0.25", "0.7", "79", "55"],
        ["crowd", "all", "greedy", "none", "120", "0.4", "0.6", "70", "50"],
    ]
    with open(sweep / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(rows)
    (sweep / "config.json").write_text(json.dumps({"command": "ssw eval --perturb-sweep"}))
    r = read_robustness(sweep, "ego")
    assert r["command"] == "ssw eval --perturb-sweep" and r["suites"] == ["crowd"]
    assert r["rows"] == {
        "none": {"n_episodes": 120, "success_rate": 0.5, "collision_rate": 0.45,
                 "ego_score": 81.5, "social_score": 58.25},
        "dropout": {"n_episodes": 120, "success_rate": 0.25, "collision_rate": 0.7,
                    "ego_score": 79.0, "social_score": 55.0},
    }  # fmt: skip
    with pytest.raises(ValueError, match="no rows for method 'social'"):
        read_robustness(sweep, "social")
    # export: the card keeps its own method's rows of the eval run, and the sweep
    cfg = load_train_config(None, [*TINY, "total_steps=40", "eval.every_steps=0"])
    train(cfg, tmp_path / "run", progress=False)
    export_policy(tmp_path / "run", tmp_path / "ego", "last", eval_dir=sweep, robustness_dir=sweep)
    card = json.loads((tmp_path / "ego" / "model_card.json").read_text())
    assert {r["method"] for r in card["test_evaluation"]} == {"ego"}
    assert len(card["test_evaluation"]) == 3 and card["robustness"] == r
    with pytest.raises(ValueError, match="no rows for method 'dwa'"):
        export_policy(tmp_path / "run", tmp_path / "dwa", "last", eval_dir=sweep)
