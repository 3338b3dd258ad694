"""The gymnasium navigation env: a Backend (2D sim or PyBullet) + the paper's task (ssw.task).

One env step = one control step of ``scene.dt`` (0.05 s) with its two laser frames. The
observation is the paper's Dict{"scan": (40, B) calibrated, min-pooled frames [m],
"goal": (distance [m], bearing [rad], v [m/s], omega [rad/s])}; the reward is R_e + R_g
(``reward="ego"``) or R_e + R_s + R_g (``reward="social"``), each term in ``info`` every step.
Collision and reaching the goal terminate; the scene's time limit truncates.

Scenes: ``reset(seed=...)`` seeds ``np_random`` as gymnasium intends; each reset then draws a
scene seed from the ``split``'s range (ssw.seeding) with it and generates that scene, unless
``options`` gives ``{"scene": Scene}`` (replayed as is) or ``{"scene_seed": int}``. The backend's
randomness (laser noise) comes from a child of ``np_random``'s SeedSequence (one per reset), so
one seed gives one identical episode.

Perturbations (``perturb=``, ``set_perturb``; ``ssw.envs.perturb``): sensor noise, latency,
odometry drift, actuation noise and delay, robot radius, fixed or drawn per episode. When
active, ``world`` is a ``PerturbedBackend`` around the backend: the observation is built from
its perturbed frames and odometry, while rewards and outcomes use the true ``WorldState``. The
zero (default) perturbation leaves the env exactly as without it.
"""

from __future__ import annotations

import importlib
import logging
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ssw import scenarios
from ssw.envs.perturb import PerturbConfig, PerturbedBackend, as_perturb_config
from ssw.robot import RobotModel, jackal
from ssw.scene import Scene
from ssw.seeding import SPLIT_OFFSETS, SPLIT_SIZE, spawn, split_seed
from ssw.task.action import ACTION_MODES, action_bounds, action_to_cmd
from ssw.task.observation import N_FRAMES, MotionHistory, goal_feature, observation_space
from ssw.task.outcome import episode_outcome
from ssw.task.reward import REWARD_MODES, RewardConfig, compute_reward
from ssw.types import Outcome, WorldState

log = logging.getLogger(__name__)

BACKENDS = ("2d", "bullet")
RESET_OPTIONS = ("scene", "scene_seed")


class BackendUnavailableError(ImportError):
    """The requested backend cannot be imported (e.g. ``ssw.bullet`` is not installed)."""


def make_world(
    backend: str,
    robot: RobotModel,
    laser: Any,
    orca: Any = None,
    world_kwargs: dict[str, Any] | None = None,
) -> Any:
    """Build the Backend: ``ssw.sim2d.World`` or, lazily, ``ssw.bullet.World``.

    Both are constructed as ``World(robot=..., laser=..., orca=..., **world_kwargs)``.
    """
    kw = dict(world_kwargs or {})
    if backend == "2d":
        from ssw.sim2d import World

        return World(robot=robot, laser=laser, orca=orca, **kw)
    if backend == "bullet":
        try:
            mod = importlib.import_module("ssw.bullet")
        except ImportError as e:
            raise BackendUnavailableError(
                f"backend='bullet' needs ssw.bullet (the PyBullet world) and pybullet, "
                f"which could not be imported: {e}"
            ) from e
        world_cls = getattr(mod, "World", None)
        if world_cls is None:
            raise BackendUnavailableError("backend='bullet': ssw.bullet has no World class")
        return world_cls(robot=robot, laser=laser, orca=orca, **kw)
    raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")


class NavEnv(gym.Env):
    """Laser-only navigation toward a goal among obstacles and pedestrians (the paper's task).

    Args:
        generator: scenario generator name (``ssw.scenarios.names()``); the registered ids
            bind it (``ssw/Train-v0`` -> "train").
        reward: "ego" (R_e + R_g) or "social" (R_e + R_s + R_g).
        action_mode: "paper" (a in [-1.5, 1.5]^2 -> v = |a|, omega = atan2) or "vw"
            ((v, omega) in [-max_v, max_v] x [-max_w, max_w]).
        generator_cfg: the generator's config (its dataclass, or a dict of its fields).
        n_beams: pooled beams per frame of the "scan" observation (1081 raw -> 216).
        split: seed split the scenes are drawn from ("train", "val", "test").
        backend: "2d" (ssw.sim2d) or "bullet" (ssw.bullet, imported only when asked for).
        render_mode: None or "rgb_array".
        robot: the robot model (default: the Jackal from its URDF).
        laser: the laser config (default: ``ssw.sim2d.LaserConfig()``).
        orca: crowd parameters handed to the backend (default: the backend's).
        reward_cfg: reward constants (default: the paper's).
        n_frames: frames in the motion history (40 = 1 s at 40 Hz).
        world_kwargs: extra keyword arguments for the backend's World.
        render_size: (width, height) of rendered frames [px].
        perturb: perturbations / domain randomisation (``ssw.envs.perturb``): a
            PerturbConfig, a preset name or "key=value,..." text, a dict, or None (none).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        generator: str = "train",
        reward: str = "social",
        action_mode: str = "paper",
        generator_cfg: Any = None,
        n_beams: int = 216,
        split: str = "train",
        backend: str = "2d",
        render_mode: str | None = None,
        robot: RobotModel | None = None,
        laser: Any = None,
        orca: Any = None,
        reward_cfg: RewardConfig | None = None,
        n_frames: int = N_FRAMES,
        world_kwargs: dict[str, Any] | None = None,
        render_size: tuple[int, int] = (480, 480),
        perturb: PerturbConfig | str | dict | None = None,
    ) -> None:
        if generator not in scenarios.names():
            raise ValueError(
                f"unknown generator {generator!r}; valid: {', '.join(scenarios.names())}"
            )
        if reward not in REWARD_MODES:
            raise ValueError(f"unknown reward {reward!r}; valid: {', '.join(REWARD_MODES)}")
        if action_mode not in ACTION_MODES:
            raise ValueError(
                f"unknown action_mode {action_mode!r}; valid: {', '.join(ACTION_MODES)}"
            )
        if split not in SPLIT_OFFSETS:
            raise ValueError(f"unknown split {split!r}; valid: {', '.join(SPLIT_OFFSETS)}")
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: None, 'rgb_array'")
        if laser is None:
            from ssw.sim2d import LaserConfig

            laser = LaserConfig()
        if not 1 <= n_beams <= laser.n_beams:
            raise ValueError(f"n_beams must be in [1, {laser.n_beams}], got {n_beams}")

        self.generator = generator
        self.reward_mode = reward
        self.action_mode = action_mode
        self.generator_cfg = _resolve_generator_cfg(generator, generator_cfg)
        self.split = split
        self.backend = backend
        self.render_mode = render_mode
        self.robot = robot if robot is not None else jackal()
        self.laser = laser
        self.reward_cfg = reward_cfg if reward_cfg is not None else RewardConfig()
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.world = make_world(backend, self.robot, laser, orca, world_kwargs)
        self.perturb = PerturbConfig()
        self._pending_perturb: PerturbConfig | None = None
        self._apply_perturb(as_perturb_config(perturb))

        self._history = MotionHistory(n_frames, n_beams, laser.fov_rad, laser.range_max)
        self.observation_space = observation_space(
            n_frames, n_beams, laser.range_max, self.robot.max_v, self.robot.max_w
        )
        lo, hi = action_bounds(action_mode, self.robot)
        self.action_space = spaces.Box(lo, hi, dtype=np.float32)

        self.scene: Scene | None = None
        self.state: WorldState | None = None  # the last WorldState
        self.outcome: Outcome = Outcome.RUNNING
        self._raw_scan: np.ndarray | None = None
        self._scan_pose: np.ndarray | None = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if self._pending_perturb is not None:
            self._apply_perturb(self._pending_perturb)
        # Both draws happen on every reset, so reset(seed=s, options={"scene": S}) with S the
        # scene that seed s draws replays the episode of reset(seed=s) exactly (same noise).
        index = int(self.np_random.integers(SPLIT_SIZE))
        world_rng = spawn(self.np_random, 1)[0]
        scene = self._pick_scene(options or {}, index)
        self.scene = scene
        self.state = self.world.load(scene, world_rng)
        self._goal = scene.robot.goal
        self._start_distance = math.dist(scene.robot.start[:2], scene.robot.goal)
        scans, poses = self.world.scans(), self.world.scan_poses()
        self._history.reset(scans, poses)
        self._raw_scan, self._scan_pose = scans[-1], poses[-1]
        self.outcome = Outcome.RUNNING
        info = {
            "raw_scan": self._raw_scan,
            "outcome": self.outcome.value,
            "scene_seed": scene.seed,
            "t": self.state.t,
        }
        return self._observation(), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.scene is None:
            raise RuntimeError("NavEnv.step called before reset()")
        if self.outcome is not Outcome.RUNNING:
            raise RuntimeError(f"the episode is over ({self.outcome.value}); call reset()")
        cmd = action_to_cmd(action, self.action_mode, self.robot)
        state = self.world.step(cmd)
        self.state = state
        scans, poses = self.world.scans(), self.world.scan_poses()
        self._history.push(scans, poses)
        self._raw_scan, self._scan_pose = scans[-1], poses[-1]
        scene = self.scene
        terms = compute_reward(
            state,
            self._goal,
            self._start_distance,
            scene.goal_tolerance_m,
            self.reward_mode,
            self.reward_cfg,
        )
        self.outcome = episode_outcome(
            state, self._goal, scene.goal_tolerance_m, scene.time_limit_s
        )
        info = {
            "raw_scan": self._raw_scan,
            "r_ego": terms.ego,
            "r_social": terms.social,
            "r_goal": terms.goal,
            "social_violations": terms.social_violations,
            "ego_violation": terms.ego_violation,
            "outcome": self.outcome.value,
            "scene_seed": scene.seed,
            "t": state.t,
        }
        return (
            self._observation(),
            float(terms.total),
            self.outcome.terminated,
            self.outcome.truncated,
            info,
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.scene is None or self.state is None:
            raise RuntimeError("NavEnv.render called before reset()")
        from ssw.envs.render import render_frame

        mx, my, _ = self.robot.laser_xyz
        return render_frame(
            self.scene,
            self.state,
            self._raw_scan,
            self._scan_pose,
            self.laser,
            (mx, my, self.robot.laser_yaw),
            self.reward_cfg,
            self.render_size,
        )

    def close(self) -> None:
        self.world.close()
        super().close()

    def set_perturb(self, perturb: PerturbConfig | str | dict | None) -> None:
        """Perturbations (``ssw.envs.perturb``) for the episodes from the next ``reset`` on."""
        self._pending_perturb = as_perturb_config(perturb)

    # ------------------------------------------------------------------ internals
    def _pick_scene(self, options: dict[str, Any], index: int) -> Scene:
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown reset option {unknown[0]!r}; valid: {', '.join(RESET_OPTIONS)}"
            )
        if "scene" in options and "scene_seed" in options:
            raise ValueError("reset options: give either 'scene' or 'scene_seed', not both")
        if "scene" in options:
            scene = options["scene"]
            if not isinstance(scene, Scene):
                raise ValueError(
                    f"reset option 'scene' must be a Scene, got {type(scene).__name__}"
                )
            return scene
        if "scene_seed" in options:
            seed = options["scene_seed"]
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
                raise ValueError(f"reset option 'scene_seed' must be an integer >= 0, got {seed!r}")
            return scenarios.generate(self.generator, int(seed), self.generator_cfg)
        return scenarios.generate(self.generator, split_seed(self.split, index), self.generator_cfg)

    def _apply_perturb(self, cfg: PerturbConfig) -> None:
        base = self.world.unwrap() if isinstance(self.world, PerturbedBackend) else self.world
        self.world = PerturbedBackend(base, cfg, self.laser) if cfg.active else base
        self.perturb = cfg
        self._pending_perturb = None

    def _observation(self) -> dict[str, np.ndarray]:
        st = self.state
        if isinstance(self.world, PerturbedBackend):  # the robot knows only its odometry
            pose, vel = self.world.odometry()
        else:
            pose, vel = st.pose, st.velocity
        goal = goal_feature(pose, vel, self._goal, self.robot.max_v, self.robot.max_w)
        return {"scan": self._history.feature(), "goal": goal}


def _resolve_generator_cfg(generator: str, cfg: Any) -> Any:
    """The generator's config dataclass from a dataclass, a dict of its fields or None."""
    return scenarios.resolve_config(generator, cfg, source="generator_cfg")
