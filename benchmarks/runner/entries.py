"""The algorithm registry: name -> how to train it for one cell and how to roll it out on one world.

Learned algorithms call the trainers of CONTRACTS.md (``train_voila``, ``train_gaifo``) and evaluate through
the one shared loop ``algorithms.common.evaluation.evaluate_on_seeds`` (one env per world); the controls ``survival`` and
``voila-shuffled`` (:mod:`algorithms.voila.controls`) train with ``train_voila`` too. The learned references
``oracle`` (VOILA's SAC) and ``oracle-ppo`` (GAIfO's PPO) train on the world's own task reward with no
demonstration: what each learner reaches at the budget when the reward is right. The untrained references
(``expert``, ``suboptimal``, ``random``, ``straight``; paper Table I) roll out with ``envs.experts.run_reference``.
Adding an algorithm is one :class:`AlgorithmEntry` in :data:`ALGORITHMS`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from benchmarks.runner.context import CellContext


class UnknownAlgorithmError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class EvalEpisode:
    """One evaluation rollout: xy float64 [T, 2] (x_m, y_m), as the Hausdorff metric wants it."""

    xy: np.ndarray
    collided: bool
    length_steps: int
    return_: float = math.nan


@dataclass(frozen=True)
class ReferencePolicy:
    """What a reference "trains" into: just its kind (its actions come from the env's scripted expert)."""

    kind: str
    meta: dict[str, Any]


@dataclass(frozen=True)
class AlgorithmEntry:
    name: str
    description: str
    train: Callable[[CellContext], Any]
    """cell context -> trained policy (``TrainedPolicy`` or :class:`ReferencePolicy`)."""
    evaluate: Callable[[Any, CellContext, str, list[int]], list[EvalEpisode]]
    """(trained, cell context, world id, episode seeds) -> one :class:`EvalEpisode` per seed."""
    needs_demo: bool = True
    """Gets demonstration videos of the training worlds (prepared by the parent process)."""
    needs_encoder: bool = True
    """Uses the shared RAE (prepared by the parent process, loaded from the cache in the cell)."""
    demo_at_policy_px: bool = False
    """Its demonstrations are recorded losslessly at the policy camera's resolution (``rae.resolution_px``)
    instead of ``demo.resolution_px``: GAIfO's discriminator compares demo frames with the policy's own
    renders, so both must take the same path (demo frames that went 128 px -> mp4 -> 64 px were 7/255 per
    pixel off the renders, and D separated them on that alone)."""
    needs_demo_poses: bool = False
    """Reads the demonstration's poses (its ``.poses.json`` sidecar), not only its frames: the survival
    controls calibrate their alive bonus along the demonstrator's path. A ``--demo`` video without a sidecar is
    refused before anything is written where such an entry runs."""
    budget: str | None = "voila"
    """Whose ``total_steps`` it trains for: ``"voila"`` (SAC learners and the controls), ``"gaifo"``, or
    None (references: no training)."""

    def train_steps(self, config: Any) -> int:
        """Environment steps this algorithm trains for under ``config`` (an ExperimentConfig); 0 = none."""
        return int(getattr(config, self.budget).total_steps) if self.budget else 0


# -- learned -----------------------------------------------------------------------------------------
def _train_voila(ctx: CellContext, policy_input: str = "latent") -> Any:
    from algorithms.voila.train import train_voila

    config = copy.deepcopy(ctx.config.voila)
    config.override("policy_input", policy_input)
    encoder = ctx.load_encoder() if policy_input == "latent" else None
    return train_voila(config, list(ctx.train_worlds), ctx.demo_path_list(), encoder, ctx.train_dir,
                       seed=ctx.seed, progress=ctx.progress)


def _train_voila_lidar(ctx: CellContext) -> Any:
    return _train_voila(ctx, policy_input="lidar")


def _train_survival(ctx: CellContext, blind: bool = False) -> Any:
    from algorithms.voila.survival import train_survival

    return train_survival(copy.deepcopy(ctx.config.voila), list(ctx.train_worlds), ctx.demo_path_list(),
                          ctx.load_encoder(), ctx.train_dir, seed=ctx.seed, imitator_rigs=dict(ctx.imitator_rigs),
                          progress=ctx.progress, blind=blind)


def _train_survival_blind(ctx: CellContext) -> Any:
    return _train_survival(ctx, blind=True)


def _train_voila_shuffled(ctx: CellContext) -> Any:
    from algorithms.voila.controls import train_voila_shuffled

    return train_voila_shuffled(copy.deepcopy(ctx.config.voila), list(ctx.train_worlds), ctx.demo_path_list(),
                                ctx.load_encoder(), ctx.train_dir, seed=ctx.seed, progress=ctx.progress)


BANK_CHECK_SKIPPED_PROFILES = ("smoke",)
"""Profiles whose GAIfO cells skip the bank check (smoke learns nothing, and would build banks in a fresh cache)."""


def _gaifo_reward_check(ctx: CellContext, encoder: Any) -> Any:
    from benchmarks.diagnostics.gaifo_checks import bank_reward_check

    if ctx.profile in BANK_CHECK_SKIPPED_PROFILES:
        return None
    return bank_reward_check(ctx.config, ctx.train_worlds, encoder)


def _train_gaifo(ctx: CellContext) -> Any:
    from algorithms.gaifo.train import train_gaifo
    from benchmarks.diagnostics.gaifo_checks import gaifo_demo_paths

    encoder = ctx.load_encoder()
    return train_gaifo(copy.deepcopy(ctx.config.gaifo), list(ctx.train_worlds), gaifo_demo_paths(ctx), encoder,
                       ctx.train_dir, seed=ctx.seed, progress=ctx.progress,
                       reward_check=_gaifo_reward_check(ctx, encoder))


def _train_gaifo_sac(ctx: CellContext) -> Any:
    from algorithms.gaifo.sac import GaifoSacConfig, train_gaifo_sac
    from benchmarks.diagnostics.gaifo_checks import gaifo_demo_paths

    encoder = ctx.load_encoder()
    config = GaifoSacConfig(sac=copy.deepcopy(ctx.config.voila), disc=copy.deepcopy(ctx.config.gaifo))
    return train_gaifo_sac(config, list(ctx.train_worlds), gaifo_demo_paths(ctx), encoder, ctx.train_dir,
                           seed=ctx.seed, progress=ctx.progress, reward_check=_gaifo_reward_check(ctx, encoder))


def _train_oracle(ctx: CellContext) -> Any:
    from algorithms.voila.oracle import train_oracle

    return train_oracle(copy.deepcopy(ctx.config.voila), list(ctx.train_worlds), ctx.load_encoder(), ctx.train_dir,
                        seed=ctx.seed, progress=ctx.progress)


def _train_oracle_ppo(ctx: CellContext) -> Any:
    from algorithms.gaifo.train import train_gaifo

    config = copy.deepcopy(ctx.config.gaifo)
    config.override("reward_source", "ground_truth")
    return train_gaifo(config, list(ctx.train_worlds), [], ctx.load_encoder(), ctx.train_dir, seed=ctx.seed,
                       progress=ctx.progress)


def evaluate_learned(trained: Any, ctx: CellContext, world_id: str, seeds: list[int]) -> list[EvalEpisode]:
    """The shared evaluation of every learned entry (one env per world, common spawns)."""
    from algorithms.common.evaluation import evaluate_on_seeds

    policy_fn, before_episode = trained.policy_fn, None
    if ctx.config.eval.actions == "stochastic":
        if trained.sample_fn is None:
            raise ValueError(f"{ctx.algorithm}: eval.actions=stochastic, but its policy has no distribution to "
                             "sample; use eval.actions=deterministic")
        import torch

        # the sampled actions depend on the episode only, not on what ran before
        policy_fn, before_episode = trained.sample_fn, torch.manual_seed
    env = trained.make_eval_env(world_id)  # one env per world: every algorithm meets the same spawns on it
    try:
        # a deterministic policy is a pure function of its observation: parked episodes are fast-forwarded
        trajectories = evaluate_on_seeds(policy_fn, env, world_id, seeds, max_steps=ctx.config.eval.max_steps or None,
                                         before_episode=before_episode, stop_at_rest=before_episode is None)
    finally:
        env.close()
    return [EvalEpisode(np.asarray(traj.xy, dtype=np.float64), bool(traj.collided), int(traj.length_steps),
                        float(traj.return_)) for traj in trajectories]


# -- references --------------------------------------------------------------------------------------
def _train_reference(kind: str) -> Callable[[CellContext], ReferencePolicy]:
    def train(ctx: CellContext) -> ReferencePolicy:
        return ReferencePolicy(kind, {"reference": kind})

    train.__name__ = train.__qualname__ = f"train_{kind}"
    return train


def evaluate_reference(trained: ReferencePolicy, ctx: CellContext, world_id: str,
                       seeds: list[int]) -> list[EvalEpisode]:
    import gymnasium

    import envs  # noqa: F401  (registers the worlds)
    from envs.experts import run_reference

    max_steps = ctx.config.eval.max_steps or None
    episodes = []
    # frames are not scored: render at the policy resolution, the cheapest one the suite uses
    env = gymnasium.make(world_id, rig=ctx.imitator_rigs[world_id], resolution=ctx.config.rae.resolution_px)
    try:
        for seed in seeds:  # one env per world: every reset(seed) rebuilds the episode from scratch
            ep = run_reference(env, trained.kind, seed=seed, max_steps=max_steps)
            xy = np.asarray(ep.poses, dtype=np.float64)[:, :2]
            episodes.append(EvalEpisode(xy, bool(ep.collided), int(len(ep.actions))))
    finally:
        env.close()
    return episodes


# Module-level callables (not lambdas or closures) so a cell pickles by reference into any worker.
train_expert = _train_reference("expert")
train_suboptimal = _train_reference("suboptimal")
train_random = _train_reference("random")
train_straight = _train_reference("straight")

ALGORITHMS: dict[str, AlgorithmEntry] = {
    e.name: e
    for e in (
        AlgorithmEntry("voila", "VOILA: keypoint-match reward + SAC on RAE latents", _train_voila,
                       evaluate_learned),
        AlgorithmEntry("voila-lidar", "VOILA's reward, SAC on the lidar scan (paper Table I)",
                       _train_voila_lidar, evaluate_learned),
        AlgorithmEntry("survival", "control: VOILA's SAC on a constant alive bonus (VOILA's mean on-path F) "
                       "with VOILA's done events", _train_survival, evaluate_learned, needs_demo_poses=True),
        AlgorithmEntry("survival-blind", "control: survival that cannot see the video (the same SAC and alive "
                       "bonus; episodes end only where the world ends them, never on the match count)",
                       _train_survival_blind, evaluate_learned, needs_demo_poses=True),
        AlgorithmEntry("voila-shuffled", "control: VOILA on the demonstration's frames in a seeded random order",
                       _train_voila_shuffled, evaluate_learned),
        AlgorithmEntry("gaifo", "GAIfO: transition discriminator + PPO on RAE latents", _train_gaifo,
                       evaluate_learned, demo_at_policy_px=True, budget="gaifo"),
        AlgorithmEntry("gaifo-sac", "GAIfO's discriminator on VOILA's SAC learner, budget and policy input "
                       "(off-policy, rewards relabelled from the current D)", _train_gaifo_sac, evaluate_learned,
                       demo_at_policy_px=True),
        AlgorithmEntry("oracle", "reference: VOILA's SAC, latent and budget on the world's own task reward "
                       "(progress along the route) and done events, no demonstration", _train_oracle,
                       evaluate_learned, needs_demo=False),
        AlgorithmEntry("oracle-ppo", "reference: GAIfO's PPO, latent and budget on the world's own task reward "
                       "(progress along the route), no demonstration", _train_oracle_ppo, evaluate_learned,
                       needs_demo=False, budget="gaifo"),
        AlgorithmEntry("expert", "scripted expert from randomised spawns (no training)", train_expert,
                       evaluate_reference, needs_demo=False, needs_encoder=False, budget=None),
        AlgorithmEntry("suboptimal", "zig-zag reference (no training)", train_suboptimal, evaluate_reference,
                       needs_demo=False, needs_encoder=False, budget=None),
        AlgorithmEntry("random", "random-action reference (no training)", train_random, evaluate_reference,
                       needs_demo=False, needs_encoder=False, budget=None),
        AlgorithmEntry("straight", "hold-the-controls reference: the zero action, straight ahead at cruise "
                       "throttle (road; no training)", train_straight, evaluate_reference,
                       needs_demo=False, needs_encoder=False, budget=None),
    )
}


BUILT_IN = frozenset(ALGORITHMS)
"""The harness's own entries (the others come from ``--entry``, :func:`load_entry`)."""


def load_entry(spec: str) -> AlgorithmEntry:
    """``--entry MODULE:NAME``: import MODULE, take its AlgorithmEntry NAME and register it beside the built-in
    ones (:data:`ALGORITHMS`). The module must be importable by the workers too (on ``PYTHONPATH``, installed,
    or under the directory the run starts in). ValueError, one line, for anything else."""
    import importlib

    module_name, sep, attribute = spec.partition(":")
    if not sep or not module_name or not attribute:
        raise ValueError(f"--entry {spec!r}: expected MODULE:NAME, e.g. --entry examples.density_only:ENTRY")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"--entry {spec}: cannot import {module_name} ({err}); run from the directory that holds "
                         "it or put it on PYTHONPATH") from None
    entry = getattr(module, attribute, None)
    if not isinstance(entry, AlgorithmEntry):
        raise ValueError(f"--entry {spec}: {module_name}.{attribute} is not an AlgorithmEntry "
                         "(benchmarks.runner.entries.AlgorithmEntry)")
    if entry.name in BUILT_IN or (entry.name in ALGORITHMS and ALGORITHMS[entry.name] is not entry):
        raise ValueError(f"--entry {spec}: the name {entry.name!r} is taken; give the entry another name")
    ALGORITHMS[entry.name] = entry
    return entry


def get_algorithm(name: str) -> AlgorithmEntry:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise UnknownAlgorithmError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}") from None
