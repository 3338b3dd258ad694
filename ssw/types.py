"""Types that flow between the layers (DESIGN.md §2). numpy only.

Conventions: SI units, angles in radians counter-clockwise, x forward.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ssw.scene import Scene


class Outcome(enum.Enum):
    """How an episode ended. RUNNING while it has not."""

    RUNNING = "running"
    REACHED = "reached"  # terminated: within the goal tolerance
    COLLISION = "collision"  # terminated: robot footprint touched an obstacle or pedestrian
    TIMEOUT = "timeout"  # truncated: scene time limit reached
    FAULT = "fault"  # terminated: backend fault (robot flipped / left the floor); never a success

    @property
    def terminated(self) -> bool:
        return self in (Outcome.REACHED, Outcome.COLLISION, Outcome.FAULT)

    @property
    def truncated(self) -> bool:
        return self is Outcome.TIMEOUT


@dataclass
class WorldState:
    """The world after one control step; emitted by every Backend.

    Arrays are owned by the state (backends hand out copies), so a state can be stored.
    """

    t: float  # [s] simulated time since load
    pose: np.ndarray  # (3,) robot x [m], y [m], theta [rad]
    velocity: np.ndarray  # (2,) robot v [m/s], omega [rad/s] actually achieved
    ped_pos: np.ndarray  # (N, 2) [m]
    ped_vel: np.ndarray  # (N, 2) [m/s]
    ped_radius: np.ndarray  # (N,) bounding-circle radius [m]
    ped_active: np.ndarray  # (N,) bool: present in the world (walk-ins appear later)
    collision: bool  # robot footprint overlaps anything this step
    collided_with: str | None  # "obstacle" | "pedestrian" | None
    nearest_obstacle_m: float  # clearance from robot footprint to the nearest static obstacle [m]
    nearest_pedestrian_m: (
        float  # clearance from robot footprint to the nearest active pedestrian [m]
    )
    robot_radius: float  # r_i [m]
    fault: bool = False  # backend fault (3D: flipped / left the floor)

    @property
    def nearest_m(self) -> float:
        """Clearance d^t to the closest pedestrian or obstacle (the R_e distance) [m]."""
        return min(self.nearest_obstacle_m, self.nearest_pedestrian_m)

    def copy(self) -> WorldState:
        return WorldState(
            t=self.t,
            pose=self.pose.copy(),
            velocity=self.velocity.copy(),
            ped_pos=self.ped_pos.copy(),
            ped_vel=self.ped_vel.copy(),
            ped_radius=self.ped_radius.copy(),
            ped_active=self.ped_active.copy(),
            collision=self.collision,
            collided_with=self.collided_with,
            nearest_obstacle_m=self.nearest_obstacle_m,
            nearest_pedestrian_m=self.nearest_pedestrian_m,
            robot_radius=self.robot_radius,
            fault=self.fault,
        )


@runtime_checkable
class Backend(Protocol):
    """A world that can replay a Scene: the 2D sim (ssw.sim2d) and PyBullet (ssw.bullet)."""

    def load(self, scene: Scene, rng: np.random.Generator) -> WorldState:
        """Build the world for ``scene``; returns the state at t = 0."""

    def step(self, cmd: np.ndarray) -> WorldState:
        """Apply (v [m/s], omega [rad/s]) for one control step (scene.dt) with its laser frames."""

    def scans(self) -> np.ndarray:
        """Laser frames taken during the last step (or at load), (frames_per_step, n_beams) [m].

        frames_per_step = 2 at the 40 Hz laser and 20 Hz control: the first frame at the
        mid-step pose, the second at the end-of-step pose. After ``load`` both frames are taken
        at the start pose.
        """

    def scan_poses(self) -> np.ndarray:
        """Robot pose (x, y, theta) at each frame of ``scans()``, (frames_per_step, 3)."""

    def state(self) -> WorldState:
        """The current state (a copy)."""

    def close(self) -> None:
        """Release resources."""


@dataclass
class EpisodeRecord:
    """Everything needed to compute metrics for one episode (and to replay it)."""

    scene: Scene
    method: str
    states: list[WorldState]  # states[0] is after load; states[k] after k-th command
    commands: np.ndarray  # (T, 2) (v, omega) commands actually sent
    outcome: Outcome
    reward_terms: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (T,)
    social_violations: np.ndarray | None = None  # (T,) count of social violations per step
    backend: str = "2d"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.commands)

    @property
    def duration_s(self) -> float:
        return self.states[-1].t - self.states[0].t
