"""The scan trunk's max-pooling and conv weight gradient as numba kernels (the learner's CPU).

``conv_pool(patches, weight, pool)`` = ``F.max_pool2d(conv(patches), pool)`` of
``ssw.rl.networks.ScanTrunk`` as (B, T'', N'', C). The forward numbers are the same (the conv
is the same torch product; the pool keeps the first maximum of a window in row-major order, as
torch's max-pool does); the weight gradient equals torch's up to float32 summation order.
What it saves (measured on this project's 2-core VM, one thread, batch 128: 33,280 conv
positions x 16 channels): torch's max-pool backward scatters into a zeroed conv-sized tensor
(~1.5 ms) and the conv's weight gradient is then a product over every conv position (~3.7 ms),
although only each pooling window's winner (a quarter of them), and of those only the ones the
ReLU after the pool lets through, receive a gradient. Here the forward's pool records where each
maximum came from, and the backward accumulates the weight gradient over those positions alone
(~1 ms). The DDPG update: 10-13 % less time (``benchmarks/bench_train.py`` prints both).

``conv_pool_multi`` runs several networks' convs on the same patches as one product (the
patches are read once) and, given the biases, adds them and applies the ReLU in the pool's
kernel (the bias gradient comes from the same backward kernel).

Blocks (the trainer's batches where the conv allows it, ``ssw.rl.networks.scan_blocks``): the
shipped kernel (4, 16) at stride (4, 8) reads every beam in two patches, so the overlapping
patches are twice the scan's bytes (8.5 MB for a batch of 128). Cut into non-overlapping
(4, 8) blocks, a patch is blocks n and n + 1 side by side: the conv is then block n @ W_left +
block n + 1 @ W_right (two products over the same rows, one shifted by a row), and a winning
patch for the weight gradient is 64 contiguous floats of the blocks. Measured (same process,
the two layouts in turn, batch 128, 2 threads): sampling 2.9 ms instead of 3.8 ms and the
whole sample + update ~10 % faster (``benchmarks/bench_train.py`` prints both); the sampling
is ~2.1-2.3 ms since the buffer writes the blocks without a scratch row.

Only the weight gets a gradient from ``conv_pool`` (the caller adds the bias after the pool);
``conv_pool_multi`` given the biases also returns theirs. The patches are data (the replay's
scans) and must not require one. ``supported`` says what is covered
(float32 CPU patches or blocks without grad, a pooling window of 4 positions, not tracing: TorchScript /
ONNX export cannot trace a numba call); the caller uses torch's ops otherwise. A NaN in the
conv output is not propagated by the pool as torch's is (the observations are finite).
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit, prange


@njit(cache=True)
def _pool_sample(y, b, N, ncol, pb, c0, bias, relu, out, arg):
    """Max-pool channels c0 .. c0 + C - 1 of one sample's conv output y[b] (T' N, C_all), rows
    t N + n for the conv columns n < ``ncol`` (N >= ncol: the row stride), in windows of 4
    positions, (4 // pb, pb), into out[b] (T' // (4 // pb), ncol // pb, C), and where each
    maximum came from into arg[b] (the row t N + n). With ``relu``:
    out = relu(max + bias[c]) (max-pool and an added per-channel bias commute, as do max-pool
    and ReLU), the same float32 numbers as torch's ``F.relu(h + bias)``."""
    pt = 4 // pb
    T, C = y.shape[1] // N, out.shape[3]
    zero = np.float32(0.0)
    for i in range(T // pt):
        for j in range(ncol // pb):
            f0 = i * pt * N + j * pb  # the window's rows in row-major order
            f1 = f0 + (1 // pb) * N + 1 % pb
            f2 = f0 + (2 // pb) * N + 2 % pb
            f3 = f0 + (3 // pb) * N + 3 % pb
            r0, r1, r2, r3 = y[b, f0], y[b, f1], y[b, f2], y[b, f3]
            o = out[b, i, j]
            g = arg[b, i, j]
            for c in range(C):
                # strict ">": a tie keeps the first position, as torch's max-pool
                d = c0 + c
                m, q = r0[d], f0
                m, q = (r1[d], f1) if r1[d] > m else (m, q)
                m, q = (r2[d], f2) if r2[d] > m else (m, q)
                m, q = (r3[d], f3) if r3[d] > m else (m, q)
                if relu:
                    m = m + bias[c]
                    m = m if m > zero else zero
                o[c] = m
                g[c] = q


@njit(cache=True)
def _pool_serial(y, N, ncol, pb, c0, bias, relu, out, arg):
    for b in range(y.shape[0]):
        _pool_sample(y, b, N, ncol, pb, c0, bias, relu, out, arg)


@njit(cache=True, parallel=True)
def _pool_parallel(y, N, ncol, pb, c0, bias, relu, out, arg):
    for b in prange(y.shape[0]):
        _pool_sample(y, b, N, ncol, pb, c0, bias, relu, out, arg)


@njit(cache=True, fastmath={"contract"})
def _weight_grad_rows(P, step, g, out, relu, arg, gW, gb, b0, b1):
    """gW (C, K) += the sum over samples b0..b1-1 and their pooled cells of g * the winning
    position's patch, the K floats P[b, r step : r step + K] for winning row r = arg (P is
    (B, L): patches (T' N' K) with step K, or blocks with step K / 2, where a patch is two
    neighbouring blocks); gb (C,) += the sum of g. With ``relu``, only over the cells whose
    output ``out`` is > 0 (ReLU's gradient)."""
    To, No, C = g.shape[1], g.shape[2], g.shape[3]
    K = gW.shape[1]
    for b in range(b0, b1):
        for i in range(To):
            for j in range(No):
                for c in range(C):
                    gv = g[b, i, j, c]
                    if gv == 0.0 or (relu and not out[b, i, j, c] > 0.0):
                        continue  # nothing passes here
                    gb[c] += gv
                    r0 = arg[b, i, j, c] * step
                    row = P[b, r0 : r0 + K]
                    w = gW[c]
                    for k in range(K):
                        w[k] += gv * row[k]


@njit(cache=True)
def _weight_grad_serial(P, step, g, out, relu, arg, gW, gb):
    _weight_grad_rows(P, step, g, out, relu, arg, gW, gb, 0, g.shape[0])


@njit(cache=True, parallel=True)
def _weight_grad_parallel(P, step, g, out, relu, arg, gW, gb, parts):
    """As the serial one, the samples split into ``parts`` with a partial sum each."""
    B = g.shape[0]
    partial = np.zeros((parts, gW.shape[0], gW.shape[1]), dtype=gW.dtype)
    partial_b = np.zeros((parts, gb.shape[0]), dtype=gb.dtype)
    for p in prange(parts):
        _weight_grad_rows(
            P,
            step,
            g,
            out,
            relu,
            arg,
            partial[p],
            partial_b[p],
            p * B // parts,
            (p + 1) * B // parts,
        )
    for p in range(parts):
        gW += partial[p]
        gb += partial_b[p]


def _pair_order(weight: torch.Tensor, st: int, sb: int) -> torch.Tensor:
    """A conv kernel (C, st * 2 sb) in patch order (frame, beam) -> block-pair order: the
    st x sb half read from block n, then the half read from block n + 1 (``scan_blocks``)."""
    return weight.reshape(weight.shape[0], st, 2, sb).permute(0, 2, 1, 3).reshape(weight.shape)


def _patch_order(g: np.ndarray, st: int, sb: int) -> np.ndarray:
    """The inverse of ``_pair_order`` (for a gradient computed in block-pair order)."""
    return np.ascontiguousarray(g.reshape(g.shape[0], 2, st, sb).transpose(0, 2, 1, 3)).reshape(
        g.shape
    )


class _PoolConv(torch.autograd.Function):
    """The max-pool (then, given a bias, + bias and ReLU) of one network's channels of a conv
    product computed outside (possibly shared with other networks, ``conv_pool_multi``); the
    gradient goes to that network's weight through the pool's winning patches, and to its
    bias."""

    @staticmethod
    def forward(ctx, y, x, weight, bias, c0: int, pt: int, pb: int):
        # y: (B, T' N, C_all) float32 numpy, the conv output of every network, row t N + n;
        # x: the patches (B, T', N', K), N = N', or the blocks (B, T', NB, st, sb), N = NB,
        # N' = NB - 1 (a patch is blocks n and n + 1); weight: (C, K), for its shape and the
        # graph; bias: (C,) or None (no bias, no ReLU).
        blocks = x.ndim == 5
        b, t, n = x.shape[:3]
        ncol = n - 1 if blocks else n
        c = weight.shape[0]
        relu = bias is not None
        bias_np = bias.detach().numpy() if relu else np.zeros(c, dtype=np.float32)
        out = np.empty((b, t // pt, ncol // pb, c), dtype=np.float32)
        arg = np.empty((b, t // pt, ncol // pb, c), dtype=np.int32)
        # On numba's threads when torch may use more than one (the learner's setting).
        pool = _pool_parallel if torch.get_num_threads() > 1 else _pool_serial
        pool(y, n, ncol, pb, c0, bias_np, relu, out, arg)
        ctx.P = x.contiguous().numpy().reshape(b, -1)
        ctx.step = x.shape[3] * x.shape[4] if blocks else x.shape[3]
        ctx.blocks = (x.shape[3], x.shape[4]) if blocks else None
        ctx.arg, ctx.out, ctx.relu = arg, out, relu
        ctx.shape = tuple(weight.shape)
        return torch.from_numpy(out)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        gW = np.zeros(ctx.shape, dtype=np.float32)
        gb = np.zeros(ctx.shape[0], dtype=np.float32)
        g = grad_out.contiguous().numpy()
        threads = torch.get_num_threads()
        if threads > 1:
            _weight_grad_parallel(ctx.P, ctx.step, g, ctx.out, ctx.relu, ctx.arg, gW, gb, threads)
        else:
            _weight_grad_serial(ctx.P, ctx.step, g, ctx.out, ctx.relu, ctx.arg, gW, gb)
        if ctx.blocks is not None:  # computed in block-pair order
            gW = _patch_order(gW, *ctx.blocks)
        g_bias = torch.from_numpy(gb) if ctx.relu else None
        return None, None, torch.from_numpy(gW), g_bias, None, None, None


def supported(patches: torch.Tensor, pool: tuple[int, int]) -> bool:
    """Whether ``conv_pool`` covers this input, the conv's patches (B, T', N', K) or its
    blocks (B, T', NB, st, sb) (``ssw.rl.networks.scan_blocks``), and pooling window (else:
    torch's ops)."""
    if torch.jit.is_tracing() or patches.ndim not in (4, 5):  # tracing: shapes are traced
        return False
    ncol = patches.shape[2] - 1 if patches.ndim == 5 else patches.shape[2]
    return (
        patches.dtype == torch.float32
        and patches.device.type == "cpu"
        and not patches.requires_grad
        and pool[0] * pool[1] == 4
        and patches.shape[1] >= pool[0]
        and ncol >= pool[1]
    )


def conv_pool(patches: torch.Tensor, weight: torch.Tensor, pool: tuple[int, int]) -> torch.Tensor:
    """max_pool2d(conv) without bias as (B, T' // pool[0], N' // pool[1], C).

    ``patches`` (B, T', N', K) float32 (``ssw.rl.networks.scan_patches``) or the blocks they
    are cut from (B, T', N' + 1, st, sb) (``scan_blocks``), no grad; ``weight`` (C, K) float32
    (the conv kernel, flattened, input scaling folded in); the result carries a gradient to
    ``weight`` only."""
    return conv_pool_multi(patches, [weight], pool)[0]


def _conv_product(x: torch.Tensor, w_all: torch.Tensor) -> np.ndarray:
    """The conv output of every network, (B, T' N, C_all) float32 numpy, row t N + n: of the
    patches (N = N'), one product; of the blocks (N = NB), conv(t, n) = block(t, n) @ W_left
    + block(t, n + 1) @ W_right, two products over the blocks as rows of one matrix, the second
    shifted by one row (the row n = NB - 1 of each time step is not a conv position; the pool
    does not read it)."""
    with torch.no_grad():  # the gradient comes from _PoolConv.backward
        if x.ndim == 4:
            b, t, n, k = x.shape
            return torch.mm(x.reshape(-1, k), w_all.t()).reshape(b, t * n, -1).numpy()
        b, t, n, st, sb = x.shape
        h = st * sb
        rows = x.reshape(-1, h)  # (B T' NB, h), block after block
        wp = _pair_order(w_all, st, sb)
        y = torch.empty(rows.shape[0], w_all.shape[0])
        torch.mm(rows[:-1], wp[:, :h].t(), out=y[:-1])
        y[:-1].addmm_(rows[1:], wp[:, h:].t())
        y[-1] = 0.0  # not a conv position (n = NB - 1)
        return y.reshape(b, t * n, -1).numpy()


def conv_pool_multi(
    patches: torch.Tensor,
    weights: list[torch.Tensor],
    pool: tuple[int, int],
    biases: list[torch.Tensor] | None = None,
) -> list[torch.Tensor]:
    """``[conv_pool(patches, w, pool) for w in weights]`` with one conv product for all; with
    ``biases``, ``relu(conv_pool(patches, w, pool) + bias)`` each, the bias and the ReLU done in
    the pool's kernel (the same numbers as torch's add and ReLU; 4 small ops less per trunk).

    Why: the product reads the patches (8.5 MB for a batch of 128; the blocks, 4.4 MB) from
    memory once instead of once per network; the DDPG update runs the actor's and the critic's
    trunks on the same patches of o, the two target trunks on those of o'. Each result's
    gradient reaches its own weight only. Up to float32 rounding in the product the numbers
    are ``conv_pool``'s one network at a time (the product's blocking may differ with its
    width; of the blocks, each conv value is the sum of two half products).
    """
    if not supported(patches, pool):
        raise ValueError(
            f"conv_pool: needs float32 CPU patches (B, T', N', K) or blocks (B, T', NB, st, sb) "
            f"without grad, untraced, and a pooling window of 4 positions; got "
            f"{tuple(patches.shape)} {patches.dtype}, requires_grad={patches.requires_grad}, "
            f"pool {tuple(pool)}"
        )
    k = patches.shape[3] * patches.shape[4] * 2 if patches.ndim == 5 else patches.shape[3]
    for weight in weights:
        if weight.dtype != torch.float32 or weight.ndim != 2 or weight.shape[1] != k:
            raise ValueError(
                f"conv_pool: weight {tuple(weight.shape)} {weight.dtype} does not match patches "
                f"{tuple(patches.shape)}"
            )
    if biases is not None and (
        len(biases) != len(weights)
        or any(
            bias.dtype != torch.float32 or bias.shape != (w.shape[0],)
            for bias, w in zip(biases, weights, strict=False)
        )
    ):
        raise ValueError("conv_pool: biases must be float32 (C,), one per weight")
    w_all = weights[0] if len(weights) == 1 else torch.cat(weights)
    y = _conv_product(patches, w_all.detach())
    out = []
    c0 = 0
    for i, weight in enumerate(weights):
        bias = None if biases is None else biases[i]
        out.append(_PoolConv.apply(y, patches, weight, bias, c0, int(pool[0]), int(pool[1])))
        c0 += weight.shape[0]
    return out
