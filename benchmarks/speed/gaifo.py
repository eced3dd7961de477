"""``python -m benchmarks.speed gaifo``: GAIfO training throughput vs plain SB3 PPO, same run.

Both learners train on the same dummy env (random latent-sized observations ``[z_t, z_{t-1}, a_{t-1}]``,
no rendering, so learner cost is all there is: the worst case for the ratio) with identical PPO settings.
GAIfO adds per rollout: ``disc_updates_per_round`` discriminator steps, one reward pass over the rollout,
a GAE recomputation, CSV/TensorBoard logging and best-checkpoint saving. Target: GAIfO / PPO steps/s
>= 0.77 (at most 30% overhead). Each learner runs ``--repeats`` times, interleaved; medians are reported.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch

TARGET_OVERHEAD = 0.30


class DummyLatentEnv(gym.Env):
    """Observation float32 [2 * latent_dim + 2] of seeded noise; episodes of ``episode_steps``."""

    def __init__(self, latent_dim: int, episode_steps: int = 200):
        n = 2 * latent_dim + 2
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.episode_steps = episode_steps

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.np_random.normal(size=self.observation_space.shape).astype(np.float32), {}

    def step(self, action):
        self.t += 1
        obs = self.np_random.normal(size=self.observation_space.shape).astype(np.float32)
        return obs, 0.0, False, self.t >= self.episode_steps, {}


def _config(args: argparse.Namespace):
    from algorithms.gaifo.config import GaifoConfig

    return GaifoConfig(total_steps=args.steps, n_envs=args.n_envs, n_steps=args.n_steps,
                       checkpoint_every_steps=10 * args.steps)


def run_ppo(args: argparse.Namespace, seed: int) -> float:
    """Plain SB3 PPO steps/s with GAIfO's PPO settings."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    cfg = _config(args)
    venv = DummyVecEnv([lambda: DummyLatentEnv(args.latent_dim) for _ in range(cfg.n_envs)])
    model = PPO("MlpPolicy", venv, n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
                learning_rate=cfg.learning_rate, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda,
                policy_kwargs={"net_arch": list(cfg.net_arch)}, seed=seed, device="cpu")
    start = time.perf_counter()
    model.learn(cfg.total_steps)
    return model.num_timesteps / (time.perf_counter() - start)


def run_gaifo(args: argparse.Namespace, seed: int) -> float:
    """GAIfO (train_gaifo_on_envs: PPO + discriminator rounds + relabelling + logging) steps/s."""
    from algorithms.gaifo.train import expert_transitions, train_gaifo_on_envs

    cfg = _config(args)
    rng = np.random.default_rng(seed)
    demo = expert_transitions([rng.normal(size=(201, args.latent_dim)).astype(np.float32)], cfg.disc_frames,
                              cfg.disc_frame_stride)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        model, _ = train_gaifo_on_envs(cfg, [lambda: DummyLatentEnv(args.latent_dim)] * cfg.n_envs, demo,
                                       args.latent_dim, out, seed, progress=False)
        elapsed = time.perf_counter() - start
    return cfg.total_steps / elapsed


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed gaifo", description=__doc__.split("\n")[0])
    parser.add_argument("--latent-dim", type=int, default=50, help="RAE latent size (50: cpu profile; 512: paper)")
    parser.add_argument("--steps", type=int, default=8192, help="env steps per measured run")
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--n-steps", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 keeps timings stable)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    ppo, gaifo = [], []
    for r in range(args.repeats):
        ppo.append(run_ppo(args, seed=r))
        gaifo.append(run_gaifo(args, seed=r))
    ppo_sps, gaifo_sps = float(np.median(ppo)), float(np.median(gaifo))
    obs = 2 * args.latent_dim + 2
    print(f"| learner | obs dim | n_envs x n_steps | env steps | steps/s (median of {args.repeats}) |")
    print("| --- | --- | --- | --- | --- |")
    print(f"| SB3 PPO (baseline) | {obs} | {args.n_envs} x {args.n_steps} | {args.steps} | {ppo_sps:.0f} |")
    print(f"| GAIfO (PPO + D + relabel) | {obs} | {args.n_envs} x {args.n_steps} | {args.steps} | {gaifo_sps:.0f} |")
    ratio = gaifo_sps / ppo_sps
    verdict = "meets" if 1.0 - ratio <= TARGET_OVERHEAD else "MISSES"
    print(f"ratio gaifo/ppo throughput: {ratio:.3f} (overhead {100 * (1 - ratio):.0f}%, {verdict} target "
          f"<= {100 * TARGET_OVERHEAD:.0f}%)")
    return 0
