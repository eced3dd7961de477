"""Gymnasium wrappers shared by VOILA and GAIfO: the imitation reward and the policy's history input.

Stack order (innermost first)::

    env (image obs, or Dict(image, lidar)) -> ImitationRewardWrapper(reward_fn)
        -> LatentHistoryWrapper(encoder)   # obs = [z_t, z_{t-1}, a_{t-1}]  (VOILA Sec. IV-C)
        or LidarHistoryWrapper()           # obs = [scan_t, scan_{t-1}, a_{t-1}] (the lidar variant)

The last slot (``action_slot``) is the most recent action ``a_{t-1}`` (the paper's reading), the controls
it left the vehicle with (``c_t``: steering and throttle in [-1, 1], which a real robot knows because it
sends them; the action is only their change), or nothing.

The reward always reads camera frames (``info["reward_frame"]`` when the env renders one at the
reward's own resolution, else the image observation); the policy reads only what the history wrapper
gives it. No wrapper reads ``info["pose"]``: that is for evaluation only.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from algorithms.common.reward_api import RewardFunction, RewardOutput
from envs.rollout import image_of

__all__ = [
    "RewardFunction",
    "RewardOutput",
    "ImitationRewardWrapper",
    "LatentHistoryWrapper",
    "LidarHistoryWrapper",
    "image_of",
    "ACTION_SLOTS",
]

ACTION_SLOTS = ("action", "controls", "none")
"""What the history observation's last slot holds: ``a_{t-1}``, the env's controls ``c_t``, or nothing."""


def _reward_frame(obs: Any, info: dict) -> np.ndarray:
    frame = info.get("reward_frame")
    return image_of(obs) if frame is None else frame


class ImitationRewardWrapper(gymnasium.Wrapper):
    """Replace the env reward with ``reward_fn``'s; the env's own reward goes to ``info["env_reward"]``.

    ``terminated`` becomes ``env terminated or RewardOutput.done``; ``info["reward_terms"]`` holds the
    reward's named terms (VOILA: F, V, matches, retrieval_index, ...), plus ``info["reward_done"]``.
    The env's ``terminated`` (collision, off-road) is the ``done`` the reward sees; a time-limit
    truncation is not a failure and is not passed as done.
    """

    def __init__(self, env: gymnasium.Env, reward_fn: RewardFunction):
        super().__init__(env)
        if not isinstance(reward_fn, RewardFunction):
            raise TypeError(
                f"ImitationRewardWrapper: {type(reward_fn).__name__} is not a RewardFunction; "
                "it needs reset(frame) and step(frame_t, action, frame_t1, done) methods"
            )
        self.reward_fn = reward_fn
        self._frame: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._frame = _reward_frame(obs, info)
        self.reward_fn.reset(self._frame)
        return obs, info

    def step(self, action):
        if self._frame is None:
            raise RuntimeError("ImitationRewardWrapper.step called before reset(); call env.reset() first")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        frame = _reward_frame(obs, info)
        out = self.reward_fn.step(self._frame, np.asarray(action), frame, bool(terminated))
        self._frame = frame
        info = dict(info)
        info["env_reward"] = float(env_reward)
        info["reward_terms"] = dict(out.terms)
        info["reward_done"] = bool(out.done)
        return obs, float(out.reward), bool(terminated or out.done), truncated, info


class HistoryWrapper(gymnasium.Wrapper):
    """obs -> float32 [f(obs_t), f(obs_{t-1}), slot_t]; at reset both feature slots hold f(obs_0).

    action_slot (:data:`ACTION_SLOTS`): "action" puts ``a_{t-1}`` in the slot (0 at reset); "controls" the
    env's normalised controls after that action (``env.unwrapped.controls``, float[n_act] in [-1, 1]; the
    spawn's controls at reset); "none" leaves the slot out.
    """

    def __init__(self, env: gymnasium.Env, feature_dim: int, low: float, high: float, action_slot: str = "action"):
        super().__init__(env)
        act = env.action_space
        if not isinstance(act, gymnasium.spaces.Box) or len(act.shape) != 1:
            raise TypeError(f"{type(self).__name__}: needs a 1-d Box action space, got {act}")
        if action_slot not in ACTION_SLOTS:
            raise ValueError(f"{type(self).__name__}: action_slot={action_slot!r}; choose one of {ACTION_SLOTS}")
        if action_slot == "controls" and np.shape(getattr(env.unwrapped, "controls", None)) != act.shape:
            raise TypeError(f"{type(self).__name__}: action_slot='controls' needs an env with controls of shape "
                            f"{act.shape} (envs.base.EgoCameraEnv); use action_slot='action'")
        self.action_slot = action_slot
        self._n_slot = 0 if action_slot == "none" else act.shape[0]
        self._feature_dim = feature_dim
        n = 2 * feature_dim + self._n_slot
        # controls share the action space's [-1, 1] bounds
        low_vec = np.concatenate([np.full(2 * feature_dim, low), act.low[:self._n_slot]]).astype(np.float32)
        high_vec = np.concatenate([np.full(2 * feature_dim, high), act.high[:self._n_slot]]).astype(np.float32)
        self.observation_space = gymnasium.spaces.Box(low_vec, high_vec, (n,), np.float32)
        self._slot_low, self._slot_high = low_vec[2 * feature_dim:], high_vec[2 * feature_dim:]
        self._out = np.zeros(n, dtype=np.float32)  # reused buffer; a copy is returned each step

    def _features(self, obs: Any) -> np.ndarray:  # float32 [feature_dim]
        raise NotImplementedError

    def _slot(self, action: Any | None) -> np.ndarray:  # float32 [n_slot]
        if self.action_slot == "controls":
            values = self.env.unwrapped.controls
        elif self.action_slot == "action" and action is not None:
            values = action
        else:
            values = np.zeros(self._n_slot)
        return np.clip(np.asarray(values, dtype=np.float32)[:self._n_slot], self._slot_low, self._slot_high)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        f = self._features(obs)
        d = self._feature_dim
        self._out[:d] = f
        self._out[d : 2 * d] = f
        self._out[2 * d :] = self._slot(None)
        return self._out.copy(), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        d = self._feature_dim
        self._out[d : 2 * d] = self._out[:d]  # z_t becomes z_{t-1}
        self._out[:d] = self._features(obs)
        self._out[2 * d :] = self._slot(action)
        return self._out.copy(), reward, terminated, truncated, info


class LatentHistoryWrapper(HistoryWrapper):
    """obs -> float32 ``[z_t, z_{t-1}, a_{t-1}]`` of size ``2 * latent_dim + 2`` (VOILA Sec. IV-C).

    encoder: a frozen encoder with ``encode_one(frame uint8 [H, W, 3]) -> float32 [latent_dim]`` and
    ``latent_dim`` (``algorithms.common.rae.FrozenEncoder``). One frame is encoded per step.
    frame_window: when > 0, ``info["policy_frames"]`` (reset and every step) holds the frames behind the
    last ``frame_window`` latents, uint8 [frame_window, H, W, 3], oldest first (the first frame repeated
    at reset): what GAIfO's discriminator augments. The observation itself is unchanged.
    """

    def __init__(self, env: gymnasium.Env, encoder: Any, frame_window: int = 0, action_slot: str = "action"):
        self.encoder = encoder
        self.frame_window = int(frame_window)
        self._frames: list[np.ndarray] = []
        # latents are unbounded in principle; SB3 only needs a Box
        super().__init__(env, encoder.latent_dim, -np.inf, np.inf, action_slot=action_slot)

    def _features(self, obs: Any) -> np.ndarray:
        frame = image_of(obs)
        if self.frame_window > 0:
            self._frames = (self._frames + [np.asarray(frame)])[-self.frame_window:]
        return self.encoder.encode_one(frame)

    def _with_frames(self, info: dict) -> dict:
        if self.frame_window <= 0:
            return info
        frames = [self._frames[0]] * (self.frame_window - len(self._frames)) + self._frames
        return {**info, "policy_frames": np.stack(frames)}

    def reset(self, **kwargs):
        self._frames = []
        obs, info = super().reset(**kwargs)
        return obs, self._with_frames(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, self._with_frames(info)


class LidarHistoryWrapper(HistoryWrapper):
    """obs Dict(image, lidar) -> float32 ``[scan_t, scan_{t-1}, a_{t-1}]``, scans divided by range_max_m.

    For the lidar variant (VOILA Sec. V): the policy reads lidar while the reward still reads camera
    frames (the reward wrapper sits inside this one). Scans are normalised to [0, 1].
    """

    def __init__(self, env: gymnasium.Env, action_slot: str = "action"):
        space = env.observation_space
        if not isinstance(space, gymnasium.spaces.Dict) or "lidar" not in space.spaces:
            raise TypeError(
                f"LidarHistoryWrapper: the env's observation space {space} has no 'lidar' entry; "
                "make the env with lidar=True"
            )
        lidar = space.spaces["lidar"]
        self._range_max = np.maximum(lidar.high.astype(np.float32), 1e-6)
        super().__init__(env, int(np.prod(lidar.shape)), 0.0, 1.0, action_slot=action_slot)

    def _features(self, obs: Any) -> np.ndarray:
        scan = np.asarray(obs["lidar"], dtype=np.float32).reshape(-1)
        return np.clip(scan / self._range_max, 0.0, 1.0)
