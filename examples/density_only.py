"""An algorithm declared outside the harness: VOILA's learner on VOILA's match density F alone (no V term, no
steering penalty), run beside the built-in entries with

    python -m benchmarks.run --suite mismatch --profile smoke --entry examples.density_only:ENTRY

The whole algorithm is a reward (:class:`DensityOnlyReward`, the one reward interface of
``algorithms.common.reward_api``) and an :class:`~benchmarks.runner.entries.AlgorithmEntry` whose ``train``
hands it to VOILA's trainer; the harness records, evaluates, tabulates and draws it like any entry.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from algorithms.common.reward_api import RewardOutput
from benchmarks.runner.entries import AlgorithmEntry, evaluate_learned


class DensityOnlyReward:
    """VOILA's F (the share of the robot frame's keypoints matched in the retrieved demonstration frame) as the
    whole reward; VOILA's done events (too few matches) are kept, paid VOILA's ``done_penalty``."""

    def __init__(self, voila_reward: Any) -> None:
        self.voila = voila_reward

    def reset(self, frame: np.ndarray) -> None:
        self.voila.reset(frame)

    def step(self, frame_t: np.ndarray, action: np.ndarray, frame_t1: np.ndarray, done: bool) -> RewardOutput:
        out = self.voila.step(frame_t, action, frame_t1, done)
        reward = out.reward if (done or out.done) else float(out.terms["F"])
        return RewardOutput(reward=reward, terms=out.terms, done=out.done)


def density_only_reward(demo: Any, config: Any) -> DensityOnlyReward:
    """(demo, VoilaConfig) -> the reward for one training world (the factory shape VOILA's trainer takes)."""
    from algorithms.voila.train import voila_reward_for

    return DensityOnlyReward(voila_reward_for(demo, config))


def train_density_only(ctx: Any) -> Any:
    from algorithms.voila.train import train_voila

    return train_voila(copy.deepcopy(ctx.config.voila), list(ctx.train_worlds), ctx.demo_path_list(),
                       ctx.load_encoder(), ctx.train_dir, seed=ctx.seed, progress=ctx.progress,
                       reward_factory=density_only_reward, algorithm="density-only")


ENTRY = AlgorithmEntry("density-only", "example: VOILA's SAC on the match density F alone (examples/)",
                       train_density_only, evaluate_learned)
