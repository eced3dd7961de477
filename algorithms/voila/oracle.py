"""The ``oracle`` reference learner: VOILA's SAC on the world's own task reward, with no demonstration.

Everything that is VOILA's learner stays VOILA's (SAC and its settings, the frozen latent, the policy input
``[z_t, z_{t-1}, a_{t-1}]``, the episode cap, checkpoints, resume, evaluation); only the reward differs.
The env's own reward is the task: progress along the route or patrol loop [m] per step
(``envs.base.EgoCameraEnv.step``), and the episode ends on the world's own done events (collision,
leaving the road or floor), so no reward camera is rendered and no demonstration is read.

It is the ceiling an imitation reward can be read against at a budget: a learner that does not get near
the oracle has a reward problem if the oracle gets near the expert, and a budget (or learner) problem if
the oracle does not.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.policy import TrainedPolicy
from algorithms.common.trainer import Trainer
from algorithms.voila.train import VoilaTrainer, policy_envs

TASK_REWARD = "progress_m"
"""What the oracle is paid: the env's own reward, metres of progress along the route per step."""


class OracleTrainer(VoilaTrainer):
    """VOILA's SAC (:meth:`VoilaTrainer.build_model`) on the plain policy envs: the world's reward and done
    events, one world drawn per episode as VOILA trains."""

    def __init__(self, config: Any, train_worlds: Sequence[str], encoder: Any, out_dir: str | os.PathLike,
                 seed: int, rig: Any = None, **kwargs: Any):
        if not train_worlds:
            raise ValueError("train_oracle: train_worlds is empty; pass at least one world id, e.g. voila/Road-01-v0")
        kwargs.setdefault("algorithm", "oracle")
        meta_extra = {"reward": TASK_REWARD, **kwargs.pop("meta_extra", {})}
        # Trainer's own constructor: VOILA's would ask for one demonstration per world
        Trainer.__init__(self, config, out_dir, seed,
                         # VOILA's own policy envs (input, slot, episode cap); with no reward plugged in, their
                         # reward camera is never rendered
                         worlds=policy_envs(config, encoder, rig),
                         train_worlds=list(train_worlds), demos=(), meta_extra=meta_extra, **kwargs)

    def env_fns(self) -> list[Callable[[], Any]]:
        worlds, ids = self.worlds, list(self.train_worlds)
        return [lambda: WorldSwitchEnv([worlds.make(w) for w in ids], ids)]


def train_oracle(config: Any, train_worlds: Sequence[str], encoder: Any, out_dir: str | os.PathLike, seed: int,
                 progress: bool = True, rig: Any = None, **trainer_kwargs: Any) -> TrainedPolicy:
    """Train (or resume, or reload) the SAC oracle on ``train_worlds`` (gymnasium ids).

    config: a VoilaConfig (its ``reward`` section is unused). encoder: the shared FrozenEncoder (None for
    ``policy_input="lidar"``). Returns a :class:`TrainedPolicy` evaluated on the same observations.
    """
    return OracleTrainer(config, train_worlds, encoder, out_dir, seed, rig=rig, progress=progress,
                         **trainer_kwargs).train()
