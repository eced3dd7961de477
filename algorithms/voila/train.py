"""Train a VOILA policy: SB3 SAC on the keypoint match-density reward over one or more worlds.

Karnan et al., "VOILA", ICRA 2022, Sec. III (reward), IV-A (RAE representation), IV-C (policy: 3 x 256
fully connected, input [z_t, z_{t-1}, a_{t-1}], SAC). The paper trains one policy on road tracks 1 and 2:
each episode runs on one training world (drawn from the seeded RNG) with that world's demonstration.

    python -m algorithms.voila.train --worlds voila/Road-01-v0 voila/Road-02-v0 --demo-rig car \
        --out runs/voila-matched --set total_steps=2000 --set rae.arch=small_conv --set rae.resolution_px=64

The run lifecycle is :class:`algorithms.common.trainer.Trainer`'s; VOILA plugs in SAC and an env whose
wrapper pays the keypoint reward (:class:`VoilaTrainer`). Run folder: ``config.json``, ``meta.json``,
``selection.json``, ``final/model.zip``, ``checkpoints/`` (resumable, at episode ends), ``logs/progress.csv``,
``logs/episodes.csv`` (episode reward, F, V, matches, retrieval index, collisions), ``logs/tb/``.
Re-running on the same folder resumes from the last checkpoint (or returns the finished model).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.policy import PolicyEnvs, TrainedPolicy
from algorithms.common.reward_api import RewardFunction
from algorithms.common.trainer import Trainer, add_run_arguments, configs_from_args
from algorithms.voila.config import VoilaConfig
from algorithms.voila.reward import VoilaReward

DemoSource = str | os.PathLike | np.ndarray
RewardFactory = Callable[[DemoSource, VoilaConfig], RewardFunction]
"""(one world's demonstration, the run's config) -> that world's reward; VOILA's by default, a control's
(``algorithms.voila.controls``) otherwise: everything else about the trainer stays VOILA's."""


def voila_reward_for(demo: DemoSource, config: VoilaConfig) -> VoilaReward:
    """VOILA's own reward on one demonstration (a video path or uint8 frames [N, H, W, 3])."""
    if isinstance(demo, np.ndarray):
        return VoilaReward(demo, config.reward)
    return VoilaReward.from_demo_file(demo, config.reward)


def policy_envs(config: VoilaConfig, encoder: Any, rig: Any = None) -> PolicyEnvs:
    """VOILA's policy envs: ``config.policy_input`` observations, the reward's own camera resolution."""
    return PolicyEnvs(rig=rig, encoder=encoder, policy_input=config.policy_input, action_slot=config.policy_action,
                      max_episode_steps=config.max_episode_steps, reward_resolution_px=config.reward.resolution_px)


def make_training_env(
    config: VoilaConfig, train_worlds: Sequence[str], demos: Sequence[DemoSource], encoder: Any, rig: Any = None,
    reward_factory: RewardFactory = voila_reward_for,
) -> WorldSwitchEnv:
    """The env SAC trains on: per world, camera -> reward -> history wrapper; a world drawn per episode."""
    envs = policy_envs(config, encoder, rig)
    per_world = [envs.make(w, reward_fn=reward_factory(d, config)) for w, d in zip(train_worlds, demos, strict=True)]
    return WorldSwitchEnv(per_world, list(train_worlds))


class VoilaTrainer(Trainer):
    """SAC on one env whose wrapper pays ``reward_factory``'s reward (VOILA's, or a control's)."""

    checkpoint_prefix = "voila"
    log_interval = 10

    def __init__(self, config: VoilaConfig, train_worlds: Sequence[str], demos: Sequence[DemoSource], encoder: Any,
                 out_dir: str | os.PathLike, seed: int, rig: Any = None,
                 reward_factory: RewardFactory = voila_reward_for, **kwargs: Any):
        train_worlds, demos = list(train_worlds), list(demos)
        if not train_worlds or len(train_worlds) != len(demos):
            raise ValueError(f"train_voila: need one demonstration per training world, got {len(train_worlds)} "
                             f"worlds and {len(demos)} demos")
        kwargs.setdefault("algorithm", "voila" if config.policy_input == "latent" else "voila-lidar")
        super().__init__(config, out_dir, seed, worlds=policy_envs(config, encoder, rig), train_worlds=train_worlds,
                         demos=demos, **kwargs)
        self.reward_factory = reward_factory

    def check_config(self) -> None:
        super().check_config()
        self.config.check_consistent()

    def env_fns(self) -> list[Callable[[], Any]]:
        return [lambda: make_training_env(self.config, self.train_worlds, self.demos, self.worlds.encoder,
                                          self.worlds.rig, self.reward_factory)]

    def build_model(self, venv: Any, device: str) -> Any:
        from stable_baselines3 import SAC

        c = self.config
        ent_coef = c.ent_coef if c.ent_coef.startswith("auto") else float(c.ent_coef)
        return SAC("MlpPolicy", venv, learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                   learning_starts=c.learning_starts, batch_size=c.batch_size, gamma=c.gamma, train_freq=c.train_freq,
                   gradient_steps=c.gradient_steps, ent_coef=ent_coef, policy_kwargs={"net_arch": list(c.net_arch)},
                   seed=self.seed, device=device)


def train_voila(
    config: VoilaConfig,
    train_worlds: Sequence[str],
    demo_paths: Sequence[DemoSource],
    encoder: Any,
    out_dir: str | os.PathLike,
    seed: int,
    progress: bool = True,
    rig: Any = None,
    reward_factory: RewardFactory = voila_reward_for,
    **trainer_kwargs: Any,
) -> TrainedPolicy:
    """Train (or resume, or reload) VOILA; returns a :class:`TrainedPolicy` evaluated on latent/lidar obs.

    train_worlds: gymnasium ids; demo_paths: one demonstration per world (a video path, or uint8
    frames [N, H, W, 3]). encoder: the shared FrozenEncoder (None allowed for ``policy_input="lidar"``).
    rig: the imitator's rig (default: each world's registered imitator rig). reward_factory: builds
    each world's reward from its demonstration (default VOILA's; the controls pass theirs).
    trainer_kwargs: :class:`~algorithms.common.trainer.Trainer` options (``algorithm``, ``meta_extra``, ...).
    """
    return VoilaTrainer(config, train_worlds, demo_paths, encoder, out_dir, seed, rig=rig,
                        reward_factory=reward_factory, progress=progress, **trainer_kwargs).train()


# ------------------------------------------------------------------------------------------------ CLI
def main(argv: list[str] | None = None) -> int:
    from algorithms.common.rae import load_or_train_rae
    from core.config import ConfigError

    parser = argparse.ArgumentParser(prog="python -m algorithms.voila.train", description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", nargs="+", default=["voila/Road-01-v0", "voila/Road-02-v0"])
    parser.add_argument("--rig", default=None, help="imitator rig (default: the world's imitator rig)")
    parser.add_argument("--demo-rig", default=None, help="demonstrator rig (default: the imitator's = matched)")
    parser.add_argument("--demo-seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=0, help="evaluate on each training world after")
    add_run_arguments(parser, "VoilaConfig", "total_steps=2000")
    args = parser.parse_args(argv)

    try:
        config, rae_config = configs_from_args(args, VoilaConfig, "total_steps=2000")
        config.check_consistent()
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    import envs  # noqa: F401
    from envs.demos import cached_demo
    from envs.registry import get_world

    rig = args.rig or get_world(args.worlds[0]).imitator_rig
    demo_rig = args.demo_rig or rig
    demos = [cached_demo(w, demo_rig, resolution=config.reward.resolution_px, seed=args.demo_seed) for w in args.worlds]
    encoder = None
    if config.policy_input == "latent":
        encoder = load_or_train_rae(args.worlds, rig, rae_config, seed=args.seed, progress=not args.no_progress)
    trained = train_voila(config, args.worlds, demos, encoder, args.out, args.seed, progress=not args.no_progress,
                          rig=rig, torch_threads=args.torch_threads)
    print(json.dumps(trained.meta, indent=2, default=str))
    if args.eval_episodes > 0:
        from algorithms.common.evaluation import evaluate_policy_on_world
        from core.trajectory import hausdorff_m
        from envs.demos import expert_trajectory

        for world in args.worlds:
            expert = expert_trajectory(world)
            trajs = evaluate_policy_on_world(trained.policy_fn, world, rig, args.eval_episodes, seed=10_000,
                                             make_env=trained.make_eval_env)
            dists = [hausdorff_m(t.xy, expert) for t in trajs]
            print(f"{world}: hausdorff_m mean {np.mean(dists):.2f} over {len(dists)} episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
