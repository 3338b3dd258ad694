"""Actor and critic of the paper (Sec. III-B, DESIGN.md §3), sized for a 2-core CPU.

Both networks read the observation in its physical units and normalise inside, so a caller
(trainer, ``DDPGPolicy``, ``ssw.deploy``) hands over ``scan`` [m] and ``goal`` as the env emits
them:

- ``scan`` (B, n_frames, n_beams) [m] -> divided by ``range_max_m``;
- ``goal`` (B, 4) = (distance [m], bearing [rad], v [m/s], omega [rad/s]) -> the 5 features
  (distance / goal_scale_m, cos bearing, sin bearing, v / v_max, omega / w_max); cos/sin keep the
  bearing continuous across +-pi.

Scan trunk (the paper: "a large kernel size on the column direction followed by a max-pooling
layer"; rows are time, columns are beams): one convolution with a small kernel along time and a
large kernel and stride along the beams, max-pooling, ReLU, a fully connected layer. The
convolution has a single input channel, so it is computed as im2col (``scan_patches``) + one
matrix product, which is several times faster on the CPU than ``nn.Conv2d`` for this shape
(same numbers, tested; the weights are stored as a Conv2d kernel). The goal features
(and, in the critic, the action) join after the convolution, as in the paper.

Near-range inputs (``NetConfig.near_sectors`` > 0; 0, the default, is the paper's network): a
departure from the paper, off by default. The newest frame is cut into ``near_sectors`` equal
sectors of the field of view; per sector, the proximity 1 - min(d, R) / R of its nearest return
and the closing c = (min(d_lag, R) - min(d, R)) / R against the frame ``near_lag_frames``
earlier (R = ``near_range_m``; the frames are heading-calibrated, so c includes the robot's own
motion, which is what matters for a collision). These 2 S features join the trunk features in
both networks. Why: the shipped ego's critic ranks "a collision within 10 steps" at an AUC of
0.785 while the newest frame's minimum range ahead alone ranks it at 0.906 (session 12,
``eval/critic_report.py``): the conv trunk carries the information, the value head does not use
it. ``expand_near_weights`` widens a checkpoint without the inputs by zero columns, so a
fine-tune starts from exactly the old function.

The actor outputs a = [a_x, a_y] = action_limit * tanh(.) (the paper's box [-1.5, 1.5]^2). The
critic Q(o, a) has its own trunk (classic DDPG: actor and critic share nothing).

Action mode (``NetConfig.action_mode``): "paper" (the default) is the box above, mapped to the
robot by v = |a|, omega = atan2(a_y, a_x) (``ssw.task.action``). "vw" is a departure from the
paper, off by default: the actor outputs the command itself, a = (v [m/s], omega [rad/s]) in
[0, v_max] x [-w_max, w_max] = mid + half * tanh(u) (forward only, as the paper's robot). Why: in
the paper's mapping full speed needs both outputs at a corner of the box (|a| >= 2 with
omega >= 0.72 rad/s) and a stop or a turn on the spot needs a ~= 0, a point inside it; the shipped
ego learned "full speed, steer, never brake" with both tanh's saturated (sessions 4-6), and the
clairvoyant planner itself loses 6 points on mapless-large in that mapping (92 % vs 98 %,
eval/reports/oracle). In "vw", braking, full speed straight ahead and a turn on the spot are each
one output at a bound. The critic reads the action as (a - mid) / half in [-1, 1]^2 either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ssw.rl import conv_pool
from ssw.rl.buffer import blocks_fit

NET_ACTION_MODES = ("paper", "vw")


@dataclass(frozen=True)
class NetConfig:
    """Shape of the actor and critic."""

    n_frames: int = 40
    """Rows of o_m: laser frames in the motion history."""
    n_beams: int = 216
    """Columns of o_m: pooled beams per frame."""
    conv_channels: int = 16
    """Output channels of the scan convolution."""
    conv_kernel: tuple[int, int] = (4, 16)
    """Kernel (time, beams): small along time, large along the beams."""
    conv_stride: tuple[int, int] = (4, 8)
    """Stride (time, beams)."""
    pool: tuple[int, int] = (2, 2)
    """Max-pooling window = stride (time, beams) after the convolution."""
    trunk_dim: int = 128
    """Width of the fully connected layer after the pooled convolution."""
    hidden_dim: int = 128
    """Width of the layer after the goal (and action) features join."""
    range_max_m: float = 10.0
    """Scan normalisation: o_m / range_max_m is in [0, 1]."""
    goal_scale_m: float = 10.0
    """Goal distance normalisation [m]."""
    v_max: float = 2.0
    """Speed normalisation [m/s] (the Jackal's limit)."""
    w_max: float = 4.0
    """Turn-rate normalisation [rad/s] (the Jackal's limit)."""
    action_limit: float = 1.5
    """Actor output bound in the "paper" mode: a in [-action_limit, action_limit]^2 (the
    paper's 1.5)."""
    action_mode: str = "paper"
    """"paper": a = [a_x, a_y] in the box above; "vw": a = (v, omega) in [0, v_max] x
    [-w_max, w_max] (module doc; a departure from the paper)."""
    near_sectors: int = 0
    """Sectors of the near-range inputs (module doc; 0: none, the paper's network)."""
    near_lag_frames: int = 10
    """Frames between the newest frame and the one the closing features compare it with
    (10 frames = 0.25 s at 40 Hz)."""
    near_range_m: float = 5.0
    """Range [m] beyond which the near-range inputs saturate."""

    def __post_init__(self) -> None:
        if self.action_mode not in NET_ACTION_MODES:
            raise ValueError(
                f"NetConfig.action_mode {self.action_mode!r} is unknown; valid: "
                f"{', '.join(NET_ACTION_MODES)}"
            )
        kt, kb = self.conv_kernel
        st, sb = self.conv_stride
        if not (1 <= kt <= self.n_frames and 1 <= kb <= self.n_beams and st >= 1 and sb >= 1):
            raise ValueError(
                f"NetConfig: conv_kernel {self.conv_kernel} / conv_stride {self.conv_stride} "
                f"do not fit o_m of ({self.n_frames}, {self.n_beams})"
            )
        pt, pb = self.pool
        t_out, b_out = self.conv_out_shape()
        if not (1 <= pt <= t_out and 1 <= pb <= b_out):
            raise ValueError(
                f"NetConfig: pool {self.pool} does not fit the conv output {t_out, b_out}"
            )
        if self.near_sectors:
            self._check_near()

    def _check_near(self) -> None:
        """The near-range inputs are read from the conv patches: they must hold both frames
        and every beam exactly once in the order of the frame."""
        kb, sb = self.conv_kernel[1], self.conv_stride[1]
        where = "NetConfig.near_sectors"
        if self.near_sectors < 0 or self.n_beams % self.near_sectors:
            raise ValueError(f"{where} {self.near_sectors} must divide n_beams {self.n_beams}")
        if not 1 <= self.near_lag_frames < self.n_frames:
            raise ValueError(
                f"NetConfig.near_lag_frames must be in [1, {self.n_frames}), "
                f"got {self.near_lag_frames}"
            )
        if not self.near_range_m > 0.0:
            raise ValueError(f"NetConfig.near_range_m must be > 0, got {self.near_range_m}")
        if kb < sb or (self.n_beams - kb) % sb:
            raise ValueError(
                f"{where}: conv_kernel {self.conv_kernel} / conv_stride {self.conv_stride} "
                "must tile every beam (kernel >= stride, the last patch ending at the last beam)"
            )
        for row in (self.n_frames - 1, self.n_frames - 1 - self.near_lag_frames):
            _patch_row(row, self)  # raises when no patch holds the row

    def action_box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(low, high) of the actor's action, per axis."""
        if self.action_mode == "vw":
            return (0.0, -self.w_max), (self.v_max, self.w_max)
        lim = self.action_limit
        return (-lim, -lim), (lim, lim)

    def action_mid_half(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(mid, half-width) of the action box per axis: a = mid + half * tanh(u)."""
        lo, hi = self.action_box()
        mid = tuple(0.5 * (h + l) for l, h in zip(lo, hi, strict=True))
        half = tuple(0.5 * (h - l) for l, h in zip(lo, hi, strict=True))
        return mid, half  # type: ignore[return-value]

    def near_features(self) -> int:
        """Number of near-range inputs (2 per sector)."""
        return 2 * self.near_sectors

    def features_dim(self) -> int:
        """Width of the scan features the heads read: trunk + near-range inputs."""
        return self.trunk_dim + self.near_features()

    def conv_out_shape(self) -> tuple[int, int]:
        """(time, beams) of the convolution's output."""
        (kt, kb), (st, sb) = self.conv_kernel, self.conv_stride
        return (self.n_frames - kt) // st + 1, (self.n_beams - kb) // sb + 1

    def pooled_features(self) -> int:
        """Number of features after max-pooling."""
        t_out, b_out = self.conv_out_shape()
        return self.conv_channels * (t_out // self.pool[0]) * (b_out // self.pool[1])


GOAL_FEATURES = 5


def goal_features(goal: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """(B, 4) raw o_g -> (B, 5) normalised features (see module doc)."""
    d, b, v, w = goal.unbind(-1)
    return torch.stack(
        (d / cfg.goal_scale_m, torch.cos(b), torch.sin(b), v / cfg.v_max, w / cfg.w_max), dim=-1
    )


def scan_patches(scan_m: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """The convolution's input patches (im2col) of o_m (B, T, N) [m]: (B, T', N', kt * kb).

    Computed once per observation batch and shared by every trunk that reads it (the DDPG
    update feeds the same patches of o to the actor and the critic, of o' to both targets).
    """
    (kt, kb), (st, sb) = cfg.conv_kernel, cfg.conv_stride
    p = scan_m.unfold(1, kt, st).unfold(2, kb, sb)  # (B, T', N', kt, kb), a view
    return p.reshape(*p.shape[:3], kt * kb)  # the one copy


def scan_blocks(scan_m: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """o_m (B, T, N) [m] cut into non-overlapping blocks of stride size, (B, T', NB, st, sb):
    blocks[b, t, n, k, c] = scan_m[b, t st + k, n sb + c], for a conv whose patches are two
    neighbouring blocks (``uses_blocks``; the shipped kernel (4, 16) at stride (4, 8)). The
    scan's own numbers, half the bytes of ``scan_patches`` (each beam is in two patches)."""
    if not uses_blocks(cfg):
        raise ValueError(
            f"NetConfig: conv kernel {cfg.conv_kernel} / stride {cfg.conv_stride} do not tile "
            f"({cfg.n_frames}, {cfg.n_beams}) scans in blocks (needs kernel = (st, 2 sb))"
        )
    (st, sb) = cfg.conv_stride
    b, t, n = scan_m.shape
    return scan_m.reshape(b, t // st, st, n // sb, sb).permute(0, 1, 3, 2, 4).contiguous()


def uses_blocks(cfg: NetConfig) -> bool:
    """Whether the conv's patches tile o_m as pairs of blocks (``scan_blocks``)."""
    return blocks_fit(cfg.conv_kernel, cfg.conv_stride, cfg.n_frames, cfg.n_beams)


def patches_from_blocks(blocks: torch.Tensor) -> torch.Tensor:
    """``scan_patches`` (B, T', NB - 1, st 2 sb) of the scan that ``scan_blocks`` cut into
    ``blocks`` (B, T', NB, st, sb): patch (t, n) is blocks n and n + 1 side by side."""
    pair = torch.cat((blocks[:, :, :-1], blocks[:, :, 1:]), dim=-1)  # (B, T', N', st, 2 sb)
    return pair.reshape(*pair.shape[:3], -1)


def as_patches(scan: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """The conv's patches of an observation batch given as scans (B, T, N) [m], as patches
    (B, T', N', K) (returned as is) or as blocks (B, T', NB, st, sb)."""
    if scan.ndim == 3:
        return scan_patches(scan, cfg)
    if scan.ndim == 5:
        return patches_from_blocks(scan)
    return scan


def _patch_row(row: int, cfg: NetConfig) -> tuple[int, int]:
    """(time patch, row offset inside it) that holds frame ``row`` of o_m."""
    (kt, _), (st, _) = cfg.conv_kernel, cfg.conv_stride
    t_out = cfg.conv_out_shape()[0]
    tp = min(row // st, t_out - 1)
    off = row - tp * st
    if not 0 <= off < kt:
        raise ValueError(
            f"NetConfig: frame {row} of o_m is in no conv patch (kernel {cfg.conv_kernel}, "
            f"stride {cfg.conv_stride}); near-range inputs need it"
        )
    return tp, off


def frame_from_patches(patches: torch.Tensor, row: int, cfg: NetConfig) -> torch.Tensor:
    """Frame ``row`` of o_m (B, n_beams) [m], read back from ``scan_patches`` (B, T', N', kt kb)
    or from ``scan_blocks`` (B, T', NB, st, sb)."""
    (_, kb), (st, sb) = cfg.conv_kernel, cfg.conv_stride
    if patches.ndim == 5:
        return patches[:, row // st, :, row % st, :].flatten(1)
    tp, off = _patch_row(row, cfg)
    rows = patches[:, tp, :, off * kb : (off + 1) * kb]  # (B, N', kb)
    # Each patch starts sb beams after the one before: its first sb beams, then the whole last one.
    return torch.cat((rows[:, :-1, :sb].flatten(1), rows[:, -1, :]), dim=1)


def near_range_features(patches: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """The near-range inputs (B, 2 near_sectors) (module doc) from ``scan_patches``."""
    s, r = cfg.near_sectors, cfg.near_range_m
    newest = cfg.n_frames - 1

    def sector_min(row: int) -> torch.Tensor:
        f = frame_from_patches(patches, row, cfg)
        return f.reshape(f.shape[0], s, -1).amin(dim=-1).clamp(max=r)

    d_now = sector_min(newest)
    d_lag = sector_min(newest - cfg.near_lag_frames)
    return torch.cat((1.0 - d_now / r, (d_lag - d_now) / r), dim=-1)


def expand_near_weights(state: dict[str, torch.Tensor], cfg: NetConfig) -> dict[str, torch.Tensor]:
    """An actor's or critic's state dict without near-range inputs, widened for ``cfg``: zero
    columns for the new inputs in the layer after the trunk (``fc.weight``), so the network
    computes exactly the function it computed before. Anything else is returned unchanged."""
    n = cfg.near_features()
    w = state.get("fc.weight")
    if not n or w is None:
        return state
    t = cfg.trunk_dim
    out = dict(state)
    out["fc.weight"] = torch.cat((w[:, :t], w.new_zeros(w.shape[0], n), w[:, t:]), dim=1)
    return out


class ScanTrunk(nn.Module):
    """o_m [m] -> conv (im2col + matmul) -> max-pool -> ReLU -> Linear -> ReLU.

    CPU savings that leave the function unchanged: the 1 / range_max_m input scaling is folded
    into the conv weights; the per-channel bias is added after the max-pool and max-pool and
    ReLU commute, so both run on the 4x smaller pooled tensor; the conv output is laid out
    (B, T', N', C), i.e. NCHW in channels-last strides, which max_pool2d reads without a copy,
    and it is flattened in that (time, beam, channel) order, also without a copy. The max-pool
    and the conv's weight gradient run in ``ssw.rl.conv_pool`` (the same forward numbers, the
    gradient computed over the pool's winning positions only) where it covers the input. Its
    inputs: the patches (``scan_patches``) or, the trainer's, the blocks they are cut from
    (``scan_blocks``, where ``uses_blocks``).
    """

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        kt, kb = cfg.conv_kernel
        c = cfg.conv_channels
        # Conv2d(1, c, kernel) layout, initialised like nn.Conv2d (on the normalised scan).
        self.conv_weight = nn.Parameter(torch.empty(c, 1, kt, kb))
        self.conv_bias = nn.Parameter(torch.empty(c))
        nn.init.kaiming_uniform_(self.conv_weight, a=math.sqrt(5))
        bound = 1.0 / math.sqrt(kt * kb)
        nn.init.uniform_(self.conv_bias, -bound, bound)
        self.fc = nn.Linear(cfg.pooled_features(), cfg.trunk_dim)

    def _weight_2d(self) -> torch.Tensor:
        """The conv kernel as (C, kt kb), the input scaling 1 / range_max_m folded in."""
        w = self.conv_weight
        return w.reshape(w.shape[0], -1) * (1.0 / self.cfg.range_max_m)

    def conv(self, patches: torch.Tensor) -> torch.Tensor:
        """Patches (B, T', N', kt kb) (or blocks, ``as_patches``) of the scan [m] -> conv output
        without bias, (B, C, T', N') in channels-last strides = F.conv2d(scan / range_max_m,
        conv_weight, None, stride)."""
        patches = as_patches(patches, self.cfg)
        b, t_out, n_out, k = patches.shape
        y = torch.mm(patches.reshape(-1, k), self._weight_2d().t())  # (B T' N', C)
        return y.reshape(b, t_out, n_out, -1).permute(0, 3, 1, 2)

    def pooled(self, patches: torch.Tensor) -> torch.Tensor:
        """relu(maxpool(conv2d(scan / range_max_m) + bias)) as (B, T'', N'', C)."""
        if conv_pool.supported(patches, self.cfg.pool):
            # The same forward numbers; a cheaper weight gradient (ssw.rl.conv_pool).
            h = conv_pool.conv_pool(patches, self._weight_2d(), self.cfg.pool)
        else:
            h = F.max_pool2d(self.conv(patches), self.cfg.pool).permute(0, 2, 3, 1)
        return F.relu(h + self.conv_bias)

    def encode(self, patches: torch.Tensor) -> torch.Tensor:
        """Trunk features (B, trunk_dim) from ``scan_patches`` (or ``scan_blocks``)."""
        return self.encode_pooled(self.pooled(patches))

    def encode_pooled(self, pooled: torch.Tensor) -> torch.Tensor:
        """Trunk features (B, trunk_dim) from ``pooled``'s output."""
        return F.relu(self.fc(pooled.flatten(1)))

    def forward(self, scan_m: torch.Tensor) -> torch.Tensor:
        return self.encode(scan_patches(scan_m, self.cfg))


def scan_features(trunk: ScanTrunk, patches: torch.Tensor) -> torch.Tensor:
    """What a head reads of the scan: the trunk's features, then the near-range inputs."""
    return _with_near(trunk.encode(patches), trunk.cfg, patches)


def _with_near(h: torch.Tensor, cfg: NetConfig, patches: torch.Tensor) -> torch.Tensor:
    if cfg.near_sectors:
        h = torch.cat((h, near_range_features(patches, cfg)), dim=-1)
    return h


def shared_scan_features(trunks: list[ScanTrunk], patches: torch.Tensor) -> list[torch.Tensor]:
    """``[scan_features(t, patches) for t in trunks]`` with one conv product for all trunks
    (``ssw.rl.conv_pool.conv_pool_multi``: the patches are read from memory once). Each
    result's gradient reaches its own trunk only. Falls back to one trunk at a time where
    ``conv_pool`` does not cover the input or the trunks' pooling windows differ."""
    pools = {t.cfg.pool for t in trunks}
    if len(trunks) < 2 or len(pools) > 1 or not conv_pool.supported(patches, trunks[0].cfg.pool):
        return [scan_features(t, patches) for t in trunks]
    hs = conv_pool.conv_pool_multi(
        patches, [t._weight_2d() for t in trunks], trunks[0].cfg.pool, [t.conv_bias for t in trunks]
    )
    return [_with_near(t.encode_pooled(h), t.cfg, patches) for t, h in zip(trunks, hs, strict=True)]


def _init_last(layer: nn.Linear, scale: float = 3e-3) -> None:
    """DDPG's final-layer init (Lillicrap et al.: U(-3e-3, 3e-3)) so initial outputs are ~0."""
    nn.init.uniform_(layer.weight, -scale, scale)
    nn.init.uniform_(layer.bias, -scale, scale)


class _ActionScale:
    """a = squash(u) = mid + half * tanh(u) and its inverse normalisation (a - mid) / half.

    The "paper" mode keeps the scalar expressions a = action_limit * tanh(u) and
    a * (1 / action_limit), so its numbers are those of every checkpoint trained before the
    mode existed."""

    def __init__(self, cfg: NetConfig) -> None:
        self.paper = cfg.action_mode == "paper"
        self.limit = cfg.action_limit
        mid, half = cfg.action_mid_half()
        self.mid = torch.tensor(mid, dtype=torch.float32)
        self.half = torch.tensor(half, dtype=torch.float32)
        self.inv_half = 1.0 / self.half

    def squash(self, u: torch.Tensor) -> torch.Tensor:
        if self.paper:
            return self.limit * torch.tanh(u)
        return torch.addcmul(self.mid, self.half, torch.tanh(u))

    def normalise(self, a: torch.Tensor) -> torch.Tensor:
        if self.paper:
            return a * (1.0 / self.limit)
        return (a - self.mid) * self.inv_half


class Actor(nn.Module):
    """pi(o) = mid + half * tanh(MLP([scan features(o_m), goal features])) (the paper's box:
    action_limit * tanh(.)); the scan features are the trunk's, then the near-range inputs if
    ``near_sectors`` (``scan_features``)."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.trunk = ScanTrunk(cfg)
        self.fc = nn.Linear(cfg.features_dim() + GOAL_FEATURES, cfg.hidden_dim)
        self.out = nn.Linear(cfg.hidden_dim, 2)
        self._scale = _ActionScale(cfg)
        _init_last(self.out)

    def squash(self, u: torch.Tensor) -> torch.Tensor:
        """a (B, 2) from the pre-tanh outputs u: mid + half * tanh(u) per axis."""
        return self._scale.squash(u)

    def forward(self, scan_m: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """a (B, 2) for scan (B, n_frames, n_beams) [m] and goal (B, 4)."""
        return self.from_patches(scan_patches(scan_m, self.cfg), goal)

    def from_patches(self, patches: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.squash(self.preact_from_patches(patches, goal))

    def preact_from_patches(self, patches: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """The pre-tanh outputs u (B, 2): a = squash(u)."""
        return self.preact_gf(scan_features(self.trunk, patches), goal_features(goal, self.cfg))

    def preact_gf(self, feats: torch.Tensor, goal_feats: torch.Tensor) -> torch.Tensor:
        """u (B, 2) from the scan features and the goal's features (``goal_features``)."""
        return self.out(F.relu(self.fc(torch.cat((feats, goal_feats), dim=-1))))


class Critic(nn.Module):
    """Q(o, a) = MLP([scan features(o_m), goal features, (a - mid) / half]) (scan features as
    in ``Actor``; the paper's box: a / action_limit).

    ``features(patches)`` and ``head(features, goal, action)`` are exposed separately so the
    DDPG update can reuse the trunk features of o for the actor loss (see ``ssw.rl.ddpg``).
    """

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.trunk = ScanTrunk(cfg)
        self.fc = nn.Linear(cfg.features_dim() + GOAL_FEATURES + 2, cfg.hidden_dim)
        self.out = nn.Linear(cfg.hidden_dim, 1)
        self._scale = _ActionScale(cfg)
        _init_last(self.out)

    def features(self, patches: torch.Tensor) -> torch.Tensor:
        """Scan features (trunk, then the near-range inputs if any) from ``scan_patches(scan)``."""
        return scan_features(self.trunk, patches)

    def head(self, feats: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.head_gf(feats, goal_features(goal, self.cfg), action)

    def head_gf(
        self, feats: torch.Tensor, goal_feats: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        """Q (B,) from the scan features, the goal's features (``goal_features``) and a."""
        h = torch.cat((feats, goal_feats, self._scale.normalise(action)), dim=-1)
        return self.out(F.relu(self.fc(h))).squeeze(-1)

    def forward(
        self, scan_m: torch.Tensor, goal: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        """Q (B,) for scan (B, n_frames, n_beams) [m], goal (B, 4), action (B, 2)."""
        return self.head(self.features(scan_patches(scan_m, self.cfg)), goal, action)
