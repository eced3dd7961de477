"""The ``survival`` controls: VOILA's trainer on a reward that carries no imitation.

A constant alive bonus every step, ``done_penalty`` (-10) on VOILA's done events: the env's collision /
off-road and VOILA's "fewer than ``min_matches`` matches" rule (a VoilaReward runs alongside only to
decide ``lost``). The bonus is VOILA's mean F along the expert path seen from the imitator's camera (the
diagnose replay, :func:`calibrate_alive_bonus`), so both rewards pay about the same while alive. A VOILA
result that does not beat this is explained by survival, not by the demonstration.

``survival-blind`` is the same control that cannot see the video at all: the same calibrated bonus and
``done_penalty``, but its episodes end only where the world ends them (collision, off the road or floor, the
route's end), never on the match count, and it computes no keypoint match while it trains
(:class:`BlindSurvivalReward`). Where ``survival`` is beaten and ``survival-blind`` is not, the video's
done events were doing the work.

The whole algorithm is this file plus its registry entry (``benchmarks.runner.entries``): a
:class:`SurvivalReward` and :class:`SurvivalTrainer`, a :class:`~algorithms.voila.train.VoilaTrainer`
whose reward factory builds it. SAC, envs, checkpoints, logs, meta and evaluation stay VOILA's.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.common.policy import TrainedPolicy
from algorithms.common.reward_api import RewardOutput
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig
from algorithms.voila.train import VoilaTrainer, voila_reward_for
from core.atomic import atomic_write_text


class SurvivalReward:
    """:class:`~algorithms.common.reward_api.RewardFunction`: ``alive_bonus`` while alive, ``done_penalty``
    on a done transition (env done, or ``tracker`` reports lost: VOILA's fewer-than-``min_matches`` rule).

    tracker: a RewardFunction whose ``step(...).done`` is VOILA's lost flag (a VoilaReward); its reward is
    ignored, its terms (F, matches, ...) are passed through for the logs, plus ``alive_bonus``.
    """

    def __init__(self, tracker: Any, alive_bonus: float, done_penalty: float = -10.0) -> None:
        if not np.isfinite(alive_bonus):
            raise ValueError(f"SurvivalReward: alive_bonus must be finite, got {alive_bonus}")
        self.tracker = tracker
        self.alive_bonus = float(alive_bonus)
        self.done_penalty = float(done_penalty)

    def reset(self, frame: np.ndarray) -> None:
        self.tracker.reset(frame)

    def step(self, frame_t: np.ndarray, action: np.ndarray, frame_t1: np.ndarray, done: bool) -> RewardOutput:
        tracked = self.tracker.step(frame_t, action, frame_t1, done)
        lost = bool(tracked.done)
        reward = self.done_penalty if (done or lost) else self.alive_bonus
        terms = {**tracked.terms, "alive_bonus": self.alive_bonus, "lost": float(lost),
                 "ended_on_match_count": float(lost)}
        return RewardOutput(reward=reward, terms=terms, done=lost)


class BlindSurvivalReward:
    """:class:`~algorithms.common.reward_api.RewardFunction` of ``survival-blind``: ``alive_bonus`` while
    alive, ``done_penalty`` on the env's own done; it never looks at a frame and never ends an episode."""

    def __init__(self, alive_bonus: float, done_penalty: float = -10.0) -> None:
        if not np.isfinite(alive_bonus):
            raise ValueError(f"BlindSurvivalReward: alive_bonus must be finite, got {alive_bonus}")
        self.alive_bonus = float(alive_bonus)
        self.done_penalty = float(done_penalty)

    def reset(self, frame: np.ndarray) -> None:
        pass

    def step(self, frame_t: np.ndarray, action: np.ndarray, frame_t1: np.ndarray, done: bool) -> RewardOutput:
        reward = self.done_penalty if done else self.alive_bonus
        return RewardOutput(reward=reward, terms={"alive_bonus": self.alive_bonus, "ended_on_match_count": 0.0},
                            done=False)


class SurvivalTrainer(VoilaTrainer):
    """VOILA's trainer with :class:`SurvivalReward` (or, ``blind``, :class:`BlindSurvivalReward`) on every
    world; the calibration goes into meta."""

    def __init__(self, config: Any, train_worlds: Sequence[str], demos: Sequence[str | os.PathLike], encoder: Any,
                 out_dir: str | os.PathLike, seed: int, imitator_rigs: dict[str, Any], blind: bool = False,
                 **kwargs: Any):
        calibrations = [calibrate_alive_bonus(w, imitator_rigs[w], d, config.reward)
                        for w, d in zip(train_worlds, demos, strict=True)]
        self.alive_bonus = pooled_alive_bonus(calibrations)
        kind = "survival-blind" if blind else "survival"
        control = {"kind": kind, "alive_bonus": self.alive_bonus, "done_penalty": config.reward.done_penalty,
                   "ends_on_match_count": not blind, "calibration": calibrations}
        factory = (blind_survival_reward_factory if blind else survival_reward_factory)(self.alive_bonus)
        super().__init__(config, train_worlds, demos, encoder, out_dir, seed, reward_factory=factory,
                         algorithm=kind, meta_extra={"control": control}, **kwargs)


def survival_reward_factory(alive_bonus: float) -> Callable[[Any, Any], SurvivalReward]:
    """(demo, VoilaConfig) -> SurvivalReward tracking that demo: the shape VoilaTrainer builds rewards with."""

    def factory(demo: Any, config: Any) -> SurvivalReward:
        return SurvivalReward(voila_reward_for(demo, config), alive_bonus, config.reward.done_penalty)

    return factory


def blind_survival_reward_factory(alive_bonus: float) -> Callable[[Any, Any], BlindSurvivalReward]:
    """(demo, VoilaConfig) -> BlindSurvivalReward: the demo is not read (only the calibration read it)."""

    def factory(demo: Any, config: Any) -> BlindSurvivalReward:
        return BlindSurvivalReward(alive_bonus, config.reward.done_penalty)

    return factory


def train_survival(config: Any, train_worlds: Sequence[str], demo_paths: Sequence[str | os.PathLike], encoder: Any,
                   out_dir: str | os.PathLike, seed: int, imitator_rigs: dict[str, Any],
                   progress: bool = True, blind: bool = False) -> TrainedPolicy:
    """Train the survival control, or with ``blind`` ``survival-blind`` (``meta["control"]`` holds the
    calibrated bonus)."""
    return SurvivalTrainer(config, train_worlds, demo_paths, encoder, out_dir, seed, imitator_rigs, blind=blind,
                           progress=progress).train()


# -- the bonus: VOILA's mean F along the demonstration's own path ---------------------------------------
CALIBRATION_VERSION = 2
"""Bump when the calibration's computation changes: cached bonuses of older versions are not reused."""


@functools.lru_cache(maxsize=1)
def calibration_code_version() -> str:
    """Hash of what the calibration runs: the worlds' code (renders) and VOILA's reward and replay code."""
    from envs.demos import code_version

    here = Path(__file__).parent
    digest = hashlib.sha1(code_version().encode())
    for path in sorted([*here.glob("*.py"), *(here / "detectors").glob("*.py")]):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def calibrate_alive_bonus(world_id: str, imitator_rig: Any, demo_path: str | os.PathLike,
                          config: VoilaRewardConfig, cache_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """VOILA's mean F along the demonstration's own path rendered from the imitator's camera.

    The diagnose replay (:mod:`algorithms.voila.diagnose`): the imitator's rig renders at the
    demonstration's poses (its sidecar), VOILA's reward runs along those frames, F is averaged over the
    steps. Returns ``{"alive_bonus", "n_steps", "lost_share", "demo", "cached"}``; cached under
    ``$VOILA_CACHE/controls`` by (world, rig, reward config, demo file bytes, code version).
    """
    from algorithms.voila.diagnose import render_path, reward_along
    from core.cache import cache_root, content_key
    from envs.demos import load_demo, sidecar_path

    demo_path = Path(demo_path)
    if not demo_path.is_file():
        raise FileNotFoundError(f"survival calibration: demonstration {demo_path} not found; record it first")
    key = content_key({"world": world_id, "rig": str(imitator_rig), "reward": config.to_dict(),
                       "version": CALIBRATION_VERSION, "code": calibration_code_version()}, demo_path.read_bytes())
    cached = cache_root(cache_dir) / "controls" / f"survival_{key}.json"
    if cached.is_file():
        try:
            return {**json.loads(cached.read_text()), "cached": True}
        except (json.JSONDecodeError, UnicodeDecodeError, TypeError):
            # a damaged cache entry is set aside (kept) and recomputed, never a failure of every later cell
            os.replace(cached, cached.with_name(f"{cached.name}.corrupt-{os.getpid()}"))
            logging.getLogger(__name__).warning("survival calibration %s was damaged: set aside and recomputed",
                                                cached)
    demo = load_demo(demo_path)
    if demo.poses is None:
        raise ValueError(f"survival calibration: {demo_path} has no pose sidecar {sidecar_path(demo_path)}; "
                         "the alive bonus needs the demonstration's poses (record it with envs.demos)")
    poses = np.asarray(demo.poses, np.float64)
    k = int(demo.meta.get("frames_per_step", 1))
    start = replay_start_frame(poses, float(demo.meta.get("run_up_m") or 0.0), k)
    # as in diagnose: the imitator acts once per k demo frames, from where imitators start (after the run-up)
    frames = render_path(world_id, imitator_rig, poses[start::k], config.resolution_px)
    run = reward_along(VoilaReward(np.asarray(demo.frames), config, demo_source=str(demo_path)), frames)
    result = {"world": world_id, "alive_bonus": float(np.mean(run["F"])), "n_steps": int(len(run["F"])),
              "lost_share": float(np.mean(run["lost"])), "demo": str(demo_path), "frames_per_step": k,
              "replay_start_frame": start}
    atomic_write_text(cached, json.dumps(result, indent=2))  # two cells may calibrate at once
    return {**result, "cached": False}


def replay_start_frame(poses: np.ndarray, run_up_m: float, frames_per_step: int) -> int:
    """First demo frame past the recording's run-up (poses float64 [N, 3]), on the control-rate grid.

    A road demonstration starts ``run_up_m`` before the imitators' spawn area (the sidecar says how far);
    no imitator ever starts there, so the replay that calibrates the bonus starts after it."""
    if run_up_m <= 0 or len(poses) < 2:
        return 0
    travelled_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1))])
    first = int(np.searchsorted(travelled_m, run_up_m))
    return min(first, len(poses) - 1) // frames_per_step * frames_per_step


def pooled_alive_bonus(calibrations: Sequence[dict[str, Any]]) -> float:
    """One bonus for all training worlds: the mean F over every replay step (worlds weighted by length)."""
    steps = sum(c["n_steps"] for c in calibrations)
    if steps == 0:
        raise ValueError("survival calibration: the demonstrations' replays have no steps")
    return float(sum(c["alive_bonus"] * c["n_steps"] for c in calibrations) / steps)
