"""The paper's observation o = [o_m, o_g] (DESIGN.md §3, contracts.md).

- ``o_m``, the motion feature: the last ``n_frames`` (40 = 20 control steps x 2 laser frames,
  1.0 s) laser frames, oldest first, each min-pooled from the raw 1081 beams to ``n_beams``
  (216) and calibrated to the current heading by a shift of the beam array.
- ``o_g``, the goal feature: (distance [m], bearing [rad] in the robot frame, v [m/s],
  omega [rad/s]).

Calibration (DESIGN.md §3; the paper only says "a shift of the scan array"): pooled frame i,
taken at heading h_i, is rolled by s_i = round(wrap(h_i - h_now) / beam_step) beams toward higher
index (new[j + s_i] = old[j]); beams that roll in from outside the field of view read the
maximum range. The shift is computed at the pooled resolution (beam_step = fov / n_beams), so a
rotation of the robot by a whole number of pooled beams is undone exactly. Only the heading is
compensated, not the translation, as in the paper.

numpy only: ``observation_space`` imports gymnasium inside the function, for the envs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ssw.task.kernels import gather_calibrated, pool_into

#: Defaults of the paper (contracts.md).
N_FRAMES = 40
N_BEAMS = 216
FOV_RAD = 1.5 * math.pi
MAX_RANGE_M = 10.0


def wrap_angle(a: Any) -> Any:
    """Wrap angle(s) [rad] to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def pool_scan(ranges: np.ndarray, n_out: int = N_BEAMS) -> np.ndarray:
    """Min-pool the last axis of ``ranges`` (..., n_in) [m] to (..., n_out).

    Windows of ``n_in // n_out`` consecutive beams; the ``n_in % n_out`` left-over beams join the
    last window (1081 -> 216: 215 windows of 5 and a last one of 6). Min-pooling keeps the
    nearest return of each window, so thin objects (legs, poles) are not averaged away.
    """
    ranges = np.asarray(ranges)
    n_in = ranges.shape[-1]
    if not 1 <= n_out <= n_in:
        raise ValueError(f"pool_scan: n_out must be in [1, {n_in}], got {n_out}")
    w = n_in // n_out
    body = ranges[..., : n_out * w].reshape(*ranges.shape[:-1], n_out, w).min(axis=-1)
    if n_in > n_out * w:
        body[..., -1] = np.minimum(body[..., -1], ranges[..., n_out * w :].min(axis=-1))
    return body


def _shifts(headings: np.ndarray, beam_step_rad: float, n_beams: int) -> np.ndarray:
    """Per-frame calibration shift [beams], clipped to +-n_beams (all beams rolled in)."""
    s = np.rint(wrap_angle(headings - headings[-1]) / beam_step_rad).astype(np.intp)
    return np.clip(s, -n_beams, n_beams)


def calibrate_history(
    frames: np.ndarray, headings: np.ndarray, beam_step_rad: float, max_range: float
) -> np.ndarray:
    """Calibrate frames (F, B) [m] taken at ``headings`` (F,) [rad] to the heading of the last.

    Frame i is rolled by s_i = round(wrap(headings[i] - headings[-1]) / beam_step_rad) beams
    toward higher index (new[j + s_i] = old[j]); beams rolled in from outside the field of
    view read ``max_range``. Returns a new (F, B) array of the frames' dtype.
    """
    frames = np.asarray(frames)
    headings = np.asarray(headings, dtype=np.float64)
    if frames.ndim != 2 or headings.shape != (frames.shape[0],):
        raise ValueError(
            f"calibrate_history: frames must be (F, B) and headings (F,), "
            f"got {frames.shape} and {headings.shape}"
        )
    n_f, n_b = frames.shape
    padded = np.full((n_f, 3 * n_b), max_range, dtype=frames.dtype)
    padded[:, n_b : 2 * n_b] = frames
    s = _shifts(headings, beam_step_rad, n_b)
    cols = n_b + np.arange(n_b)[None, :] - s[:, None]
    return np.take_along_axis(padded, cols, axis=1)


def goal_feature(
    pose: np.ndarray,
    velocity: np.ndarray,
    goal: Any,
    v_max: float = math.inf,
    w_max: float = math.inf,
) -> np.ndarray:
    """o_g = (distance [m], bearing [rad] in the robot frame in [-pi, pi), v, omega), float32.

    v and omega are clipped to +-v_max, +-w_max (the observation space's bounds).
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    dx, dy = float(goal[0]) - x, float(goal[1]) - y
    bearing = (math.atan2(dy, dx) - th + math.pi) % (2.0 * math.pi) - math.pi
    v = min(max(float(velocity[0]), -v_max), v_max)
    w = min(max(float(velocity[1]), -w_max), w_max)
    return np.array((math.hypot(dx, dy), bearing, v, w), dtype=np.float32)


class MotionHistory:
    """The motion feature o_m: a ring buffer of pooled frames with their headings.

    ``reset(frames, poses)`` fills the history with copies of the newest frame (at reset the
    backend's frames are both taken at the start pose); ``push(frames, poses)`` appends the
    frames of one control step, oldest first; ``feature()`` returns the calibrated (n_frames,
    n_beams) float32 array, oldest frame first. ``frames`` are raw (k, n_raw) ranges [m]
    (pooled here, so n_raw >= n_beams) and ``poses`` the (k, 3) robot pose at each frame.

    The frames are stored between ``max_range`` padding; pooling and the calibrated gather are
    compiled loops (ssw.task.kernels) equal to ``pool_scan`` + clipping and
    ``calibrate_history``.
    """

    def __init__(
        self,
        n_frames: int = N_FRAMES,
        n_beams: int = N_BEAMS,
        fov_rad: float = FOV_RAD,
        max_range: float = MAX_RANGE_M,
    ) -> None:
        if n_frames < 1 or n_beams < 1:
            raise ValueError(
                f"MotionHistory: n_frames and n_beams must be >= 1, got {n_frames}, {n_beams}"
            )
        self.n_frames = int(n_frames)
        self.n_beams = int(n_beams)
        self.fov_rad = float(fov_rad)
        self.max_range = float(max_range)
        self.beam_step_rad = self.fov_rad / self.n_beams
        nf, nb = self.n_frames, self.n_beams
        self._width = 3 * nb
        self._buf = np.full((nf, self._width), self.max_range, dtype=np.float32)
        self._head = np.zeros(nf, dtype=np.float64)
        self._next = 0  # slot the next frame goes to (= the oldest frame's slot)
        # _rows[k] lists the slots oldest-first when the next slot is k.
        self._rows = (np.arange(nf)[None, :] + np.arange(nf)[:, None]) % nf
        self._ready = False

    def _check(self, frames: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        frames = np.asarray(frames, dtype=np.float32)
        poses = np.asarray(poses, dtype=np.float64)
        if frames.ndim != 2 or frames.shape[1] < self.n_beams:
            raise ValueError(
                f"MotionHistory: frames must be (k, n_raw >= {self.n_beams}), got {frames.shape}"
            )
        if poses.ndim != 2 or poses.shape != (len(frames), 3):
            raise ValueError(
                f"MotionHistory: {len(frames)} frames but poses of shape {poses.shape}"
            )
        return frames, poses

    def reset(self, frames: np.ndarray, poses: np.ndarray) -> None:
        """Fill the history with copies of the newest frame of ``frames`` and its heading."""
        frames, poses = self._check(frames, poses)
        nb = self.n_beams
        pool_into(frames[-1:], nb, 0.0, self.max_range, self._buf, self._rows[0, :1], nb)
        self._buf[1:, nb : 2 * nb] = self._buf[0, nb : 2 * nb]
        self._head[:] = poses[-1, 2]
        self._next = 0
        self._ready = True

    def push(self, frames: np.ndarray, poses: np.ndarray) -> None:
        """Append the frames of one step (oldest first) with the poses they were taken at."""
        if not self._ready:
            raise RuntimeError("MotionHistory.push before reset")
        frames, poses = self._check(frames, poses)
        k = len(frames)
        slots = self._rows[self._next, :k]  # the k oldest slots, in order
        pool_into(frames, self.n_beams, 0.0, self.max_range, self._buf, slots, self.n_beams)
        self._head[slots] = poses[:, 2]
        self._next = int((self._next + k) % self.n_frames)

    def headings(self) -> np.ndarray:
        """Heading [rad] of each frame, oldest first, (n_frames,)."""
        return self._head[self._rows[self._next]]

    def feature(self) -> np.ndarray:
        """The calibrated motion feature (n_frames, n_beams) float32 [m], oldest first."""
        if not self._ready:
            raise RuntimeError("MotionHistory.feature before reset")
        out = np.empty((self.n_frames, self.n_beams), dtype=np.float32)
        gather_calibrated(self._buf, self._head, self._next, self.beam_step_rad, self.n_beams, out)
        return out


def observation_bounds(
    n_frames: int = N_FRAMES,
    n_beams: int = N_BEAMS,
    max_range: float = MAX_RANGE_M,
    v_max: float = 2.0,
    w_max: float = 4.0,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(low, high) float32 arrays of each observation key.

    scan: [0, max_range] [m], shape (n_frames, n_beams); goal: distance [0, inf) [m],
    bearing [-pi, pi] [rad], v [-v_max, v_max] [m/s], omega [-w_max, w_max] [rad/s].
    """
    scan_lo = np.zeros((n_frames, n_beams), dtype=np.float32)
    scan_hi = np.full((n_frames, n_beams), max_range, dtype=np.float32)
    goal_lo = np.array([0.0, -np.pi, -v_max, -w_max], dtype=np.float32)
    goal_hi = np.array([np.inf, np.pi, v_max, w_max], dtype=np.float32)
    return {"scan": (scan_lo, scan_hi), "goal": (goal_lo, goal_hi)}


def observation_space(
    n_frames: int = N_FRAMES,
    n_beams: int = N_BEAMS,
    max_range: float = MAX_RANGE_M,
    v_max: float = 2.0,
    w_max: float = 4.0,
) -> Any:
    """The gymnasium ``Dict`` space of ``observation_bounds`` (imports gymnasium lazily)."""
    from gymnasium import spaces

    b = observation_bounds(n_frames, n_beams, max_range, v_max, w_max)
    return spaces.Dict(
        {k: spaces.Box(low=lo, high=hi, dtype=np.float32) for k, (lo, hi) in b.items()}
    )
