"""Perturbations / domain randomisation (ssw.envs.perturb): each preset changes what it claims,
by the numbers; the zero perturbation is the identity, bit for bit."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from ssw.envs import NavEnv
from ssw.envs.perturb import (
    PERTURBATIONS,
    PerturbConfig,
    PerturbedBackend,
    as_perturb_config,
    parse_perturb,
)
from ssw.scene import PedestrianSpec, RobotSpec, Scene, Wall
from ssw.seeding import spawn
from ssw.sim2d import LaserConfig, World

R_MAX = LaserConfig().range_max
RADIUS = NavEnv("empty").robot.radius_m

#: A room open on the back left: most beams hit a wall, some (behind-left) have no return.
ROOM = Scene(
    robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(4.0, 0.5)),
    obstacles=(
        Wall((-2.0, -2.0), (6.0, -2.0)),
        Wall((0.5, 2.0), (6.0, 2.0)),
        Wall((6.0, -2.0), (6.0, 2.0)),
        Wall((-2.0, -2.0), (-2.0, 0.0)),
    ),
    pedestrians=(PedestrianSpec(start=(3.0, 1.5), waypoints=((3.0, -1.5),), pref_speed=0.8),),
    bounds=(-3.0, -3.0, 7.0, 3.0),
)


def actions(n: int, seed: int = 0) -> np.ndarray:
    """(v, omega) commands: forward with some turning."""
    rng = np.random.default_rng(seed)
    return np.column_stack((rng.uniform(0.2, 1.0, n), rng.uniform(-1.0, 1.0, n))).astype(np.float32)


def run(env: NavEnv, cmds: np.ndarray, seed: int = 3):
    """Obs, rewards, infos, perceived frames, inner frames and states of an episode."""
    obs, info = env.reset(seed=seed, options={"scene": ROOM})
    out = {
        "obs": [obs],
        "rew": [],
        "info": [info],
        "scans": [env.world.scans()],
        "states": [env.state],
    }
    inner = env.world.inner if isinstance(env.world, PerturbedBackend) else env.world
    out["inner"] = [inner.scans()]
    for a in cmds:
        obs, r, term, trunc, info = env.step(a)
        for k, v in (("obs", obs), ("rew", r), ("info", info), ("scans", env.world.scans())):
            out[k].append(v)
        out["inner"].append(inner.scans())
        out["states"].append(env.state)
        if term or trunc:
            break
    return out


def assert_same_episode(a, b):
    assert len(a["obs"]) == len(b["obs"])
    for oa, ob in zip(a["obs"], b["obs"], strict=True):
        np.testing.assert_array_equal(oa["scan"], ob["scan"])
        np.testing.assert_array_equal(oa["goal"], ob["goal"])
    assert a["rew"] == b["rew"]
    for ia, ib in zip(a["info"], b["info"], strict=True):
        np.testing.assert_array_equal(ia["raw_scan"], ib["raw_scan"])
        assert {k: v for k, v in ia.items() if k != "raw_scan"} == {
            k: v for k, v in ib.items() if k != "raw_scan"
        }


def make(perturb=None) -> NavEnv:
    return NavEnv("empty", action_mode="vw", perturb=perturb)


CMDS = actions(40)


@pytest.fixture(scope="module")
def base():
    return run(make(), CMDS)


# --------------------------------------------------------------------------- identity


def test_zero_perturbation_is_the_unperturbed_env_bit_for_bit(base):
    for p in (None, "none", "", PerturbConfig(), {}, PERTURBATIONS["none"]):
        env = make(p)
        assert not isinstance(env.world, PerturbedBackend)
        assert_same_episode(run(env, CMDS), base)
    # Even forced around the backend, a zero config changes nothing (odometry = truth).
    env = make()
    env.world = PerturbedBackend(env.world, PerturbConfig(), env.laser)
    forced = run(env, CMDS)
    assert_same_episode(forced, base)
    for sa, sb in zip(forced["states"], base["states"], strict=True):
        np.testing.assert_array_equal(sa.pose, sb.pose)


def test_perturbation_leaves_the_inner_backend_noise_untouched(base):
    for name in ("range_noise", "dropout", "scan_latency", "odom_drift"):
        pert = run(make(name), CMDS)
        # The true world and its own laser noise are unchanged: the perturbation draws from
        # its own child of the episode's rng.
        assert len(pert["inner"]) == len(base["inner"])
        for a, b in zip(pert["inner"], base["inner"], strict=True):
            np.testing.assert_array_equal(a, b)
    # With perturbed commands, the world is the same until the first command.
    pert = run(make("real"), CMDS)
    np.testing.assert_array_equal(pert["inner"][0], base["inner"][0])
    assert not np.array_equal(pert["inner"][5], base["inner"][5])


def test_same_seed_same_perturbed_episode():
    a, b = run(make("real"), CMDS), run(make("real"), CMDS)
    assert_same_episode(a, b)
    c = run(make("real"), CMDS, seed=4)
    assert not np.array_equal(a["obs"][5]["scan"], c["obs"][5]["scan"])


# --------------------------------------------------------------------------- each preset


def hits(frames: np.ndarray) -> np.ndarray:
    return frames < R_MAX


def test_range_bias_adds_to_every_return(base):
    pert = run(make("range_bias"), CMDS)
    for fp, fb in zip(pert["scans"], base["scans"], strict=True):
        h = hits(fb)
        assert h.mean() > 0.5 and (~h).sum() > 50
        want = np.clip(fb.astype(np.float64) + 0.05, 0.1, R_MAX).astype(np.float32)
        np.testing.assert_array_equal(fp[h], want[h])
        np.testing.assert_array_equal(fp[~h], fb[~h])  # no return stays no return
    np.testing.assert_array_equal(pert["obs"][-1]["goal"], base["obs"][-1]["goal"])


def test_range_noise_has_its_std_on_returns_only(base):
    pert = run(make("range_noise"), CMDS)
    fp, fb = np.concatenate(pert["scans"]), np.concatenate(base["scans"])
    h = hits(fb) & (fb < R_MAX - 0.2) & (fb > 0.3)  # away from the clipping bounds
    d = fp[h].astype(np.float64) - fb[h]
    assert h.sum() > 50_000
    assert abs(d.mean()) < 1e-3 and d.std() == pytest.approx(0.03, rel=0.03)
    np.testing.assert_array_equal(fp[~hits(fb)], fb[~hits(fb)])


def test_dropout_drops_its_fraction_of_beams(base):
    pert = run(make("dropout"), CMDS)
    fp, fb = np.concatenate(pert["scans"]), np.concatenate(base["scans"])
    h = hits(fb)
    frac = np.mean(fp[h] == R_MAX)
    n = h.sum()
    assert abs(frac - 0.05) < 4 * math.sqrt(0.05 * 0.95 / n)
    np.testing.assert_array_equal(fp[h & (fp < R_MAX)], fb[h & (fp < R_MAX)])  # others untouched


def test_scan_latency_shows_frames_two_frames_late(base):
    pert = run(make("scan_latency"), CMDS)
    seq = np.concatenate(base["scans"])  # every frame in order: 2 per step
    for t, fp in enumerate(pert["scans"]):
        if t == 0:  # before the load the first frame is repeated
            np.testing.assert_array_equal(fp, np.stack([seq[0], seq[0]]))
        else:
            np.testing.assert_array_equal(fp, seq[2 * t - 2 : 2 * t])
    # The policy's history is the unperturbed history one step late.
    np.testing.assert_array_equal(pert["obs"][10]["scan"][-2:], base["obs"][9]["scan"][-2:])
    np.testing.assert_array_equal(
        pert["obs"][10]["goal"], base["obs"][10]["goal"]
    )  # odometry is not late


def test_odom_drift_moves_the_odometry_by_its_rates():
    env = make("odom_drift")
    obs0, _ = env.reset(seed=1, options={"scene": ROOM})
    for _ in range(20):  # stand still for 1.0 s
        obs, *_ = env.step(np.zeros(2, np.float32))
    pose, twist = env.world.odometry()
    true = env.state.pose
    assert math.remainder(pose[2] - true[2], 2 * math.pi) == pytest.approx(0.01 * 1.0, abs=1e-12)
    assert math.dist(pose[:2], true[:2]) == pytest.approx(0.01 * 1.0, abs=1e-12)
    np.testing.assert_allclose(twist, [0.0, 0.01], atol=1e-15)
    # The goal feature is computed from the odometry pose: the bearing turned by -0.01 rad
    # (plus the parallax of the 1 cm position error at 4 m, < 0.0025 rad).
    d_bearing = float(obs["goal"][1] - obs0["goal"][1])
    assert d_bearing == pytest.approx(-0.01, abs=0.003)
    # The calibration uses the odometry headings: over the 40 frames (0.025 .. 1.0 s) they
    # drift by 0.01 rad/s x 0.975 s.
    heads = env._history.headings()
    assert heads[-1] - heads[0] == pytest.approx(0.01 * 39 * 0.025, abs=1e-12)


def test_odom_scale_error_scales_the_distance():
    env = make(PerturbConfig(odom_scale_error=0.05))
    env.reset(seed=1, options={"scene": ROOM})
    start = env.state.pose.copy()
    for _ in range(20):
        env.step(np.array([0.8, 0.0], np.float32))
    pose, twist = env.world.odometry()
    true = env.state.pose
    assert math.dist(pose[:2], start[:2]) == pytest.approx(
        1.05 * math.dist(true[:2], start[:2]), rel=1e-12
    )
    assert pose[2] == pytest.approx(true[2], abs=1e-12)
    assert twist[0] == pytest.approx(1.05 * env.state.velocity[0], rel=1e-12)


class Recorder:
    """A World that records the commands it executes."""

    def __init__(self, world: World) -> None:
        self.w, self.cmds = world, []

    def step(self, cmd):
        self.cmds.append(np.array(cmd, dtype=np.float64))
        return self.w.step(cmd)

    def __getattr__(self, name):
        return getattr(self.w, name)


def wrapped(
    cfg: PerturbConfig, seed: int = 7
) -> tuple[PerturbedBackend, Recorder, np.random.Generator]:
    rec = Recorder(World())
    pb = PerturbedBackend(rec, cfg, LaserConfig())
    pb.load(ROOM, np.random.default_rng(seed))
    child = spawn(np.random.default_rng(seed), 1)[0]  # the wrapper's rng, reproduced
    return pb, rec, child


def test_actuation_noise_adds_its_std_to_each_command():
    pb, rec, child = wrapped(PERTURBATIONS["actuation_noise"])
    for a in CMDS[:10]:
        pb.step(a)
    for a, got in zip(CMDS[:10], rec.cmds, strict=True):
        n = child.standard_normal(2)
        np.testing.assert_allclose(got, a.astype(np.float64) + [0.1 * n[0], 0.3 * n[1]], atol=1e-15)


def test_actuation_delay_executes_commands_two_steps_late():
    pb, rec, _ = wrapped(PERTURBATIONS["actuation_delay"])
    for a in CMDS[:8]:
        pb.step(a)
    got = np.array(rec.cmds)
    np.testing.assert_array_equal(got[:2], 0.0)
    np.testing.assert_array_equal(got[2:], CMDS[:6].astype(np.float64))


def test_radius_grows_the_footprint(base):
    env = make("radius")
    pert = run(env, CMDS)
    for sp, sb in zip(pert["states"], base["states"], strict=True):
        assert sp.robot_radius == pytest.approx(RADIUS + 0.05, abs=1e-12)
        assert sp.nearest_obstacle_m == pytest.approx(sb.nearest_obstacle_m - 0.05, abs=1e-9)
    # Switching the perturbation off restores the robot (at the next reset).
    env.set_perturb(None)
    assert isinstance(env.world, PerturbedBackend)  # not before the reset
    env.reset(seed=3, options={"scene": ROOM})
    assert not isinstance(env.world, PerturbedBackend)
    assert env.state.robot_radius == RADIUS and env.world.robot.radius_m == RADIUS


def test_training_randomisation_draws_each_episode_within_its_ranges():
    env = make("train_dr")
    cfg = PERTURBATIONS["train_dr"]
    assert cfg.randomised
    drawn = []
    for seed in range(6):
        env.reset(seed=seed, options={"scene": ROOM})
        ep = env.world.episode
        assert not ep.randomised
        for f in fields(cfg):
            rng_ = getattr(cfg, f.name)
            lo, hi = rng_ if isinstance(rng_, tuple) else (rng_, rng_)
            assert lo <= getattr(ep, f.name) <= hi
        assert env.state.robot_radius == pytest.approx(RADIUS + ep.robot_radius_delta_m)
        drawn.append(ep)
    assert len({d.range_bias_m for d in drawn}) == 6  # a fresh draw per episode
    env.reset(seed=2, options={"scene": ROOM})
    assert env.world.episode == drawn[2]  # ... from the episode's seed


def test_every_preset_is_active_except_none():
    for name, cfg in PERTURBATIONS.items():
        assert cfg.active == (name != "none"), name
        assert parse_perturb(name) == cfg
        assert parse_perturb(cfg.label()) == cfg


# --------------------------------------------------------------------------- parsing


def test_parse_perturb():
    assert parse_perturb("range_bias_m=0.1, cmd_delay_steps=3") == PerturbConfig(
        range_bias_m=0.1, cmd_delay_steps=3
    )
    p = parse_perturb("real,cmd_delay_steps=0,scan_latency_frames=0:3")
    assert p.cmd_delay_steps == 0 and p.scan_latency_frames == (0, 3)
    assert p.range_noise_std_m == 0.02
    assert isinstance(parse_perturb("cmd_delay_steps=2").cmd_delay_steps, int)
    assert parse_perturb("range_bias_m=0.1:0.1").range_bias_m == 0.1  # a point range
    with pytest.raises(ValueError, match="presets: none, range_noise"):
        parse_perturb("windy")
    with pytest.raises(ValueError, match="unknown perturbation key 'wind'"):
        parse_perturb("wind=3")
    with pytest.raises(ValueError, match="not a number"):
        parse_perturb("range_bias_m=lots")
    with pytest.raises(ValueError, match="integer"):
        parse_perturb("cmd_delay_steps=1.5")
    with pytest.raises(ValueError, match="dropout_prob"):
        PerturbConfig(dropout_prob=1.5)
    with pytest.raises(ValueError, match=">= 0"):
        PerturbConfig(range_noise_std_m=-0.1)
    with pytest.raises(ValueError, match="lo > hi"):
        PerturbConfig(range_bias_m=(0.1, -0.1))


def test_dict_round_trip():
    cfg = PERTURBATIONS["train_dr"]
    assert PerturbConfig.from_dict(cfg.to_dict()) == cfg
    assert as_perturb_config(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown perturbation key 'x'"):
        PerturbConfig.from_dict({"x": 1})
    with pytest.raises(ValueError, match="perturb must be"):
        as_perturb_config(3.0)
