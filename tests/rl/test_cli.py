"""``ssw train``: argument handling and one-line errors (the training itself: test_trainer)."""

from __future__ import annotations

from ssw.cli import main
from ssw.commands.train import default_config
from ssw.rl.config import load_train_config


def test_shipped_configs_load():
    ego = load_train_config(default_config("ego"))
    assert ego.policy == "ego" and ego.env.reward == "ego" and ego.env.id == "ssw/Train-v0"
    social = load_train_config(default_config("social"))
    assert social.policy == "social" and social.env.reward == "social"
    assert (ego.ddpg.actor_lr, ego.ddpg.critic_lr, ego.batch_size) == (1e-4, 1e-3, 128)


def test_social_needs_init(tmp_path, capsys):
    rc = main(["train", "--policy", "social", "--run-dir", str(tmp_path / "s")])
    assert rc == 1
    err = capsys.readouterr().err
    assert "--init" in err and len(err.strip().splitlines()) == 1


def test_bad_override_is_one_line(tmp_path, capsys):
    rc = main(
        ["train", "--policy", "ego", "--set", "ddpg.nope=1", "--run-dir", str(tmp_path / "e")]
    )
    assert rc == 1
    err = capsys.readouterr().err.strip()
    assert "ddpg.nope: unknown key" in err and len(err.splitlines()) == 1


def test_resume_without_a_checkpoint_names_the_file(tmp_path, capsys):
    rc = main(["train", "--policy", "ego", "--resume", "--run-dir", str(tmp_path / "none")])
    assert rc == 1
    err = capsys.readouterr().err.strip()
    assert "checkpoint.pt" in err and "no such file" in err


def test_missing_init_checkpoint_names_the_file(tmp_path, capsys):
    missing = tmp_path / "ego.pt"
    rc = main(
        [
            "train",
            "--policy",
            "social",
            "--init",
            str(missing),
            "--run-dir",
            str(tmp_path / "s"),
            "--set",
            'env.id="ssw/Empty-v0"',
        ]
    )
    assert rc == 1
    assert str(missing) in capsys.readouterr().err


def test_resume_keeps_the_runs_own_config(tmp_path, capsys):
    # A resume once took the default config file's length and thread count (train/configs/
    # ego.toml: 800k steps, 2 threads) over the run's own; only an explicit --set may change them.
    import json

    from ssw.rl.trainer import train
    from tests.rl.test_trainer import TINY

    run = tmp_path / "r"
    train(load_train_config(None, TINY), run, progress=False, stop_at=120)
    base = ["train", "--policy", "ego", "--resume", "--run-dir", str(run), "--no-progress"]
    for extra, message in (
        (["--set", "batch_size=8"], "--resume --set batch_size: only total_steps"),
        (["--config", str(default_config("ego"))], "drop --config"),
        (["--set", "num_threads=0"], "num_threads must be >= 1"),
    ):
        assert main([*base, *extra]) == 1
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1
    assert main([*base, "--set", "max_wall_s=500"]) == 0
    done = json.loads((run / "config.json").read_text())
    assert (done["num_threads"], done["total_steps"], done["max_wall_s"]) == (1, 240, 500.0)
    assert json.loads((run / "progress.json").read_text())["counters"]["step"] == 240


def test_every_config_file_loads():
    """Each train/configs/*.toml is a valid TrainConfig (a typo in one fails here, not hours
    into a run); ego_2h.toml's net is the light (v, omega) one it documents."""
    from ssw.rl.config import load_train_config

    files = sorted(default_config("ego").parent.glob("*.toml"))
    assert {f.stem for f in files} >= {"ego", "social", "ego_vw_ft", "social_vw_ft", "ego_2h"}
    cfgs = {f.stem: load_train_config(f) for f in files}
    light = cfgs["ego_2h"].net
    assert (light.action_mode, light.conv_channels, light.trunk_dim) == ("vw", 8, 64)
    assert cfgs["ego_2h"].max_wall_s <= 7200 and cfgs["ego_2h"].num_threads == 2
