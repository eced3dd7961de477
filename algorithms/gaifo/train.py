"""GAIfO trainer: SB3 PPO on a transition discriminator's reward (Torabi, Warnell & Stone 2019; the
comparison point of Karnan et al. 2022, Sec. V).

As in the VOILA paper, GAIfO sees the same frozen RAE latent as VOILA (policy input
``[z_t, z_{t-1}, a_{t-1}]``, 3x256 MLPs), gets ten times VOILA's environment steps (the harness sets
``gaifo.total_steps = 10 * voila.total_steps`` in every profile), and the evaluated policy is the one
with the best mean return during training. Which return (``GaifoConfig.best_by``): by default the
env's task reward (road: progress along the route) of the mean action (what is evaluated), one episode
per training world after each round (:mod:`algorithms.gaifo.selection`); ``env_return`` is the paper's
rule, the same reward averaged over the stochastic episodes that ended during one rollout. Both are
privileged information, but it can only help the baseline; the discriminator-reward return
(``best_by=disc_return``) is not comparable across rounds because D keeps sharpening (see
``algorithms.gaifo.config.BEST_BY``). The choice, the best value and its step are written to
``best/meta.json``, ``selection.json`` and ``TrainedPolicy.meta``.

The run lifecycle is :class:`algorithms.common.trainer.Trainer`'s; GAIfO plugs in PPO, the discriminator
round that rewrites the rollout's rewards, its checkpoint state and the best-return selection
(:class:`GaifoTrainer`). Run folder ``out_dir``: ``config.json``, ``meta.json``, ``selection.json``; ``logs/progress.csv`` (per
round: ``gaifo/disc_loss``, ``gaifo/disc_acc_expert``, ``gaifo/disc_acc_agent``, ``gaifo/reward_mean``,
``gaifo/absorbing_value`` (mean discounted tail a termination earned), ``gaifo/terminations``,
``gaifo/disc_return_mean``, ``gaifo/env_return_mean``, ``gaifo/ep_len_mean``, ``gaifo/best_return`` + SB3's
PPO stats), ``logs/episodes.csv``, ``logs/tb/`` (TensorBoard); ``checkpoints/`` (common's resumable
checkpoints, discriminator in ``.extra.pt``); ``best/`` (the selected policy + D), ``final/``. Re-running
on the same folder reloads a finished run, or resumes from the newest checkpoint.

    python -m algorithms.gaifo.train voila/Road-01-v0 --demo demo.mp4 --out runs/gaifo --set total_steps=20000
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from algorithms.common.checkpoints import latest_checkpoint, load_weights, read_plain
from algorithms.common.multiworld import WorldSwitchEnv
from algorithms.common.policy import PolicyEnvs, TrainedPolicy
from algorithms.common.trainer import Trainer, add_run_arguments, configs_from_args
from algorithms.gaifo.augment import Augmenter, FrameWindows, episode_frame_windows, tail_frame_windows
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.discriminator import DiscriminatorTrainer
from algorithms.gaifo.relabel import GaifoRoundCallback
from algorithms.gaifo.selection import DeterministicSelector, selection_seeds
from algorithms.gaifo.transitions import Transitions, absorbing_tail, episode_windows
from core.atomic import atomic_path, write_json

RewardCheck = Callable[[DiscriminatorTrainer], dict[str, float]]
"""The current discriminator -> named numbers about its reward (logged after each round)."""

__all__ = ["GaifoTrainer", "expert_transitions", "latest_checkpoint", "main", "train_gaifo", "train_gaifo_on_envs"]


class _Bookkeeper(BaseCallback):
    """Keeps the best-return policy, saved at rollout end: exactly the policy that produced those returns
    (PPO has not yet updated on them)."""

    def __init__(self, trainer: GaifoTrainer):
        super().__init__()
        self.trainer = trainer

    def _on_step(self) -> bool:
        return True

    def on_round(self, rounds: GaifoRoundCallback) -> None:
        config, state = self.trainer.config, self.trainer.state
        self.trainer.check_reward(self.logger, int(self.model.num_timesteps))
        if config.best_by == "deterministic_return":
            returns = self.trainer.selector.score(self.model)[1]
            self.logger.record("gaifo/selection_return", float(np.mean(returns)))
        else:
            returns = rounds.round_disc_returns if config.best_by == "disc_return" else rounds.round_env_returns
        if not returns:
            return  # no episode finished in this rollout: nothing on-policy to compare
        value = float(np.mean(returns))
        self.logger.record("gaifo/best_return", max(value, state["best_return"]))
        if value > state["best_return"]:
            state.update(best_return=value, best_step=int(self.model.num_timesteps), best_episodes=len(returns))
            best = self.trainer.out_dir / "best"
            self.trainer.save_policy(self.model, best / "model")
            write_json(best / "meta.json", {
                "best_by": config.best_by, "best_return": state["best_return"], "best_step": state["best_step"],
                "episodes_averaged": state["best_episodes"],
                "selection": SELECTION_TEXT[config.best_by]})


SELECTION_TEXT = {
    "env_return": "mean return of the episodes that ended in one rollout, under the env's own reward",
    "disc_return": "mean return of the episodes that ended in one rollout, under the discriminator reward",
    "deterministic_return": "mean env return of one deterministic episode per training world, fixed spawns",
}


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


def expert_frame_windows(demo_frames: Sequence[np.ndarray], n_frames: int = 3, stride: int = 1,
                         terminated: Sequence[bool] | None = None) -> FrameWindows:
    """The frames behind :func:`expert_transitions`' windows, row for row (same demos, same order)."""
    terminated = [False] * len(demo_frames) if terminated is None else list(terminated)
    parts = []
    for frames, ended in zip(demo_frames, terminated, strict=True):
        parts.append(episode_frame_windows(frames, n_frames, stride))
        if ended:
            parts.append(tail_frame_windows(np.asarray(frames)[-((n_frames - 1) * stride + 1):], None, n_frames,
                                            stride))
    return FrameWindows.concat(parts)


def frame_window(config: GaifoConfig) -> int:
    """Frames behind one D window: ``(disc_frames - 1) * disc_frame_stride + 1``."""
    return (config.disc_frames - 1) * config.disc_frame_stride + 1


def expert_data(demos: Sequence[Any], encoder: Any, config: GaifoConfig
                ) -> tuple[Transitions | None, FrameWindows | None]:
    """(expert windows, the frames behind them when D's inputs are augmented, else None) of loaded demos."""
    if not demos:
        return None, None
    ended = [bool(d.meta.get("collided", False)) for d in demos]
    expert = expert_transitions([encoder.encode(d.frames) for d in demos], config.disc_frames,
                                config.disc_frame_stride, ended)
    frames = None
    if Augmenter.of(config).active:
        frames = expert_frame_windows([d.frames for d in demos], config.disc_frames, config.disc_frame_stride, ended)
    return expert, frames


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


class GaifoTrainer(Trainer):
    """PPO whose rollout rewards a discriminator round rewrites (GaifoRoundCallback); the evaluated policy
    is the one with the best on-policy return (``best/``), saved with its discriminator."""

    checkpoint_prefix = "gaifo"

    @property
    def rewards_relabelled(self) -> bool:
        """Each round's rollout rewards are the discriminator's, written after the rollout (the PPO oracle's
        ground-truth reward is the env's own, known at the step)."""
        return self.config.reward_source != "ground_truth"

    def __init__(self, config: GaifoConfig, env_fns: Sequence[Callable[[], gym.Env]], expert: Transitions | None,
                 latent_dim: int, out_dir: str | Path, seed: int, ppo_class: type[PPO] = PPO,
                 time_limits: Sequence[int] | None = None,
                 selection_env_fns: Sequence[Callable[[], gym.Env]] | None = None,
                 selection_reset_seeds: Sequence[int] | None = None, expert_frames: FrameWindows | None = None,
                 encoder: Any = None, reward_check: RewardCheck | None = None, **kwargs: Any):
        """expert: the demonstration's windows; None only with ``reward_source="ground_truth"`` (no D).
        selection_env_fns / selection_reset_seeds: for ``best_by="deterministic_return"``, one eval-env
        factory per training world and its reset seed (default: the training factories, seeded from ``seed``).
        expert_frames / encoder: the frames behind ``expert`` and the frozen encoder, for augmented D inputs
        (``gaifo.disc_shift_px`` ...; the envs must then give ``info["policy_frames"]``). reward_check:
        called with the discriminator after every round; its numbers (e.g. Kendall's tau of D's returns on a
        bank of rollouts against their true progress) are logged as ``gaifo/<name>`` and kept in meta."""
        if len(env_fns) != config.n_envs:
            raise ValueError(f"got {len(env_fns)} env factories for gaifo.n_envs={config.n_envs}; pass one per env")
        if expert is None and config.reward_source != "ground_truth":
            raise ValueError("GAIfO needs the demonstration's transitions; only gaifo.reward_source=ground_truth "
                             "trains without one")
        super().__init__(config, out_dir, seed, **kwargs)
        self._env_fns = list(env_fns)
        self.expert, self.latent_dim, self.ppo_class = expert, int(latent_dim), ppo_class
        self.given_time_limits = time_limits
        self.time_limits: list[int] | None = None  # resolved from the VecEnv in setup()
        self.state: dict[str, Any] = {"best_return": -float("inf"), "best_step": None, "best_episodes": 0}
        self.disc: DiscriminatorTrainer | None = None
        self.rounds: GaifoRoundCallback | None = None
        self.running_disc_return: np.ndarray | None = None  # each env's D return so far in its episode (resume)
        self._selection_env_fns = list(selection_env_fns or env_fns)
        self._selection_seeds = (list(selection_reset_seeds) if selection_reset_seeds is not None else
                                 selection_seeds(seed, [f"env{i}" for i in range(len(self._selection_env_fns))]))
        self.selector: DeterministicSelector | None = None
        self.expert_frames, self.encoder, self.reward_check = expert_frames, encoder, reward_check
        self.state["reward_checks"] = []

    def check_reward(self, logger: Any, step: int) -> None:
        """Run ``reward_check`` on the current D (after a round): log its numbers, keep them in the state."""
        if self.reward_check is None or self.disc is None:
            return
        numbers = {k: float(v) for k, v in self.reward_check(self.disc).items()}
        for key, value in numbers.items():
            logger.record(f"gaifo/{key}", value)
        self.state["reward_checks"].append({"step": step, **numbers})

    def env_fns(self) -> list[Callable[[], gym.Env]]:
        return self._env_fns

    def vec_env_class(self) -> type:
        return SubprocVecEnv if self.config.vec_env == "subproc" else DummyVecEnv

    def setup(self, venv: Any) -> None:
        obs_dim = venv.observation_space.shape[0]
        if obs_dim < 2 * self.latent_dim:
            raise ValueError(f"policy observation has {obs_dim} values, fewer than 2 * latent_dim "
                             f"({2 * self.latent_dim}); wrap the env in LatentHistoryWrapper with the same encoder "
                             "as the demonstration")
        self.time_limits = _time_limits(self.config, venv, self.given_time_limits)
        # PPO on the world's own reward (ground truth) may come without a demonstration: then there is no D
        self.disc = (None if self.expert is None
                     else DiscriminatorTrainer(self.latent_dim, self.expert, self.config, seed=self.seed,
                                               expert_frames=self.expert_frames, encoder=self.encoder))
        if self.config.best_by == "deterministic_return":
            self.selector = DeterministicSelector(self._selection_env_fns, self._selection_seeds)

    def build_model(self, venv: Any, device: str) -> PPO:
        c = self.config
        return self.ppo_class("MlpPolicy", venv, n_steps=c.n_steps, batch_size=c.batch_size, n_epochs=c.n_epochs,
                              learning_rate=c.learning_rate, gamma=c.gamma, gae_lambda=c.gae_lambda,
                              ent_coef=c.ent_coef, policy_kwargs={"net_arch": list(c.net_arch)}, seed=self.seed,
                              device=device, verbose=0)

    def callbacks(self, model: PPO) -> list[BaseCallback]:
        keeper = _Bookkeeper(self)
        self.rounds = GaifoRoundCallback(self.disc, self.latent_dim, on_round=keeper.on_round,
                                         time_limits=self.time_limits, config=self.config)
        if self.running_disc_return is not None:
            self.rounds._running_disc_return = self.running_disc_return
        return [self.rounds, keeper]  # rounds first: it relabels before anything reads the rollout

    # checkpoints: saved at a rollout start, right after the PPO update, with D as it was for that rollout
    def extra_state(self) -> dict[str, Any]:
        running = None if self.rounds is None else self.rounds._running_disc_return
        return {"disc": None if self.disc is None else self.disc.state_dict(), "bookkeeping": dict(self.state),
                "running_disc_return": None if running is None else torch.from_numpy(running.copy())}

    def load_extra_state(self, extra: dict[str, Any] | None) -> None:
        if self.disc is not None:
            self.disc.load_state_dict(extra["disc"])
        self.state.update(extra["bookkeeping"])
        running = extra.get("running_disc_return")
        self.running_disc_return = None if running is None else running.numpy().astype(np.float64)

    def save_sidecar(self, stem: Path) -> None:
        with atomic_path(stem.with_name(stem.name + ".disc.pt")) as tmp:
            torch.save({"disc": None if self.disc is None else self.disc.state_dict(),
                        "bookkeeping": dict(self.state)}, tmp)

    def load_sidecar(self, stem: Path) -> None:
        path = stem.with_name(stem.name + ".disc.pt")
        payload = read_plain(path, "discriminator", "delete the run folder's final/ to retrain")
        if self.disc is not None:
            self.disc.load_state_dict(payload["disc"])
        self.state.update(payload["bookkeeping"])

    def resume_files(self) -> list[Path]:
        return self.policy_files(self.out_dir / "best" / "model")

    def select(self, model: PPO) -> tuple[PPO, dict[str, Any]]:
        if self.selector is not None:
            self.selector.close()
        if self.state["best_step"] is not None:
            model, selected = load_weights(model, self.out_dir / "best" / "model.zip"), "best"  # final is saved
        else:
            selected = "final (no episode ended during training)"
        return model, {"best_by": self.config.best_by, "best_return": self.state["best_return"],
                       "best_step": self.state["best_step"], "selected": selected}

    def meta(self) -> dict[str, Any]:
        checks = self.state.get("reward_checks") or []
        at_best = [c for c in checks if c["step"] == self.state["best_step"]]
        return {"expert_transitions": 0 if self.expert is None else int(len(self.expert)),
                "latent_dim": self.latent_dim, "reward_checks": checks,
                "reward_check_final": checks[-1] if checks else None,
                "reward_check_selected": at_best[-1] if at_best else None}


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
    return GaifoTrainer(config, env_fns, expert, latent_dim, out_dir, seed, ppo_class=ppo_class,
                        time_limits=time_limits, progress=progress).run()


def demo_pipeline(demo: Any, policy_px: int, render_px: int | None = None) -> dict:
    """How a demonstration reached D, vs the learner's frames (rendered at ``policy_px``, or area-resampled
    to it from a render at ``render_px``; never coded).

    ``same_as_policy``: recorded at the learner's render size into a lossless file (and resampled on loading
    as the env resamples), so its frames took the learner's path (frames that went 128 px -> mp4 -> 64 px were
    7/255 per pixel off the learner's, and D separated them on that alone).
    """
    from envs.demos import LOSSLESS_SUFFIXES

    source = str(demo.meta.get("source", ""))
    lossless = Path(source).suffix.lower() in LOSSLESS_SUFFIXES
    recorded_px = demo.meta.get("resolution")
    return {"source": source, "recorded_px": recorded_px, "lossless": lossless,
            "same_as_policy": bool(lossless and recorded_px == (render_px or policy_px))}


def train_gaifo(
    config: GaifoConfig,
    train_worlds: Sequence[str],
    demo_paths: Sequence[str | Path],
    encoder: Any,
    out_dir: str | Path,
    seed: int,
    progress: bool = True,
    rig: Any = None,
    torch_threads: int | None = None,
    reward_check: RewardCheck | None = None,
) -> TrainedPolicy:
    """Train GAIfO on ``train_worlds`` against the demonstration videos in ``demo_paths``.

    encoder: the frozen, shared FrozenEncoder (``encode(frames uint8 [N,H,W,3]) -> float32 [N, L]``); the
    demonstrations are decoded at ``encoder.resolution_px`` and encoded with it. rig: the imitator's
    camera (default: each world's ``imitator_rig``). World assignment: when ``n_envs`` is a multiple of
    the number of worlds, env i runs world ``i % n_worlds`` (exactly balanced); otherwise every env is a
    WorldSwitchEnv drawing a world per episode (as VOILA trains). One discriminator sees the pooled
    transitions of all demonstrations. torch_threads: torch's thread count for the run (None: leave it).
    With ``reward_source="ground_truth"`` ``demo_paths`` may be empty (PPO on the world's reward, no D).
    reward_check: see :class:`GaifoTrainer`. Returns the policy with the best on-policy return (see the
    module docstring).
    """
    from envs.demos import load_demo
    from envs.registry import get_world

    if not train_worlds:
        raise ValueError("train_gaifo: train_worlds is empty; pass at least one world id, e.g. voila/Road-01-v0")
    ground_truth = config.reward_source == "ground_truth"
    if not demo_paths and not ground_truth:
        raise ValueError("train_gaifo: demo_paths is empty; record one with `python -m envs record-demo`")
    train_worlds = list(train_worlds)
    demos = [load_demo(p, resolution=encoder.resolution_px) for p in demo_paths]
    # PPO on the world's reward without a demonstration (the oracle) has no discriminator to feed
    expert, expert_frames = expert_data(demos, encoder, config)
    worlds = PolicyEnvs(rig=rig, encoder=encoder, max_episode_steps=config.max_episode_steps,
                        frame_window=frame_window(config) if expert_frames is not None else 0,
                        action_slot=config.policy_action)

    def make_switching_env() -> gym.Env:
        return WorldSwitchEnv([worlds.make(w) for w in train_worlds], train_worlds)

    balanced = config.n_envs % len(train_worlds) == 0
    if balanced:
        env_fns = [functools.partial(worlds.make, train_worlds[i % len(train_worlds)]) for i in range(config.n_envs)]
    else:
        env_fns = [make_switching_env] * config.n_envs
    limits = {get_world(w).max_episode_steps for w in train_worlds}
    if len(limits) > 1 and not balanced and config.max_episode_steps is None:
        raise ValueError(f"train_gaifo: worlds {train_worlds} have different time limits {sorted(limits)}; "
                         "set gaifo.max_episode_steps or make n_envs a multiple of the number of worlds")
    time_limits = [config.max_episode_steps or get_world(train_worlds[i % len(train_worlds)]).max_episode_steps
                   for i in range(config.n_envs)]
    pipeline = [demo_pipeline(d, encoder.resolution_px, getattr(encoder, "render_px", None)) for d in demos]
    return GaifoTrainer(config, env_fns, expert, encoder.latent_dim, out_dir, seed, time_limits=time_limits,
                        selection_env_fns=[functools.partial(worlds.make, w) for w in train_worlds],
                        selection_reset_seeds=selection_seeds(seed, train_worlds),
                        progress=progress, worlds=worlds, train_worlds=train_worlds, demos=demo_paths,
                        torch_threads=torch_threads, meta_extra={"demo_pipeline": pipeline},
                        expert_frames=expert_frames, encoder=encoder, reward_check=reward_check).train()


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: train GAIfO on one or more worlds from demonstration videos; prints the run's meta as JSON.

    Bad input (unknown world or rig, a --set key or value, a missing, empty, undecodable, blank, still or
    featureless demo) exits 2 with one line on stderr, before the RAE or anything else is trained.
    """
    from algorithms.common.rae import load_or_train_rae
    from core.config import ConfigError
    from envs.demos import DemoError, check_demo, load_demo
    from envs.registry import get_rig, get_world

    parser = argparse.ArgumentParser(prog="python -m algorithms.gaifo.train", description=__doc__.split("\n")[0])
    parser.add_argument("worlds", nargs="+", help="training world ids, e.g. voila/Road-01-v0 voila/Road-02-v0")
    parser.add_argument("--demo", action="append", required=True, help="demonstration video (repeatable)")
    parser.add_argument("--rig", default=None, help="imitator rig (default: each world's imitator rig)")
    add_run_arguments(parser, "GaifoConfig", "total_steps=20000")
    args = parser.parse_args(argv)

    try:
        config, rae_config = configs_from_args(args, GaifoConfig, "total_steps=20000")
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
                          progress=not args.no_progress, rig=args.rig, torch_threads=args.torch_threads)
    print(json.dumps({k: v for k, v in trained.meta.items() if k != "config"}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
