"""Checkpoint selection by deterministic rollouts (``gaifo.best_by="deterministic_return"``).

The paper's selection (``env_return``) ranks rounds by the *stochastic* on-policy episodes PPO collected,
but the harness evaluates the *mean* action. Measured on the road (matched cameras, 2 seeds, 10k-40k PPO
steps): the on-policy progress kept rising while the deterministic policy slowed down and crawled, so the
kept policy got worse with training (results/gaifo-matched-quick/standard-10k/). This selector scores the
policy the way it will be judged: one deterministic episode per training world, after each round, from
fixed spawns of its own (a function of the training seed and the world, never the harness's evaluation
seeds), on the env's task reward (as ``env_return``: privileged, but it can only favour the baseline).

No state of its own survives a round (fixed spawns, deterministic actions), so resuming a run needs only
the best return already in the trainer's bookkeeping.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

SELECTION_TAG = 0x5E1EC7
"""Mixed into the spawn seeds so they never coincide with the harness's ``eval_seeds(seed, world, n)``."""


def selection_seeds(seed: int, worlds: Sequence[str]) -> list[int]:
    """One reset seed per selection env: a function of (training seed, world id) only."""
    return [int(np.random.SeedSequence([seed, zlib.crc32(w.encode()), SELECTION_TAG]).generate_state(1)[0])
            for w in worlds]


class DeterministicSelector:
    """Scores a policy by the mean task return of one deterministic episode per env factory.

    env_fns: one factory per training world (the eval env: the world's own reward). seeds: one reset seed
    per factory (:func:`selection_seeds`). The envs are built on first use and kept until :meth:`close`.
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], seeds: Sequence[int]):
        if len(env_fns) != len(seeds) or not env_fns:
            raise ValueError(f"DeterministicSelector: {len(env_fns)} env factories for {len(seeds)} seeds; "
                             "pass one seed per factory")
        self._env_fns, self.seeds = list(env_fns), [int(s) for s in seeds]
        self._venvs: list[Any] | None = None

    def score(self, model: Any) -> tuple[float, list[float]]:
        """(mean return, per-env returns) of ``model``'s mean action, one whole episode per env."""
        from stable_baselines3.common.evaluation import evaluate_policy
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv

        if self._venvs is None:
            self._venvs = [DummyVecEnv([lambda fn=fn: Monitor(fn())]) for fn in self._env_fns]
        returns = []
        for venv, seed in zip(self._venvs, self.seeds, strict=True):
            venv.seed(seed)  # applied at evaluate_policy's reset: the same spawn every round
            episode_returns, _ = evaluate_policy(model, venv, n_eval_episodes=1, deterministic=True,
                                                 return_episode_rewards=True, warn=False)
            returns.append(float(episode_returns[0]))
        return float(np.mean(returns)), returns

    def close(self) -> None:
        for venv in self._venvs or []:
            venv.close()
        self._venvs = None
