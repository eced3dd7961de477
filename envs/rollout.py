"""The one rollout loop: references, RAE frame collection and evaluation all drive episodes through it.

``rollout(env, act, seed)`` resets ``env`` with ``seed`` and steps ``act(obs, info) -> action`` until the
env ends the episode (or ``max_steps``), recording what each caller needs: poses (``info["pose"]``, for
scoring only), actions, env rewards, collision / off-road flags and, optionally, the camera frames.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np


@dataclasses.dataclass
class Rollout:
    """One episode. N = length_steps + 1 observations (the reset one first).

    frames: uint8 [N, H, W, 3] camera images (None unless ``keep_frames``); poses: float64 [N, 3]
    (x_m, y_m, yaw_rad); actions: float32 [N-1, 2]; rewards: float64 [N-1] (the env's, whatever it carries).
    terminated: the env ended it (collision, off-road, a reward's own end); truncated: a time limit, the
    route's end or ``max_steps``.
    """

    frames: np.ndarray | None
    poses: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    collided: bool
    offroad: bool
    terminated: bool
    truncated: bool

    @property
    def length_steps(self) -> int:
        return len(self.actions)


def image_of(obs: Any) -> np.ndarray:
    """The camera image in an observation: the obs itself, or ``obs["image"]`` for Dict observations."""
    if isinstance(obs, dict):
        if "image" not in obs:
            raise KeyError(f"observation dict has no 'image' key (keys: {sorted(obs)}); make the env with an image")
        return obs["image"]
    return obs


def _pose(info: dict, env: gymnasium.Env) -> np.ndarray:
    if "pose" not in info:
        raise KeyError(f"{env.unwrapped.spec.id if env.unwrapped.spec else env}: info has no 'pose'; "
                       "rollouts need envs that report info['pose']")
    return np.asarray(info["pose"], dtype=np.float64)


def rollout(
    env: gymnasium.Env,
    act: Callable[[Any, dict], np.ndarray],
    seed: int | None,
    max_steps: int | None = None,
    keep_frames: bool = False,
    on_reset: Callable[[Any], None] | None = None,
) -> Rollout:
    """Drive one episode of ``env`` from ``reset(seed=seed)`` with ``act(obs, info) -> action float32 [2]``.

    max_steps: cap [steps] (None: until the env ends it; its time limit bounds it). on_reset: called with
    the unwrapped env after the reset (privileged references query it). keep_frames: record the camera
    image of every observation.
    """
    obs, info = env.reset(seed=seed)
    if on_reset is not None:
        on_reset(env.unwrapped)
    frames = [image_of(obs)] if keep_frames else None
    poses, actions, rewards = [_pose(info, env)], [], []
    collided, offroad = bool(info.get("collision", False)), bool(info.get("offroad", False))
    terminated = truncated = False
    while not (terminated or truncated):
        action = np.asarray(act(obs, info), dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action.reshape(-1))
        rewards.append(float(reward))
        poses.append(_pose(info, env))
        if frames is not None:
            frames.append(image_of(obs))
        collided |= bool(info.get("collision", False))
        offroad |= bool(info.get("offroad", False))
        if max_steps is not None and len(actions) >= max_steps:
            truncated = True
    return Rollout(
        frames=np.stack(frames) if frames is not None else None,
        poses=np.stack(poses),
        actions=np.asarray(actions, np.float32).reshape(-1, 2),
        rewards=np.asarray(rewards, np.float64),
        collided=collided,
        offroad=offroad,
        terminated=bool(terminated),
        truncated=bool(truncated),
    )
