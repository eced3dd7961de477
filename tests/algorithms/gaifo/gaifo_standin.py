"""A tiny stand-in for a LatentHistoryWrapper'd world, for GAIfO tests only (no rendering, no encoder).

State: planar position p (float [2]); action a in [-1, 1]^2 moves p by ``STEP_M * a``. The "latent" is
z = [p_x, p_y, 0, 0] and the observation is the policy input layout [z_t, z_{t-1}, a_{t-1}] (float32
[2 * LATENT + 2]). The expert drives along +x at full speed: z_{t+1} - z_t = (STEP_M, 0, 0, 0).
Episodes end by truncation after ``max_steps`` or by termination when |p_y| > ``y_limit`` (1 by default). The env (task) reward
is 5 + progress along x [m] (the offset keeps it distinguishable from any relabelled reward).
"""

import gymnasium as gym
import numpy as np

LATENT = 4
STEP_M = 0.1


class LatentLineEnv(gym.Env):
    def __init__(self, max_steps: int = 30, y_limit: float = 1.0):
        self.y_limit = y_limit
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * LATENT + 2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.max_steps = max_steps
        self._max_episode_steps = max_steps  # where GAIfO reads T, as on gymnasium's TimeLimit (fixed_length)

    def _z(self) -> np.ndarray:
        return np.array([self.p[0], self.p[1], 0.0, 0.0], dtype=np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.p = self.np_random.uniform(-0.05, 0.05, size=2)
        self.t = 0
        self.prev_z = self._z()
        self.xy = [self.p.copy()]
        obs = np.concatenate([self.prev_z, self.prev_z, np.zeros(2, np.float32)])
        return obs, {"pose": np.array([*self.p, 0.0])}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1, 1)
        z_prev = self._z()
        self.p = self.p + STEP_M * a
        self.t += 1
        self.xy.append(self.p.copy())
        obs = np.concatenate([self._z(), z_prev, a.astype(np.float32)])
        terminated = bool(abs(self.p[1]) > self.y_limit)
        truncated = self.t >= self.max_steps
        return obs, 5.0 + float(self.p[0] - z_prev[0]), terminated, truncated, {"pose": np.array([*self.p, 0.0])}


def expert_latents(n: int = 31) -> np.ndarray:
    """The expert's latent sequence float32 [n, LATENT]: straight along +x from the origin."""
    z = np.zeros((n, LATENT), dtype=np.float32)
    z[:, 0] = STEP_M * np.arange(n)
    return z


def expert_xy(n: int = 31) -> np.ndarray:
    """The expert's path float64 [n, 2] (the Hausdorff reference)."""
    return expert_latents(n)[:, :2].astype(np.float64)


def mean_hausdorff_m(policy_fn, episode_steps: int) -> float:
    """Mean Hausdorff distance [m] to the expert's path of 5 seeded episodes of ``policy_fn`` on the line world."""
    from algorithms.common.evaluation import evaluate_policy_on_world
    from core.trajectory import hausdorff_m

    trajs = evaluate_policy_on_world(policy_fn, "standin-line", None, n_episodes=5, seed=100,
                                     make_env=lambda _: LatentLineEnv(episode_steps))
    reference = expert_xy(episode_steps + 1)
    return float(np.mean([hausdorff_m(t.xy, reference) for t in trajs]))
