"""Frame-level replay buffer: each laser frame is stored once, not 40 times per transition.

The env's observation o_m is the last ``n_frames`` (40) pooled laser frames, calibrated to the
newest heading (``ssw.task.observation``). Consecutive observations share 38 of their 40
frames, so the buffer stores events of one env stream in slots instead of observations:

- a *reset slot* per episode start: the ``frames_per_step`` (2) frames the backend took at
  load, their headings, and the goal feature of o_0;
- a *step slot* per env step: the action, reward, terminated, truncated, the step's new frames
  and headings, and the goal feature of o_{t+1}.

Sampling step slot k rebuilds o_t from the frames of slots ..k-1 and o_{t+1} from slots ..k,
exactly as ``MotionHistory`` does in the env: frames before the episode's start read the reset
slot's newest frame (the env fills its history with 40 copies of it), and every frame is
calibrated to the window's newest heading with the rule of ``ssw.task.calibrate_history``
(a batched numba kernel here, tested equal to it). Frames are stored as uint16 codes of
max_range / 65535 (0.15 mm at 10 m, far below the laser's 1 cm noise; 0 and max_range are
exact), so a sampled history equals the env's observation to within 0.08 mm, and equals
``calibrate_history`` of the stored (decoded) frames exactly.

The learner reads a sampled history as the conv's patches (``history_patches``) or, where the
conv's patches tile it in pairs of non-overlapping blocks (``blocks_fit``: the shipped (4, 16)
kernel at stride (4, 8)), as those blocks (``history_blocks``): the same numbers in another
order, half the bytes of the patches.

Per slot: 2 x 216 uint16 frames (864 B) + 2 float64 headings + goal, action, reward, flags
and the episode start index: 919 B. ``ReplayBuffer(capacity)`` holds ``capacity`` transitions
plus ``capacity // 4`` reset slots (episodes of >= 4 steps on average; with shorter episodes
the oldest transitions are overwritten earlier), i.e. 1.15 GB for 1,000,000 transitions.

Bootstrap (DESIGN.md §6): terminated (goal, collision) transitions do not bootstrap; truncated
(timeout) ones bootstrap from o_{t+1}. With ``n_step`` > 1 a sample sums up to n rewards of
the same episode, stopping at the first terminated or truncated step, and returns
discount = gamma^m (1 - terminated) for the m steps it summed.

One buffer takes one env stream (reset, step, step, ..., reset, ...): slots of an episode are
contiguous, which is what makes the frame windows plain index ranges.
"""

from __future__ import annotations

import ast
import math
import os
import tempfile
from pathlib import Path

import numpy as np
from numba import njit, prange

from ssw.rl.checkpoint import current_umask


def blocks_fit(
    kernel: tuple[int, int], stride: tuple[int, int], n_frames: int, n_beams: int
) -> bool:
    """Whether a conv of ``kernel`` / ``stride`` (time, beams) over (n_frames, n_beams)
    histories reads non-overlapping blocks of stride size, two per patch along the beams:
    kernel = (st, 2 sb), and st, sb divide n_frames, n_beams (the shipped (4, 16) / (4, 8))."""
    (kt, kb), (st, sb) = kernel, stride
    return (
        min(st, sb) >= 1
        and kt == st
        and kb == 2 * sb
        and n_frames % st == 0
        and n_beams % sb == 0
        and n_beams // sb >= 2
    )


#: Reset slots allowed per transition of capacity (see module doc).
RESET_RESERVE = 0.25


#: Frames are stored as uint16 codes: range [m] = code * max_range / 65535 (see module doc).
CODE_MAX = 65535


def encode_frames(frames: np.ndarray, max_range: float) -> np.ndarray:
    """Ranges [m] -> uint16 codes (clipped to [0, max_range]; max_range is code 65535)."""
    f = np.clip(np.asarray(frames, dtype=np.float64), 0.0, max_range)
    return np.rint(f * (CODE_MAX / max_range)).astype(np.uint16)


def decode_table(max_range: float) -> np.ndarray:
    """float32 range [m] of every uint16 code (65536,): code 65535 reads exactly max_range."""
    t = (np.arange(CODE_MAX + 1, dtype=np.float64) * (max_range / CODE_MAX)).astype(np.float32)
    t[CODE_MAX] = np.float32(max_range)
    return t


@njit(cache=True)
def _shift(heading, ref, beam_step_rad, n_beams):  # pragma: no cover
    """(s, lo, hi): the beam shift of a frame taken at ``heading`` calibrated to ``ref``, and
    the beams [lo, hi) of the calibrated frame that read the frame (beam j reads j - s).

    ``ssw.task.calibrate_history``'s rule: s = rint(wrap(heading - ref) / beam_step) with
    wrap(a) = (a + pi) % (2 pi) - pi (floored modulo, as numpy's), clipped to +-n_beams."""
    a = heading - ref
    w = (a + np.pi) % (2.0 * np.pi) - np.pi
    s = int(np.rint(w / beam_step_rad))
    s = min(max(s, -n_beams), n_beams)
    return s, max(s, 0), min(n_beams + s, n_beams)


@njit(cache=True)
def _calibrated_row(codes, heads, scale, r, ref, beam_step_rad, mr, row):  # pragma: no cover
    """row[:] = frame r of flat storage ``codes`` calibrated to heading ``ref``: row[j] =
    frame[j - s] (``_shift``), max_range where j - s falls outside the field of view.
    ``scale`` = max_range / CODE_MAX (float64).
    """
    n_beams = codes.shape[1]
    s, lo, hi = _shift(heads[r], ref, beam_step_rad, n_beams)
    for j in range(lo):
        row[j] = mr
    # decode_table's numbers, computed instead of looked up (the loop vectorises; a gather
    # from the 256 KB table does not): float32(code * scale), code CODE_MAX reads max_range.
    src = codes[r]
    for j in range(lo, hi):
        c = src[j - s]
        row[j] = mr if c == CODE_MAX else np.float32(c * scale)
    for j in range(hi, n_beams):
        row[j] = mr


@njit(cache=True)
def _gather_calibrated(codes, heads, scale, idx, beam_step_rad, max_range, out):  # pragma: no cover
    """out[b] (n_frames, n_beams) = calibrated history of flat frames idx[b] (oldest first).

    Serial on purpose: on a busy 2-core machine a parallel kernel's threads contend with
    torch's (measured: 5 ms serial vs 37 ms with 2 numba threads under load).
    """
    n_batch, n_frames = idx.shape
    mr = np.float32(max_range)
    for b in range(n_batch):
        ref = heads[idx[b, n_frames - 1]]
        for f in range(n_frames):
            _calibrated_row(codes, heads, scale, idx[b, f], ref, beam_step_rad, mr, out[b, f])


@njit(cache=True)
def _patches_of(
    codes, heads, scale, idx, b, beam_step_rad, mr, kt, kb, st, sb, row, out
):  # pragma: no cover
    """out[b] (T', N', kt * kb) = the convolution's patches (``ssw.rl.networks.scan_patches``)
    of the calibrated history of flat frames idx[b], written straight from the frames.

    The same numbers as ``scan_patches(history)``, without the history in between: torch's
    im2col copy of a (B, T', N', kt, kb) strided view was 3 ms per batch of 128 (a quarter of
    a one-thread DDPG update, twice per update), this writes each row's patches as it
    calibrates it. ``row`` is scratch (n_beams,) float32.
    """
    n_frames = idx.shape[1]
    t_out, n_out = out.shape[1], out.shape[2]
    ref = heads[idx[b, n_frames - 1]]
    for t in range(t_out):
        for k in range(kt):
            _calibrated_row(codes, heads, scale, idx[b, t * st + k], ref, beam_step_rad, mr, row)
            o = k * kb
            for j in range(n_out):
                j0 = j * sb
                for c in range(kb):
                    out[b, t, j, o + c] = row[j0 + c]


@njit(cache=True)
def _gather_patches(
    codes, heads, scale, idx, beam_step_rad, max_range, kt, kb, st, sb, rows, out
):  # pragma: no cover
    """``_patches_of`` for every batch item, serially (``rows``: (1, n_beams) scratch)."""
    mr = np.float32(max_range)
    for b in range(idx.shape[0]):
        _patches_of(codes, heads, scale, idx, b, beam_step_rad, mr, kt, kb, st, sb, rows[0], out)


@njit(cache=True, parallel=True)
def _gather_patches_parallel(
    codes, heads, scale, idx, beam_step_rad, max_range, kt, kb, st, sb, rows, out
):  # pragma: no cover
    """``_patches_of`` for every batch item on numba's threads (``rows``: (B, n_beams)
    scratch). Only for a learner that has the machine to itself (``ReplayBuffer.parallel``):
    beside another busy process the threads contend (see ``_gather_calibrated``)."""
    mr = np.float32(max_range)
    for b in prange(idx.shape[0]):
        _patches_of(codes, heads, scale, idx, b, beam_step_rad, mr, kt, kb, st, sb, rows[b], out)


@njit(cache=True)
def _blocks_of(codes, heads, scale, idx, b, beam_step_rad, mr, st, sb, out):  # pragma: no cover
    """out[b] (T', NB, st, sb) = the calibrated history of flat frames idx[b] cut into
    non-overlapping blocks of st frames x sb beams (``ssw.rl.networks.scan_blocks``):
    out[b, t, n, k, c] = history[t st + k, n sb + c].

    ``_calibrated_row``'s numbers (shift, fill with max_range, decode), written straight into
    the blocks: a block wholly inside the shifted field of view is one branch-free loop, the
    (at most two) blocks across its edges go beam by beam. Measured: 1.8 ms instead of 2.5 ms
    for o and o' of a batch of 128 (2 threads) against calibrating each frame into a scratch
    row and copying that into the blocks."""
    n_frames = idx.shape[1]
    n_beams = codes.shape[1]
    t_out, n_blocks = out.shape[1], out.shape[2]
    ref = heads[idx[b, n_frames - 1]]
    for t in range(t_out):
        for k in range(st):
            r = idx[b, t * st + k]
            s, lo, hi = _shift(heads[r], ref, beam_step_rad, n_beams)
            src = codes[r]
            for n in range(n_blocks):
                o = out[b, t, n, k]
                j0 = n * sb
                if j0 >= lo and j0 + sb <= hi:
                    for c in range(sb):
                        code = src[j0 + c - s]
                        o[c] = mr if code == CODE_MAX else np.float32(code * scale)
                else:
                    for c in range(sb):
                        j = j0 + c
                        if lo <= j < hi:
                            code = src[j - s]
                            o[c] = mr if code == CODE_MAX else np.float32(code * scale)
                        else:
                            o[c] = mr


@njit(cache=True)
def _gather_blocks(
    codes, heads, scale, idx, beam_step_rad, max_range, st, sb, out
):  # pragma: no cover
    """``_blocks_of`` for every batch item, serially."""
    mr = np.float32(max_range)
    for b in range(idx.shape[0]):
        _blocks_of(codes, heads, scale, idx, b, beam_step_rad, mr, st, sb, out)


@njit(cache=True, parallel=True)
def _gather_blocks_parallel(
    codes, heads, scale, idx, beam_step_rad, max_range, st, sb, out
):  # pragma: no cover
    """``_blocks_of`` for every batch item on numba's threads, as
    ``_gather_patches_parallel``."""
    mr = np.float32(max_range)
    for b in prange(idx.shape[0]):
        _blocks_of(codes, heads, scale, idx, b, beam_step_rad, mr, st, sb, out)


class ReplayBuffer:
    """Ring buffer of reset/step slots of one env stream (see module doc)."""

    def __init__(
        self,
        capacity: int,
        n_frames: int = 40,
        n_beams: int = 216,
        frames_per_step: int = 2,
        fov_rad: float = 1.5 * math.pi,
        max_range: float = 10.0,
        seed: int = 0,
    ) -> None:
        if capacity < 1:
            raise ValueError(f"ReplayBuffer: capacity must be >= 1, got {capacity}")
        if n_frames % frames_per_step:
            raise ValueError("ReplayBuffer: n_frames must be a multiple of frames_per_step")
        self.capacity = int(capacity)
        self.n_frames, self.n_beams, self.fps = int(n_frames), int(n_beams), int(frames_per_step)
        self.fov_rad, self.max_range = float(fov_rad), float(max_range)
        self.beam_step_rad = self.fov_rad / self.n_beams  # as MotionHistory computes it
        # One window of o_m spans n_frames / fps slots; keep at least a few windows in the ring.
        self.n_slots = max(self.capacity + int(self.capacity * RESET_RESERVE), 4 * n_frames)
        s, h, b = self.n_slots, self.fps, self.n_beams
        self.frames = np.zeros((s, h, b), dtype=np.uint16)  # range codes (encode_frames)
        self.headings = np.zeros((s, h), dtype=np.float64)
        self.goal = np.zeros((s, 4), dtype=np.float32)
        self.action = np.zeros((s, 2), dtype=np.float32)
        self.reward = np.zeros(s, dtype=np.float32)
        self.terminated = np.zeros(s, dtype=bool)
        self.truncated = np.zeros(s, dtype=bool)
        self.is_step = np.zeros(s, dtype=bool)
        self.ep_start = np.zeros(s, dtype=np.int64)  # global index of the episode's reset slot
        self._n_steps = 0  # step slots held
        self.written = 0  # slots written so far (global counter; slot k lives at k % n_slots)
        self._episode: int | None = None  # reset slot of the open episode, None if none open
        self.rng = np.random.default_rng(seed)
        # Global slot indices of terminated steps (for ``terminal_frac`` sampling): appended as
        # they are written, rebuilt from ``terminated`` on load, pruned once overwritten.
        self._terminals = np.zeros(0, dtype=np.int64)
        self._new_terminals: list[int] = []
        self._table = decode_table(self.max_range)
        #: Build sampled patches on numba's threads (same numbers; for a learner that has the
        #: machine to itself, e.g. the trainer with num_threads > 1).
        self.parallel = False

    # ------------------------------------------------------------------ sizes
    _ARRAYS = (
        "frames",
        "headings",
        "goal",
        "action",
        "reward",
        "terminated",
        "truncated",
        "is_step",
        "ep_start",
    )

    @property
    def nbytes(self) -> int:
        """Bytes held by the buffer's arrays."""
        return sum(getattr(self, k).nbytes for k in self._ARRAYS)

    def __len__(self) -> int:
        """Number of step slots held (transitions; the few at the ring's tail whose history
        was overwritten are counted but no longer sampled)."""
        return self._n_steps

    # ------------------------------------------------------------------ writing
    def _write(
        self, frames: np.ndarray, headings: np.ndarray, goal: np.ndarray, is_step: bool
    ) -> int:
        frames = np.asarray(frames)
        headings = np.asarray(headings, dtype=np.float64)
        if frames.shape != (self.fps, self.n_beams) or headings.shape != (self.fps,):
            raise ValueError(
                f"ReplayBuffer: frames must be ({self.fps}, {self.n_beams}) and headings "
                f"({self.fps},), got {frames.shape} and {headings.shape}"
            )
        k = self.written
        i = k % self.n_slots
        codes = encode_frames(frames, self.max_range)
        if k >= self.n_slots and self.is_step[i]:
            self._n_steps -= 1
        self._n_steps += int(is_step)
        self.is_step[i] = is_step
        self.frames[i] = codes
        self.headings[i] = headings
        self.goal[i] = goal
        self.written = k + 1
        return i

    def add_reset(self, frames: np.ndarray, headings: np.ndarray, goal: np.ndarray) -> None:
        """Start an episode: the pooled frames (fps, n_beams) [m] taken at load, their headings
        [rad] and the goal feature of o_0."""
        k = self.written
        i = self._write(frames, headings, goal, is_step=False)
        self.terminated[i] = self.truncated[i] = False
        self.action[i] = 0.0
        self.reward[i] = 0.0
        self.ep_start[i] = k
        self._episode = k

    def add_step(
        self,
        action: np.ndarray,
        reward: float,
        terminated: bool,
        truncated: bool,
        frames: np.ndarray,
        headings: np.ndarray,
        next_goal: np.ndarray,
    ) -> None:
        """One env step: a_t, r_t, the flags, the step's new frames/headings and o_{t+1}'s goal."""
        if self._episode is None:
            raise RuntimeError("ReplayBuffer.add_step without an open episode (call add_reset)")
        i = self._write(frames, headings, next_goal, is_step=True)
        self.action[i] = action
        self.reward[i] = reward
        self.terminated[i] = bool(terminated)
        self.truncated[i] = bool(truncated)
        self.ep_start[i] = self._episode
        if terminated:
            self._new_terminals.append(self.written - 1)
        if terminated or truncated:
            self._episode = None

    # ------------------------------------------------------------------ reading
    def _oldest_needed(self, k: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Oldest slot that the o_t window of step slot k reads."""
        return np.maximum(k - self.n_frames // self.fps, start)

    def _sample_slots(self, batch_size: int) -> np.ndarray:
        lo = max(0, self.written - self.n_slots)
        hi = self.written
        if len(self) == 0:
            raise ValueError("ReplayBuffer.sample: the buffer holds no transitions")
        out: list[np.ndarray] = []
        got = 0
        for _ in range(1000):
            k = self.rng.integers(lo, hi, size=2 * batch_size)
            i = k % self.n_slots
            ok = self.is_step[i] & (self._oldest_needed(k, self.ep_start[i]) >= lo)
            out.append(k[ok])
            got += int(ok.sum())
            if got >= batch_size:
                return np.concatenate(out)[:batch_size]
        raise ValueError("ReplayBuffer.sample: no sampleable transition (too few slots written)")

    def _sample_near_terminal(self, m: int, window: int) -> np.ndarray:
        """Up to ``m`` global step slots among the last ``window`` steps of episodes that ended
        terminated (goal or collision), uniformly over (terminal, offset); empty if none."""
        lo = max(0, self.written - self.n_slots)
        if self._new_terminals:
            self._terminals = np.concatenate((self._terminals, self._new_terminals))
            self._new_terminals = []
        t = self._terminals
        if len(t) and t[0] < lo:
            t = self._terminals = t[t >= lo]
        if m < 1 or len(t) == 0:
            return np.zeros(0, dtype=np.int64)
        out: list[np.ndarray] = []
        got = 0
        for _ in range(1000):
            kt = t[self.rng.integers(0, len(t), size=2 * m)]
            k = kt - self.rng.integers(0, window, size=2 * m)
            i = k % self.n_slots
            start = self.ep_start[kt % self.n_slots]
            ok = (k >= lo) & self.is_step[i] & (self.ep_start[i] == start)
            ok &= self._oldest_needed(k, start) >= lo
            out.append(k[ok])
            got += int(ok.sum())
            if got >= m:
                break
        return np.concatenate(out)[:m]

    def _frame_index(self, end_slot: np.ndarray, start_slot: np.ndarray) -> np.ndarray:
        """Flat frame indices (B, n_frames), oldest first, of the histories ending at the last
        frame of global slots ``end_slot``; frames before the episode's reset slot
        ``start_slot`` read the reset slot's newest frame (as ``MotionHistory.reset``)."""
        end = end_slot[:, None] * self.fps + (self.fps - 1)
        g = end - (self.n_frames - 1) + np.arange(self.n_frames)[None, :]
        g = np.maximum(g, start_slot[:, None] * self.fps + (self.fps - 1))
        return g % (self.n_slots * self.fps)

    def history(self, end_slot: np.ndarray, start_slot: np.ndarray) -> np.ndarray:
        """Calibrated o_m (B, n_frames, n_beams) float32 [m] of the histories ending at global
        slots ``end_slot`` (see ``_frame_index``)."""
        src = self._gather_source(end_slot, start_slot)
        out = np.empty((len(src[3]), self.n_frames, self.n_beams), dtype=np.float32)
        _gather_calibrated(*src, out)
        return out

    def _gather_source(self, end_slot: np.ndarray, start_slot: np.ndarray) -> tuple:
        """The gather kernels' leading arguments: frame codes, headings, decode scale, flat
        frame indices (B, n_frames), beam step [rad], max range [m]."""
        flat = self._frame_index(np.asarray(end_slot), np.asarray(start_slot))
        return (
            self.frames.reshape(-1, self.n_beams),
            self.headings.reshape(-1),
            self.max_range / CODE_MAX,  # the decode scale (decode_table)
            flat,
            self.beam_step_rad,
            self.max_range,
        )

    def history_patches(
        self,
        end_slot: np.ndarray,
        start_slot: np.ndarray,
        kernel: tuple[int, int],
        stride: tuple[int, int],
    ) -> np.ndarray:
        """``scan_patches(history(end_slot, start_slot))`` for a conv of ``kernel`` / ``stride``
        (time, beams): (B, T', N', kt * kb) float32, built without the history (see
        ``_gather_patches``)."""
        (kt, kb), (st, sb) = kernel, stride
        t_out = (self.n_frames - kt) // st + 1
        n_out = (self.n_beams - kb) // sb + 1
        if t_out < 1 or n_out < 1 or min(kt, kb, st, sb) < 1:
            raise ValueError(
                f"conv kernel {kernel} / stride {stride} do not fit ({self.n_frames}, "
                f"{self.n_beams}) histories"
            )
        return self._gather(
            end_slot,
            start_slot,
            (t_out, n_out, kt * kb),
            (_gather_patches_parallel if self.parallel else _gather_patches),
            (kt, kb, st, sb),
            scratch=True,
        )

    def _gather(
        self,
        end_slot: np.ndarray,
        start_slot: np.ndarray,
        shape: tuple,
        kernel,
        args: tuple,
        scratch: bool,
    ) -> np.ndarray:
        """Run a gather kernel (serial or parallel, ``self.parallel``) into a new float32
        (B, *shape) array; with ``scratch``, the kernel's (1 or B, n_beams) row scratch too."""
        src = self._gather_source(end_slot, start_slot)
        out = np.empty((len(src[3]), *shape), dtype=np.float32)
        if scratch:
            rows = np.empty((len(out) if self.parallel else 1, self.n_beams), dtype=np.float32)
            args = (*args, rows)
        kernel(*src, *args, out)
        return out

    def history_blocks(
        self,
        end_slot: np.ndarray,
        start_slot: np.ndarray,
        kernel: tuple[int, int],
        stride: tuple[int, int],
    ) -> np.ndarray:
        """``scan_blocks(history(end_slot, start_slot))`` for a conv of ``kernel`` / ``stride``
        whose patches tile the history in blocks (``blocks_fit``): (B, T', NB,
        st, sb) float32, the history's own numbers in another order, half the bytes of the
        overlapping patches (see ``ssw.rl.conv_pool``)."""
        if not blocks_fit(kernel, stride, self.n_frames, self.n_beams):
            raise ValueError(
                f"conv kernel {kernel} / stride {stride} do not tile ({self.n_frames}, "
                f"{self.n_beams}) histories in blocks (needs kernel = (st, 2 sb) for stride "
                f"(st, sb) dividing the history)"
            )
        (st, sb) = stride
        return self._gather(
            end_slot,
            start_slot,
            (self.n_frames // st, self.n_beams // sb, st, sb),
            (_gather_blocks_parallel if self.parallel else _gather_blocks),
            (st, sb),
            scratch=False,
        )

    def stored_frames(self, slot: int) -> np.ndarray:
        """The frames of global slot ``slot`` as stored, decoded to float32 [m] (fps, n_beams)."""
        return self._table[self.frames[slot % self.n_slots]]

    def sample(
        self,
        batch_size: int,
        gamma: float,
        n_step: int = 1,
        patches: tuple[tuple[int, int], tuple[int, int]] | None = None,
        terminal_frac: float = 0.0,
        terminal_window: int = 10,
        blocks: bool = False,
    ) -> dict[str, np.ndarray]:
        """A minibatch of transitions as float32 arrays (keys of ``ssw.rl.ddpg.Batch``).

        ``patches`` = (kernel, stride) of the networks' convolution: ``scan`` / ``next_scan``
        come as their conv patches (``history_patches``), which the DDPG update takes as is;
        with ``blocks`` too, as the non-overlapping blocks those patches are cut from
        (``history_blocks``, half the bytes; the trainer's path where the conv allows it).

        Uniform over the held transitions, except that ``terminal_frac`` of the batch (rounded)
        is drawn from the last ``terminal_window`` steps before terminated transitions (goal or
        collision), uniformly over (episode end, offset). Why: in the training mixture an
        episode is ~90 steps and ~1 in 5 ends in a collision, so the -10 steps are ~0.2 % of
        a uniform batch, and the shipped ego's critic reads Q = -3.3 on average 0-4 steps
        before a collision whose realised return is -10 (60 crowd-val episodes). No importance
        weights: it re-weights the critic's regression towards those states (as prioritised
        replay without its correction). 0 (default): the uniform batch, the same draws as
        without the option.
        """
        if not 0.0 <= terminal_frac < 1.0:
            raise ValueError(f"terminal_frac must be in [0, 1), got {terminal_frac}")
        if terminal_window < 1:
            raise ValueError(f"terminal_window must be >= 1, got {terminal_window}")
        near = self._sample_near_terminal(int(round(terminal_frac * batch_size)), terminal_window)
        k = self._sample_slots(batch_size - len(near))
        return self.transitions(np.concatenate((near, k)), gamma, n_step, patches, blocks)

    def transitions(
        self,
        k: np.ndarray,
        gamma: float,
        n_step: int = 1,
        patches: tuple[tuple[int, int], tuple[int, int]] | None = None,
        blocks: bool = False,
    ) -> dict[str, np.ndarray]:
        """The transitions of global step slots ``k`` (B,) (see ``sample``)."""
        if blocks and patches is None:
            raise ValueError("ReplayBuffer: blocks=True needs the conv's (kernel, stride)")
        if n_step < 1:
            raise ValueError(f"n_step must be >= 1, got {n_step}")
        k = np.asarray(k, dtype=np.int64)
        s = self.n_slots
        i = k % s
        start = self.ep_start[i]
        reward = np.zeros(len(k), dtype=np.float64)
        alive = np.ones(len(k), dtype=bool)
        last = k.copy()
        disc = np.ones(len(k), dtype=np.float64)
        for j in range(n_step):
            kj = k + j
            ij = kj % s
            if j > 0:
                alive &= (kj < self.written) & self.is_step[ij] & (self.ep_start[ij] == start)
            reward += np.where(alive, disc * self.reward[ij], 0.0)
            last = np.where(alive, kj, last)
            disc = np.where(alive, disc * gamma, disc)
            alive &= ~(self.terminated[ij] | self.truncated[ij])
        il = last % s
        discount = disc * ~self.terminated[il]
        # o and o' in one kernel call (one parallel region), then split: two views of one array.
        ends, starts = np.concatenate((k - 1, last)), np.concatenate((start, start))
        if patches is None:
            both = self.history(ends, starts)
        elif blocks:
            both = self.history_blocks(ends, starts, *patches)
        else:
            both = self.history_patches(ends, starts, *patches)
        scan, next_scan = both[: len(k)], both[len(k) :]
        return {
            "scan": scan,
            "goal": self.goal[(k - 1) % s],
            "action": self.action[i],
            "reward": reward.astype(np.float32),
            "next_scan": next_scan,
            "next_goal": self.goal[il],
            "discount": discount.astype(np.float32),
        }

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the buffer (arrays, counters, RNG state) atomically to an .npz file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        n = min(self.written, self.n_slots)
        meta = np.array(
            [
                self.capacity,
                self.n_frames,
                self.n_beams,
                self.fps,
                self.written,
                -1 if self._episode is None else self._episode,
            ],
            dtype=np.int64,
        )
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(
                    f,
                    meta=meta,
                    geometry=np.array([self.fov_rad, self.max_range]),
                    rng=np.array(repr(self.rng.bit_generator.state)),
                    **{k: getattr(self, k)[:n] for k in self._ARRAYS},
                )
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def load(self, path: str | os.PathLike[str]) -> None:
        """Restore a buffer written by ``save`` into this (same-shaped) buffer."""
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in ("meta", "rng", *self._ARRAYS)}
        except FileNotFoundError:
            raise FileNotFoundError(f"replay buffer {path}: no such file") from None
        except (KeyError, OSError, EOFError, ValueError) as e:
            msg = str(e).splitlines()[0][:80] if str(e) else ""
            raise ValueError(f"replay buffer {path}: corrupt ({type(e).__name__}: {msg})") from None
        cap, nf, nb, fps, written, episode = (int(x) for x in data["meta"])
        if (cap, nf, nb, fps) != (self.capacity, self.n_frames, self.n_beams, self.fps):
            raise ValueError(
                f"replay buffer {path}: shape {(cap, nf, nb, fps)} does not match "
                f"{(self.capacity, self.n_frames, self.n_beams, self.fps)}"
            )
        n = min(written, self.n_slots)
        for k in self._ARRAYS:
            getattr(self, k)[:n] = data[k]
        self.written = written
        self._episode = None if episode < 0 else episode
        self._n_steps = int(self.is_step[:n].sum())
        slots = np.flatnonzero(self.terminated[:n] & self.is_step[:n])
        # global index of ring slot i: the newest k < written with k % n_slots == i
        self._terminals = np.sort(slots + self.n_slots * ((written - 1 - slots) // self.n_slots))
        self._new_terminals = []
        self.rng.bit_generator.state = ast.literal_eval(str(data["rng"]))

    def end_episode(self) -> None:
        """Close the open episode without a terminal step (e.g. before a resume): the next
        event must be ``add_reset``; n-step sums stop at the break."""
        self._episode = None
