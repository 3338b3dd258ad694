"""The paper's task on top of any Backend: observation, action mapping, reward, outcome.

Pure functions of ``WorldState`` and laser scans (numpy only), shared by the gymnasium envs
(``ssw.envs``), the evaluation runner and the deployment adapter.
"""

from ssw.task.action import (
    ACTION_MODES,
    PAPER_ACTION_LIMIT,
    action_bounds,
    action_to_cmd,
    paper_action_to_cmd,
    vw_action_to_cmd,
)
from ssw.task.observation import (
    MotionHistory,
    calibrate_history,
    goal_feature,
    observation_bounds,
    observation_space,
    pool_scan,
    wrap_angle,
)
from ssw.task.outcome import episode_outcome
from ssw.task.reward import (
    REWARD_MODES,
    RewardConfig,
    RewardTerms,
    compute_reward,
    ego_reward,
    goal_reward,
    rectangles_intersect,
    social_reward,
    social_zone,
)

__all__ = [
    "ACTION_MODES",
    "PAPER_ACTION_LIMIT",
    "REWARD_MODES",
    "MotionHistory",
    "RewardConfig",
    "RewardTerms",
    "action_bounds",
    "action_to_cmd",
    "calibrate_history",
    "compute_reward",
    "ego_reward",
    "episode_outcome",
    "goal_feature",
    "goal_reward",
    "observation_bounds",
    "observation_space",
    "paper_action_to_cmd",
    "pool_scan",
    "rectangles_intersect",
    "social_reward",
    "social_zone",
    "vw_action_to_cmd",
    "wrap_angle",
]
