"""What a trainer returns, and the one factory for the env a policy reads (shared by VOILA and GAIfO).

``make_policy_env`` builds the observation pipeline the paper's policy sees (VOILA Sec. IV-C):
``gymnasium.make(world)`` at the encoder's resolution -> optional ``ImitationRewardWrapper`` ->
``LatentHistoryWrapper`` (``[z_t, z_{t-1}, a_{t-1}]``) or ``LidarHistoryWrapper``. Training and
evaluation both call it, so every algorithm is evaluated on exactly the observations it trained on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

from algorithms.common.reward_api import RewardFunction
from algorithms.common.wrappers import ImitationRewardWrapper, LatentHistoryWrapper, LidarHistoryWrapper

POLICY_INPUTS = ("latent", "lidar")
DEFAULT_IMAGE_PX = 64  # camera resolution for lidar policies that carry no encoder


@dataclasses.dataclass
class TrainedPolicy:
    """A trained (or reference) policy, ready for :func:`algorithms.common.evaluation.evaluate_policy_on_world`.

    policy_fn: obs (what ``make_eval_env`` produces) -> action float32 [2].
    make_eval_env: world_id -> gymnasium.Env producing those observations.
    meta: JSON-able facts about the run (algorithm, steps, seed, paths, wall time, ...).
    """

    policy_fn: Callable[[Any], np.ndarray]
    make_eval_env: Callable[[str], gymnasium.Env]
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)


def sb3_policy_fn(model: Any, deterministic: bool = True) -> Callable[[Any], np.ndarray]:
    """obs -> action from an SB3 model (deterministic by default: evaluation uses the mean action)."""

    def policy_fn(obs: Any) -> np.ndarray:
        action, _ = model.predict(obs, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32)

    return policy_fn


def make_policy_env(
    world_id: str,
    rig: Any,
    encoder: Any | None = None,
    policy_input: str = "latent",
    reward_fn: RewardFunction | None = None,
    reward_resolution_px: int | None = None,
    max_episode_steps: int | None = None,
    **env_kwargs: Any,
) -> gymnasium.Env:
    """The env a policy trains and is evaluated on.

    encoder: a FrozenEncoder (required for ``policy_input="latent"``); its ``resolution_px`` sets the
        camera resolution. reward_fn: plugged in with ImitationRewardWrapper when given (training);
        evaluation leaves it out. reward_resolution_px: the reward's own camera resolution; when it
        differs from the policy camera the env renders ``info["reward_frame"]`` at it.
    """
    import envs  # noqa: F401  (registers the gymnasium ids)

    if policy_input not in POLICY_INPUTS:
        raise ValueError(f"policy_input {policy_input!r} unknown; choose one of {POLICY_INPUTS}")
    if policy_input == "latent" and encoder is None:
        raise ValueError("make_policy_env: policy_input='latent' needs an encoder (see algorithms.common.rae)")
    resolution = encoder.resolution_px if encoder is not None else DEFAULT_IMAGE_PX
    kwargs = dict(rig=rig, resolution=resolution, lidar=policy_input == "lidar", **env_kwargs)
    if reward_fn is not None and reward_resolution_px is not None and reward_resolution_px != resolution:
        kwargs["reward_resolution"] = reward_resolution_px
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    env = gymnasium.make(world_id, **kwargs)
    if reward_fn is not None:
        env = ImitationRewardWrapper(env, reward_fn)
    return LatentHistoryWrapper(env, encoder) if policy_input == "latent" else LidarHistoryWrapper(env)
