"""What a trainer returns, and the one factory for the env a policy reads (shared by VOILA and GAIfO).

``make_policy_env`` builds the observation pipeline the paper's policy sees (VOILA Sec. IV-C):
``gymnasium.make(world)`` at the encoder's resolution -> optional ``ImitationRewardWrapper`` ->
``LatentHistoryWrapper`` (``[z_t, z_{t-1}, a_{t-1}]``) or ``LidarHistoryWrapper``. :class:`PolicyEnvs`
holds one run's recipe for it; training (with a reward) and evaluation (without) both use it, so every
algorithm is evaluated on exactly the observations, and the episode cap, it trained with.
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

    policy_fn: obs (what ``make_eval_env`` produces) -> action float32 [2] (the deterministic action).
    make_eval_env: world_id -> gymnasium.Env producing those observations.
    meta: JSON-able facts about the run (algorithm, steps, seed, paths, wall time, ...).
    sample_fn: obs -> an action sampled from the stochastic policy, as it acted in training (None when the
        policy has no distribution to sample).
    """

    policy_fn: Callable[[Any], np.ndarray]
    make_eval_env: Callable[[str], gymnasium.Env]
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    sample_fn: Callable[[Any], np.ndarray] | None = None


@dataclasses.dataclass(frozen=True)
class PolicyEnvs:
    """One run's recipe for the envs its policy reads: training envs carry a reward, eval envs none.

    rig: the imitator's rig (None: each world's registered imitator rig). encoder: the FrozenEncoder
    (None for lidar policies). max_episode_steps: the episode cap of training and evaluation alike
    (None: the world's own). reward_resolution_px: the reward's camera resolution (training only).
    """

    rig: Any = None
    encoder: Any = None
    policy_input: str = "latent"
    max_episode_steps: int | None = None
    reward_resolution_px: int | None = None
    frame_window: int = 0
    """Latent policies: frames behind the last this many latents in ``info["policy_frames"]`` (0 = none)."""
    action_slot: str = "action"
    """The history observation's last slot (:data:`~algorithms.common.wrappers.ACTION_SLOTS`)."""

    def rig_of(self, world_id: str) -> Any:
        from envs.registry import get_world

        return self.rig if self.rig is not None else get_world(world_id).imitator_rig

    def make(self, world_id: str, reward_fn: RewardFunction | None = None) -> gymnasium.Env:
        """The policy env of ``world_id``: with ``reward_fn`` the training env, without it the eval env."""
        return make_policy_env(world_id, self.rig_of(world_id), encoder=self.encoder, policy_input=self.policy_input,
                               reward_fn=reward_fn, reward_resolution_px=self.reward_resolution_px,
                               max_episode_steps=self.max_episode_steps, frame_window=self.frame_window,
                               action_slot=self.action_slot)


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
    frame_window: int = 0,
    action_slot: str = "action",
    **env_kwargs: Any,
) -> gymnasium.Env:
    """The env a policy trains and is evaluated on.

    encoder: a FrozenEncoder (required for ``policy_input="latent"``); its ``resolution_px`` sets the
        camera resolution, its ``render_px`` (when set) the one render each frame is resampled from.
        reward_fn: plugged in with ImitationRewardWrapper when given (training); evaluation leaves it out.
        reward_resolution_px: the reward's own camera resolution; when it differs from the policy camera
        the env renders ``info["reward_frame"]`` at it. frame_window: see
        :class:`~algorithms.common.wrappers.LatentHistoryWrapper` (latent policies only). action_slot: what the
        observation's last slot holds (:class:`~algorithms.common.wrappers.HistoryWrapper`).
    """
    import envs  # noqa: F401  (registers the gymnasium ids)

    if policy_input not in POLICY_INPUTS:
        raise ValueError(f"policy_input {policy_input!r} unknown; choose one of {POLICY_INPUTS}")
    if policy_input == "latent" and encoder is None:
        raise ValueError("make_policy_env: policy_input='latent' needs an encoder (see algorithms.common.rae)")
    resolution = encoder.resolution_px if encoder is not None else DEFAULT_IMAGE_PX
    kwargs = dict(rig=rig, resolution=resolution, lidar=policy_input == "lidar", **env_kwargs)
    if getattr(encoder, "render_px", None) is not None:  # the frames the encoder was trained on are made so
        kwargs["render_resolution"] = encoder.render_px
    if reward_fn is not None and reward_resolution_px is not None and reward_resolution_px != resolution:
        kwargs["reward_resolution"] = reward_resolution_px
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    env = gymnasium.make(world_id, **kwargs)
    if reward_fn is not None:
        env = ImitationRewardWrapper(env, reward_fn)
    if policy_input == "latent":
        return LatentHistoryWrapper(env, encoder, frame_window=frame_window, action_slot=action_slot)
    return LidarHistoryWrapper(env, action_slot=action_slot)
