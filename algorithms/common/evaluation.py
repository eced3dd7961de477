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
    fast_forwarded_steps: int = 0
    """Steps at the end that were not simulated but copied from the last one, at a fixed point
    (:class:`AtRestStop`); the path, length and return are those the simulated steps would give."""


def _time_limit_wrappers(env: gymnasium.Env) -> list[gymnasium.wrappers.TimeLimit]:
    found, layer = [], env
    while isinstance(layer, gymnasium.Wrapper):
        if isinstance(layer, gymnasium.wrappers.TimeLimit):
            found.append(layer)
        layer = layer.env
    return found


def _observation_copy(obs: Any) -> Any:
    return {k: np.array(v, copy=True) for k, v in obs.items()} if isinstance(obs, dict) else np.array(obs, copy=True)


def _same_observation(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


class AtRestStop(gymnasium.Wrapper):
    """Ends an evaluation episode at a fixed point of a deterministic policy and says how many steps it left out.

    When a step leaves the env's :meth:`~envs.base.EgoCameraEnv.rest_state` (pose, speed, controls, the
    simulator's own flags) and the observation exactly as the step before left them, a policy that is a pure
    function of its observation (a deterministic SB3 policy) repeats its action, so every later step repeats
    that step: same pose, reward and observation, up to the time limit. Parked policies spend most of their
    evaluation there. The wrapper then reports ``truncated`` and sets ``skipped_steps`` to the steps left to
    the env's time limit (or ``max_steps``), which the caller appends as copies of the last step. Envs
    without a rest state (a hand-held camera moves with time) are never cut.
    """

    def __init__(self, env: gymnasium.Env, max_steps: int | None = None):
        super().__init__(env)
        self.max_steps = max_steps
        self.skipped_steps = 0
        self._steps = 0
        self._last: tuple[Any, Any] = (None, None)

    def _rest_state(self) -> np.ndarray | None:
        rest_state = getattr(self.env.unwrapped, "rest_state", None)
        return None if rest_state is None else rest_state()

    def _steps_left(self) -> int:
        left = [int(w._max_episode_steps) - int(w._elapsed_steps) for w in _time_limit_wrappers(self.env)
                if w._max_episode_steps is not None]
        if self.max_steps is not None:
            left.append(self.max_steps - self._steps)
        return min(left) if left else 0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._steps, self.skipped_steps = 0, 0
        self._last = (self._rest_state(), _observation_copy(obs))
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        state = self._rest_state()
        at_rest = (state is not None and self._last[0] is not None and np.array_equal(state, self._last[0])
                   and _same_observation(obs, self._last[1]))
        steps_left = self._steps_left() if at_rest and not (terminated or truncated) else 0
        if steps_left > 0:
            self.skipped_steps, truncated = steps_left, True
        self._last = (state, _observation_copy(obs))
        return obs, reward, terminated, truncated, info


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
    stop_at_rest: bool = False,
) -> list[Trajectory]:
    """One episode of ``policy_fn`` per reset seed in ``seeds``, all on the one built ``env`` (left open).

    ``reset(seed)`` rebuilds the episode from scratch (spawn, controls, observation history), so episode k is
    the same whether it runs on a fresh env or after others: building the world once per world instead of
    once per episode saves its scene build (about a second) per episode. before_episode: called with each
    seed before its reset (e.g. to seed the sampled actions of a stochastic policy). Trajectory ``episode``
    is the index k into ``seeds``. stop_at_rest: ``policy_fn`` is a pure function of its observation (a
    deterministic policy), so an episode that reaches a fixed point is fast-forwarded to its time limit
    (:class:`AtRestStop`): the same trajectories, without simulating the parked steps.
    """
    on_reset = getattr(policy_fn, "on_reset", None)
    run_env = AtRestStop(env, max_steps) if stop_at_rest else env
    trajectories: list[Trajectory] = []
    for episode, seed in enumerate(tqdm(seeds, desc=f"eval {world_id}", disable=not progress, leave=False)):
        if before_episode is not None:
            before_episode(seed)
        run = rollout(run_env, lambda obs, info: policy_fn(obs), seed, max_steps=max_steps, on_reset=on_reset)
        skipped = run_env.skipped_steps if stop_at_rest else 0
        xy, rewards = run.poses[:, :2].copy(), run.rewards.tolist()
        if skipped:  # the parked steps repeat the last one: its pose and its reward
            xy = np.concatenate([xy, np.repeat(xy[-1:], skipped, axis=0)])
            rewards += rewards[-1:] * skipped
        trajectories.append(Trajectory(world_id, episode, xy, run.collided, run.length_steps + skipped,
                                       sum(rewards, 0.0), run.offroad, run.truncated, skipped))  # in step order
    return trajectories
