"""CADRL (Chen, Liu, Everett, How 2017) for a unicycle robot, given the full crowd state.

"Decentralized non-communicating multiagent collision avoidance with deep reinforcement
learning": a value network V(s_jn) over the *joint* state of the robot and one other agent,
expressed in a robot-centred frame whose x axis points at the goal, and a one-step lookahead
policy ``argmax_a R(s, a) + gamma^(dt * v_pref) V(s'(a))`` with the other agents propagated at
constant velocity.

Joint state (14 features, all invariant to a rotation or translation of the whole scene by
construction: positions and velocities enter only through the goal frame):

- robot: d_g (distance to goal) [m], v_pref [m/s], v [m/s], omega [rad/s], cos and sin of the
  heading relative to the goal direction, radius r [m];
- other: position p~ and velocity v~ rotated into the goal frame (p~ relative to the robot)
  [m, m/s], radius r~ [m], centre distance d_a [m], combined radius r + r~ [m].

N pedestrians: the value of a joint state is the **minimum over the pairwise values** (the
robot is as badly off as its worst pair), over the active pedestrians within
``sensing_range_m``; with none, one far dummy agent (10 m behind the robot, standing) stands
in. Training targets go to the pair with the closest pedestrian (``ssw.policies.cadrl_train``).

Actions (a unicycle, not a holonomic agent): speeds ``speed_fractions * v_pref`` x ``n_omega``
turn rates spread over the dynamic window ``omega0 +- max_acc_w * dt`` (plus the rate closest
to 0), all clipped to the robot's limits and to the speeds reachable in one control step, so
every command is one the robot achieves at the next step. The lookahead holds the command for
``lookahead_s`` (1 s) along the exact arc, checked every control step against the pedestrians
moving at constant velocity; the reward of that interval is Chen et al.'s: +1 on reaching the
goal, -0.25 on a collision, ``discomfort_factor * (d_min - discomfort_dist) * lookahead`` when
the closest clearance d_min is below ``discomfort_dist_m``. The next state's value is capped at
the goal reward (no value can exceed reaching the goal now; an overestimate near the goal would
otherwise make the robot orbit it), and ties break toward the goal (-1e-6 per metre of the
arc's end distance). The policy replans every control step (0.05 s).

Why 1 s and not the control step: one-step values differ between actions by about
``(1 - gamma_bar) * V``; over 0.05-0.25 s that is below the value network's fitting error, and
the robot freezes or orbits; over 1 s the differences are a few times larger than the error.

Used on the crowd task only, as in the paper: it does not see static obstacles. Privileged:
it reads ``obs["state"]`` (``ssw.types.WorldState``).
"""

from __future__ import annotations

import json
import logging
import math
import os
import tempfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ssw.robot import RobotModel, jackal

log = logging.getLogger(__name__)

FEATURE_NAMES = (
    "d_goal",
    "v_pref",
    "v",
    "omega",
    "cos_heading",
    "sin_heading",
    "radius",
    "other_px",
    "other_py",
    "other_vx",
    "other_vy",
    "other_radius",
    "distance",
    "radius_sum",
)
N_FEATURES = len(FEATURE_NAMES)
#: Fixed input scales (the network divides by these): a few metres, m/s, rad/s.
FEATURE_SCALE = (5.0, 1.0, 1.0, 4.0, 1.0, 1.0, 0.5, 5.0, 5.0, 1.5, 1.5, 0.5, 5.0, 1.0)
#: Where the dummy agent stands when no pedestrian is in range: this far behind the robot [m].
DUMMY_DISTANCE_M = 10.0
DUMMY_RADIUS_M = 0.3
CHECKPOINT_NAME = "policy.pt"
MODEL_CARD_NAME = "model_card.json"


class CheckpointError(ValueError):
    """A missing or malformed CADRL checkpoint (one-line message naming the file)."""


@dataclass(frozen=True)
class CADRLConfig:
    """Policy-side constants (stored in the checkpoint with the weights)."""

    v_pref_mps: float = 1.0  # preferred speed [m/s]
    lookahead_s: float = 1.0  # the one-step lookahead holds each action this long [s]
    gamma: float = 0.9  # discount per (second x v_pref): gamma_bar = gamma^(dt * v_pref)
    speed_fractions: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    n_omega: int = 9  # turn rates spread over the dynamic window
    hidden: tuple[int, ...] = (150, 100, 100)  # as Chen et al.
    sensing_range_m: float = 6.0  # pedestrians farther than this (centre distance) are ignored
    max_agents: int = 16  # at most this many (the closest) pedestrians are considered
    goal_reward: float = 1.0
    collision_reward: float = -0.25
    discomfort_dist_m: float = 0.2
    discomfort_factor: float = 0.5

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CADRLConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise CheckpointError(f"CADRLConfig: unknown key {unknown[0]!r}")
        kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**kw)


class ValueNetwork(nn.Module):
    """MLP V(s_jn) -> scalar; inputs divided by ``FEATURE_SCALE``."""

    def __init__(self, hidden: tuple[int, ...] = (150, 100, 100)):
        super().__init__()
        layers: list[nn.Module] = []
        n = N_FEATURES
        for h in hidden:
            layers += [nn.Linear(n, h), nn.ReLU()]
            n = h
        layers.append(nn.Linear(n, 1))
        self.mlp = nn.Sequential(*layers)
        self.register_buffer("scale", torch.tensor(FEATURE_SCALE, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mlp(x / self.scale).squeeze(-1)


# --------------------------------------------------------------------------- features


def joint_features(
    robot_xy: np.ndarray,
    robot_theta: np.ndarray,
    robot_v: np.ndarray,
    robot_w: np.ndarray,
    goal_xy: np.ndarray,
    v_pref: float,
    radius: float,
    ped_xy: np.ndarray,
    ped_vel: np.ndarray,
    ped_r: np.ndarray,
) -> np.ndarray:
    """Rotated joint states, broadcast over leading dims.

    Robot arrays have shape (*R, 2) / (*R,), pedestrian arrays (*R, N, 2) / (*R, N) (or
    anything broadcastable); returns (*R, N, 14) float64.
    """
    robot_xy = np.asarray(robot_xy, dtype=float)
    d = np.asarray(goal_xy, dtype=float) - robot_xy
    d_goal = np.hypot(d[..., 0], d[..., 1])
    phi = np.arctan2(d[..., 1], d[..., 0])
    c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]  # (*R, 1) against the N axis
    rel = np.asarray(ped_xy, dtype=float) - robot_xy[..., None, :]
    px, py = c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1]
    pv = np.asarray(ped_vel, dtype=float)
    vx, vy = c * pv[..., 0] + s * pv[..., 1], -s * pv[..., 0] + c * pv[..., 1]
    rel_heading = np.asarray(robot_theta, dtype=float) - phi
    ped_r = np.asarray(ped_r, dtype=float)
    shape = px.shape
    robot_part = np.stack(
        np.broadcast_arrays(
            d_goal[..., None],
            np.full(shape, float(v_pref)),
            np.asarray(robot_v, dtype=float)[..., None],
            np.asarray(robot_w, dtype=float)[..., None],
            np.cos(rel_heading)[..., None],
            np.sin(rel_heading)[..., None],
            np.full(shape, float(radius)),
        ),
        axis=-1,
    )
    ped_r = np.broadcast_to(ped_r, shape)
    other_part = np.stack([px, py, vx, vy, ped_r, np.hypot(px, py), ped_r + float(radius)], axis=-1)
    return np.concatenate([robot_part, other_part], axis=-1)


def select_pedestrians(
    robot_xy: np.ndarray,
    goal_xy: np.ndarray,
    ped_pos: np.ndarray,
    ped_vel: np.ndarray,
    ped_radius: np.ndarray,
    ped_active: np.ndarray,
    sensing_range_m: float,
    max_agents: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pedestrians CADRL considers (active, in range, closest first), or the dummy.

    Returns positions (M, 2), velocities (M, 2), radii (M,) with M >= 1.
    """
    pos = np.asarray(ped_pos, dtype=float).reshape(-1, 2)
    dist = np.hypot(*(pos - robot_xy).T) if len(pos) else np.zeros(0)
    keep = np.asarray(ped_active, dtype=bool).reshape(-1) & (dist <= sensing_range_m)
    idx = np.flatnonzero(keep)
    if len(idx) == 0:
        d = np.asarray(goal_xy, dtype=float) - robot_xy
        n = math.hypot(d[0], d[1])
        u = d / n if n > 1e-9 else np.array([1.0, 0.0])
        return (
            (robot_xy - DUMMY_DISTANCE_M * u)[None],
            np.zeros((1, 2)),
            np.array([DUMMY_RADIUS_M]),
        )
    idx = idx[np.argsort(dist[idx], kind="stable")][:max_agents]
    vel = np.asarray(ped_vel, dtype=float).reshape(-1, 2)
    return pos[idx], vel[idx], np.asarray(ped_radius, dtype=float).reshape(-1)[idx]


# --------------------------------------------------------------------------- policy


class CADRLPolicy:
    """One-step-lookahead CADRL over a value network (privileged: needs ``obs["state"]``)."""

    name = "cadrl"
    privileged = True

    def __init__(
        self,
        cfg: CADRLConfig | None = None,
        net: ValueNetwork | None = None,
        robot: RobotModel | None = None,
        dt: float = 0.05,
        epsilon: float = 0.0,
        rng: np.random.Generator | None = None,
        torch_threads: int | None = 1,
    ):
        # The network sees ~500 rows per step: one thread is several times faster than a
        # pool on a shared machine (the eval harness parallelises over processes instead).
        # This is torch's process-wide setting; None leaves it alone.
        if torch_threads is not None:
            torch.set_num_threads(torch_threads)
        self.cfg = cfg or CADRLConfig()
        self.net = net if net is not None else ValueNetwork(self.cfg.hidden)
        self.net.eval()
        self.robot = robot or jackal()
        self.dt = dt
        self.epsilon = epsilon
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.goal: np.ndarray | None = None
        self.goal_tolerance_m = 0.3
        self.last_q: np.ndarray | None = None
        self.last_actions: np.ndarray | None = None

    # ---------------------------------------------------------------- protocol
    def reset(self, scene_info: dict[str, Any]) -> None:
        self.robot = scene_info.get("robot", self.robot) or self.robot
        self.dt = float(scene_info.get("dt", self.dt))
        scene = scene_info.get("scene")
        if scene is not None:
            self.goal = np.asarray(scene.robot.goal, dtype=float)
            self.goal_tolerance_m = float(scene.goal_tolerance_m)
            self.dt = float(scene_info.get("dt", scene.dt))
        else:
            self.goal = None

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        state = obs.get("state")
        if state is None:
            raise ValueError("CADRLPolicy is privileged: obs['state'] (a WorldState) is required")
        goal = self.goal
        if goal is None:  # no scene given: the goal from the robot-frame goal feature
            x, y, th = (float(u) for u in state.pose)
            dist, bearing = float(obs["goal"][0]), float(obs["goal"][1])
            goal = np.array([x + dist * math.cos(th + bearing), y + dist * math.sin(th + bearing)])
        return self.choose(state, goal)

    # ---------------------------------------------------------------- pieces
    @property
    def lookahead_steps(self) -> int:
        return max(1, int(round(self.cfg.lookahead_s / self.dt)))

    @property
    def gamma_bar(self) -> float:
        """Discount of one lookahead interval."""
        return self.cfg.gamma ** (self.lookahead_steps * self.dt * self.cfg.v_pref_mps)

    def action_set(self, v0: float, w0: float) -> np.ndarray:
        """Commands (A, 2) reachable in one control step from the achieved (v0, w0)."""
        c, r = self.cfg, self.robot
        dv, dw = r.max_acc_v * self.dt, r.max_acc_w * self.dt
        v_hi = min(c.v_pref_mps, r.max_v)
        vs = np.clip(np.asarray(c.speed_fractions) * c.v_pref_mps, max(0.0, v0 - dv), v0 + dv)
        vs = np.clip(vs, 0.0, v_hi)
        lo, hi = max(-r.max_w, w0 - dw), min(r.max_w, w0 + dw)
        ws = np.append(np.linspace(lo, hi, c.n_omega), np.clip(0.0, lo, hi))
        V, W = np.meshgrid(vs, ws, indexing="ij")
        return np.stack([V.ravel(), W.ravel()], axis=1)

    def values(self, feats: np.ndarray) -> np.ndarray:
        """V for joint states (..., 14) -> (...)."""
        with torch.no_grad():
            x = torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float32))
            return self.net(x).numpy().astype(float)

    def state_value(self, state: Any, goal: np.ndarray) -> float:
        """V of the current joint state: min over the considered pedestrians' pairs."""
        f = self.state_features(state, goal)
        return float(self.values(f).min())

    def state_features(self, state: Any, goal: np.ndarray) -> np.ndarray:
        """(M, 14) joint states of the robot with each considered pedestrian (or the dummy)."""
        pose = np.asarray(state.pose, dtype=float)
        p, v, r = select_pedestrians(
            pose[:2],
            goal,
            state.ped_pos,
            state.ped_vel,
            state.ped_radius,
            state.ped_active,
            self.cfg.sensing_range_m,
            self.cfg.max_agents,
        )
        vel = np.asarray(state.velocity, dtype=float)
        return joint_features(
            pose[:2],
            pose[2],
            vel[0],
            vel[1],
            goal,
            self.cfg.v_pref_mps,
            float(state.robot_radius),
            p,
            v,
            r,
        )

    def lookahead(self, state: Any, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actions (A, 2) and their one-step lookahead values Q (A,)."""
        c = self.cfg
        pose = np.asarray(state.pose, dtype=float)
        v0, w0 = (float(u) for u in state.velocity)
        acts = self.action_set(v0, w0)
        k = self.lookahead_steps
        times = self.dt * np.arange(1, k + 1)  # (K,)
        traj = _arcs(pose, acts[:, 0], acts[:, 1], times)  # (A, K, 3)
        p, pv, pr = select_pedestrians(
            pose[:2],
            goal,
            state.ped_pos,
            state.ped_vel,
            state.ped_radius,
            state.ped_active,
            c.sensing_range_m,
            c.max_agents,
        )
        r_robot = float(state.robot_radius)
        ped_t = p[:, None, :] + pv[:, None, :] * times[None, :, None]  # (M, K, 2)
        gap = traj[:, None, :, :2] - ped_t[None]  # (A, M, K, 2)
        clear = np.hypot(gap[..., 0], gap[..., 1]) - (pr[None, :, None] + r_robot)
        d_goal = np.hypot(traj[..., 0] - goal[0], traj[..., 1] - goal[1])  # (A, K)
        reached_at = np.where(
            (d_goal <= self.goal_tolerance_m).any(1), (d_goal <= self.goal_tolerance_m).argmax(1), k
        )
        hit = clear.min(axis=1) < 0.0  # (A, K): any pedestrian overlapping
        hit_at = np.where(hit.any(1), hit.argmax(1), k)
        collide = hit_at <= np.minimum(reached_at, k - 1)
        reached = (~collide) & (reached_at < k)
        d_min = clear.min(axis=(1, 2))
        discomfort = np.where(
            d_min < c.discomfort_dist_m,
            c.discomfort_factor * (d_min - c.discomfort_dist_m) * k * self.dt,
            0.0,
        )
        end = traj[:, -1]
        feats = joint_features(
            end[:, :2],
            end[:, 2],
            acts[:, 0],
            acts[:, 1],
            goal,
            c.v_pref_mps,
            r_robot,
            ped_t[None, :, -1, :],
            pv[None],
            pr[None],
        )  # (A, M, 14)
        # A value is at most the goal reward (reached at once): clipping keeps an overestimate
        # near the goal from beating actually reaching it (orbiting the goal).
        v_next = np.minimum(self.values(feats).min(axis=1), c.goal_reward)
        q = discomfort + self.gamma_bar * v_next
        q = np.where(reached, c.goal_reward, q)
        q = np.where(collide, c.collision_reward, q)
        # Ties (capped values) break toward the goal: 1e-6 per metre is far below any value gap.
        q = q - 1e-6 * np.minimum(d_goal[:, -1], 10.0)
        return acts, q

    def choose(self, state: Any, goal: np.ndarray) -> np.ndarray:
        """The command (v, omega): the best lookahead action (a random one with prob. eps)."""
        acts, q = self.lookahead(state, np.asarray(goal, dtype=float))
        self.last_actions, self.last_q = acts, q
        if self.epsilon > 0.0 and self.rng.random() < self.epsilon:
            return acts[int(self.rng.integers(len(acts)))].copy()
        return acts[int(np.argmax(q))].copy()

    # ---------------------------------------------------------------- checkpoints
    def save(self, path: str | os.PathLike[str], card: dict[str, Any] | None = None) -> None:
        """Write ``path`` (the weights + config, atomically) and, with ``card``, a model card
        JSON beside it (``model_card.json``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        blob = {
            "format": "ssw-cadrl-v1",
            "config": asdict(self.cfg),
            "state_dict": {k: v.detach().cpu() for k, v in self.net.state_dict().items()},
        }
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        try:
            torch.save(blob, tmp)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it 0600
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        if card is not None:
            from ssw.scene import atomic_write_text

            atomic_write_text(path.parent / MODEL_CARD_NAME, json.dumps(card, indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike[str], **kwargs: Any) -> CADRLPolicy:
        """Load a checkpoint written by ``save`` (a file, or a folder holding ``policy.pt``)."""
        p = Path(path)
        if p.is_dir():
            p = p / CHECKPOINT_NAME
        if not p.is_file():
            raise CheckpointError(f"{p}: no such CADRL checkpoint")
        try:
            blob = torch.load(p, map_location="cpu", weights_only=True)
        except Exception as e:  # torch raises many kinds on a corrupt file
            raise CheckpointError(f"{p}: not a readable checkpoint: {e}") from None
        if not isinstance(blob, dict) or blob.get("format") != "ssw-cadrl-v1":
            raise CheckpointError(f"{p}: not a CADRL checkpoint (format ssw-cadrl-v1)")
        cfg = CADRLConfig.from_dict(blob["config"])
        net = ValueNetwork(cfg.hidden)
        try:
            net.load_state_dict(blob["state_dict"])
        except (RuntimeError, KeyError) as e:
            raise CheckpointError(f"{p}: weights do not match the network: {e}") from None
        return cls(cfg=cfg, net=net, **kwargs)


def _arcs(pose: np.ndarray, v: np.ndarray, w: np.ndarray, times: np.ndarray) -> np.ndarray:
    """World poses (A, K, 3) driving (v, w) (A,) from ``pose`` for ``times`` (K,) (exact arcs)."""
    x0, y0, th0 = (float(u) for u in pose)
    v, w, t = v[:, None], w[:, None], times[None, :]
    th = th0 + w * t
    small = np.abs(w) < 1e-9
    w_safe = np.where(small, 1.0, w)
    x = np.where(small, x0 + v * t * math.cos(th0), x0 + v / w_safe * (np.sin(th) - math.sin(th0)))
    y = np.where(small, y0 + v * t * math.sin(th0), y0 - v / w_safe * (np.cos(th) - math.cos(th0)))
    return np.stack([x, y, th], axis=-1)
