"""The numba max-pool + conv weight gradient (ssw.rl.conv_pool) against torch's ops."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from ssw.rl import conv_pool
from ssw.rl.networks import NetConfig, ScanTrunk, scan_patches, shared_scan_features

CFG = NetConfig()


def _torch_conv_pool(patches: torch.Tensor, w: torch.Tensor, pool) -> torch.Tensor:
    b, t, n, k = patches.shape
    y = torch.mm(patches.reshape(-1, k), w.t()).reshape(b, t, n, -1).permute(0, 3, 1, 2)
    return F.max_pool2d(y, pool).permute(0, 2, 3, 1)


def _patches(seed: int, batch: int = 8) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    scan = torch.rand(batch, CFG.n_frames, CFG.n_beams, generator=g) * 10.0
    return scan_patches(scan, CFG)


@pytest.mark.parametrize("pool", [(2, 2), (1, 4), (4, 1)])
def test_forward_is_torchs_and_gradient_matches(pool):
    patches = _patches(0)
    g = torch.Generator().manual_seed(1)
    w = (torch.rand(16, patches.shape[3], generator=g) - 0.5) * 0.05
    w_ref, w_new = w.clone().requires_grad_(), w.clone().requires_grad_()
    ref = _torch_conv_pool(patches, w_ref, pool)
    new = conv_pool.conv_pool(patches, w_new, pool)
    assert new.shape == ref.shape
    assert torch.equal(new, ref)  # the same product, the same maxima: bit for bit
    # An upstream gradient with zeros, as the ReLU after the pool gives.
    up = torch.randn(ref.shape, generator=g) * (torch.rand(ref.shape, generator=g) > 0.5)
    (ref * up).sum().backward()
    (new * up).sum().backward()
    scale = float(w_ref.grad.abs().max())
    assert scale > 1.0
    assert float((w_new.grad - w_ref.grad).abs().max()) <= 1e-5 * scale


def test_ties_send_the_gradient_to_the_first_position_as_torch():
    # The weights read only each patch's first value (frame 4 t, beam 8 n), set to 4 m
    # everywhere: all conv outputs of a window tie, while the rest of each patch, and so the
    # weight gradient, depends on which position the pool credits.
    g = torch.Generator().manual_seed(6)
    scan = torch.rand(2, CFG.n_frames, CFG.n_beams, generator=g) * 10.0
    scan[:, ::4, ::8] = 4.0
    patches = scan_patches(scan, CFG)
    w = torch.zeros(16, patches.shape[3])
    w[:, 0] = 1.0
    w_ref, w_new = w.clone().requires_grad_(), w.clone().requires_grad_()
    ref = _torch_conv_pool(patches, w_ref, (2, 2))
    assert bool((ref == 4.0).all())
    up = torch.rand(ref.shape, generator=g)
    (ref * up).sum().backward()
    (conv_pool.conv_pool(patches, w_new, (2, 2)) * up).sum().backward()
    assert torch.allclose(w_new.grad, w_ref.grad, rtol=1e-5, atol=1e-4)
    # Crediting the last position of each window instead gives a different gradient.
    last = patches[:, 1::2, 1::2]  # (B, 5, 13, K): the bottom-right position of each window
    wrong = torch.einsum("bijc,bijk->ck", up, last)
    assert float((wrong - w_ref.grad).abs().max()) > 1.0


def test_threads_give_the_same_numbers():
    patches = _patches(2, batch=16)
    w = torch.randn(16, patches.shape[3], generator=torch.Generator().manual_seed(3))
    up = torch.randn(16, 5, 13, 16, generator=torch.Generator().manual_seed(4))
    n = torch.get_num_threads()
    outs, grads = [], []
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            wt = w.clone().requires_grad_()
            y = conv_pool.conv_pool(patches, wt, (2, 2))
            (y * up).sum().backward()
            outs.append(y.detach())
            grads.append(wt.grad)
    finally:
        torch.set_num_threads(n)
    assert torch.equal(outs[0], outs[1])
    scale = float(grads[0].abs().max())
    assert float((grads[0] - grads[1]).abs().max()) <= 1e-5 * scale  # partial sums per thread


def test_trunk_uses_it_with_the_same_outputs_and_gradients(monkeypatch):
    torch.manual_seed(0)
    fast = ScanTrunk(CFG)
    slow = ScanTrunk(CFG)
    slow.load_state_dict(fast.state_dict())
    patches = _patches(4)
    calls = []
    real = conv_pool.conv_pool
    monkeypatch.setattr(conv_pool, "conv_pool", lambda *a: calls.append(1) or real(*a))
    out_fast = fast.encode(patches)
    assert calls == [1]
    monkeypatch.setattr(conv_pool, "supported", lambda *a: False)
    out_slow = slow.encode(patches)
    assert calls == [1]  # the torch path
    assert torch.equal(out_fast, out_slow)
    out_fast.square().sum().backward()
    out_slow.square().sum().backward()
    for (name, a), (_, b) in zip(fast.named_parameters(), slow.named_parameters(), strict=True):
        assert torch.allclose(a.grad, b.grad, rtol=1e-4, atol=1e-6), name


def test_what_it_does_not_cover():
    patches = _patches(5, batch=2)
    w = torch.zeros(16, patches.shape[3])
    assert conv_pool.supported(patches, (2, 2))
    assert not conv_pool.supported(patches, (2, 3))  # 6-position windows: torch's pool
    assert not conv_pool.supported(patches.double(), (2, 2))
    assert not conv_pool.supported(patches.clone().requires_grad_(), (2, 2))
    assert not conv_pool.supported(patches[0, 0], (2, 2))  # 2-D: neither patches nor blocks
    assert not conv_pool.supported(patches[..., None, None], (2, 2))  # 6-D
    with pytest.raises(ValueError, match="pooling window of 4 positions"):
        conv_pool.conv_pool(patches, w, (3, 3))
    with pytest.raises(ValueError, match="does not match patches"):
        conv_pool.conv_pool(patches, torch.zeros(16, 7), (2, 2))
    # Tracing (TorchScript / ONNX export) takes torch's ops: the trace runs without numba.
    trunk = ScanTrunk(CFG).eval()
    scan = torch.rand(1, CFG.n_frames, CFG.n_beams) * 10.0
    with torch.no_grad():
        traced = torch.jit.trace(trunk, scan)
        assert torch.equal(traced(scan), trunk(scan))


def test_shared_product_matches_one_trunk_at_a_time_and_keeps_gradients_apart():
    # Two trunks on the same patches through one conv product, each with its bias and ReLU
    # done in the pool's kernel, against each trunk on its own through torch's ops.
    torch.manual_seed(7)
    a, b = ScanTrunk(CFG), ScanTrunk(CFG)
    with torch.no_grad():  # biases that switch part of the ReLUs off
        a.conv_bias.uniform_(-0.3, 0.3)
        b.conv_bias.uniform_(-0.3, 0.3)
    ref_a, ref_b = ScanTrunk(CFG), ScanTrunk(CFG)
    ref_a.load_state_dict(a.state_dict())
    ref_b.load_state_dict(b.state_dict())
    patches = _patches(8, batch=16)
    fa, fb = shared_scan_features([a, b], patches)
    supported = conv_pool.supported
    try:
        conv_pool.supported = lambda *x: False  # torch's max-pool, add, ReLU
        ra, rb = ref_a.encode(patches), ref_b.encode(patches)
    finally:
        conv_pool.supported = supported
    assert torch.allclose(fa, ra, rtol=1e-5, atol=1e-6)
    assert torch.allclose(fb, rb, rtol=1e-5, atol=1e-6)
    assert 0.05 < float((a.pooled(patches) == 0).float().mean()) < 0.95  # ReLU cuts some
    # Only a's loss: b gets no gradient, a gets torch's.
    fa.square().sum().backward()
    ra.square().sum().backward()
    assert all(p.grad is None for p in b.parameters())
    for (name, p), (_, q) in zip(a.named_parameters(), ref_a.named_parameters(), strict=True):
        scale = float(q.grad.abs().max())
        assert scale > 0.0, name
        assert float((p.grad - q.grad).abs().max()) <= 1e-4 * scale, name


def test_shared_product_rejects_mismatched_biases():
    patches = _patches(9, batch=2)
    w = torch.zeros(16, patches.shape[3])
    with pytest.raises(ValueError, match="one per weight"):
        conv_pool.conv_pool_multi(patches, [w, w], (2, 2), [torch.zeros(16)])
    with pytest.raises(ValueError, match="one per weight"):
        conv_pool.conv_pool_multi(patches, [w], (2, 2), [torch.zeros(8)])


BLOCK_CFGS = [CFG, NetConfig(conv_kernel=(2, 6), conv_stride=(2, 3), pool=(2, 2))]


@pytest.mark.parametrize("cfg", BLOCK_CFGS, ids=["shipped-4x16", "2x6"])
@pytest.mark.parametrize("pool", [(2, 2), (1, 4), (4, 1)])
@pytest.mark.parametrize("threads", [1, 2])
def test_blocks_give_the_patches_conv_pool_and_gradient(cfg, pool, threads):
    # The trainer's batches: the scan cut into non-overlapping blocks (half the bytes); the
    # conv is two half products, one of them shifted by a block. Against torch's ops on the
    # patches: the same maxima up to float32 rounding of the sum, the same weight gradient.
    from ssw.rl.networks import scan_blocks, uses_blocks

    assert uses_blocks(cfg)
    g = torch.Generator().manual_seed(3)
    scan = torch.rand(8, cfg.n_frames, cfg.n_beams, generator=g) * 10.0
    patches, blocks = scan_patches(scan, cfg), scan_blocks(scan, cfg)
    assert blocks.numel() == scan.numel() < patches.numel()
    w = (torch.rand(16, patches.shape[3], generator=g) - 0.5) * 0.05
    w_ref, w_new = w.clone().requires_grad_(), w.clone().requires_grad_()
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        ref = _torch_conv_pool(patches, w_ref, pool)
        new = conv_pool.conv_pool(blocks, w_new, pool)
        assert new.shape == ref.shape
        assert torch.allclose(new, ref, rtol=1e-5, atol=1e-6)
        up = torch.randn(ref.shape, generator=g) * (torch.rand(ref.shape, generator=g) > 0.5)
        (ref * up).sum().backward()
        (new * up).sum().backward()
    finally:
        torch.set_num_threads(old)
    scale = float(w_ref.grad.abs().max())
    assert scale > 1.0
    assert float((w_new.grad - w_ref.grad).abs().max()) <= 1e-5 * scale


@pytest.mark.parametrize("cfg", BLOCK_CFGS, ids=["shipped-4x16", "2x6"])
def test_shared_product_on_blocks_is_the_trunks_on_patches(cfg):
    # Two trunks through one (two-half) product on the blocks, bias and ReLU in the pool's
    # kernel, against each trunk on its own on the patches through torch's ops.
    from ssw.rl.networks import scan_blocks

    torch.manual_seed(11)
    a, b = ScanTrunk(cfg), ScanTrunk(cfg)
    with torch.no_grad():
        a.conv_bias.uniform_(-0.3, 0.3)
        b.conv_bias.uniform_(-0.3, 0.3)
    ref_a, ref_b = ScanTrunk(cfg), ScanTrunk(cfg)
    ref_a.load_state_dict(a.state_dict())
    ref_b.load_state_dict(b.state_dict())
    scan = torch.rand(16, cfg.n_frames, cfg.n_beams, generator=torch.Generator().manual_seed(2))
    scan = scan * 10.0
    fa, fb = shared_scan_features([a, b], scan_blocks(scan, cfg))
    supported = conv_pool.supported
    try:
        conv_pool.supported = lambda *x: False
        patches = scan_patches(scan, cfg)
        ra, rb = ref_a.encode(patches), ref_b.encode(patches)
        # Where conv_pool does not cover the input, the trunk reads the blocks as patches.
        assert torch.equal(ref_a.encode(scan_blocks(scan, cfg)), ra)
    finally:
        conv_pool.supported = supported
    assert torch.allclose(fa, ra, rtol=1e-5, atol=1e-6)
    assert torch.allclose(fb, rb, rtol=1e-5, atol=1e-6)
    (fa.square().sum() + 2.0 * fb.square().sum()).backward()
    (ra.square().sum() + 2.0 * rb.square().sum()).backward()
    for net, ref in ((a, ref_a), (b, ref_b)):
        for (name, p), (_, q) in zip(net.named_parameters(), ref.named_parameters(), strict=True):
            scale = float(q.grad.abs().max())
            assert scale > 0.0, name
            assert float((p.grad - q.grad).abs().max()) <= 1e-4 * scale, name


def test_blocks_reject_a_kernel_of_the_wrong_width():
    from ssw.rl.networks import scan_blocks

    blocks = scan_blocks(torch.rand(2, 40, 216), CFG)
    with pytest.raises(ValueError, match="does not match patches"):
        conv_pool.conv_pool(blocks, torch.zeros(16, 32), (2, 2))
