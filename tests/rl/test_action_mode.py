"""NetConfig.action_mode "vw" (a = (v, omega), a departure from the paper) beside the paper's box:
the actor's bounds, the critic's action input, the trainer's env and actions, the policy's command,
checkpoints and export. The paper's mode keeps its numbers (the existing tests of ssw.rl)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from ssw.config import ConfigError
from ssw.policies.ddpg import DDPGPolicy
from ssw.rl.checkpoint import CheckpointError, save_checkpoint
from ssw.rl.config import load_train_config
from ssw.rl.networks import Actor, Critic, NetConfig, scan_patches
from ssw.rl.rollout import goal_seeking_action, noise_scale, random_action
from ssw.robot import jackal
from ssw.task.action import paper_action_to_cmd

SMALL = dict(n_frames=8, n_beams=64, conv_channels=4, conv_kernel=(2, 8), conv_stride=(2, 4))


def _obs(n: int, seed: int = 0, cfg: NetConfig | None = None):
    cfg = cfg or NetConfig(**SMALL)
    g = torch.Generator().manual_seed(seed)
    scan = 10.0 * torch.rand(n, cfg.n_frames, cfg.n_beams, generator=g)
    goal = torch.rand(n, 4, generator=g) * torch.tensor([8.0, 6.0, 4.0, 8.0]) - torch.tensor(
        [0.0, 3.0, 2.0, 4.0]
    )
    return scan, goal


def test_boxes_and_unknown_mode():
    assert NetConfig().action_box() == ((-1.5, -1.5), (1.5, 1.5))
    vw = NetConfig(action_mode="vw")
    assert vw.action_box() == ((0.0, -4.0), (2.0, 4.0))
    assert vw.action_mid_half() == ((1.0, 0.0), (1.0, 4.0))
    with pytest.raises(ValueError, match="NetConfig.action_mode 'xy' is unknown; valid: paper, vw"):
        NetConfig(action_mode="xy")
    with pytest.raises(ConfigError, match="action_mode"):
        load_train_config(None, ['net.action_mode="xy"'])


def test_vw_actor_spans_its_box_and_starts_at_half_speed_straight():
    torch.manual_seed(0)
    actor = Actor(NetConfig(action_mode="vw", **SMALL))
    scan, goal = _obs(256)
    with torch.no_grad():
        a0 = actor(scan, goal)  # DDPG's last-layer init: u ~ 0 -> the box's middle
        np.testing.assert_allclose(a0.numpy(), np.tile([1.0, 0.0], (256, 1)), atol=0.02)
        torch.nn.init.normal_(actor.out.weight, std=30.0)  # saturate both outputs
        a = actor(scan, goal).numpy()
    assert a[:, 0].min() >= 0.0 and a[:, 0].max() <= 2.0
    assert np.abs(a[:, 1]).max() <= 4.0
    # both ends of both axes are reached: stop, full speed, full turn either way
    assert a[:, 0].min() < 0.05 and a[:, 0].max() > 1.95
    assert a[:, 1].min() < -3.9 and a[:, 1].max() > 3.9
    u = actor.preact_from_patches(scan_patches(scan, actor.cfg), goal)
    expect = torch.tensor([1.0, 0.0]) + torch.tensor([1.0, 4.0]) * torch.tanh(u)
    torch.testing.assert_close(torch.from_numpy(a), expect.detach(), atol=1e-6, rtol=0)


@pytest.mark.parametrize(
    "mode, actions, normalised",
    [
        (
            "vw",
            [[0.0, -4.0], [2.0, 4.0], [1.0, 0.0], [0.5, 2.0]],
            [[-1, -1], [1, 1], [0, 0], [-0.5, 0.5]],
        ),
        (
            "paper",
            [[-1.5, -1.5], [1.5, 1.5], [0.0, 0.0], [0.75, -0.3]],
            [[-1, -1], [1, 1], [0, 0], [0.5, -0.2]],
        ),
    ],
)
def test_critic_reads_the_action_normalised_to_its_box(mode, actions, normalised):
    critic = Critic(NetConfig(action_mode=mode, **SMALL))
    seen = []
    critic.fc.register_forward_hook(lambda m, inp, out: seen.append(inp[0].detach()))
    scan, goal = _obs(4)
    critic(scan, goal, torch.tensor(actions))
    torch.testing.assert_close(seen[0][:, -2:], torch.tensor(normalised, dtype=torch.float32))


def test_exploration_noise_is_scaled_to_the_box():
    np.testing.assert_array_equal(noise_scale(NetConfig().action_box()), [1.0, 1.0])
    np.testing.assert_allclose(
        noise_scale(NetConfig(action_mode="vw").action_box()), [1 / 1.5, 4 / 1.5]
    )


def test_warmup_actions_in_vw_are_the_paper_controller_s_commands():
    goal = np.array([3.0, 0.8, 0.0, 0.0])
    for seed in range(5):
        a = goal_seeking_action(goal, np.random.default_rng(seed), 0.3)
        vw = goal_seeking_action(goal, np.random.default_rng(seed), 0.3, "vw")
        np.testing.assert_allclose(vw, paper_action_to_cmd(a, jackal()), atol=1e-12)
    box = NetConfig(action_mode="vw").action_box()
    many = np.array([random_action(r, box) for r in map(np.random.default_rng, range(400))])
    assert many[:, 0].min() < 0.1 and many[:, 0].max() > 1.9 and np.abs(many[:, 1]).max() > 3.8


def test_vw_policy_checkpoint_commands_are_the_actions(tmp_path):
    torch.manual_seed(3)
    cfg = NetConfig(action_mode="vw")
    actor = Actor(cfg)
    with torch.no_grad():
        torch.nn.init.normal_(actor.out.weight, std=0.5)
    path = tmp_path / "vw.pt"
    payload = {"net": dataclasses.asdict(cfg), "actor": actor.state_dict()}
    payload["critic"] = Critic(cfg).state_dict()
    save_checkpoint(path, payload, "policy")
    pol = DDPGPolicy.load(path)
    assert pol.net_cfg.action_mode == "vw"
    scan, goal = _obs(6, cfg=cfg)
    for i in range(6):
        obs = {"scan": scan[i].numpy(), "goal": goal[i].numpy()}
        a = pol.actor_action(obs)
        with torch.no_grad():
            ref = actor.eval()(scan[i : i + 1], goal[i : i + 1])[0].numpy()
        np.testing.assert_array_equal(a, ref)  # save -> load gives identical actions
        np.testing.assert_array_equal(pol.act(obs), a.astype(np.float64))  # (v, omega) = a
    assert (
        np.array(
            [
                pol.act({"scan": s.numpy(), "goal": g.numpy()})
                for s, g in zip(scan, goal, strict=True)
            ]
        )[:, 0]
        >= 0
    ).all()


def test_exported_vw_actor_drives_as_the_checkpoint(tmp_path):
    from ssw.deploy.export import ExportedPolicy, export_torchscript

    torch.manual_seed(4)
    cfg = NetConfig(action_mode="vw", **SMALL)
    actor = Actor(cfg).eval()
    with torch.no_grad():
        torch.nn.init.normal_(actor.out.weight, std=0.5)
    path = export_torchscript(actor, tmp_path / "vw.ts")
    pol = ExportedPolicy(path)
    assert pol.actor.meta["action_mode"] == "vw" and pol.actor.net == cfg
    scan, goal = _obs(4, cfg=cfg)
    with torch.no_grad():
        ref = actor(scan, goal).numpy()
    for i in range(4):
        np.testing.assert_allclose(
            pol.act({"scan": scan[i].numpy(), "goal": goal[i].numpy()}), ref[i], atol=1e-5
        )


def test_trainer_drives_the_vw_env_within_the_box(tmp_path, monkeypatch):
    import ssw.rl.trainer as trainer
    from tests.rl.test_trainer import TINY

    seen: list[np.ndarray] = []
    modes: list[str] = []
    make_env = trainer.make_env

    def recording_make_env(cfg, split, env_id=None):
        env = make_env(cfg, split, env_id)
        modes.append(env.unwrapped.action_mode)
        if split == "train":
            step = env.step

            def rec_step(action):
                seen.append(np.array(action, dtype=np.float64))
                return step(action)

            env.step = rec_step
        return env

    monkeypatch.setattr(trainer, "make_env", recording_make_env)
    cfg = load_train_config(None, [*TINY, 'net.action_mode="vw"', "total_steps=160"])
    trainer.train(cfg, tmp_path / "vw", progress=False)
    assert set(modes) == {"vw"}  # the training env and the validation envs
    a = np.array(seen)
    assert len(a) == 160
    assert a[:, 0].min() >= 0.0 and a[:, 0].max() <= 2.0 and np.abs(a[:, 1]).max() <= 4.0
    # the random warm-up episodes turn faster than the paper's box allows (|omega| <= pi)
    assert np.abs(a[:, 1]).max() > np.pi
    pol = DDPGPolicy.load(tmp_path / "vw" / "policy_last.pt")
    assert pol.net_cfg.action_mode == "vw"
    # a paper-mode checkpoint cannot initialise a vw run: same shapes, other commands
    trainer.train(
        load_train_config(None, [*TINY, "total_steps=100"]), tmp_path / "paper", progress=False
    )
    with pytest.raises(CheckpointError, match="action_mode 'paper' is not this run's"):
        trainer.train(
            load_train_config(
                None,
                [*TINY, 'net.action_mode="vw"', f'init="{tmp_path / "paper" / "checkpoint.pt"}"'],
            ),
            tmp_path / "vw_init",
            progress=False,
        )


@pytest.mark.parametrize(
    "name", ["ego", "social", "ego-wide", "social-wide", "ego-vw", "social-vw"]
)
def test_shipped_vw_policy_loads_by_name_and_drives_within_its_box(name):
    from ssw.policies import make_policy

    pol = make_policy(name)
    assert pol.name == name and pol.net_cfg.action_mode == "vw"
    scan, goal = _obs(8, cfg=pol.net_cfg)
    cmds = np.array(
        [pol.act({"scan": s.numpy(), "goal": g.numpy()}) for s, g in zip(scan, goal, strict=True)]
    )
    assert (cmds[:, 0] >= 0.0).all() and (cmds[:, 0] <= 2.0).all()
    assert (np.abs(cmds[:, 1]) <= 4.0).all()
    assert np.ptp(cmds, axis=0).min() > 0.0  # the commands depend on the observation


def test_shipped_names_point_at_their_folders():
    """ego / social are the light vw pair, ego-wide / social-wide the 16-channel one (ego-vw /
    social-vw: its old names, the same files); ego-paper / social-paper the paper's action
    mapping (ssw.policies module doc)."""
    from ssw.policies import make_policy, shipped_checkpoint

    for name in ("ego", "social"):
        assert shipped_checkpoint(name).parent.name == name
    for alias, name, folder in (
        ("ego-vw", "ego-wide", "ego_wide"),
        ("social-vw", "social-wide", "social_wide"),
    ):
        assert shipped_checkpoint(alias) == shipped_checkpoint(name)
        assert shipped_checkpoint(name).parent.name == folder
    for name, folder in (("ego-paper", "ego_paper"), ("social-paper", "social_paper")):
        assert shipped_checkpoint(name).parent.name == folder
        pol = make_policy(name)
        assert pol.name == name and pol.net_cfg.action_mode == "paper"
    files = {
        n: shipped_checkpoint(n).read_bytes() for n in ("ego", "social", "ego-wide", "ego-paper")
    }
    assert len(set(files.values())) == len(files)  # four different policies


def test_shipped_ego_has_the_net_that_trains_in_two_hours():
    """Issue #4 items 5 and 6 on one net: the shipped pair's scan trunk is train/configs/
    ego_2h.toml's (the from-scratch run under 2 h that benchmarks/bench_train.py times first);
    ego-wide / social-wide keep the default 16-channel trunk."""
    from ssw.commands.train import default_config
    from ssw.policies import make_policy

    light = load_train_config(default_config("ego").parent / "ego_2h.toml").net
    for name in ("ego", "social"):
        net = make_policy(name).net_cfg
        assert (
            (net.conv_channels, net.trunk_dim) == (light.conv_channels, light.trunk_dim) == (8, 64)
        )
    for name in ("ego-wide", "social-wide"):
        net = make_policy(name).net_cfg
        assert (net.conv_channels, net.trunk_dim) == (NetConfig.conv_channels, NetConfig.trunk_dim)
