"""The learned policy: a DDPG actor behind the ``Policy`` protocol (ssw.policies.base).

``DDPGPolicy.load(path)`` reads a "policy" checkpoint (assets/policies/<name>/policy.pt, or a
run's policy_best.pt / policy_last.pt) or a run's "train" checkpoint.pt; a missing or corrupt
file raises ``ssw.rl.checkpoint.CheckpointError`` naming it. ``act(obs)`` runs the actor on
obs["scan"] (n_frames, n_beams) [m] and obs["goal"] (4,) and maps its action to (v, omega) by the
checkpoint's ``NetConfig.action_mode``: the paper's a = [a_x, a_y] with
``ssw.task.action.paper_action_to_cmd``, or a = (v, omega) itself ("vw", ``vw_action_to_cmd``).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from ssw.rl.checkpoint import CheckpointError, load_checkpoint
from ssw.rl.networks import Actor, NetConfig
from ssw.robot import RobotModel, jackal
from ssw.task.action import action_to_cmd


class DDPGPolicy:
    """Deterministic actor pi(o) -> a -> (v, omega)."""

    privileged = False

    def __init__(
        self,
        actor: Actor,
        robot: RobotModel | None = None,
        name: str = "ddpg",
        meta: dict[str, Any] | None = None,
    ) -> None:
        self.actor = actor.eval()
        self.net_cfg: NetConfig = actor.cfg
        self.robot = robot if robot is not None else jackal()
        self.name = name
        self.meta = dict(meta or {})

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], robot: RobotModel | None = None, name: str = "ddpg"
    ) -> DDPGPolicy:
        data = load_checkpoint(path)
        if data["kind"] == "policy":
            net_dict, weights, meta = data["net"], data["actor"], data.get("meta", {})
        else:
            net_dict = data["config"]["net"]
            weights, meta = data["ddpg"]["actor"], {"counters": data.get("counters")}
        try:
            net = NetConfig(
                **{k: tuple(v) if isinstance(v, list) else v for k, v in net_dict.items()}
            )
            actor = Actor(net)
            actor.load_state_dict(weights)
        except (TypeError, ValueError, RuntimeError, KeyError) as e:
            msg = str(e).splitlines()[0][:120] if str(e) else type(e).__name__
            raise CheckpointError(f"checkpoint {path}: cannot build the actor ({msg})") from None
        return cls(actor, robot=robot, name=name, meta=meta)

    def reset(self, scene_info: dict[str, Any]) -> None:
        robot = scene_info.get("robot") if scene_info else None
        if robot is not None:
            self.robot = robot

    @torch.no_grad()
    def actor_action(self, obs: dict[str, Any]) -> np.ndarray:
        """The actor's a as a float32 (2,) array: [a_x, a_y] in [-1.5, 1.5]^2 in the paper's
        mode, (v, omega) in "vw" (``NetConfig.action_mode``)."""
        scan = np.asarray(obs["scan"], dtype=np.float32)
        goal = np.asarray(obs["goal"], dtype=np.float32)
        cfg = self.net_cfg
        if scan.shape != (cfg.n_frames, cfg.n_beams) or goal.shape != (4,):
            raise ValueError(
                f"DDPGPolicy: obs scan must be ({cfg.n_frames}, {cfg.n_beams}) and goal (4,), "
                f"got {scan.shape} and {goal.shape}"
            )
        a = self.actor(torch.from_numpy(scan)[None], torch.from_numpy(goal)[None])[0]
        return a.numpy()

    paper_action = actor_action  # the name from before the "vw" mode

    def to_cmd(self, action: np.ndarray) -> np.ndarray:
        """(v [m/s], omega [rad/s]) of the actor's action under the checkpoint's mode."""
        return action_to_cmd(action, self.net_cfg.action_mode, self.robot)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        """(v [m/s], omega [rad/s]): the actor's action mapped by the checkpoint's mode."""
        return self.to_cmd(self.actor_action(obs))
