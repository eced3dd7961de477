"""The one evaluation loop for every algorithm (VOILA, GAIfO, expert, suboptimal, random).

Rollouts from the world's randomised spawns (episode k resets with ``seed + k``), recording the xy path
from ``info["pose"]``: pose is read here, for the Hausdorff metric only, and never by a learner.
(VOILA, Karnan et al. 2022, Sec. V: Hausdorff distance between imitator and expert trajectories.)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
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
    on_reset = getattr(policy_fn, "on_reset", None)
    trajectories: list[Trajectory] = []
    try:
        for episode in tqdm(range(n_episodes), desc=f"eval {world_id}", disable=not progress, leave=False):
            run = rollout(env, lambda obs, info: policy_fn(obs), seed + episode, max_steps=max_steps,
                          on_reset=on_reset)
            trajectories.append(Trajectory(world_id, episode, run.poses[:, :2].copy(), run.collided, run.length_steps,
                                           sum(run.rewards.tolist(), 0.0), run.offroad, run.truncated))  # in step order
    finally:
        env.close()
    return trajectories
