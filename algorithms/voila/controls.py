"""Controls for VOILA (issue 11): what the same trainer learns when the reward carries no imitation.

Both are trained by :func:`algorithms.voila.train.train_voila` (same SAC, policy input, seeds, budget),
so a VOILA result that does not beat them is explained by survival, not by the demonstration.

- ``survival``: :class:`SurvivalReward` pays a constant alive bonus every step and ``done_penalty`` (-10)
  on the same done events as VOILA: the env's collision / off-road, and VOILA's own "fewer than
  ``min_matches`` matches" rule, for which a :class:`~algorithms.voila.reward.VoilaReward` runs alongside
  only to decide ``lost``. The bonus is VOILA's mean F along the expert path seen from the imitator's
  camera (the diagnose replay, :func:`calibrate_alive_bonus`), cached by content.
- ``voila-shuffled``: VOILA on the demonstration's frames in a seeded random order
  (:func:`shuffled_frames`): the same pictures without their temporal structure.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.common.reward_api import RewardOutput
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig
from core.atomic import atomic_write_text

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


# -- voila-shuffled -----------------------------------------------------------------------------------
def shuffled_frames(frames: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(frames[perm], perm) for a seeded permutation perm [N] of the demonstration frames [N, H, W, 3].

    For N >= 2 the permutation is never the identity (a draw that happens to be is rolled by one), so the
    control always loses the frame order it is meant to lose.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or len(frames) == 0:
        raise ValueError(f"shuffled_frames: expected frames [N, H, W, 3] with N >= 1, got shape {frames.shape}")
    perm = np.random.default_rng(seed).permutation(len(frames))
    if len(perm) >= 2 and np.array_equal(perm, np.arange(len(perm))):
        perm = np.roll(perm, 1)
    return frames[perm], perm


def permutation_seed(cell_seed: int, world_id: str) -> int:
    """The shuffle's seed: a function of the cell's seed and the world only (recorded in the cell's meta)."""
    return int(np.random.SeedSequence([cell_seed, zlib.crc32(world_id.encode())]).generate_state(1)[0])


# -- survival ----------------------------------------------------------------------------------------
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
        terms = {**tracked.terms, "alive_bonus": self.alive_bonus, "lost": float(lost)}
        return RewardOutput(reward=reward, terms=terms, done=lost)


def survival_reward_factory(alive_bonus: float) -> Callable[[Any, Any], SurvivalReward]:
    """(demo, VoilaConfig) -> SurvivalReward tracking that demo: the shape train_voila builds rewards with."""

    def factory(demo: Any, config: Any) -> SurvivalReward:
        from algorithms.voila.train import voila_reward_for

        return SurvivalReward(voila_reward_for(demo, config), alive_bonus, config.reward.done_penalty)

    return factory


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
        return {**json.loads(cached.read_text()), "cached": True}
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


# -- trainers (called by benchmarks.algorithms) -------------------------------------------------------
def _record(trained: Any, algorithm: str, control: dict[str, Any], out_dir: str | os.PathLike) -> Any:
    """Name the control in the trained policy's meta (the cell's meta.json) and in the run folder's."""
    trained.meta["algorithm"] = algorithm
    trained.meta["control"] = control
    Path(out_dir, "meta.json").write_text(json.dumps(trained.meta, indent=2, default=str))
    return trained


def train_survival(config: Any, train_worlds: Sequence[str], demo_paths: Sequence[str | os.PathLike],
                   encoder: Any, out_dir: str | os.PathLike, seed: int, imitator_rigs: dict[str, Any],
                   progress: bool = True) -> Any:
    """train_voila with :class:`SurvivalReward`; the calibrated bonus goes into ``meta["control"]``."""
    from algorithms.voila.train import train_voila

    calibrations = [calibrate_alive_bonus(w, imitator_rigs[w], d, config.reward)
                    for w, d in zip(train_worlds, demo_paths, strict=True)]
    bonus = pooled_alive_bonus(calibrations)
    trained = train_voila(config, list(train_worlds), list(demo_paths), encoder, out_dir, seed=seed,
                          progress=progress, reward_factory=survival_reward_factory(bonus))
    control = {"kind": "survival", "alive_bonus": bonus, "done_penalty": config.reward.done_penalty,
               "calibration": calibrations}
    return _record(trained, "survival", control, out_dir)


def train_voila_shuffled(config: Any, train_worlds: Sequence[str], demo_paths: Sequence[str | os.PathLike],
                         encoder: Any, out_dir: str | os.PathLike, seed: int, progress: bool = True) -> Any:
    """train_voila on each demonstration's frames in a seeded random order (seed from the cell seed)."""
    from algorithms.voila.train import train_voila
    from envs.demos import load_demo

    demos, shuffles = [], []
    for world_id, path in zip(train_worlds, demo_paths, strict=True):
        frames = np.asarray(load_demo(path, resolution=config.reward.resolution_px).frames)
        perm_seed = permutation_seed(seed, world_id)
        shuffled, perm = shuffled_frames(frames, perm_seed)
        demos.append(shuffled)
        shuffles.append({"world": world_id, "demo": str(path), "permutation_seed": perm_seed,
                         "permutation": perm.tolist()})
    trained = train_voila(config, list(train_worlds), demos, encoder, out_dir, seed=seed, progress=progress)
    return _record(trained, "voila-shuffled", {"kind": "voila-shuffled", "shuffles": shuffles}, out_dir)
