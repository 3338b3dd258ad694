"""Replay buffer: exact histories, bootstrap flags, n-step sums, memory, ring wrap, persistence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssw.rl.buffer import RESET_RESERVE, ReplayBuffer, decode_table, encode_frames
from ssw.task.observation import MotionHistory, calibrate_history

NB = 216
FOV = 1.5 * math.pi
STEP = FOV / NB


def _episode(rng, n_steps, h0=None):
    """Synthetic pooled frames (1 + n_steps, 2, NB) and headings (1 + n_steps, 2)."""
    h = rng.uniform(-math.pi, math.pi) if h0 is None else h0
    frames = rng.uniform(0.1, 10.0, (1 + n_steps, 2, NB)).astype(np.float32)
    frames[:, :, :5] = 10.0  # some max-range beams
    heads = np.empty((1 + n_steps, 2))
    heads[0] = h
    for t in range(1, 1 + n_steps):
        # turns of up to ~5 pooled beams per frame, so shifts hit the FOV edges and wrap at pi
        h1 = h + rng.normal(0, 2.5 * STEP)
        h2 = h1 + rng.normal(0, 2.5 * STEP)
        heads[t] = (h1, h2)
        h = h2
    return frames, heads


def _fill(buf, rng, episodes, steps_range=(3, 60)):
    """Fill ``buf`` and a reference list of (decoded frames, headings) per step slot."""
    table = decode_table(buf.max_range)
    refs = {}  # global step slot -> (o_t, o_t+1) from MotionHistory on the decoded frames
    for _ in range(episodes):
        n = int(rng.integers(*steps_range))
        frames, heads = _episode(rng, n)
        poses = np.zeros((1 + n, 2, 3))
        poses[..., 2] = heads
        dec = table[encode_frames(frames, buf.max_range)]
        mh = MotionHistory(40, NB, FOV, buf.max_range)
        mh.reset(dec[0], poses[0])
        buf.add_reset(frames[0], heads[0], np.zeros(4))
        prev = mh.feature()
        for t in range(1, 1 + n):
            mh.push(dec[t], poses[t])
            cur = mh.feature()
            buf.add_step(np.zeros(2), -0.01, False, t == n, frames[t], heads[t], np.full(4, t))
            refs[buf.written - 1] = (prev, cur)
            prev = cur
    return refs


def test_decode_encode_are_exact_at_the_ends():
    table = decode_table(10.0)
    assert table[encode_frames(np.array([0.0, 10.0, 12.0, -1.0]), 10.0)].tolist() == [
        0.0,
        10.0,
        10.0,
        0.0,
    ]
    x = np.linspace(0, 10, 10001)
    assert np.abs(table[encode_frames(x, 10.0)] - x).max() <= 10.0 / 65535 / 2 + 1e-6


def test_history_equals_motion_history_of_the_stored_frames():
    """Every step slot's o_t and o_t+1 equal the env's MotionHistory (fed the decoded frames),
    including the first 20 steps of an episode (padding with the reset frame)."""
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(5000, seed=0)
    refs = _fill(buf, rng, episodes=12)
    k = np.array(sorted(refs))
    out = buf.transitions(k, gamma=0.99)
    for i, kk in enumerate(k):
        o, o2 = refs[kk]
        np.testing.assert_array_equal(out["scan"][i], o)
        np.testing.assert_array_equal(out["next_scan"][i], o2)


def test_calibration_matches_calibrate_history_exactly():
    """The numba kernel's shift rule is calibrate_history's, also at |dh| near pi and FOV-size
    shifts (all beams rolled in)."""
    rng = np.random.default_rng(1)
    buf = ReplayBuffer(1000, seed=0)
    buf.add_reset(rng.uniform(0, 10, (2, NB)), np.array([0.0, 0.0]), np.zeros(4))
    heads = [0.0]
    for _ in range(60):
        h = rng.choice([rng.uniform(-4, 4), math.pi - 1e-9, -math.pi, 0.5 * STEP, 3.0])
        heads.append(h)
        buf.add_step(
            np.zeros(2),
            0.0,
            False,
            False,
            rng.uniform(0, 10, (2, NB)),
            np.array([h, h]),
            np.zeros(4),
        )
    k = np.arange(21, buf.written)
    got = buf.history(k, np.zeros(len(k), dtype=np.int64))
    for i, kk in enumerate(k):
        fr = np.concatenate([buf.stored_frames(j) for j in range(kk - 19, kk + 1)])
        hd = np.concatenate([buf.headings[j] for j in range(kk - 19, kk + 1)])
        np.testing.assert_array_equal(got[i], calibrate_history(fr, hd, STEP, 10.0))


def test_first_transition_pads_with_the_reset_frame():
    buf = ReplayBuffer(100)
    f0 = np.stack([np.full(NB, 3.0), np.full(NB, 4.0)])  # newest reset frame reads 4 m
    buf.add_reset(f0, np.array([0.1, 0.1]), np.array([5.0, 0.0, 0.0, 0.0]))
    f1 = np.stack([np.full(NB, 6.0), np.full(NB, 7.0)])
    buf.add_step(np.array([1.0, 0.0]), -0.01, False, False, f1, np.array([0.1, 0.1]), np.ones(4))
    out = buf.transitions(np.array([1]), 0.99)
    q = 10.0 / 65535  # storage resolution [m]
    np.testing.assert_allclose(out["scan"][0], 4.0, atol=q)  # 40 copies of the newest reset frame
    np.testing.assert_allclose(out["next_scan"][0, :38], 4.0, atol=q)
    np.testing.assert_allclose(out["next_scan"][0, 38], 6.0, atol=q)
    np.testing.assert_allclose(out["next_scan"][0, 39], 7.0, atol=q)
    assert out["goal"][0].tolist() == [5.0, 0.0, 0.0, 0.0]
    assert out["next_goal"][0].tolist() == [1.0, 1.0, 1.0, 1.0]


def _chain(buf, rewards, terminal):
    """One episode with the given rewards; the last step ends it as ``terminal``."""
    z = np.zeros((2, NB))
    buf.add_reset(z, np.zeros(2), np.zeros(4))
    for i, r in enumerate(rewards):
        last = i == len(rewards) - 1
        buf.add_step(
            np.zeros(2),
            r,
            last and terminal == "terminated",
            last and terminal == "truncated",
            z,
            np.zeros(2),
            np.full(4, float(i + 1)),
        )


def test_terminated_does_not_bootstrap_truncated_does():
    buf = ReplayBuffer(100)
    _chain(buf, [1.0, 10.0], "terminated")  # slots 0 (reset), 1, 2
    _chain(buf, [1.0, -1.0], "truncated")  # slots 3, 4, 5
    out = buf.transitions(np.array([1, 2, 4, 5]), gamma=0.9)
    assert out["discount"].tolist() == pytest.approx([0.9, 0.0, 0.9, 0.9])
    assert out["reward"].tolist() == pytest.approx([1.0, 10.0, 1.0, -1.0])


def test_n_step_sums_within_the_episode_and_stops_at_its_end():
    buf = ReplayBuffer(100)
    _chain(buf, [1.0, 2.0, 4.0, 8.0], "terminated")  # step slots 1..4
    _chain(buf, [16.0, 32.0], "truncated")  # step slots 6, 7
    g = 0.5
    out = buf.transitions(np.array([1, 3, 4, 6, 7]), gamma=g, n_step=3)
    assert out["reward"].tolist() == pytest.approx(
        [1 + g * 2 + g**2 * 4, 4 + g * 8, 8, 16 + g * 32, 32]
    )
    # slot 1: 3 steps, bootstrap from o after slot 3; slot 3 and 4 reach the terminal step.
    assert out["discount"].tolist() == pytest.approx([g**3, 0.0, 0.0, g**2, g])
    assert out["next_goal"][:, 0].tolist() == [3.0, 4.0, 4.0, 2.0, 2.0]


def test_n_step_of_the_open_episode_uses_the_steps_written_so_far():
    buf = ReplayBuffer(100)
    z = np.zeros((2, NB))
    buf.add_reset(z, np.zeros(2), np.zeros(4))
    for r in (1.0, 1.0):
        buf.add_step(np.zeros(2), r, False, False, z, np.zeros(2), np.zeros(4))
    out = buf.transitions(np.array([1, 2]), gamma=0.5, n_step=5)
    assert out["reward"].tolist() == pytest.approx([1.5, 1.0])
    assert out["discount"].tolist() == pytest.approx([0.25, 0.5])


def test_memory_for_one_million_transitions_is_below_2_gb():
    buf = ReplayBuffer(1_000_000)  # np.zeros: pages are not touched, so this is cheap
    per_slot = 2 * NB * 2 + 2 * 8 + 4 * 4 + 2 * 4 + 4 + 3 + 8
    assert per_slot == 919
    assert buf.n_slots == 1_000_000 + int(1_000_000 * RESET_RESERVE)
    assert buf.nbytes == buf.n_slots * per_slot
    assert buf.nbytes <= 2e9


def test_ring_wrap_keeps_histories_exact_and_skips_overwritten_ones():
    rng = np.random.default_rng(3)
    buf = ReplayBuffer(200, seed=1)  # 250 slots; write far more
    refs = _fill(buf, rng, episodes=60, steps_range=(5, 40))
    assert buf.written > 3 * buf.n_slots
    assert len(buf) == int(buf.is_step.sum())
    for _ in range(20):
        k = buf._sample_slots(64)
        assert (k >= buf.written - buf.n_slots).all()
        out = buf.transitions(k, 0.99)
        for i, kk in enumerate(k):
            o, o2 = refs[int(kk)]
            np.testing.assert_array_equal(out["scan"][i], o)
            np.testing.assert_array_equal(out["next_scan"][i], o2)


def test_sampling_is_seeded():
    rng = np.random.default_rng(4)
    a, b = ReplayBuffer(1000, seed=7), ReplayBuffer(1000, seed=7)
    _fill(a, np.random.default_rng(4), 5)
    _fill(b, np.random.default_rng(4), 5)
    del rng
    sa, sb = a.sample(32, 0.99), b.sample(32, 0.99)
    for key in sa:
        np.testing.assert_array_equal(sa[key], sb[key])


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("kernel, stride", [((4, 16), (4, 8)), ((3, 15), (1, 5)), ((5, 7), (6, 9))])
def test_patches_equal_im2col_of_the_sampled_histories(kernel, stride, parallel):
    """``sample(..., patches=(kernel, stride))`` writes the conv patches straight from the
    frames: exactly ``scan_patches`` of the history it stands for (the trainer's path)."""
    import torch

    from ssw.rl.networks import NetConfig, scan_patches

    buf = ReplayBuffer(2000, seed=3)
    _fill(buf, np.random.default_rng(6), 12)
    buf.parallel = parallel
    net = NetConfig(conv_kernel=kernel, conv_stride=stride, pool=(1, 1))
    k = buf._sample_slots(64)
    plain = buf.transitions(k, 0.99, 3)
    pat = buf.transitions(k, 0.99, 3, patches=(kernel, stride))
    for key in ("scan", "next_scan"):
        ref = scan_patches(torch.from_numpy(plain[key]), net).numpy()
        assert pat[key].shape == ref.shape and pat[key].dtype == np.float32
        np.testing.assert_array_equal(pat[key], ref)
    for key in ("goal", "action", "reward", "next_goal", "discount"):
        np.testing.assert_array_equal(pat[key], plain[key])
    with pytest.raises(ValueError, match="do not fit"):
        buf.transitions(k, 0.99, 1, patches=((41, 16), (4, 8)))


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("kernel, stride", [((4, 16), (4, 8)), ((2, 6), (2, 3))])
def test_blocks_are_the_sampled_histories_cut_into_blocks(kernel, stride, parallel):
    """``sample(..., patches=conv, blocks=True)`` (the trainer's path for the shipped conv)
    writes the history's own numbers in blocks: exactly ``scan_blocks`` of the history, and
    the patches read back from them are exactly the overlapping patches."""
    import torch

    from ssw.rl.buffer import blocks_fit
    from ssw.rl.networks import NetConfig, patches_from_blocks, scan_blocks

    buf = ReplayBuffer(2000, seed=3)
    _fill(buf, np.random.default_rng(6), 12)
    buf.parallel = parallel
    net = NetConfig(conv_kernel=kernel, conv_stride=stride, pool=(1, 1))
    assert blocks_fit(kernel, stride, 40, 216)
    k = buf._sample_slots(64)
    plain = buf.transitions(k, 0.99, 3)
    blk = buf.transitions(k, 0.99, 3, patches=(kernel, stride), blocks=True)
    pat = buf.transitions(k, 0.99, 3, patches=(kernel, stride))
    st, sb = stride
    for key in ("scan", "next_scan"):
        ref = scan_blocks(torch.from_numpy(plain[key]), net).numpy()
        assert blk[key].shape == (64, 40 // st, 216 // sb, st, sb) == ref.shape
        np.testing.assert_array_equal(blk[key], ref)
        np.testing.assert_array_equal(patches_from_blocks(torch.from_numpy(blk[key])), pat[key])
    for key in ("goal", "action", "reward", "next_goal", "discount"):
        np.testing.assert_array_equal(blk[key], plain[key])
    for bad in (((3, 15), (1, 5)), ((4, 16), (4, 5)), ((4, 14), (4, 7))):
        assert not blocks_fit(*bad, 40, 216)
        with pytest.raises(ValueError, match="do not tile"):
            buf.transitions(k, 0.99, 1, patches=bad, blocks=True)
    with pytest.raises(ValueError, match="needs the conv"):
        buf.transitions(k, 0.99, 1, blocks=True)


@pytest.mark.parametrize("parallel", [False, True])
def test_blocks_under_any_turn_are_the_calibrated_history(parallel):
    """The blocks kernel shifts and decodes straight into the blocks, block by block, with the
    blocks across the shifted field of view's edges beam by beam: under headings drawn anew
    every frame (shifts of any size, up to the 144 beams of a half turn, not multiples of the
    block width) it writes exactly the calibrated history, max-range fill included."""
    import torch

    from ssw.rl.networks import NetConfig, scan_blocks

    rng = np.random.default_rng(11)
    buf = ReplayBuffer(3000, seed=1)
    for _ in range(10):
        n = int(rng.integers(5, 60))
        # no max-range beams at the ends of a frame: a fill written for a beam would show
        frames = rng.uniform(0.1, 9.9, (1 + n, 2, NB))
        heads = rng.uniform(-math.pi, math.pi, (1 + n, 2))
        buf.add_reset(frames[0], heads[0], np.zeros(4))
        for t in range(1, 1 + n):
            buf.add_step(np.zeros(2), 0.0, False, t == n, frames[t], heads[t], np.zeros(4))
    buf.parallel = parallel
    k = buf._sample_slots(96)
    plain = buf.transitions(k, 0.99, 2)
    blk = buf.transitions(k, 0.99, 2, patches=((4, 16), (4, 8)), blocks=True)
    net = NetConfig()
    for key in ("scan", "next_scan"):
        h = plain[key]
        assert (h == buf.max_range).mean() > 0.3  # large shifts: much of it is fill
        np.testing.assert_array_equal(blk[key], scan_blocks(torch.from_numpy(h), net).numpy())


def test_save_load_round_trip(tmp_path):
    buf = ReplayBuffer(300, seed=2)
    _fill(buf, np.random.default_rng(5), 4)
    buf.save(tmp_path / "replay.npz")
    other = ReplayBuffer(300, seed=99)
    other.load(tmp_path / "replay.npz")
    assert other.written == buf.written and len(other) == len(buf)
    sa, sb = buf.sample(16, 0.99), other.sample(16, 0.99)
    for key in sa:
        np.testing.assert_array_equal(sa[key], sb[key])
    with pytest.raises(ValueError, match="does not match"):
        ReplayBuffer(301).load(tmp_path / "replay.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.npz"):
        other.load(tmp_path / "bad.npz")


def test_add_step_needs_an_open_episode():
    buf = ReplayBuffer(10)
    z = np.zeros((2, NB))
    with pytest.raises(RuntimeError, match="add_reset"):
        buf.add_step(np.zeros(2), 0.0, False, False, z, np.zeros(2), np.zeros(4))
    buf.add_reset(z, np.zeros(2), np.zeros(4))
    buf.add_step(np.zeros(2), 0.0, True, False, z, np.zeros(2), np.zeros(4))
    with pytest.raises(RuntimeError):
        buf.add_step(np.zeros(2), 0.0, False, False, z, np.zeros(2), np.zeros(4))


@pytest.mark.parametrize("env_id", ["ssw/Train-v0", "ssw/Empty-v0"])
def test_buffer_rebuilds_the_envs_observations(env_id):
    """Store a real env's frames (rollout.step_frames) and compare every sampled o_t, o_t+1
    with the observation the env returned: equal up to the 16-bit storage (<= 0.08 mm)."""
    import gymnasium as gym

    import ssw.envs  # noqa: F401
    from ssw.rl.rollout import scan_geometry, step_frames

    env = gym.make(env_id, reward="ego")
    geom = scan_geometry(env)
    buf = ReplayBuffer(2000, geom.n_frames, geom.n_beams, geom.frames_per_step, geom.fov_rad)
    rng = np.random.default_rng(0)
    seen = {}
    obs, _ = env.reset(seed=3)
    buf.add_reset(*step_frames(env, geom), obs["goal"])
    steps = 0
    while steps < 150:
        prev = obs
        # strong turns so that the calibration shifts are large
        a = np.array([rng.uniform(-0.5, 1.5), rng.uniform(-1.5, 1.5)], dtype=np.float32)
        obs, r, term, trunc, _ = env.step(a)
        buf.add_step(a, r, term, trunc, *step_frames(env, geom), obs["goal"])
        seen[buf.written - 1] = (prev, obs)
        steps += 1
        if term or trunc:
            obs, _ = env.reset()
            buf.add_reset(*step_frames(env, geom), obs["goal"])
    env.close()
    k = np.array(sorted(seen))
    out = buf.transitions(k, 0.99)
    tol = geom.max_range / 65535 / 2 + 1e-6
    for i, kk in enumerate(k):
        o, o2 = seen[kk]
        np.testing.assert_allclose(out["scan"][i], o["scan"], rtol=0, atol=tol)
        np.testing.assert_allclose(out["next_scan"][i], o2["scan"], rtol=0, atol=tol)
        np.testing.assert_array_equal(out["goal"][i], o["goal"])
        np.testing.assert_array_equal(out["next_goal"][i], o2["goal"])


def _ends_buffer(capacity, episodes, seed=0):
    """Episodes of 12-30 steps, alternately terminated and truncated; reward = steps to the
    episode's end (+1000 in truncated episodes), so a sample's reward says where it lies."""
    buf = ReplayBuffer(capacity, seed=seed)
    rng = np.random.default_rng(seed + 1)
    z = np.zeros((2, NB))
    for e in range(episodes):
        n = int(rng.integers(12, 31))
        term = e % 2 == 0
        buf.add_reset(z, np.zeros(2), np.zeros(4))
        for t in range(n):
            left = n - 1 - t
            r = float(left if term else 1000 + left)
            buf.add_step(
                np.zeros(2),
                r,
                term and left == 0,
                not term and left == 0,
                z,
                np.zeros(2),
                np.zeros(4),
            )
    return buf


def test_terminal_oversampling_draws_that_share_from_the_last_steps_before_terminations():
    buf = _ends_buffer(5000, 60)
    for _ in range(10):
        r = buf.sample(64, 0.99, terminal_frac=0.25, terminal_window=3)["reward"]
        near = r[:16]
        assert set(near.tolist()) <= {0.0, 1.0, 2.0}  # the last 3 steps of terminated episodes
    # the rest is uniform: over 200 batches, its share of the near-terminal steps is their share
    rest = np.concatenate(
        [
            buf.sample(64, 0.99, terminal_frac=0.25, terminal_window=3)["reward"][16:]
            for _ in range(200)
        ]
    )
    share = float(np.isin(rest, [0.0, 1.0, 2.0]).mean())
    expected = 30 * 3 / len(buf)  # 30 terminated episodes, 3 steps each
    assert abs(share - expected) < 0.02, (share, expected)
    with pytest.raises(ValueError, match="terminal_frac"):
        buf.sample(8, 0.99, terminal_frac=1.0)
    with pytest.raises(ValueError, match="terminal_window"):
        buf.sample(8, 0.99, terminal_frac=0.5, terminal_window=0)


def test_terminal_oversampling_off_gives_the_uniform_draws():
    a, b = _ends_buffer(5000, 20, seed=3), _ends_buffer(5000, 20, seed=3)
    sa, sb = a.sample(32, 0.99), b.sample(32, 0.99, terminal_frac=0.0)
    for key in sa:
        np.testing.assert_array_equal(sa[key], sb[key])


def test_terminal_oversampling_after_ring_wrap_and_reload(tmp_path):
    buf = _ends_buffer(400, 120, seed=5)  # 500 slots, ~2,600 written: wraps several times
    assert buf.written > 4 * buf.n_slots
    buf.save(tmp_path / "replay.npz")
    other = ReplayBuffer(400, seed=77)
    other.load(tmp_path / "replay.npz")
    sa = buf.sample(32, 0.99, terminal_frac=0.5, terminal_window=4)
    sb = other.sample(32, 0.99, terminal_frac=0.5, terminal_window=4)
    np.testing.assert_array_equal(sa["reward"], sb["reward"])
    assert set(sa["reward"][:16].tolist()) <= {0.0, 1.0, 2.0, 3.0}
    # the terminal index is rebuilt from the arrays: the same live global slots
    np.testing.assert_array_equal(other._terminals, buf._terminals)
    assert len(buf._terminals) >= 8
    assert (buf._terminals >= buf.written - buf.n_slots).all()
    assert other.terminated[other._terminals % other.n_slots].all()
