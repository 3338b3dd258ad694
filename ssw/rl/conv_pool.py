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

Only the weight gets a gradient from ``conv_pool`` (the caller adds the bias after the pool);
``conv_pool_multi`` given the biases also returns theirs. The patches are data (the replay's
scans) and must not require one. ``supported`` says what is covered
(float32 CPU patches without grad, a pooling window of 4 positions, not tracing: TorchScript /
ONNX export cannot trace a numba call); the caller uses torch's ops otherwise. A NaN in the
conv output is not propagated by the pool as torch's is (the observations are finite).
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit, prange


@njit(cache=True)
def _pool_sample(y, b, N, pb, c0, bias, relu, out, arg):
    """Max-pool channels c0 .. c0 + C - 1 of one sample's conv output y[b] (T' N', C_all), rows
    t N' + n, in windows of 4 positions, (4 // pb, pb), into out[b] (T' // (4 // pb), N' // pb,
    C), and where each maximum came from into arg[b] (the row t N' + n). With ``relu``:
    out = relu(max + bias[c]) (max-pool and an added per-channel bias commute, as do max-pool
    and ReLU), the same float32 numbers as torch's ``F.relu(h + bias)``."""
    pt = 4 // pb
    T, C = y.shape[1] // N, out.shape[3]
    zero = np.float32(0.0)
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
def _pool_serial(y, N, pb, c0, bias, relu, out, arg):
    for b in range(y.shape[0]):
        _pool_sample(y, b, N, pb, c0, bias, relu, out, arg)


@njit(cache=True, parallel=True)
def _pool_parallel(y, N, pb, c0, bias, relu, out, arg):
    for b in prange(y.shape[0]):
        _pool_sample(y, b, N, pb, c0, bias, relu, out, arg)


@njit(cache=True, fastmath={"contract"})
def _weight_grad_rows(P, g, out, relu, arg, gW, gb, b0, b1):
    """gW (C, K) += the sum over samples b0..b1-1 and their pooled cells of g * the winning
    position's patch (P is (B, T' N', K), arg the flat winning positions); gb (C,) += the sum
    of g. With ``relu``, only over the cells whose output ``out`` is > 0 (ReLU's gradient)."""
    To, No, C = g.shape[1], g.shape[2], g.shape[3]
    K = P.shape[2]
    for b in range(b0, b1):
        for i in range(To):
            for j in range(No):
                for c in range(C):
                    gv = g[b, i, j, c]
                    if gv == 0.0 or (relu and not out[b, i, j, c] > 0.0):
                        continue  # nothing passes here
                    gb[c] += gv
                    row = P[b, arg[b, i, j, c]]
                    w = gW[c]
                    for k in range(K):
                        w[k] += gv * row[k]


@njit(cache=True)
def _weight_grad_serial(P, g, out, relu, arg, gW, gb):
    _weight_grad_rows(P, g, out, relu, arg, gW, gb, 0, g.shape[0])


@njit(cache=True, parallel=True)
def _weight_grad_parallel(P, g, out, relu, arg, gW, gb, parts):
    """As the serial one, the samples split into ``parts`` with a partial sum each."""
    B = g.shape[0]
    partial = np.zeros((parts, gW.shape[0], gW.shape[1]), dtype=gW.dtype)
    partial_b = np.zeros((parts, gb.shape[0]), dtype=gb.dtype)
    for p in prange(parts):
        _weight_grad_rows(
            P, g, out, relu, arg, partial[p], partial_b[p], p * B // parts, (p + 1) * B // parts
        )
    for p in range(parts):
        gW += partial[p]
        gb += partial_b[p]


class _PoolConv(torch.autograd.Function):
    """The max-pool (then, given a bias, + bias and ReLU) of one network's channels of a conv
    product computed outside (possibly shared with other networks, ``conv_pool_multi``); the
    gradient goes to that network's weight through the pool's winning patches, and to its
    bias."""

    @staticmethod
    def forward(ctx, y, patches, weight, bias, c0: int, pt: int, pb: int):
        # y: (B, T' N', C_all) float32 numpy, the product patches @ [W_0; W_1; ...]^T;
        # patches: (B, T', N', K) tensor; weight: (C, K), only for its shape and the graph;
        # bias: (C,) or None (no bias, no ReLU).
        b, t, n, k = patches.shape
        c = weight.shape[0]
        relu = bias is not None
        bias_np = bias.detach().numpy() if relu else np.zeros(c, dtype=np.float32)
        out = np.empty((b, t // pt, n // pb, c), dtype=np.float32)
        arg = np.empty((b, t // pt, n // pb, c), dtype=np.int32)
        # On numba's threads when torch may use more than one (the learner's setting).
        pool = _pool_parallel if torch.get_num_threads() > 1 else _pool_serial
        pool(y, n, pb, c0, bias_np, relu, out, arg)
        ctx.P = patches.contiguous().numpy().reshape(b, t * n, k)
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
            _weight_grad_parallel(ctx.P, g, ctx.out, ctx.relu, ctx.arg, gW, gb, threads)
        else:
            _weight_grad_serial(ctx.P, g, ctx.out, ctx.relu, ctx.arg, gW, gb)
        g_bias = torch.from_numpy(gb) if ctx.relu else None
        return None, None, torch.from_numpy(gW), g_bias, None, None, None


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
    return conv_pool_multi(patches, [weight], pool)[0]


def conv_pool_multi(
    patches: torch.Tensor,
    weights: list[torch.Tensor],
    pool: tuple[int, int],
    biases: list[torch.Tensor] | None = None,
) -> list[torch.Tensor]:
    """``[conv_pool(patches, w, pool) for w in weights]`` with one conv product for all; with
    ``biases``, ``relu(conv_pool(patches, w, pool) + bias)`` each, the bias and the ReLU done in
    the pool's kernel (the same numbers as torch's add and ReLU; 4 small ops less per trunk).

    Why: the product reads the patches (8.5 MB for a batch of 128) from memory once instead
    of once per network; the DDPG update runs the actor's and the critic's trunks on the
    same patches of o, the two target trunks on those of o'. Each result's gradient reaches
    its own weight only. Up to float32 rounding in the product the numbers are
    ``conv_pool``'s one network at a time (the product's blocking may differ with its width).
    """
    if not supported(patches, pool):
        raise ValueError(
            f"conv_pool: needs float32 CPU patches (B, T', N', K) without grad, untraced, and a "
            f"pooling window of 4 positions; got {tuple(patches.shape)} {patches.dtype}, "
            f"requires_grad={patches.requires_grad}, pool {tuple(pool)}"
        )
    k = patches.shape[3]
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
    b, t, n, _ = patches.shape
    w_all = weights[0] if len(weights) == 1 else torch.cat(weights)
    with torch.no_grad():  # the gradient comes from _PoolConv.backward
        y = torch.mm(patches.reshape(-1, k), w_all.t()).reshape(b, t * n, -1).numpy()
    out = []
    c0 = 0
    for i, weight in enumerate(weights):
        bias = None if biases is None else biases[i]
        out.append(_PoolConv.apply(y, patches, weight, bias, c0, int(pool[0]), int(pool[1])))
        c0 += weight.shape[0]
    return out
