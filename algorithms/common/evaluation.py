"""The one evaluation loop for every algorithm (VOILA, GAIfO, expert, suboptimal, random).

Rollouts from the world's randomised spawns (episode k resets with ``seed + k``), recording the xy path
from ``info["pose"]``: pose is read here, for the Hausdorff metric only, and never by a learner.
(VOILA, Karnan et al. 2022, Sec. V: Hausdorff distance between imitator and expert trajectories.)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium
import numpy as np
from tqdm.auto import tqdm

from envs.rollout import rollout


@dataclasses.dataclass
class Trajectory:
    """One evaluation episode.

    xy: float64 [T, 2] positions [m], the reset pose first (T = length_steps + 1).
    collided: any step reported ``info["collision"]``; offroad: any step reported ``info["offroad"]``.
    return_: the sum of the env's rewards (whatever reward the evaluated env carries).
    """

    world_id: str
    episode: int
    xy: np.ndarray
    collided: bool
    length_steps: int
    return_: float
    offroad: bool = False
    truncated: bool = False


def evaluate_policy_on_world(
    policy_fn: Callable[[Any], np.ndarray],
    world_id: str,
    rig: Any,
    n_episodes: int,
    seed: int,
    make_env: Callable[[str], gymnasium.Env] | None = None,
    max_steps: int | None = None,
    progress: bool = False,
) -> list[Trajectory]:
    """Roll ``policy_fn`` out ``n_episodes`` times on ``world_id``; one :class:`Trajectory` per episode.

    make_env: world_id -> env whose observations ``policy_fn`` reads (a TrainedPolicy's
        ``make_eval_env``); default ``gymnasium.make(world_id, rig=rig)`` with raw camera frames.
    max_steps: cap per episode [steps] (None: the env's own time limit).
    policy_fn may define ``on_reset(env)``: it is called after each reset with the raw (unwrapped) env,
        so privileged reference policies (the scripted expert) can query it.
    """
    if n_episodes < 1:
        raise ValueError(f"evaluate_policy_on_world: n_episodes must be >= 1, got {n_episodes}")
    if make_env is None:
        import envs  # noqa: F401  (registers the gymnasium ids)

        env = gymnasium.make(world_id, rig=rig)
    else:
        env = make_env(world_id)
    try:
        return evaluate_on_seeds(policy_fn, env, world_id, [seed + k for k in range(n_episodes)], max_steps=max_steps,
                                 progress=progress)
    finally:
        env.close()


def evaluate_on_seeds(
    policy_fn: Callable[[Any], np.ndarray],
    env: gymnasium.Env,
    world_id: str,
    seeds: Sequence[int],
    max_steps: int | None = None,
    before_episode: Callable[[int], None] | None = None,
    progress: bool = False,
) -> list[Trajectory]:
    """One episode of ``policy_fn`` per reset seed in ``seeds``, all on the one built ``env`` (left open).

    ``reset(seed)`` rebuilds the episode from scratch (spawn, controls, observation history), so episode k is
    the same whether it runs on a fresh env or after others: building the world once per world instead of
    once per episode saves its scene build (about a second) per episode. before_episode: called with each
    seed before its reset (e.g. to seed the sampled actions of a stochastic policy). Trajectory ``episode``
    is the index k into ``seeds``.
    """
    on_reset = getattr(policy_fn, "on_reset", None)
    trajectories: list[Trajectory] = []
    for episode, seed in enumerate(tqdm(seeds, desc=f"eval {world_id}", disable=not progress, leave=False)):
        if before_episode is not None:
            before_episode(seed)
        run = rollout(env, lambda obs, info: policy_fn(obs), seed, max_steps=max_steps, on_reset=on_reset)
        trajectories.append(Trajectory(world_id, episode, run.poses[:, :2].copy(), run.collided, run.length_steps,
                                       sum(run.rewards.tolist(), 0.0), run.offroad, run.truncated))  # in step order
    return trajectories
