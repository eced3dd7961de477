"""The one reward interface shared by VOILA's keypoint reward and GAIfO's discriminator.

Shape follows the ``imitation`` library's ``RewardNet(state, action, next_state, done)``: a reward sees
one transition at a time. ``algorithms.common.wrappers.ImitationRewardWrapper`` calls it on every env
step and replaces the env reward with :attr:`RewardOutput.reward`.

Frames are ``uint8 [H, W, 3]`` RGB; a reward may resize them to its own resolution.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, runtime_checkable

import numpy as np


@dataclasses.dataclass(frozen=True)
class RewardOutput:
    """What a reward returns for one transition.

    reward: the scalar handed to the RL learner.
    terms: named components for logging (e.g. VOILA's ``F``, ``V``, ``matches``, ``retrieval_index``).
    done: True when the reward itself ends the episode (VOILA: too few matches); the wrapper ORs it into
        ``terminated``.
    """

    reward: float
    terms: dict[str, float] = dataclasses.field(default_factory=dict)
    done: bool = False


@runtime_checkable
class RewardFunction(Protocol):
    """An imitation reward computed from camera frames (and the action)."""

    def reset(self, frame: np.ndarray) -> None:
        """Start an episode whose first observation is ``frame`` (uint8 [H, W, 3])."""
        ...

    def step(
        self, frame_t: np.ndarray, action: np.ndarray, frame_t1: np.ndarray, done: bool
    ) -> RewardOutput:
        """Reward for the transition ``frame_t --action--> frame_t1``; ``done`` is the env's own end flag.

        frame_t, frame_t1: uint8 [H, W, 3]; action: float [2] (normalised steer, throttle).
        """
        ...
