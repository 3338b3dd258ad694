"""Perturbations and domain randomisation of the robot's senses and actuation (sim-to-real).

A ``PerturbConfig`` says how the robot's view of the world and its commands differ from the
simulator's ideal ones. ``PerturbedBackend`` applies it around any ``ssw.types.Backend`` (the
2D sim or PyBullet, so a perturbation means the same in both), and ``NavEnv(perturb=...)`` /
``NavEnv.set_perturb(...)`` installs it, for training and for evaluation alike.

What each field does (every default is zero: the unperturbed env, bit for bit):

- ``range_noise_std_m``: extra Gaussian noise [m] on every return (a beam below range_max);
- ``range_bias_m``: added to every return [m] (a miscalibrated or different scanner);
  noisy and biased returns are clipped to [range_min, range_max] as the sensor's are;
- ``dropout_prob``: extra probability that a beam reads range_max (dark / glancing surfaces);
- ``scan_latency_frames``: the policy sees frames this many laser frames (25 ms each) late,
  each still paired with the pose it was taken at (as ``ssw.deploy.PolicyRunner`` pairs a
  stamped scan with the odometry at its stamp);
- ``odom_heading_drift_rad_s``, ``odom_scale_error``, ``odom_position_drift_m_s``: the
  robot's odometry, dead-reckoned frame by frame from the true motion with a heading rate bias
  [rad/s] (a gyro bias), a distance scale error (odometry distance = (1 + e) x true) and a
  position drift [m/s] in a direction drawn per episode. The odometry pose replaces the true
  pose where the robot can only know its odometry: the goal feature (distance, bearing to the
  goal given in the odometry frame; the twist (v (1 + e), omega + heading drift)) and the
  headings of the history calibration (``scan_poses()``);
- ``cmd_noise_v_m_s``, ``cmd_noise_w_rad_s``: Gaussian noise added to each command before
  the robot executes it (the backend then applies its limits);
- ``cmd_delay_steps``: a command is executed this many control steps (50 ms) late (zero
  commands first);
- ``robot_radius_delta_m``: added to the robot's collision radius r_i (a payload or a bumper;
  the reward's ego zone grows with it, since it reads ``WorldState.robot_radius``).

Domain randomisation: any field may be a ``(lo, hi)`` pair instead of a number; each episode
then draws its value uniformly from [lo, hi] (integers: inclusive). ``PERTURBATIONS`` holds
named presets; ``parse_perturb`` reads "preset", "key=value,..." and "key=lo:hi" text.

Randomness comes only from the rng the backend is loaded with (the env's seeded per-episode
child of ``np_random``): the wrapper takes one child of it (``ssw.seeding.spawn``, which leaves
the parent's stream untouched, so the inner backend's noise is identical with and without the
perturbation). Draw order, fixed whatever the values: at load, the ranged fields in field order,
then the drift direction (if ``odom_position_drift_m_s`` != 0); per frame set, F x n normals
(range noise), then F x n uniforms (dropout); per step, 2 normals (command noise).

``WorldState`` (``state()`` and what ``step`` returns) stays the truth: rewards, collisions,
outcomes and metrics are computed from the real world, not from what the robot believes.
numpy only (``import ssw.envs`` must not pull torch).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ssw.seeding import spawn
from ssw.types import WorldState

Number = float | int
Value = float | int | tuple[float, float]

#: Fields whose values are integers (drawn inclusively when ranged).
_INT_FIELDS = ("scan_latency_frames", "cmd_delay_steps")
#: Fields that must be >= 0 (signed fields may be negative: bias, drift, scale, radius).
_NONNEG_FIELDS = (
    "range_noise_std_m",
    "dropout_prob",
    "scan_latency_frames",
    "odom_position_drift_m_s",
    "cmd_noise_v_m_s",
    "cmd_noise_w_rad_s",
    "cmd_delay_steps",
)


@dataclass(frozen=True)
class PerturbConfig:
    """Perturbations of the robot's senses and actuation (module doc); zero = none."""

    range_noise_std_m: Value = 0.0
    """Std of extra Gaussian range noise on returns [m]."""
    range_bias_m: Value = 0.0
    """Bias added to every return [m]."""
    dropout_prob: Value = 0.0
    """Extra probability that a beam reads range_max."""
    scan_latency_frames: Value = 0
    """Scan latency [laser frames of dt / frames_per_step = 25 ms]."""
    odom_heading_drift_rad_s: Value = 0.0
    """Odometry heading rate bias [rad/s]."""
    odom_scale_error: Value = 0.0
    """Odometry distance scale error: odometry distance = (1 + e) x true distance."""
    odom_position_drift_m_s: Value = 0.0
    """Odometry position drift speed [m/s], in a direction drawn per episode."""
    cmd_noise_v_m_s: Value = 0.0
    """Std of Gaussian noise on the commanded speed [m/s]."""
    cmd_noise_w_rad_s: Value = 0.0
    """Std of Gaussian noise on the commanded turn rate [rad/s]."""
    cmd_delay_steps: Value = 0
    """Actuation delay [control steps of dt = 50 ms]."""
    robot_radius_delta_m: Value = 0.0
    """Added to the robot's collision radius r_i [m]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            is_int = f.name in _INT_FIELDS
            if isinstance(v, list | tuple):
                if len(v) != 2:
                    raise ValueError(f"perturb {f.name}: a range is (lo, hi), got {v!r}")
                lo, hi = (_number(f.name, x, is_int) for x in v)
                if lo > hi:
                    raise ValueError(f"perturb {f.name}: range lo > hi: {v!r}")
                v = lo if lo == hi else (lo, hi)
            else:
                v = _number(f.name, v, is_int)
            lo_v = v[0] if isinstance(v, tuple) else v
            hi_v = v[1] if isinstance(v, tuple) else v
            if f.name in _NONNEG_FIELDS and lo_v < 0:
                raise ValueError(f"perturb {f.name} must be >= 0, got {getattr(self, f.name)!r}")
            if f.name == "dropout_prob" and hi_v > 1.0:
                raise ValueError(f"perturb dropout_prob must be in [0, 1], got {hi_v}")
            if f.name == "odom_scale_error" and lo_v <= -1.0:
                raise ValueError(f"perturb odom_scale_error must be > -1, got {lo_v}")
            object.__setattr__(self, f.name, v)

    @property
    def active(self) -> bool:
        """False for the zero config (the env is then left unwrapped)."""
        return self != PerturbConfig()

    @property
    def randomised(self) -> bool:
        """True if any field is a (lo, hi) range drawn per episode."""
        return any(isinstance(getattr(self, f.name), tuple) for f in fields(self))

    def sample(self, rng: np.random.Generator) -> PerturbConfig:
        """This config with every (lo, hi) field drawn (uniform; integers inclusive), in field
        order; a config without ranges is returned as is and draws nothing."""
        if not self.randomised:
            return self
        kw: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                if f.name in _INT_FIELDS:
                    kw[f.name] = int(rng.integers(v[0], v[1], endpoint=True))
                else:
                    kw[f.name] = float(rng.uniform(v[0], v[1]))
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (ranges as [lo, hi] lists); ``from_dict`` reads it back."""
        return {
            f.name: list(v) if isinstance(v, tuple) else v
            for f in fields(self)
            for v in (getattr(self, f.name),)
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "perturb") -> PerturbConfig:
        """Strict: unknown keys raise ValueError naming the key and ``source``."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(
                f"{source}: unknown perturbation key {unknown[0]!r}; valid: {', '.join(sorted(names))}"
            )
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

    def label(self) -> str:
        """'none' or the non-zero fields as "key=value,..." (``parse_perturb`` reads it back)."""
        zero = PerturbConfig()
        parts = []
        for f in fields(self):
            v = getattr(self, f.name)
            if v != getattr(zero, f.name):
                parts.append(
                    f"{f.name}={v[0]:g}:{v[1]:g}" if isinstance(v, tuple) else f"{f.name}={v:g}"
                )
        return ",".join(parts) or "none"


def _number(name: str, v: Any, is_int: bool) -> Number:
    if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
        raise ValueError(f"perturb {name} must be a number or a (lo, hi) pair, got {v!r}")
    if not math.isfinite(float(v)):
        raise ValueError(f"perturb {name} must be finite, got {v!r}")
    if is_int:
        if float(v) != int(v):
            raise ValueError(f"perturb {name} must be an integer, got {v!r}")
        return int(v)
    return float(v)


#: Named presets: one perturbation each at a level a real Jackal meets (UST-10 / UTM-30LX
#: accuracy, wheel odometry on a skid steer, ROS transport delays), a combination ("real")
#: and the training-time domain randomisation ("train_dr").
PERTURBATIONS: dict[str, PerturbConfig] = {
    "none": PerturbConfig(),
    "range_noise": PerturbConfig(range_noise_std_m=0.03),
    "range_bias": PerturbConfig(range_bias_m=0.05),
    "dropout": PerturbConfig(dropout_prob=0.05),
    "scan_latency": PerturbConfig(scan_latency_frames=2),
    "odom_drift": PerturbConfig(
        odom_heading_drift_rad_s=0.01, odom_scale_error=0.05, odom_position_drift_m_s=0.01
    ),
    "actuation_noise": PerturbConfig(cmd_noise_v_m_s=0.1, cmd_noise_w_rad_s=0.3),
    "actuation_delay": PerturbConfig(cmd_delay_steps=2),
    "radius": PerturbConfig(robot_radius_delta_m=0.05),
    "real": PerturbConfig(
        range_noise_std_m=0.02,
        range_bias_m=0.02,
        dropout_prob=0.02,
        scan_latency_frames=1,
        odom_heading_drift_rad_s=0.005,
        odom_scale_error=0.02,
        cmd_noise_v_m_s=0.05,
        cmd_noise_w_rad_s=0.1,
        cmd_delay_steps=1,
    ),
    "train_dr": PerturbConfig(
        range_noise_std_m=(0.0, 0.03),
        range_bias_m=(-0.03, 0.03),
        dropout_prob=(0.0, 0.05),
        scan_latency_frames=(0, 2),
        odom_heading_drift_rad_s=(-0.01, 0.01),
        odom_scale_error=(-0.05, 0.05),
        cmd_noise_v_m_s=(0.0, 0.1),
        cmd_noise_w_rad_s=(0.0, 0.2),
        cmd_delay_steps=(0, 2),
        robot_radius_delta_m=(0.0, 0.05),
    ),
}


def parse_perturb(text: str | None) -> PerturbConfig:
    """A PerturbConfig from text: comma-separated preset names and ``key=value`` /
    ``key=lo:hi`` items, applied left to right ("real,cmd_delay_steps=0"). None, "" and
    "none" give the zero config. ValueError names a bad key, preset or value."""
    if text is None or not text.strip():
        return PerturbConfig()
    names = [f.name for f in fields(PerturbConfig)]
    kw: dict[str, Any] = {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        key, sep, val = item.partition("=")
        key = key.strip()
        if not sep:
            if key not in PERTURBATIONS:
                raise ValueError(
                    f"unknown perturbation preset {key!r}; presets: {', '.join(PERTURBATIONS)}; "
                    f"or key=value with keys: {', '.join(names)}"
                )
            preset = PERTURBATIONS[key]
            zero = PerturbConfig()
            for f in fields(PerturbConfig):
                if getattr(preset, f.name) != getattr(zero, f.name):
                    kw[f.name] = getattr(preset, f.name)
            continue
        if key not in names:
            raise ValueError(f"unknown perturbation key {key!r}; valid: {', '.join(names)}")
        lo, colon, hi = val.partition(":")
        try:
            kw[key] = (float(lo), float(hi)) if colon else float(val)
        except ValueError:
            raise ValueError(f"perturbation {key}: not a number or lo:hi range: {val!r}") from None
        if key in _INT_FIELDS:
            kw[key] = tuple(_intish(key, x) for x in kw[key]) if colon else _intish(key, kw[key])
    return PerturbConfig(**kw)


def _intish(key: str, x: float) -> int:
    if x != int(x):
        raise ValueError(f"perturbation {key} must be an integer, got {x:g}")
    return int(x)


def as_perturb_config(perturb: PerturbConfig | str | dict | None) -> PerturbConfig:
    """Accepts a PerturbConfig, preset / key=value text, a dict of fields, or None (zero)."""
    if perturb is None:
        return PerturbConfig()
    if isinstance(perturb, PerturbConfig):
        return perturb
    if isinstance(perturb, str):
        return parse_perturb(perturb)
    if isinstance(perturb, dict):
        return PerturbConfig.from_dict(perturb)
    raise ValueError(
        f"perturb must be a PerturbConfig, a string, a dict or None, got {type(perturb).__name__}"
    )


def _compose(pose: np.ndarray, dx: float, dy: float, dth: float) -> np.ndarray:
    """pose (x, y, theta) moved by (dx, dy) in its own frame and turned by dth."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array((pose[0] + c * dx - s * dy, pose[1] + s * dx + c * dy, pose[2] + dth))


class PerturbedBackend:
    """A Backend whose scans, scan poses and commands are perturbed per a PerturbConfig.

    ``scans()`` / ``scan_poses()`` are what the robot perceives (perturbed, delayed frames with
    the odometry pose at each); ``odometry()`` is the robot's odometry (pose, twist) now;
    ``state()`` and ``step()``'s return are the true WorldState. ``episode`` is the config
    drawn for the current episode. ``inner`` is the wrapped backend.
    """

    def __init__(self, inner: Any, cfg: PerturbConfig, laser: Any) -> None:
        self.inner = inner
        self.cfg = cfg
        self.episode = cfg
        self.range_min = float(laser.range_min)
        self.range_max = float(laser.range_max)
        self._base_robot = getattr(inner, "robot", None)
        self._rng: np.random.Generator | None = None

    def __getattr__(self, name: str) -> Any:
        # Everything else (scene, crowd, static_map, robot, ...) is the inner backend's.
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # ------------------------------------------------------------------ Backend
    def load(self, scene: Any, rng: np.random.Generator) -> WorldState:
        self._rng = rng_p = spawn(rng, 1)[0]
        ep = self.episode = self.cfg.sample(rng_p)
        if self._base_robot is not None:
            r = self._base_robot.radius_m + float(ep.robot_radius_delta_m)
            if r <= 0.0:
                raise ValueError(f"perturb robot_radius_delta_m leaves radius {r:g} m <= 0")
            self.inner.robot = (
                dataclasses.replace(self._base_robot, radius_m=r)
                if ep.robot_radius_delta_m
                else self._base_robot
            )
        elif ep.robot_radius_delta_m:
            raise ValueError(
                f"perturb robot_radius_delta_m: backend {type(self.inner).__name__} has no robot"
            )
        state = self.inner.load(scene, rng)
        if ep.robot_radius_delta_m and abs(state.robot_radius - self.inner.robot.radius_m) > 1e-12:
            raise ValueError(
                f"perturb robot_radius_delta_m: backend {type(self.inner).__name__} "
                "does not read robot.radius_m at load"
            )
        self._frame_dt = float(scene.dt) / self.inner.scans().shape[0]
        phi = rng_p.uniform(-math.pi, math.pi) if ep.odom_position_drift_m_s else 0.0
        self._drift_v = float(ep.odom_position_drift_m_s) * np.array((math.cos(phi), math.sin(phi)))
        self._cmds: deque[np.ndarray] = deque(np.zeros(2) for _ in range(int(ep.cmd_delay_steps)))
        true_poses = self.inner.scan_poses()
        self._true_last = true_poses[0].copy()
        self._odom = true_poses[0].astype(np.float64).copy()
        self._frames: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self._take_frames(state, first=True)
        return state

    def step(self, cmd: np.ndarray) -> WorldState:
        ep = self.episode
        cmd = np.asarray(cmd, dtype=np.float64).reshape(2)
        if ep.cmd_noise_v_m_s or ep.cmd_noise_w_rad_s:
            n = self._rng.standard_normal(2)
            cmd = cmd + np.array((ep.cmd_noise_v_m_s * n[0], ep.cmd_noise_w_rad_s * n[1]))
        if ep.cmd_delay_steps:
            self._cmds.append(cmd)
            cmd = self._cmds.popleft()
        state = self.inner.step(cmd)
        self._take_frames(state)
        return state

    def scans(self) -> np.ndarray:
        """The frames the robot perceives now (latency and sensor perturbations applied)."""
        return np.stack([f for f, _ in self._view()])

    def scan_poses(self) -> np.ndarray:
        """The odometry pose at each frame of ``scans()`` (the true pose without odometry drift)."""
        return np.stack([p for _, p in self._view()])

    def odometry(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's odometry now: pose (x, y, theta) in the world frame it started in, and
        twist (v [m/s], omega [rad/s])."""
        return self._odom.copy(), self._twist.copy()

    def state(self) -> WorldState:
        return self.inner.state()

    def close(self) -> None:
        self.inner.close()

    def unwrap(self) -> Any:
        """The inner backend with its own robot model restored (the wrapper is then unused)."""
        if self._base_robot is not None:
            self.inner.robot = self._base_robot
        return self.inner

    # ------------------------------------------------------------------ internals
    def _view(self) -> list[tuple[np.ndarray, np.ndarray]]:
        k = int(self.episode.scan_latency_frames)
        n = self._n_frames
        frames = list(self._frames)
        return frames[len(frames) - n - k : len(frames) - k]

    def _take_frames(self, state: WorldState, first: bool = False) -> None:
        ep = self.episode
        scans = self._sense(self.inner.scans())
        true_poses = self.inner.scan_poses()
        self._n_frames = len(scans)
        v, w = float(state.velocity[0]), float(state.velocity[1])
        self._twist = np.array((v * (1.0 + ep.odom_scale_error), w + ep.odom_heading_drift_rad_s))
        poses = np.empty_like(true_poses, dtype=np.float64)
        for i, p in enumerate(true_poses):
            self._odom = self._dead_reckon(p) if not first else self._odom
            poses[i] = self._odom
        if first:  # frames before the load do not exist: the latency view repeats the first
            k = int(ep.scan_latency_frames)
            for _ in range(k):
                self._frames.append((scans[0], poses[0].copy()))
        for f, p in zip(scans, poses, strict=True):
            self._frames.append((f, p.copy()))
        while len(self._frames) > self._n_frames + int(ep.scan_latency_frames):
            self._frames.popleft()

    def _dead_reckon(self, true_pose: np.ndarray) -> np.ndarray:
        ep = self.episode
        prev = self._true_last
        self._true_last = np.asarray(true_pose, dtype=np.float64).copy()
        if not (ep.odom_heading_drift_rad_s or ep.odom_scale_error or ep.odom_position_drift_m_s):
            return self._true_last.copy()  # exact: no drift, odometry = truth
        c, s = math.cos(prev[2]), math.sin(prev[2])
        gx, gy = true_pose[0] - prev[0], true_pose[1] - prev[1]
        dx, dy = c * gx + s * gy, -s * gx + c * gy  # true motion in the robot frame
        dth = math.remainder(true_pose[2] - prev[2], 2.0 * math.pi)
        k = 1.0 + ep.odom_scale_error
        out = _compose(
            self._odom, k * dx, k * dy, dth + ep.odom_heading_drift_rad_s * self._frame_dt
        )
        out[:2] += self._drift_v * self._frame_dt
        return out

    def _sense(self, scans: np.ndarray) -> np.ndarray:
        """Range noise, bias and dropout on the inner backend's frames (F, n) [m] -> float32."""
        ep = self.episode
        out = np.asarray(scans, dtype=np.float32)
        noise, bias, drop = ep.range_noise_std_m, ep.range_bias_m, ep.dropout_prob
        if not (noise or bias or drop):
            return out.copy()
        r = out.astype(np.float64)
        hit = r < self.range_max
        if noise:
            r = np.where(hit, r + noise * self._rng.standard_normal(r.shape), r)
        if bias:
            r = np.where(hit, r + bias, r)
        r = np.clip(r, self.range_min, self.range_max)
        if drop:
            r = np.where(self._rng.random(r.shape) < drop, self.range_max, r)
        return r.astype(np.float32)
