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

Only the weight gets a gradient (the bias is added by the caller after the pool); the patches
are data (the replay's scans) and must not require one. ``supported`` says what is covered
(float32 CPU patches without grad, a pooling window of 4 positions, not tracing: TorchScript /
ONNX export cannot trace a numba call); the caller uses torch's ops otherwise. A NaN in the
conv output is not propagated by the pool as torch's is (the observations are finite).
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit, prange


@njit(cache=True)
def _pool_sample(y, b, N, pb, out, arg):
    """Max-pool one sample's conv output y[b] (T' N', C), rows t N' + n, in windows of 4
    positions, (4 // pb, pb), into out[b] (T' // (4 // pb), N' // pb, C), and where each
    maximum came from into arg[b] (the row t N' + n)."""
    pt = 4 // pb
    T, C = y.shape[1] // N, y.shape[2]
    for i in range(T // pt):
        for j in range(N // pb):
            f0 = i * pt * N + j * pb  # the window's rows in row-major order
            f1 = f0 + (1 // pb) * N + 1 % pb
            f2 = f0 + (2 // pb) * N + 2 % pb
            f3 = f0 + (3 // pb) * N + 3 % pb
            r0, r1, r2, r3 = y[b, f0], y[b, f1], y[b, f2], y[b, f3]
            o = out[b, i, j]
            g = arg[b, i, j]
            for c in range(C):
                # strict ">": a tie keeps the first position, as torch's max-pool
                m, q = r0[c], f0
                m, q = (r1[c], f1) if r1[c] > m else (m, q)
                m, q = (r2[c], f2) if r2[c] > m else (m, q)
                m, q = (r3[c], f3) if r3[c] > m else (m, q)
                o[c] = m
                g[c] = q


@njit(cache=True)
def _pool_serial(y, N, pb, out, arg):
    for b in range(y.shape[0]):
        _pool_sample(y, b, N, pb, out, arg)


@njit(cache=True, parallel=True)
def _pool_parallel(y, N, pb, out, arg):
    for b in prange(y.shape[0]):
        _pool_sample(y, b, N, pb, out, arg)


@njit(cache=True, fastmath={"contract"})
def _weight_grad_rows(P, g, arg, gW, b0, b1):
    """gW (C, K) += the sum over samples b0..b1-1 and their pooled cells of g * the winning
    position's patch (P is (B, T' N', K), arg the flat winning positions)."""
    To, No, C = g.shape[1], g.shape[2], g.shape[3]
    K = P.shape[2]
    for b in range(b0, b1):
        for i in range(To):
            for j in range(No):
                for c in range(C):
                    gv = g[b, i, j, c]
                    if gv == 0.0:  # the ReLU after the pool passes nothing here
                        continue
                    row = P[b, arg[b, i, j, c]]
                    w = gW[c]
                    for k in range(K):
                        w[k] += gv * row[k]


@njit(cache=True)
def _weight_grad_serial(P, g, arg, gW):
    _weight_grad_rows(P, g, arg, gW, 0, g.shape[0])


@njit(cache=True, parallel=True)
def _weight_grad_parallel(P, g, arg, gW, parts):
    """As the serial one, the samples split into ``parts`` with a partial sum each."""
    B = g.shape[0]
    partial = np.zeros((parts, gW.shape[0], gW.shape[1]), dtype=gW.dtype)
    for p in prange(parts):
        _weight_grad_rows(P, g, arg, partial[p], p * B // parts, (p + 1) * B // parts)
    for p in range(parts):
        gW += partial[p]


class _ConvPool(torch.autograd.Function):
    @staticmethod
    def forward(ctx, patches: torch.Tensor, weight: torch.Tensor, pt: int, pb: int):
        b, t, n, k = patches.shape
        # The conv as ScanTrunk.conv computes it (the same product: the same numbers).
        y = torch.mm(patches.reshape(-1, k), weight.t()).reshape(b, t * n, -1).numpy()
        c = y.shape[2]
        out = np.empty((b, t // pt, n // pb, c), dtype=np.float32)
        arg = np.empty((b, t // pt, n // pb, c), dtype=np.int32)
        # On numba's threads when torch may use more than one (the learner's setting).
        (_pool_parallel if torch.get_num_threads() > 1 else _pool_serial)(y, n, pb, out, arg)
        ctx.P = patches.contiguous().numpy().reshape(b, t * n, k)
        ctx.arg = arg
        ctx.shape = tuple(weight.shape)
        return torch.from_numpy(out)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        gW = np.zeros(ctx.shape, dtype=np.float32)
        g = grad_out.contiguous().numpy()
        threads = torch.get_num_threads()
        if threads > 1:
            _weight_grad_parallel(ctx.P, g, ctx.arg, gW, threads)
        else:
            _weight_grad_serial(ctx.P, g, ctx.arg, gW)
        return None, torch.from_numpy(gW), None, None


def supported(patches: torch.Tensor, pool: tuple[int, int]) -> bool:
    """Whether ``conv_pool`` covers this input and pooling window (else: torch's ops)."""
    return (
        not torch.jit.is_tracing()  # first: under a trace, shapes are traced values
        and patches.dtype == torch.float32
        and patches.device.type == "cpu"
        and patches.ndim == 4
        and not patches.requires_grad
        and pool[0] * pool[1] == 4
        and patches.shape[1] >= pool[0]
        and patches.shape[2] >= pool[1]
    )


def conv_pool(patches: torch.Tensor, weight: torch.Tensor, pool: tuple[int, int]) -> torch.Tensor:
    """max_pool2d(conv) without bias as (B, T' // pool[0], N' // pool[1], C).

    ``patches`` (B, T', N', K) float32 (``ssw.rl.networks.scan_patches``), no grad;
    ``weight`` (C, K) float32 (the conv kernel, flattened, input scaling folded in); the
    result carries a gradient to ``weight`` only."""
    if not supported(patches, pool):
        raise ValueError(
            f"conv_pool: needs float32 CPU patches (B, T', N', K) without grad, untraced, and a "
            f"pooling window of 4 positions; got {tuple(patches.shape)} {patches.dtype}, "
            f"requires_grad={patches.requires_grad}, pool {tuple(pool)}"
        )
    if weight.dtype != torch.float32 or weight.ndim != 2 or weight.shape[1] != patches.shape[3]:
        raise ValueError(
            f"conv_pool: weight {tuple(weight.shape)} {weight.dtype} does not match patches "
            f"{tuple(patches.shape)}"
        )
    return _ConvPool.apply(patches, weight, int(pool[0]), int(pool[1]))
