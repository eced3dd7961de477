"""GAIfO trainer: SB3 PPO on a transition discriminator's reward (Torabi, Warnell & Stone 2019; the
comparison point of Karnan et al. 2022, Sec. V).

As in the VOILA paper, GAIfO sees the same frozen RAE latent as VOILA (policy input
``[z_t, z_{t-1}, a_{t-1}]``, 3x256 MLPs), gets ten times VOILA's environment steps (the harness sets
``gaifo.total_steps = 10 * voila.total_steps`` in every profile), and the evaluated policy is the one
with the best mean on-policy return during training. Which return (``GaifoConfig.best_by``): by default
the env's task reward (road: progress along the route), averaged over the episodes that ended during one
rollout. It is privileged information, but it can only help the baseline; the discriminator-reward
return (``best_by=disc_return``) is not comparable across rounds because D keeps sharpening (see
``algorithms.gaifo.config.BEST_BY``). The choice, the best value and its step are written to
``best/meta.json``, ``selection.json`` and ``TrainedPolicy.meta``.

Run folder ``out_dir``: ``config.json``, ``meta.json``, ``selection.json``; ``logs/progress.csv`` (per
round: ``gaifo/disc_loss``, ``gaifo/disc_acc_expert``, ``gaifo/disc_acc_agent``, ``gaifo/reward_mean``,
``gaifo/absorbing_value`` (mean discounted tail a termination earned), ``gaifo/terminations``,
``gaifo/disc_return_mean``, ``gaifo/env_return_mean``, ``gaifo/ep_len_mean``, ``gaifo/best_return`` + SB3's
PPO stats), ``logs/episodes.csv``, ``logs/tb/`` (TensorBoard); ``checkpoints/`` (common's resumable
checkpoints, discriminator in ``.extra.pt``); ``best/`` (the selected policy + D), ``final/``. Re-running
on the same folder resumes from the newest checkpoint.

    python -m algorithms.gaifo.train voila/Road-01-v0 --demo demo.mp4 --out runs/gaifo --set total_steps=20000
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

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
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.relabel import GaifoRoundCallback
from algorithms.gaifo.transitions import Transitions, absorbing_tail, episode_windows


def _save_pair(model: PPO, disc: DiscriminatorTrainer, stem: Path, extra: dict) -> None:
    """A selected policy (best / final, not a resume point): ``stem.zip`` + ``stem.disc.pt`` side by side."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    model.save(str(stem) + ".zip")
    torch.save({"disc": disc.state_dict(), **extra}, str(stem) + ".disc.pt")


class _Bookkeeper(BaseCallback):
    """Keeps the best-return policy, saved at rollout end: exactly the policy that produced those returns
    (PPO has not yet updated on them)."""

    def __init__(self, config: GaifoConfig, disc: DiscriminatorTrainer, out_dir: Path, state: dict):
        super().__init__()
        self.config, self.disc, self.out_dir, self.state = config, disc, out_dir, state

    def _on_step(self) -> bool:
        return True

    def on_round(self, rounds: GaifoRoundCallback) -> None:
        returns = rounds.round_disc_returns if self.config.best_by == "disc_return" else rounds.round_env_returns
        if not returns:
            return  # no episode finished in this rollout: nothing on-policy to compare
        value = float(np.mean(returns))
        self.logger.record("gaifo/best_return", max(value, self.state["best_return"]))
        if value > self.state["best_return"]:
            self.state.update(best_return=value, best_step=int(self.model.num_timesteps),
                              best_episodes=len(returns))
            _save_pair(self.model, self.disc, self.out_dir / "best" / "model", {"bookkeeping": dict(self.state)})
            (self.out_dir / "best" / "meta.json").write_text(json.dumps(self._best_meta(), indent=2))

    def _best_meta(self) -> dict:
        return {"best_by": self.config.best_by, "best_return": self.state["best_return"],
                "best_step": self.state["best_step"], "episodes_averaged": self.state["best_episodes"],
                "selection": "mean return of the episodes that ended in one rollout, under "
                             + ("the discriminator reward" if self.config.best_by == "disc_return"
                                else "the env's own reward")}


def expert_transitions(demo_latents: Sequence[np.ndarray], n_frames: int = 3, stride: int = 1,
                       terminated: Sequence[bool] | None = None) -> Transitions:
    """The windows D judges as expert, from each demonstration (never across two videos).

    demo_latents: one float [N_k, L] array per demonstration -> Transitions of sum(N_k - 1) windows
    [n_frames, L] (plus each terminated demo's absorbing tail: a demo that ended in a crash).
    """
    terminated = [False] * len(demo_latents) if terminated is None else list(terminated)
    parts = []
    for z, ended in zip(demo_latents, terminated, strict=True):
        parts.append(episode_windows(z, n_frames, stride))
        if ended:
            parts.append(absorbing_tail(np.asarray(z)[-((n_frames - 1) * stride + 1):], n_frames, stride))
    return Transitions.concat(parts)


def _time_limits(config: GaifoConfig, venv: Any, given: Sequence[int] | None = None) -> list[int] | None:
    """Each env's time limit T [steps] for ``absorbing_mode="fixed_length"`` (else None): gymnasium's
    TimeLimit ``_max_episode_steps`` (``gaifo.max_episode_steps`` when set, since it becomes that limit)."""
    if not (config.absorbing and config.absorbing_mode == "fixed_length"):
        return None
    if config.max_episode_steps is not None:
        return [config.max_episode_steps] * venv.num_envs
    if given is not None:
        return [int(t) for t in given]
    try:
        return [int(t) for t in venv.get_attr("_max_episode_steps")]
    except (AttributeError, TypeError) as err:
        raise ValueError("gaifo.absorbing_mode=fixed_length: the envs have no TimeLimit to read T from; "
                         "set gaifo.max_episode_steps") from err


def train_gaifo_on_envs(
    config: GaifoConfig,
    env_fns: Sequence[Callable[[], gym.Env]],
    expert: Transitions,
    latent_dim: int,
    out_dir: str | Path,
    seed: int,
    progress: bool = True,
    ppo_class: type[PPO] = PPO,
    time_limits: Sequence[int] | None = None,
) -> tuple[PPO, dict]:
    """The GAIfO loop on ready-made policy-input envs (obs float32 ``[z_t, z_{t-1}, a_{t-1}]``).

    env_fns: ``config.n_envs`` factories (cycled over the training worlds by the caller). expert: the
    demonstration's windows (:func:`expert_transitions` with ``config.disc_frames`` and
    ``config.disc_frame_stride``). time_limits: each env's time limit T [steps] for
    ``absorbing_mode="fixed_length"`` (default: ``gaifo.max_episode_steps`` or each env's TimeLimit). Resumes from
    the newest checkpoint in ``out_dir/checkpoints``. Returns the selected PPO model (best on-policy
    return; the final one if no episode ever ended) and the run's meta dict.
    """
    if len(env_fns) != config.n_envs:
        raise ValueError(f"got {len(env_fns)} env factories for gaifo.n_envs={config.n_envs}; pass one per env")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
    set_random_seed(seed)
    # the recorder lets a resumed run rebuild each env's episode in progress exactly (checkpoints.py)
    monitored = [lambda fn=fn: EpisodeStartRecorder(Monitor(fn())) for fn in env_fns]
    venv = (SubprocVecEnv(monitored) if config.vec_env == "subproc" else DummyVecEnv(monitored))
    venv.seed(seed)

    disc = DiscriminatorTrainer(latent_dim, expert, config, seed=seed)
    state: dict[str, Any] = {"best_return": -float("inf"), "best_step": None, "best_episodes": 0}
    ckpt = latest_checkpoint(out_dir / "checkpoints", name_prefix="gaifo")
    running_disc_return = None  # each env's discriminator return so far in its episode in progress
    model = ppo_class(
        "MlpPolicy", venv, n_steps=config.n_steps, batch_size=config.batch_size, n_epochs=config.n_epochs,
        learning_rate=config.learning_rate, gamma=config.gamma, gae_lambda=config.gae_lambda,
        ent_coef=config.ent_coef, policy_kwargs={"net_arch": list(config.net_arch)}, seed=seed,
        device="cpu", verbose=0,
    )
    if ckpt is not None:  # tensors and plain data only, loaded into the freshly built PPO (never unpickled)
        extra = load_checkpoint(ckpt, model)
        drop_log_rows_after(out_dir / "logs", ckpt.steps)
        disc.load_state_dict(extra["disc"])
        state.update(extra["bookkeeping"])
        running_disc_return = extra.get("running_disc_return")
    obs_dim = venv.observation_space.shape[0]
    if obs_dim < 2 * latent_dim:
        raise ValueError(f"policy observation has {obs_dim} values, fewer than 2 * latent_dim ({2 * latent_dim});"
                         " wrap the env in LatentHistoryWrapper with the same encoder as the demonstration")
    model.set_logger(configure_logger(out_dir / "logs"))
    keeper = _Bookkeeper(config, disc, out_dir, state)
    rounds = GaifoRoundCallback(disc, latent_dim, on_round=keeper.on_round, time_limits=_time_limits(config, venv, time_limits))
    if running_disc_return is not None:
        rounds._running_disc_return = running_disc_return.numpy().astype(np.float64)

    def extra_state() -> dict[str, Any]:
        running = rounds._running_disc_return
        return {"disc": disc.state_dict(), "bookkeeping": dict(state),
                "running_disc_return": None if running is None else torch.from_numpy(running.copy())}

    callbacks: list[BaseCallback] = [
        rounds,  # first: relabels before anything reads the rollout
        keeper,
        # on-policy: saved at rollout start, right after the PPO update, with D as it was for that rollout
        ResumableCheckpointCallback(out_dir / "checkpoints", config.checkpoint_every_steps, name_prefix="gaifo",
                                    save_replay_buffer=False,
                                    extra_state=extra_state),
        EpisodeTermsCallback(out_dir / "logs" / "episodes.csv"),  # per-episode env return and length
        TqdmCallback(config.total_steps, desc=f"gaifo seed {seed}", disable=not progress),
    ]
    remaining = config.total_steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=ckpt is None)
    _save_pair(model, disc, out_dir / "final" / "model", {"bookkeeping": dict(state)})
    venv.close()

    meta = {"algorithm": "gaifo", "seed": seed, "total_steps": int(model.num_timesteps),
            "resumed_from": str(ckpt.model_path) if ckpt is not None else None, "config": config.to_dict(),
            "best_by": config.best_by, "best_return": state["best_return"], "best_step": state["best_step"]}
    if state["best_step"] is not None:
        selected = load_weights(model, out_dir / "best" / "model.zip")  # final is saved: reuse the model
        meta["selected"] = "best"
    else:
        selected = model
        meta["selected"] = "final (no episode ended during training)"
    (out_dir / "selection.json").write_text(json.dumps(
        {k: meta[k] for k in ("best_by", "best_return", "best_step", "selected")}, indent=2))
    return selected, meta


def demo_pipeline(demo: Any, policy_px: int) -> dict:
    """How a demonstration reached D, vs the learner's frames (rendered at ``policy_px``, never coded).

    ``same_as_policy``: recorded at the policy's resolution into a lossless file, so its frames took the
    learner's path (issue 12: 128 px -> mp4 -> 64 px frames were 7/255 per pixel off and separable).
    """
    from envs.demos import LOSSLESS_SUFFIXES

    source = str(demo.meta.get("source", ""))
    lossless = Path(source).suffix.lower() in LOSSLESS_SUFFIXES
    recorded_px = demo.meta.get("resolution")
    return {"source": source, "recorded_px": recorded_px, "lossless": lossless,
            "same_as_policy": bool(lossless and recorded_px == policy_px)}


def train_gaifo(
    config: GaifoConfig,
    train_worlds: Sequence[str],
    demo_paths: Sequence[str | Path],
    encoder: Any,
    out_dir: str | Path,
    seed: int,
    progress: bool = True,
    rig: Any = None,
) -> TrainedPolicy:
    """Train GAIfO on ``train_worlds`` against the demonstration videos in ``demo_paths``.

    encoder: the frozen, shared FrozenEncoder (``encode(frames uint8 [N,H,W,3]) -> float32 [N, L]``); the
    demonstrations are decoded at ``encoder.resolution_px`` and encoded with it. rig: the imitator's
    camera (default: each world's ``imitator_rig``). World assignment: when ``n_envs`` is a multiple of
    the number of worlds, env i runs world ``i % n_worlds`` (exactly balanced); otherwise every env is a
    WorldSwitchEnv drawing a world per episode (as VOILA trains). One discriminator sees the pooled
    transitions of all demonstrations. Returns the policy with the best on-policy return (see the module docstring).
    """
    from envs.demos import load_demo
    from envs.registry import get_world

    if not train_worlds:
        raise ValueError("train_gaifo: train_worlds is empty; pass at least one world id, e.g. voila/Road-01-v0")
    if not demo_paths:
        raise ValueError("train_gaifo: demo_paths is empty; record one with `python -m envs record-demo`")
    started = time.time()
    demos = [load_demo(p, resolution=encoder.resolution_px) for p in demo_paths]
    expert = expert_transitions([encoder.encode(d.frames) for d in demos], config.disc_frames,
                                config.disc_frame_stride, [bool(d.meta.get("collided", False)) for d in demos])

    def rig_of(world_id: str) -> Any:
        return rig if rig is not None else get_world(world_id).imitator_rig

    def make_env(world_id: str) -> gym.Env:
        return make_policy_env(world_id, rig_of(world_id), encoder, max_episode_steps=config.max_episode_steps)

    def make_switching_env() -> gym.Env:
        return WorldSwitchEnv([make_env(w) for w in train_worlds], list(train_worlds))

    if config.n_envs % len(train_worlds) == 0:
        env_fns = [functools.partial(make_env, train_worlds[i % len(train_worlds)]) for i in range(config.n_envs)]
    else:
        env_fns = [make_switching_env] * config.n_envs
    limits = {get_world(w).max_episode_steps for w in train_worlds}
    if len(limits) > 1 and config.n_envs % len(train_worlds) != 0 and config.max_episode_steps is None:
        raise ValueError(f"train_gaifo: worlds {list(train_worlds)} have different time limits {sorted(limits)}; "
                         "set gaifo.max_episode_steps or make n_envs a multiple of the number of worlds")
    time_limits = [config.max_episode_steps or get_world(train_worlds[i % len(train_worlds)]).max_episode_steps
                   for i in range(config.n_envs)]
    model, meta = train_gaifo_on_envs(config, env_fns, expert, encoder.latent_dim, out_dir, seed,
                                      progress=progress, time_limits=time_limits)
    meta.update(train_worlds=list(train_worlds), demo_paths=[str(p) for p in demo_paths],
                demo_pipeline=[demo_pipeline(d, encoder.resolution_px) for d in demos],
                expert_transitions=int(len(expert)), latent_dim=int(encoder.latent_dim),
                wall_time_s=round(time.time() - started, 1), out_dir=str(out_dir))
    (Path(out_dir) / "meta.json").write_text(json.dumps(meta, indent=2, default=str))
    return TrainedPolicy(sb3_policy_fn(model), make_env, meta)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: train GAIfO on one or more worlds from demonstration videos; prints the run's meta as JSON.

    Bad input (unknown world or rig, a --set key or value, a missing, empty, undecodable, blank, still or
    featureless demo) exits 2 with one line on stderr, before the RAE or anything else is trained.
    """
    from algorithms.common.rae import RAEConfig, load_or_train_rae
    from core.config import ConfigError, parse_overrides, split_prefixed
    from envs.demos import DemoError, check_demo, load_demo
    from envs.registry import get_rig, get_world

    parser = argparse.ArgumentParser(prog="python -m algorithms.gaifo.train", description=__doc__.split("\n")[0])
    parser.add_argument("worlds", nargs="+", help="training world ids, e.g. voila/Road-01-v0 voila/Road-02-v0")
    parser.add_argument("--demo", action="append", required=True, help="demonstration video (repeatable)")
    parser.add_argument("--out", required=True, help="run folder (resumes if it holds checkpoints)")
    parser.add_argument("--rig", default=None, help="imitator rig (default: each world's imitator rig)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rae-cpu", action="store_true", help="use RAEConfig.cpu() (small conv, 64 px)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="GaifoConfig override, e.g. --set total_steps=20000 (prefix rae. for the RAE)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    try:
        gaifo_overrides, rae_overrides = split_prefixed(parse_overrides(args.set, "total_steps=20000"), "rae")
        config = GaifoConfig().apply(gaifo_overrides)
        rae_config = (RAEConfig.cpu() if args.rae_cpu else RAEConfig()).apply(rae_overrides)
        for world in args.worlds:
            get_world(world)
            if args.rig is not None:
                get_rig(world, args.rig)
        for path in args.demo:  # the shared check VOILA's harness runs too (envs.demos.check_demo)
            check_demo(load_demo(path, resolution=rae_config.resolution_px), path)
    except (ConfigError, DemoError, KeyError, ValueError) as err:
        message = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"error: {message}", file=sys.stderr)
        return 2

    rig = args.rig or get_world(args.worlds[0]).imitator_rig
    encoder = load_or_train_rae(args.worlds, rig, rae_config, seed=args.seed)
    trained = train_gaifo(config, args.worlds, args.demo, encoder, args.out, args.seed,
                          progress=not args.no_progress, rig=args.rig)
    print(json.dumps({k: v for k, v in trained.meta.items() if k != "config"}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
