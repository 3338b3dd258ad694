"""TorchScript / ONNX export of the DDPG actor: same actions as PyTorch to 1e-5, metadata, CLI."""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from ssw.deploy.export import (
    ExportedActor,
    ExportedPolicy,
    ExportError,
    actor_of,
    export_actor,
    export_onnx,
    export_torchscript,
)
from ssw.rl.networks import NetConfig
from ssw.task.action import paper_action_to_cmd

HAS_ORT = importlib.util.find_spec("onnxruntime") is not None and (
    importlib.util.find_spec("onnx") is not None
)
needs_ort = pytest.mark.skipif(
    not HAS_ORT, reason="onnx / onnxruntime not installed (pip install ssw[onnx])"
)


def observations(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    scan = rng.uniform(0.1, 10.0, (n, 40, 216)).astype(np.float32)
    goal = np.column_stack(
        (
            rng.uniform(0, 10, n),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-2, 2, n),
            rng.uniform(-4, 4, n),
        )
    ).astype(np.float32)
    return scan, goal


def torch_actions(actor, scan, goal) -> np.ndarray:
    with torch.no_grad():
        return actor(torch.from_numpy(scan), torch.from_numpy(goal)).numpy()


@pytest.mark.parametrize(
    "fmt, suffix",
    [("torchscript", ".ts"), pytest.param("onnx", ".onnx", marks=needs_ort)],
)
def test_exported_actions_equal_pytorch(tmp_path, make_actor_policy, fmt, suffix):
    _, actor = make_actor_policy(1)
    path = export_actor(actor, tmp_path / f"actor{suffix}", fmt, source="unit test")
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temp file left
    loaded = ExportedActor(path)
    assert loaded.fmt == fmt and loaded.meta["source"] == "unit test"
    assert loaded.net == actor.cfg and loaded.meta["action_mode"] == "paper"
    scan, goal = observations(32)
    ref = torch_actions(actor, scan, goal)
    assert np.abs(ref).max() > 0.3  # the actions are not all ~0
    np.testing.assert_allclose(loaded.batch(scan, goal), ref, atol=1e-5, rtol=0)  # batch of 32
    for i in range(3):  # one observation at a time, as on the robot
        np.testing.assert_allclose(loaded.act(scan[i], goal[i]), ref[i], atol=1e-5, rtol=0)
    # As a Policy: the paper's (v, omega) mapping of those actions.
    pol = ExportedPolicy(path)
    obs = {"scan": scan[0], "goal": goal[0]}
    np.testing.assert_allclose(
        pol.act(obs), paper_action_to_cmd(ref[0].astype(np.float64), pol.robot), atol=1e-5
    )


def test_export_of_a_smaller_net_keeps_its_config(tmp_path):
    from ssw.rl.networks import Actor

    cfg = NetConfig(n_frames=8, n_beams=64, conv_channels=4, conv_kernel=(2, 8), conv_stride=(2, 4))
    actor = Actor(cfg).eval()
    loaded = ExportedActor(export_torchscript(actor, tmp_path / "small.ts"))
    assert loaded.net == cfg
    rng = np.random.default_rng(2)
    scan = rng.uniform(0, 10, (5, 8, 64)).astype(np.float32)
    goal = rng.uniform(-1, 1, (5, 4)).astype(np.float32)
    np.testing.assert_allclose(
        loaded.batch(scan, goal), torch_actions(actor, scan, goal), atol=1e-5
    )


def test_actor_of_finds_the_actor_and_refuses_baselines(make_actor_policy):
    pol, actor = make_actor_policy(0)
    assert actor_of(actor) is actor
    assert actor_of(SimpleNamespace(actor=actor)) is actor  # DDPGPolicy, ssw.rl.ddpg.DDPG
    with pytest.raises(ExportError, match="greedy"):
        actor_of("greedy")
    with pytest.raises(ExportError, match="format"):
        export_actor(actor, "x.bin", "tflite")


@pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
def test_bad_files_are_clear_errors(tmp_path, make_actor_policy):
    with pytest.raises(ExportError, match="no such"):
        ExportedActor(tmp_path / "missing.ts")
    junk = tmp_path / "junk.ts"
    junk.write_bytes(b"not a model")
    with pytest.raises(ExportError, match="TorchScript"):
        ExportedActor(junk)
    # A TorchScript file without ssw's metadata (e.g. a plain torch.jit.save).
    _, actor = make_actor_policy(0)
    plain = tmp_path / "plain.ts"
    torch.jit.save(torch.jit.trace(actor, (torch.zeros(1, 40, 216), torch.zeros(1, 4))), plain)
    with pytest.raises(ExportError, match="metadata"):
        ExportedActor(plain)


@needs_ort
def test_onnx_has_dynamic_batch_and_metadata(tmp_path, make_actor_policy):
    import onnx

    _, actor = make_actor_policy(4)
    path = export_onnx(actor, tmp_path / "a.onnx")
    model = onnx.load(path)
    assert [p.key for p in model.metadata_props] == ["ssw_actor"]
    dims = model.graph.input[0].type.tensor_type.shape.dim
    assert dims[0].dim_param == "batch" and [d.dim_value for d in dims[1:]] == [40, 216]


def test_cli_export(tmp_path, monkeypatch, make_actor_policy, capsys):
    import ssw.policies
    from ssw.cli import main

    _, actor = make_actor_policy(5)
    monkeypatch.setattr(
        ssw.policies, "make_policy", lambda name, **kw: SimpleNamespace(actor=actor)
    )
    out = tmp_path / "sub" / "ego.ts"
    assert main(["export", "ego", "--format", "torchscript", "-o", str(out), "--check"]) == 0
    printed = capsys.readouterr().out
    assert str(out) in printed and "max |action - pytorch action|" in printed
    assert ExportedActor(out).meta["source"] == "ego"
    monkeypatch.undo()
    assert main(["export", "greedy", "-o", str(tmp_path / "g.ts")]) == 1
    assert "no DDPG actor" in capsys.readouterr().err


def _ddpg_checkpoint(path, seed: int = 0):
    """A policy checkpoint as training writes it (random weights, scaled-up last layer)."""
    from ssw.rl.checkpoint import save_checkpoint
    from ssw.rl.config import TrainConfig
    from ssw.rl.ddpg import DDPG, DDPGConfig
    from ssw.rl.trainer import policy_payload

    agent = DDPG(NetConfig(), DDPGConfig(), seed=seed)
    with torch.no_grad():
        agent.actor.out.weight.mul_(100.0)
        agent.actor.out.bias.mul_(100.0)
    return save_checkpoint(path, policy_payload(agent, TrainConfig(), {}), "policy")


@pytest.mark.parametrize(
    "fmt, suffix",
    [("torchscript", ".ts"), pytest.param("onnx", ".onnx", marks=needs_ort)],
)
def test_cli_exports_a_ddpg_checkpoint_that_acts_like_ddpg_policy(tmp_path, capsys, fmt, suffix):
    from ssw.cli import main
    from ssw.policies.ddpg import DDPGPolicy

    ckpt = _ddpg_checkpoint(tmp_path / "policy.pt")
    out = tmp_path / f"policy{suffix}"
    assert main(["export", str(ckpt), "--format", fmt, "-o", str(out), "--check"]) == 0, (
        capsys.readouterr().err
    )
    ddpg, exported = DDPGPolicy.load(ckpt), ExportedPolicy(out)
    scan, goal = observations(16, seed=3)
    cmds = []
    for s, g in zip(scan, goal, strict=True):
        obs = {"scan": s, "goal": g}
        want = ddpg.act(obs)
        np.testing.assert_allclose(exported.act(obs), want, atol=1e-5, rtol=0)
        cmds.append(want)
    assert np.ptp(np.array(cmds), axis=0).min() > 0.1  # varied commands, not one saturated value
