"""Train a VOILA policy: SB3 SAC on the keypoint match-density reward over one or more worlds.

Karnan et al., "VOILA", ICRA 2022, Sec. III (reward), IV-A (RAE representation), IV-C (policy: 3 x 256
fully connected, input [z_t, z_{t-1}, a_{t-1}], SAC). The paper trains one policy on road tracks 1 and 2:
each episode runs on one training world (drawn from the seeded RNG) with that world's demonstration.

    python -m algorithms.voila.train --worlds voila/Road-01-v0 voila/Road-02-v0 --demo-rig car \
        --out runs/voila-matched --set total_steps=2000 --set rae.arch=small_conv --set rae.resolution_px=64

Run folder: ``config.json`` (resolved), ``meta.json``, ``model.zip`` (final), ``checkpoints/`` (resumable),
``logs/progress.csv``, ``logs/episodes.csv`` (episode reward, F, V, matches, retrieval index,
collisions), ``logs/tb/`` (TensorBoard). Re-running on the same folder resumes from the last checkpoint
(or returns the finished model).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.common.checkpoints import (
    EpisodeStartRecorder,
    EpisodeTermsCallback,
    ResumableCheckpointCallback,
    TqdmCallback,
    configure_logger,
    drop_log_rows_after,
    latest_checkpoint,
    load_checkpoint,
    load_weights,
)
from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.policy import TrainedPolicy, make_policy_env, sb3_policy_fn
from algorithms.common.reward_api import RewardFunction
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


def _default_rig(world_id: str) -> str:
    from envs.registry import get_world

    return get_world(world_id).imitator_rig


def make_training_env(
    config: VoilaConfig, train_worlds: Sequence[str], demos: Sequence[DemoSource], encoder: Any, rig: Any,
    reward_factory: RewardFactory = voila_reward_for,
):
    """The env SAC trains on: per world, camera -> reward -> history wrapper; several worlds switch per episode."""
    per_world = [
        make_policy_env(
            world_id,
            rig,
            encoder=encoder,
            policy_input=config.policy_input,
            reward_fn=reward_factory(demo, config),
            reward_resolution_px=config.reward.resolution_px,
            max_episode_steps=config.max_episode_steps,
        )
        for world_id, demo in zip(train_worlds, demos, strict=True)
    ]
    return WorldSwitchEnv(per_world, list(train_worlds))


def _ent_coef(value: str) -> str | float:
    return value if value.startswith("auto") else float(value)


def train_voila(
    config: VoilaConfig,
    train_worlds: Sequence[str],
    demo_paths: Sequence[DemoSource],
    encoder: Any,
    out_dir: str | os.PathLike,
    seed: int,
    progress: bool = True,
    rig: Any = None,
    resume: bool = True,
    reward_factory: RewardFactory = voila_reward_for,
) -> TrainedPolicy:
    """Train (or resume, or reload) VOILA; returns a :class:`TrainedPolicy` evaluated on latent/lidar obs.

    train_worlds: gymnasium ids; demo_paths: one demonstration per world (a video path, or uint8
    frames [N, H, W, 3]). encoder: the shared FrozenEncoder (None allowed for ``policy_input="lidar"``).
    rig: the imitator's rig (default: the first world's registered imitator rig). reward_factory: builds
    each world's reward from its demonstration (default VOILA's; the controls pass theirs).
    """
    from stable_baselines3 import SAC
    from stable_baselines3.common.utils import set_random_seed

    config.validate()
    config.check_consistent()
    train_worlds = list(train_worlds)
    demo_paths = list(demo_paths)
    if not train_worlds or len(train_worlds) != len(demo_paths):
        raise ValueError(
            f"train_voila: need one demonstration per training world, got {len(train_worlds)} worlds and "
            f"{len(demo_paths)} demos"
        )
    rig = rig if rig is not None else _default_rig(train_worlds[0])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ckpt_dir, log_dir = out_dir / "checkpoints", out_dir / "logs"
    (out_dir / "config.json").write_text(json.dumps(config.to_dict(), indent=2))

    set_random_seed(seed)
    # the recorder lets a checkpoint taken at an episode end restart the next episode exactly (checkpoints.py)
    env = EpisodeStartRecorder(make_training_env(config, train_worlds, demo_paths, encoder, rig, reward_factory))
    device = config.device
    started = time.perf_counter()
    final_path = out_dir / "model.zip"
    ckpt = latest_checkpoint(ckpt_dir) if resume else None
    # always built as a fresh run builds it; a saved run's tensors are then loaded into it (never unpickled)
    model = SAC(
        "MlpPolicy",
        env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        gamma=config.gamma,
        train_freq=config.train_freq,
        gradient_steps=config.gradient_steps,
        ent_coef=_ent_coef(config.ent_coef),
        policy_kwargs={"net_arch": list(config.net_arch)},
        seed=seed,
        device=device,
    )
    if resume and final_path.exists():
        load_weights(model, final_path)
    elif ckpt is not None:
        load_checkpoint(ckpt, model)
        drop_log_rows_after(log_dir, ckpt.steps)
    steps_before = int(model.num_timesteps)
    remaining = config.total_steps - steps_before
    if remaining > 0:
        model.set_logger(configure_logger(log_dir))
        callbacks = [
            ResumableCheckpointCallback(ckpt_dir, config.checkpoint_every_steps, name_prefix="voila"),
            EpisodeTermsCallback(log_dir / "episodes.csv"),
            TqdmCallback(config.total_steps, desc=f"voila seed {seed}", disable=not progress),
        ]
        model.learn(remaining, callback=callbacks, reset_num_timesteps=steps_before == 0, log_interval=10)
        model.save(final_path)
    env.close()
    wall_s = time.perf_counter() - started
    meta = {
        "algorithm": "voila" if config.policy_input == "latent" else "voila-lidar",
        "seed": seed,
        "train_worlds": train_worlds,
        "demos": [str(d) if not isinstance(d, np.ndarray) else f"<frames {d.shape}>" for d in demo_paths],
        "rig": rig if isinstance(rig, str) else str(rig),
        "total_steps": int(model.num_timesteps),
        "resumed_from_step": steps_before,
        "train_wall_s": wall_s,
        "steps_per_s": (model.num_timesteps - steps_before) / wall_s if remaining > 0 and wall_s > 0 else None,
        "sb3_device": str(model.device),
        "encoder": str(getattr(encoder, "path", None)),
        "out_dir": str(out_dir),
    }
    (out_dir / "meta.json").write_text(json.dumps(meta, indent=2))

    def make_eval_env(world_id: str):
        return make_policy_env(world_id, rig, encoder=encoder, policy_input=config.policy_input)

    return TrainedPolicy(sb3_policy_fn(model), make_eval_env, meta)


# ------------------------------------------------------------------------------------------------ CLI
def main(argv: list[str] | None = None) -> int:
    from algorithms.common.rae import RAEConfig, load_or_train_rae
    from core.config import ConfigError, parse_overrides, split_prefixed

    parser = argparse.ArgumentParser(prog="python -m algorithms.voila.train", description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", nargs="+", default=["voila/Road-01-v0", "voila/Road-02-v0"])
    parser.add_argument("--rig", default=None, help="imitator rig (default: the world's imitator rig)")
    parser.add_argument("--demo-rig", default=None, help="demonstrator rig (default: the imitator's = matched)")
    parser.add_argument("--demo-seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="run folder (re-run to resume)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="VoilaConfig override, e.g. --set total_steps=2000 (repeatable; prefix rae. for the RAE)")
    parser.add_argument("--rae-cpu", action="store_true", help="start from RAEConfig.cpu() (small conv, 64 px)")
    parser.add_argument("--eval-episodes", type=int, default=0, help="evaluate on each training world after")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    try:
        voila_overrides, rae_overrides = split_prefixed(parse_overrides(args.set, "total_steps=2000"), "rae")
        config = VoilaConfig().apply(voila_overrides)
        rae_config = (RAEConfig.cpu() if args.rae_cpu else RAEConfig()).apply(rae_overrides)
        config.check_consistent()
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    import envs  # noqa: F401
    from envs.demos import cached_demo

    rig = args.rig or _default_rig(args.worlds[0])
    demo_rig = args.demo_rig or rig
    demos = [cached_demo(w, demo_rig, resolution=config.reward.resolution_px, seed=args.demo_seed) for w in args.worlds]
    encoder = None
    if config.policy_input == "latent":
        encoder = load_or_train_rae(args.worlds, rig, rae_config, seed=args.seed, progress=not args.no_progress)
    trained = train_voila(config, args.worlds, demos, encoder, args.out, args.seed, progress=not args.no_progress,
                          rig=rig)
    print(json.dumps(trained.meta, indent=2))
    if args.eval_episodes > 0:
        from scipy.spatial.distance import directed_hausdorff

        from algorithms.common.evaluation import evaluate_policy_on_world
        from envs.demos import expert_trajectory

        for world in args.worlds:
            expert = expert_trajectory(world)
            trajs = evaluate_policy_on_world(trained.policy_fn, world, rig, args.eval_episodes, seed=10_000,
                                             make_env=trained.make_eval_env)
            dists = [max(directed_hausdorff(t.xy, expert)[0], directed_hausdorff(expert, t.xy)[0]) for t in trajs]
            print(f"{world}: hausdorff_m mean {np.mean(dists):.2f} over {len(dists)} episodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
