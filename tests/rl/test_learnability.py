"""Learnability: a short DDPG run on ssw/Empty-v0 lifts the validation success rate from ~0 to
>= 80 % (the default networks and DDPG settings; ~6,000 updates, a few minutes on 2 cores).

A fixed-seed check, as SB3's: at this budget DDPG still fails some seeds outright (the actor
settles on a spin, a_y near +1.5, and the validation episodes time out), and any change to the
update's float32 rounding draws the outcome anew. Measured in session 16 with the shared conv
product: 6,000 env steps passed seeds 1-3 and failed seed 0 (success 0.07); 8,000 steps pass
seeds 0-3 and 5 and fail seed 4 (0.03). With ``ddpg.actor_preact_l2 = 1e-3`` the rate is the
same at 8,000 steps (seeds 0-4 pass, seed 5 fails with 0.07). Session 17, with the batches
as blocks (``ssw.rl.networks.scan_blocks``; the same update up to float32 rounding): 8,000
steps pass all of seeds 0-5, success 1.00 except seed 2 (0.93), 87-99 s per seed (the test's
config plus ``seed=N``)."""

from __future__ import annotations

import torch

from ssw.rl.config import load_train_config
from ssw.rl.ddpg import DDPG
from ssw.rl.rollout import evaluate_policy
from ssw.rl.trainer import make_env, train

EPISODES = 30  # validation scenes split_seed("val", 0..29)


def _success(agent: DDPG, cfg) -> float:
    env = make_env(cfg, "val")
    try:
        m = evaluate_policy(lambda o: agent.act(o["scan"], o["goal"]), env, EPISODES)
    finally:
        env.close()
    return m["success_rate"]


# In CI (issue 4: <= 5 min): 107 s at 8,000 steps (94 s at 6,000) on an idle 2-core machine
# in session 16, 87-99 s with the blocks of session 17
# (the whole test, both success evaluations included). It is CPU-bound: on a machine shared with other jobs it takes
# proportionally longer (365 s beside a 2-worker evaluation, > 10 min under 2 trainings).
def test_ddpg_learns_to_reach_the_goal_in_an_empty_room(tmp_path):
    cfg = load_train_config(
        None,
        [
            'env.id="ssw/Empty-v0"',
            "total_steps=8000",
            "warmup_steps=2000",
            "buffer_size=20000",
            "n_step=5",
            "noise.decay_steps=8000",
            "eval.every_steps=0",
            "checkpoint_every=0",
            "save_buffer=false",
            "log_every=1000",
            "num_threads=2",
        ],
    )
    before = _success(DDPG(cfg.net, cfg.ddpg, seed=cfg.seed), cfg)
    assert before <= 0.1
    train(cfg, tmp_path / "run", progress=False)
    agent = DDPG(cfg.net, cfg.ddpg, seed=cfg.seed)
    from ssw.rl.checkpoint import load_checkpoint

    agent.load_state_dict(load_checkpoint(tmp_path / "run" / "checkpoint.pt")["ddpg"])
    after = _success(agent, cfg)
    assert after >= 0.8, f"success {before:.2f} -> {after:.2f}"
    assert torch.get_num_threads() == 2
