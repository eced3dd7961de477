"""Slow: the project's GAIfO (discriminator, relabelling callback, PPO loop) imitates on true states.

Pendulum-v1 with the true state as the "latent" (identity features, no rendering, no encoder): 30
episodes of a scripted swing-up expert (energy pumping, then a PD hold; mean return about -140) are the
demonstration. This separates the algorithm from the road's representation: the unchanged loop reached
the expert here (-156 / -168 vs expert -155, random -1247) in about 150k steps.
Margin, fixed before running: the trained policy's mean return over 10 evaluation episodes closes at least
75% of the gap from the random policy to the expert. Measured with a discriminator on three-frame windows
with RunningNorm inputs and absorbing states, and reward softplus: GAIfO -176, expert -155, random -1193
(passed, 17 min on a loaded machine); with today's defaults (reward ``logit``, D augmentation off):
GAIfO -163, expert -155, random -1193 (passed, 44 s on an idle 2-core machine, 2026-12-21).
"""

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from algorithms.common.wrappers import HistoryWrapper
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.train import expert_transitions, train_gaifo_on_envs

STATE_DIM = 3  # (cos theta, sin theta, theta_dot)


class StateHistoryWrapper(HistoryWrapper):
    """obs -> float32 [s_t, s_{t-1}, a_{t-1}]: the policy-input layout GAIfO reads, with s as the latent."""

    def __init__(self, env: gym.Env):
        super().__init__(env, STATE_DIM, -np.inf, np.inf)

    def _features(self, obs) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32)


def swing_up_expert(obs: np.ndarray) -> np.ndarray:
    """Scripted expert: PD hold near upright, else pump energy towards the upright rest energy."""
    c, s, w = obs[:3]
    if c > 0.85:
        u = -(12.0 * np.arctan2(s, c) + 2.5 * w)
    else:
        energy = 0.5 * w**2 + 15.0 * (c - 1.0)  # 0 at upright rest (theta'' = 15 sin theta + 3 u)
        u = 2.0 * np.sign(-w * energy) if abs(w) > 1e-3 else 2.0
    return np.array([np.clip(u, -2.0, 2.0)], dtype=np.float32)


def _rollouts(policy, n: int, seed: int) -> tuple[list[np.ndarray], list[float]]:
    env = gym.make("Pendulum-v1")
    states, returns = [], []
    for k in range(n):
        obs, _ = env.reset(seed=seed + k)
        seq, ret, done = [obs], 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(policy(obs))
            seq.append(obs)
            ret += float(r)
            done = terminated or truncated
        states.append(np.asarray(seq, dtype=np.float32))
        returns.append(ret)
    return states, returns


@pytest.mark.slow
@pytest.mark.timeout(3600)  # 150k PPO steps on states: minutes on an idle 2-core machine
def test_gaifo_reaches_the_expert_on_pendulum_states(tmp_path):
    torch.set_num_threads(1)
    demo_states, expert_returns = _rollouts(swing_up_expert, 30, seed=1000)
    rng = np.random.default_rng(0)
    _, random_returns = _rollouts(lambda obs: rng.uniform(-2, 2, 1).astype(np.float32), 10, seed=2000)
    cfg = GaifoConfig(total_steps=150_000, n_envs=4, n_steps=1024, batch_size=256, gamma=0.9,
                      learning_rate=1e-3, net_arch=(64, 64), disc_net_arch=(64, 64),
                      checkpoint_every_steps=50_000)
    expert = expert_transitions(demo_states, cfg.disc_frames, cfg.disc_frame_stride)
    envs = [lambda: StateHistoryWrapper(gym.make("Pendulum-v1"))] * cfg.n_envs
    model, _ = train_gaifo_on_envs(cfg, envs, expert, STATE_DIM, tmp_path, seed=0, progress=False)
    mean_return, _ = evaluate_policy(model, Monitor(StateHistoryWrapper(gym.make("Pendulum-v1"))),
                                     n_eval_episodes=10)
    expert_mean, random_mean = float(np.mean(expert_returns)), float(np.mean(random_returns))
    print(f"GAIfO {mean_return:.0f}, expert {expert_mean:.0f}, random {random_mean:.0f}")
    assert mean_return > random_mean + 0.75 * (expert_mean - random_mean), (mean_return, expert_mean, random_mean)
