"""The episode runner: one (scene, policy, backend) -> ``EpisodeRecord`` -> ``EpisodeResult``.

An episode is a pure function of its task: the scene comes from the pure generator
(``ssw.scenarios.generate(name, seed, cfg)``), the env is reset with ``seed = scene seed`` (so
the laser noise is the same every time) and the policy is a fresh copy of a prototype built once
per process. That is what makes a run with any number of workers, local or on Ray, give exactly
the serial results.

Policies see the env's observation (``scan``, ``goal``) and ``raw_scan`` from ``info``; only a
policy with ``privileged = True`` (CADRL) also gets ``state``, the backend's ``WorldState``. A
command is checked (shape (2,), finite) and clipped to the robot's limits before the env
(``action_mode="vw"``) sees it.

Perturbations (``ssw.eval.conditions``): a task's condition edits its scene (``ped_speed``) and
installs its ``PerturbConfig`` in the env (``NavEnv.set_perturb``) before the reset, every
episode (the env is cached per process, so a clean episode after a perturbed one is clean).
The policy then sees the perturbed frames, odometry-based goal feature and ``raw_scan``, and its
commands are perturbed on the way to the robot; the records (states, metrics) are the true
world's. A privileged policy's ``state`` is the truth too (it is a privileged baseline).
"""

from __future__ import annotations

import copy
import logging
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssw.envs.perturb import PerturbConfig, as_perturb_config
from ssw.eval.conditions import NONE, Condition
from ssw.eval.records import EpisodeResult, Trajectory, robot_path
from ssw.eval.suites import EpisodeSpec
from ssw.metrics import episode_metrics
from ssw.scene import Scene
from ssw.types import EpisodeRecord, Outcome

log = logging.getLogger(__name__)

#: Scenario generator -> gymnasium id (ssw.envs).
ENV_IDS = {
    "empty": "ssw/Empty-v0",
    "mapless": "ssw/Mapless-v0",
    "crowd": "ssw/Crowd-v0",
    "combined": "ssw/Combined-v0",
    "train": "ssw/Train-v0",
}
BACKENDS = ("2d", "bullet")
#: What a task keeps besides the metrics: the path only, a trajectory for plots, or one for video.
KEEP = ("path", "trajectory", "video")
#: Pedestrian sampling of kept trajectories [steps]: 0.2 s for plots, 0.1 s for videos.
PED_STRIDE = {"trajectory": 4, "video": 2}


@dataclass(frozen=True)
class EpisodeTask:
    """Everything a worker needs to run one episode (picklable)."""

    spec: EpisodeSpec
    method: str  # policy name or checkpoint path
    backend: str = "2d"
    condition: Condition = NONE
    keep: str = "path"
    scenario: str = ""  # labels carried into the result (plots)
    size: int = 0

    @property
    def key(self) -> tuple[str, str, int, str, str, str]:
        s = self.spec
        return (s.suite, s.group, s.index, self.method, self.backend, self.condition.name)

    @property
    def label(self) -> str:
        s = self.spec
        pert = f" under {self.condition.name}" if self.condition.active else ""
        return f"{s.suite}/{s.group}#{s.index} (seed {s.seed}) {self.method} [{self.backend}]{pert}"


# --------------------------------------------------------------------------- per-process caches

_ENVS: dict[tuple[str, str], Any] = {}
_POLICIES: dict[str, Any] = {}


def make_env(generator: str, backend: str = "2d") -> Any:
    """A gymnasium env for ``generator``'s scenes in ``backend`` (direct (v, omega) actions)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    import gymnasium as gym

    import ssw.envs  # noqa: F401  (registers the ids)

    env_id = ENV_IDS.get(generator)
    if env_id is None:
        raise ValueError(f"no env for scenario {generator!r}; valid: {', '.join(ENV_IDS)}")
    return gym.make(
        env_id,
        action_mode="vw",
        reward="social",
        backend=backend,
        split="test",
        disable_env_checker=True,
    )


def _env(generator: str, backend: str) -> Any:
    key = (generator, backend)
    if key not in _ENVS:
        _ENVS[key] = make_env(generator, backend)
    return _ENVS[key]


def _policy_prototype(method: str) -> Any:
    if method not in _POLICIES:
        from ssw.policies import make_policy

        _POLICIES[method] = make_policy(method)
    return _POLICIES[method]


def fresh_policy(method: str) -> Any:
    """A copy of the process's prototype of ``method``: no state leaks between episodes."""
    return copy.deepcopy(_policy_prototype(method))


def close_cached() -> None:
    """Close the cached envs and forget the cached policies of this process."""
    for env in _ENVS.values():
        try:
            env.close()
        except Exception:  # pragma: no cover - best effort on shutdown
            log.debug("env close failed", exc_info=True)
    _ENVS.clear()
    _POLICIES.clear()


def pin_threads() -> int | None:
    """One intra-op thread for torch (identical float reductions in every process).

    Returns the previous thread count, or None when torch is not loaded.
    """
    torch = sys.modules.get("torch")
    if torch is None:
        return None
    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    return prev


# --------------------------------------------------------------------------- one episode


def _robot_limits(env: Any) -> tuple[float, float]:
    robot = getattr(env.unwrapped, "robot", None)
    if robot is None:
        from ssw.robot import jackal

        robot = jackal()
    return float(robot.max_v), float(robot.max_w)


def run_episode(
    env: Any,
    policy: Any,
    scene: Scene,
    method: str = "",
    backend: str = "2d",
    perturb: PerturbConfig | str | None = None,
) -> EpisodeRecord:
    """Run ``policy`` on ``scene`` in ``env`` until the episode ends; return the full record.

    ``perturb`` (a PerturbConfig, preset / key=value text or None = none) is installed in the
    env before the reset, also when it is none (the env may be reused).
    """
    u = env.unwrapped
    if hasattr(u, "set_perturb"):
        u.set_perturb(as_perturb_config(perturb))
    elif perturb is not None and as_perturb_config(perturb).active:
        raise ValueError(f"env {type(u).__name__} cannot be perturbed (no set_perturb)")
    obs, info = env.reset(seed=int(scene.seed), options={"scene": scene})
    world = u.world
    robot = getattr(u, "robot", None)
    max_v, max_w = _robot_limits(env)
    policy.reset({"scene": scene, "robot": robot, "dt": scene.dt})
    privileged = bool(getattr(policy, "privileged", False))
    states = [world.state()]
    cmds: list[np.ndarray] = []
    terms: dict[str, list[float]] = {"r_ego": [], "r_social": [], "r_goal": []}
    social: list[int] = []
    ego_flags: list[bool] = []
    outcome = Outcome.RUNNING
    max_steps = int(math.ceil(scene.time_limit_s / scene.dt)) + 10
    for _ in range(max_steps):
        raw = info.get("raw_scan")
        if raw is None:
            raw = world.scans()[-1]
        pobs: dict[str, Any] = {"scan": obs["scan"], "goal": obs["goal"], "raw_scan": raw}
        if privileged:
            pobs["state"] = world.state()
        cmd = np.asarray(policy.act(pobs), dtype=np.float64)
        if cmd.shape != (2,) or not np.all(np.isfinite(cmd)):
            raise ValueError(f"policy {method!r} returned {cmd!r}; expected finite (v, omega)")
        cmd = np.array([np.clip(cmd[0], -max_v, max_v), np.clip(cmd[1], -max_w, max_w)])
        obs, _, terminated, truncated, info = env.step(cmd)
        cmds.append(cmd)
        states.append(world.state())
        for k in terms:
            terms[k].append(float(info.get(k, math.nan)))
        social.append(int(info.get("social_violations", 0)))
        ego_flags.append(bool(info.get("ego_violation", False)))
        if terminated or truncated:
            outcome = Outcome(info["outcome"])
            break
    else:
        raise RuntimeError(
            f"episode of scene seed {scene.seed} did not end within {max_steps} steps "
            f"(time limit {scene.time_limit_s} s)"
        )
    return EpisodeRecord(
        scene=scene,
        method=method,
        states=states,
        commands=np.array(cmds, dtype=np.float64).reshape(-1, 2),
        outcome=outcome,
        reward_terms={k: np.array(v) for k, v in terms.items()},
        social_violations=np.array(social, dtype=np.int64),
        backend=backend,
        extra={"ego_violation": np.array(ego_flags, dtype=bool)},
    )


def task_scene(task: EpisodeTask) -> Scene:
    """The scene of a task, from the pure generator, with its condition's scene edits."""
    from ssw.scenarios import generate

    s = task.spec
    return task.condition.apply_to_scene(generate(s.generator, s.seed, s.cfg_dict()))


def run_task(task: EpisodeTask) -> EpisodeResult:
    """Run one task in this process (envs and policy prototypes cached per process)."""
    t0 = time.perf_counter()
    try:
        scene = task_scene(task)
        env = _env(task.spec.generator, task.backend)
        record = run_episode(
            env, fresh_policy(task.method), scene, task.method, task.backend, task.condition.perturb
        )
        return result_from_record(task, record, time.perf_counter() - t0)
    except Exception as e:
        raise RuntimeError(f"{task.label}: {type(e).__name__}: {e}") from e


def result_from_record(
    task: EpisodeTask, record: EpisodeRecord, wall_s: float = 0.0
) -> EpisodeResult:
    s = task.spec
    traj = None
    scene_d = None
    if task.keep in PED_STRIDE:
        traj = Trajectory.from_record(record, PED_STRIDE[task.keep])
        scene_d = record.scene.to_dict()
    extra: dict[str, Any] = {"scenario": task.scenario, "size": task.size, "keep": task.keep}
    return EpisodeResult(
        suite=s.suite,
        group=s.group,
        index=s.index,
        seed=s.seed,
        generator=s.generator,
        method=task.method,
        backend=task.backend,
        metrics=episode_metrics(record),
        path=robot_path(record),
        trajectory=traj,
        scene=scene_d,
        extra=extra,
        cfg=s.cfg_dict(),
        condition=task.condition.to_dict() if task.condition != NONE else None,
        wall_s=wall_s,
    )


def task_of(result: EpisodeResult, keep: str = "path") -> EpisodeTask:
    """The task that produced a stored result (to replay it, e.g. for a video)."""
    spec = EpisodeSpec(
        result.suite,
        result.group,
        result.index,
        result.generator,
        tuple(sorted(result.cfg.items())),
        result.seed,
    )
    cond = Condition.from_dict(result.condition, "record") if result.condition else NONE
    return EpisodeTask(
        spec,
        result.method,
        result.backend,
        cond,
        keep,
        str(result.extra.get("scenario", "")),
        int(result.extra.get("size", 0)),
    )


def replay(result: EpisodeResult) -> EpisodeRecord:
    """Run a stored episode again and return its full record (every state)."""
    task = task_of(result)
    scene = task_scene(task)
    env = _env(task.spec.generator, task.backend)
    return run_episode(
        env, fresh_policy(task.method), scene, task.method, task.backend, task.condition.perturb
    )
