"""Reference drivers for any :class:`~envs.base.EgoCameraEnv` world (road or hallway).

- ``expert``: the scripted route tracker at zero lateral offset (the demonstrator; the Hausdorff reference).
- ``suboptimal``: the same tracker chasing a sinusoidal lateral offset (a zig-zag along the route).
- ``random``: a randomly initialised, seeded policy (a small random-weight network over a downsampled frame),
  i.e. what an untrained learner does; it is not uniform noise, so it drives with some consistency.
- ``straight``: the zero action every step. The road's actions *change* (steering, throttle), so it holds the
  spawn's controls: straight ahead at cruise, what an untrained policy's mean action does. The road's spawns
  are drawn so that it fails (``envs.road.env.SPAWN_HEADING_MIN_RAD``).
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import gymnasium
import numpy as np

from envs.rollout import image_of, rollout

KINDS = ("expert", "suboptimal", "random", "straight")
ZIGZAG_AMPLITUDE_M = 0.8
"""Lateral amplitude of the suboptimal zig-zag [m] (stays inside a 3.5 m lane for a 1.8 m car)."""
ZIGZAG_WAVELENGTH_M = 30.0
"""Distance along the route of one zig-zag period [m]."""


@dataclasses.dataclass
class Episode:
    """One reference episode: frames uint8 [N,H,W,3], poses float64 [N,3], actions float32 [N-1,2]."""

    frames: np.ndarray
    poses: np.ndarray
    actions: np.ndarray
    collided: bool
    offroad: bool = False


class RandomPolicy:
    """Random-weight two-layer tanh network over an 8x8 grey thumbnail of the frame, seeded."""

    def __init__(self, seed: int, hidden: int = 16):
        rng = np.random.default_rng(seed)
        self.w1 = rng.normal(0, 1 / 8, size=(hidden, 64))
        self.b1 = rng.normal(0, 0.5, size=hidden)
        self.w2 = rng.normal(0, 1 / math.sqrt(hidden), size=(2, hidden))

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        grey = cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2GRAY)
        thumb = cv2.resize(grey, (8, 8), interpolation=cv2.INTER_AREA).astype(np.float64).reshape(-1) / 255.0 - 0.5
        return np.tanh(self.w2 @ np.tanh(self.w1 @ thumb + self.b1)).astype(np.float32)


def run_reference(env: gymnasium.Env, kind: str, seed: int, max_steps: int | None = None) -> Episode:
    """Drive one episode of ``env`` with the reference ``kind`` from ``reset(seed=seed)`` (envs.rollout).

    ``max_steps`` caps the episode (default: until terminated/truncated, which the env's time limit bounds).
    """
    if kind not in KINDS:
        raise ValueError(f"unknown reference kind {kind!r}; use one of {', '.join(KINDS)}")
    base = env.unwrapped
    policy = RandomPolicy(seed) if kind == "random" else None
    zero = np.zeros(env.action_space.shape, dtype=np.float32)

    def act(obs, info) -> np.ndarray:
        if kind == "straight":
            return zero
        if kind == "expert":
            return base.expert_action(0.0)
        if kind == "suboptimal":
            phase = 2 * math.pi * info["progress_m"] / ZIGZAG_WAVELENGTH_M
            return base.expert_action(ZIGZAG_AMPLITUDE_M * math.sin(phase))
        return policy(image_of(obs))

    run = rollout(env, act, seed, max_steps=max_steps, keep_frames=True)
    return Episode(frames=run.frames, poses=run.poses, actions=run.actions, collided=run.collided,
                   offroad=run.offroad)
