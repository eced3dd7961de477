"""``python -m benchmarks.diagnostics.rewards``: every reward a suite trains on, ranked on a fixed bank of rollouts.

    nice python -m benchmarks.diagnostics.rewards --worlds voila/Road-01-v0 --out results/reward-bank
    nice python -m benchmarks.diagnostics.rewards --worlds voila/Hallway-v0 --sweep reduced --out results/reward-bank
    python -m benchmarks.diagnostics.rewards --out results/reward-bank --report-only     # tables and figures from saved rows

Before any RL (XIRL's Kendall-tau evaluator; EPIC, Gleave et al. 2021, compares rewards without training):
each world's bank (:mod:`benchmarks.diagnostics.reward_bank`: the expert, the expert with steering noise, offset,
parking at 25% / 50% of the route until the time limit, holding the controls, random actions, on the
hallway the route backwards) is scored, for each demonstrator camera, with

- ``oracle``: the world's own reward, progress along the route [m] (the ranking every other is judged by);
- ``voila``: VOILA's reward, ``F + V - lambda |a_steer|`` while alive, ``done_penalty`` (-10) on a crash or
  when fewer than ``min_matches`` matches remain (``algorithms.voila.reward.VoilaReward``), the suite's config;
- ``voila-F`` / ``voila-V``: the same episodes paid F alone / V alone (VOILA's done events and penalty kept);
- ``voila-shuffled``: VOILA on the demonstration's frames in the control's seeded order
  (``algorithms.voila.controls``: ``shuffled_frames``, ``permutation_seed`` of cell seed 0);
- ``survival``: the survival control (``algorithms.voila.survival.SurvivalReward``: the calibrated alive bonus,
  ``calibrate_alive_bonus`` on this world and camera, VOILA's done events);
- ``gaifo``: GAIfO's discriminator reward (``logit``; a crash's fixed-length absorbing tail to the time
  limit added to its last step, undiscounted like every return here). D is trained here, not loaded from a
  cell: on the demonstration's windows (lossless, at the policy's resolution, encoded by the suite's shared
  RAE, ``load_or_train_rae``) against the windows of a second bank of the same behaviours from the next
  spawn seed (non-expert rollouts, with their absorbing tails), with the suite's D settings for as many
  updates as a GAIfO run makes (rounds x ``disc_updates_per_round``). The scored bank is never trained on.

A return is the sum of a rollout's rewards up to the reward's own end (VOILA's "lost" ends an episode in
training too). Reported per world and camera (``rewards.csv``, ``rewards.md``): Kendall's tau-b between
the returns and the true progress over the bank's rollouts; each parking rollout's return minus (and over)
the expert's, and whether the reward pays parking (a parking rollout's return >= the expert's); whether
the expert is the bank's best rollout; the tracker's tracking accuracy on the bank's expert (share of
steps whose retrieved demo frame is within +-3 of the frame nearest the car, as
``algorithms.voila.diagnose``). Across viewpoints (``--sweep``): the same for demonstrations from the road
height sweep's rigs (``envs.road.sweep_rig``) or, in the hallway, the human's hand-held camera at other
heights and pitches. Figures per world: returns against true progress per reward and camera, and tau and
tracking against camera height. Each world's rows are saved under ``OUT/rows/`` so worlds can run one at
a time; the tables are rebuilt from every saved world.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from benchmarks.diagnostics.reward_bank import Bank, BankRollout, cached_bank, recipe_for

REWARDS = ("oracle", "voila", "voila-F", "voila-V", "voila-shuffled", "survival", "gaifo")
"""Every reward scored, in table order."""
TRACKING_TOLERANCE_FRAMES = 3
"""A retrieved demo frame within this many frames of the true one counts as tracking (as in diagnose)."""
ROAD_SWEEP_HEIGHTS_M = (1.2, 2.0, 2.8, 3.6, 4.4)
"""The road height sweep's demonstrator heights [m] (benchmarks.experiment.suites.HEIGHT_SWEEP_M's rigs)."""
HALLWAY_SWEEP_HEIGHTS_M = (0.9, 1.05, 1.2, 1.35, 1.5, 1.65, 1.8)
"""Heights of the hallway's hand-held demonstrator camera in the sweep [m]."""
HALLWAY_SWEEP_PITCHES_DEG = (-10.0, 0.0, 10.0)
"""Pitches of the hallway's demonstrator camera in the sweep [deg, positive up]."""
REDUCED_PITCH_HEIGHTS_M = (1.2, 1.65)
"""``--sweep reduced``: the hallway heights that also get the +-10 deg pitches (every height gets 0)."""


# -- one reward along one rollout -------------------------------------------------------------------------
@dataclasses.dataclass
class RewardRun:
    """A reward along a rollout: rewards float64 [T] per step up to and including the reward's own end
    (T <= the rollout's steps); ended: the reward ended the episode before the rollout did."""

    rewards: np.ndarray
    ended: bool = False

    @property
    def episode_return(self) -> float:
        return float(np.sum(self.rewards))


Scorer = Callable[[BankRollout], RewardRun]
"""A reward as the bank sees it: rollout -> its :class:`RewardRun`."""


def oracle_run(rollout: BankRollout) -> RewardRun:
    """The world's own reward: the progress made in each step [m] (never ends an episode itself)."""
    return RewardRun(np.diff(rollout.progress_m).astype(np.float64))


def until_first_done(rewards: np.ndarray, done: np.ndarray, done_penalty: float) -> RewardRun:
    """Per-step rewards [T] cut after the first done step, which pays ``done_penalty`` (VOILA's rule)."""
    rewards = np.asarray(rewards, np.float64).copy()
    hits = np.flatnonzero(np.asarray(done, bool))
    if not len(hits):
        return RewardRun(rewards)
    end = int(hits[0])
    rewards[end] = done_penalty
    return RewardRun(rewards[: end + 1], ended=end < len(rewards) - 1)


@dataclasses.dataclass
class StepLog:
    """A :class:`~algorithms.common.reward_api.RewardFunction` run over a whole rollout, never stopped:
    rewards float64 [T], reward_done bool [T] (the reward's own end), env_done bool [T] (the rollout's
    crash on its last step), terms {name: float64 [T]}; ``outputs`` the RewardOutputs themselves."""

    rewards: np.ndarray
    reward_done: np.ndarray
    env_done: np.ndarray
    terms: dict[str, np.ndarray]
    outputs: list[Any]

    def run(self) -> RewardRun:
        """The episode the reward pays: cut at its own end or the env's (the penalty it paid is kept)."""
        done = self.reward_done | self.env_done
        hits = np.flatnonzero(done)
        end = int(hits[0]) if len(hits) else len(self.rewards) - 1
        return RewardRun(self.rewards[: end + 1].copy(), ended=bool(len(hits)) and end < len(self.rewards) - 1)


def env_done_flags(rollout: BankRollout) -> np.ndarray:
    """bool [T]: True on the last step of a rollout the env terminated (what a reward's ``done`` receives)."""
    done = np.zeros(rollout.length_steps, bool)
    if rollout.terminated and len(done):
        done[-1] = True
    return done


def log_reward(reward_fn: Any, rollout: BankRollout) -> StepLog:
    """Run ``reward_fn`` (reset + step) along every step of ``rollout``, past its own end too (the tracker's
    accuracy is measured over the whole drive, as diagnose does)."""
    frames, actions, env_done = rollout.frames, rollout.actions, env_done_flags(rollout)
    reward_fn.reset(frames[0])
    outputs = [reward_fn.step(frames[t], actions[t], frames[t + 1], bool(env_done[t])) for t in range(len(actions))]
    names = sorted({k for o in outputs for k in o.terms})
    return StepLog(rewards=np.asarray([o.reward for o in outputs], np.float64),
                   reward_done=np.asarray([o.done for o in outputs], bool), env_done=env_done,
                   terms={k: np.asarray([o.terms.get(k, np.nan) for o in outputs], np.float64) for k in names},
                   outputs=outputs)


def term_run(log: StepLog, term: str, done_penalty: float) -> RewardRun:
    """VOILA's episodes paid one term alone (``F`` or ``V``) while alive, ``done_penalty`` on its done step."""
    return until_first_done(log.terms[term], log.reward_done | log.env_done, done_penalty)


class ReplayTracker:
    """A RewardFunction that replays logged outputs: the survival control reads VOILA's lost flags from it
    (the same tracker run, not a second one)."""

    def __init__(self, outputs: Sequence[Any]):
        self.outputs = list(outputs)
        self._t = 0

    def reset(self, frame: np.ndarray) -> None:
        self._t = 0

    def step(self, frame_t, action, frame_t1, done):
        out = self.outputs[self._t]
        self._t += 1
        return out


def survival_run(log: StepLog, rollout: BankRollout, alive_bonus: float, done_penalty: float) -> RewardRun:
    """The survival control's reward on the rollout: ``SurvivalReward`` over VOILA's logged tracker."""
    from algorithms.voila.survival import SurvivalReward

    reward = SurvivalReward(ReplayTracker(log.outputs), alive_bonus, done_penalty)
    return log_reward(reward, rollout).run()


# -- VOILA's reward with the bank's frame features shared ---------------------------------------------------
def shared_feature_reward(demo_frames: np.ndarray, config: Any, cache: dict, demo_source: str) -> Any:
    """A :class:`~algorithms.voila.reward.VoilaReward` whose camera-frame features come from ``cache``
    (frame bytes -> Features): every camera's reward sees the same bank, so each frame is detected once."""
    from algorithms.voila.reward import VoilaReward

    class SharedFeatureReward(VoilaReward):
        def features(self, frame: np.ndarray):
            key = (frame.shape, hashlib.sha1(np.ascontiguousarray(frame).tobytes()).digest())
            if key not in cache:
                cache[key] = super().features(frame)
            return cache[key]

    return SharedFeatureReward(demo_frames, config, demo_source=demo_source)


# -- the tracker's accuracy on the expert ------------------------------------------------------------------
def true_demo_frames(demo_poses: np.ndarray, poses: np.ndarray, frames_per_step: int) -> np.ndarray:
    """Per pose [M, 3], the demo frame [N, 3] nearest to it (xy), searched forward from the previous one
    (a lap's end and start are the same place): int [M]."""
    truth = np.zeros(len(poses), np.int64)
    ahead = 10 * frames_per_step
    for i, pose in enumerate(poses):
        lo, hi = (0, len(demo_poses)) if i == 0 else (max(truth[i - 1] - 2 * frames_per_step, 0),
                                                      min(truth[i - 1] + ahead + 1, len(demo_poses)))
        distance = np.linalg.norm(demo_poses[lo:hi, :2] - pose[None, :2], axis=1)
        truth[i] = lo + int(np.argmin(distance))
    return truth


def tracking_accuracy(log: StepLog, rollout: BankRollout, demo_poses: np.ndarray, frames_per_step: int,
                      tolerance: int = TRACKING_TOLERANCE_FRAMES) -> float:
    """Share of the rollout's steps whose retrieved frame (VOILA's ``retrieval_index`` after each step) is
    within ``tolerance`` demo frames of the frame nearest the car (the tracker is never stopped)."""
    truth = true_demo_frames(demo_poses, rollout.poses, frames_per_step)[1:]
    return float(np.mean(np.abs(log.terms["retrieval_index"] - truth) <= tolerance))


# -- GAIfO's discriminator ----------------------------------------------------------------------------------
def disc_updates(gaifo: Any) -> int:
    """Discriminator updates of one GAIfO run: rounds (one per PPO rollout of n_envs x n_steps) x per round."""
    return int(math.ceil(gaifo.total_steps / (gaifo.n_envs * gaifo.n_steps))) * int(gaifo.disc_updates_per_round)


def rollout_windows(z: np.ndarray, rollout: BankRollout, time_limit_steps: int, gaifo: Any) -> Any:
    """A rollout's windows as D trains on them: every step's, plus a crash's fixed-length absorbing tail."""
    from algorithms.gaifo.transitions import Transitions, episode_windows, fixed_length_tail

    windows = episode_windows(z, gaifo.disc_frames, gaifo.disc_frame_stride)
    if not (rollout.terminated and gaifo.absorbing):
        return windows
    span = (gaifo.disc_frames - 1) * gaifo.disc_frame_stride + 1
    tail = fixed_length_tail(z[-span:], time_limit_steps - rollout.length_steps, gaifo.disc_frames,
                             gaifo.disc_frame_stride)
    return Transitions.concat([windows, tail]) if len(tail) else windows


def train_discriminator(demo_latents: np.ndarray, agent_latents: Sequence[tuple[np.ndarray, BankRollout]],
                        time_limit_steps: int, gaifo: Any, seed: int = 0) -> Any:
    """D on the demo's windows (latents float [N, L]) against the agent rollouts' windows, for
    :func:`disc_updates` steps with ``gaifo``'s settings; returns the DiscriminatorTrainer."""
    from algorithms.gaifo.discriminator import DiscriminatorTrainer
    from algorithms.gaifo.train import expert_transitions
    from algorithms.gaifo.transitions import Transitions

    expert = expert_transitions([demo_latents], gaifo.disc_frames, gaifo.disc_frame_stride)
    agent = Transitions.concat([rollout_windows(z, r, time_limit_steps, gaifo) for z, r in agent_latents])
    disc = DiscriminatorTrainer(demo_latents.shape[1], expert, gaifo, seed)
    disc.update(agent, n_updates=disc_updates(gaifo))
    return disc


def discriminator_run(disc: Any, z: np.ndarray, rollout: BankRollout, time_limit_steps: int) -> RewardRun:
    """D's reward per step; a terminated rollout's last step also earns its absorbing tail (undiscounted)."""
    from algorithms.gaifo.transitions import episode_windows, fixed_length_tail

    gaifo = disc.config
    rewards = disc.reward(episode_windows(z, gaifo.disc_frames, gaifo.disc_frame_stride)).astype(np.float64)
    if rollout.terminated and gaifo.absorbing:
        span = (gaifo.disc_frames - 1) * gaifo.disc_frame_stride + 1
        tail = fixed_length_tail(z[-span:], time_limit_steps - rollout.length_steps, gaifo.disc_frames,
                                 gaifo.disc_frame_stride)
        if len(tail):
            rewards[-1] += float(np.sum(disc.reward(tail)))
    return RewardRun(rewards)


# -- cameras ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Camera:
    """A demonstrator camera: ``name`` in the tables (``matched``, ``mismatched``, ``h2.0m`` or
    ``h1.05m-p10``), the Rig, and its height and pitch [m, deg]; ``sweep`` for the viewpoint sweep's."""

    name: str
    rig: Any
    height_m: float
    pitch_deg: float
    sweep: bool = False


def named_cameras(world_id: str) -> list[Camera]:
    """The suites' two demonstrations: from the imitator's own rig (matched) and the demonstrator's."""
    from envs import registry

    info = registry.get_world(world_id)
    out = []
    for name, rig_name in (("matched", info.imitator_rig), ("mismatched", info.demonstrator_rig)):
        rig = registry.get_rig(world_id, rig_name)
        out.append(Camera(name, rig, rig.height_m, rig.pitch_deg))
    return out


def hallway_sweep_rig(world_id: str, height_m: float, pitch_deg: float) -> Any:
    """The human's hand-held camera (FOV, walking bob, sway, jitter) at another height and pitch."""
    from envs import registry

    human = registry.get_rig(world_id, registry.get_world(world_id).demonstrator_rig)
    return dataclasses.replace(human, name=f"human-h{height_m:g}-p{pitch_deg:g}", height_m=float(height_m),
                               pitch_deg=float(pitch_deg))


def sweep_cameras(world_id: str, sweep: str) -> list[Camera]:
    """The viewpoint sweep (``full`` | ``reduced`` | ``none``): road heights of ``envs.road.sweep_rig``; hallway
    heights x pitches (reduced: every height at pitch 0, the +-10 deg pitches at :data:`REDUCED_PITCH_HEIGHTS_M`)."""
    from envs import registry
    from envs.road import sweep_rig

    if sweep == "none":
        return []
    if registry.get_world(world_id).domain == "road":
        return [Camera(f"h{h:.1f}m", sweep_rig(h), h, sweep_rig(h).pitch_deg, sweep=True) for h in ROAD_SWEEP_HEIGHTS_M]
    out = []
    for pitch in HALLWAY_SWEEP_PITCHES_DEG:
        for h in HALLWAY_SWEEP_HEIGHTS_M:
            if sweep == "reduced" and pitch != 0 and h not in REDUCED_PITCH_HEIGHTS_M:
                continue
            out.append(Camera(f"h{h:g}m-p{pitch:+g}", hallway_sweep_rig(world_id, h, pitch), h, pitch, sweep=True))
    return out


# -- scoring a bank for one camera ------------------------------------------------------------------------
@dataclasses.dataclass
class CameraScores:
    """Every reward's run on every rollout for one camera, plus the camera's own measurements."""

    runs: dict[str, dict[str, RewardRun]]  # reward -> rollout name -> run
    info: dict[str, Any]


class BankScorer:
    """Scores one world's bank for any demonstrator camera with the suite's rewards (config: ExperimentConfig).

    Holds what every camera shares: the bank, the frame-feature cache, the encoded bank and the GAIfO
    agent data (a second bank, the next spawn seed), and the shared RAE.
    """

    def __init__(self, bank: Bank, train_bank: Bank | None, config: Any, encoder: Any | None, progress: bool = True):
        self.bank, self.train_bank, self.config, self.encoder = bank, train_bank, config, encoder
        self.progress = progress
        self.features: dict = {}
        self.latents = None if encoder is None else {r.name: encoder.encode(r.policy_frames) for r in bank.rollouts}
        self.agent = None if encoder is None or train_bank is None else [
            (encoder.encode(r.policy_frames), r) for r in train_bank.rollouts if r.kind != "expert"]

    def score(self, camera: Camera) -> CameraScores:
        from algorithms.voila.controls import permutation_seed, shuffled_frames
        from algorithms.voila.survival import calibrate_alive_bonus
        from envs.demos import cached_demo, load_demo

        cfg, world = self.config, self.bank.recipe.world_id
        reward_cfg = cfg.voila.reward
        demo_path = cached_demo(world, camera.rig, resolution=cfg.demo.resolution_px, seed=cfg.demo.seed,
                                frames_per_step=cfg.demo.frames_per_step, run_up_m=cfg.demo.run_up_m)
        demo = load_demo(demo_path, resolution=reward_cfg.resolution_px)
        k = int(demo.meta.get("frames_per_step", 1))
        voila = shared_feature_reward(demo.frames, reward_cfg, self.features, str(demo_path))
        shuffled, _ = shuffled_frames(demo.frames, permutation_seed(0, world))
        control = shared_feature_reward(shuffled, reward_cfg, self.features, f"{demo_path} (shuffled)")
        bonus = calibrate_alive_bonus(world, _imitator(self.bank), demo_path, reward_cfg)["alive_bonus"]
        runs: dict[str, dict[str, RewardRun]] = {name: {} for name in REWARDS}
        tracking = float("nan")
        bar = tqdm(self.bank.rollouts, desc=f"{camera.name}", disable=not self.progress, leave=False)
        for rollout in bar:
            log = log_reward(voila, rollout)
            runs["oracle"][rollout.name] = oracle_run(rollout)
            runs["voila"][rollout.name] = log.run()
            runs["voila-F"][rollout.name] = term_run(log, "F", reward_cfg.done_penalty)
            runs["voila-V"][rollout.name] = term_run(log, "V", reward_cfg.done_penalty)
            runs["survival"][rollout.name] = survival_run(log, rollout, bonus, reward_cfg.done_penalty)
            runs["voila-shuffled"][rollout.name] = log_reward(control, rollout).run()
            if rollout.kind == "expert":
                tracking = tracking_accuracy(log, rollout, np.asarray(demo.poses), k)
        info = {"demo": Path(demo_path).name, "demo_frames": len(demo.frames), "alive_bonus": bonus,
                "tracking_accuracy": tracking}
        if self.encoder is None or self.agent is None:
            runs.pop("gaifo")
        else:
            info.update(self._score_gaifo(camera, runs["gaifo"]))
        return CameraScores(runs, info)

    def _score_gaifo(self, camera: Camera, out: dict[str, RewardRun]) -> dict[str, Any]:
        from algorithms.gaifo.train import expert_transitions
        from algorithms.gaifo.transitions import Transitions
        from envs.demos import cached_demo, load_demo

        cfg, world = self.config, self.bank.recipe.world_id
        # GAIfO's demonstration: one frame per control step, lossless at the policy's resolution
        path = cached_demo(world, camera.rig, resolution=cfg.rae.resolution_px, seed=cfg.demo.seed,
                           run_up_m=cfg.demo.run_up_m, lossless=True)
        demo_z = self.encoder.encode(load_demo(path, resolution=self.encoder.resolution_px).frames)
        disc = train_discriminator(demo_z, self.agent, self.train_bank.time_limit_steps, cfg.gaifo)
        for rollout in self.bank.rollouts:
            out[rollout.name] = discriminator_run(disc, self.latents[rollout.name], rollout, self.bank.time_limit_steps)
        # D's own accuracy on what it trained on: how separable the demo is from the agent data
        expert = expert_transitions([demo_z], cfg.gaifo.disc_frames, cfg.gaifo.disc_frame_stride)
        agent = Transitions.concat([rollout_windows(z, r, self.train_bank.time_limit_steps, cfg.gaifo)
                                    for z, r in self.agent])
        return {"disc_acc_expert": float(np.mean(disc.logits(expert) > 0)),
                "disc_acc_agent": float(np.mean(disc.logits(agent) < 0)), "disc_updates": disc_updates(cfg.gaifo)}


def _imitator(bank: Bank) -> Any:
    from benchmarks.diagnostics.reward_bank import imitator_rig

    return imitator_rig(bank.recipe)


# -- tables from runs ------------------------------------------------------------------------------------
def returns_rows(bank_rollouts: Sequence[BankRollout], runs: dict[str, dict[str, RewardRun]],
                 **labels: Any) -> pd.DataFrame:
    """One row per (reward, rollout): ``return``, ``true_progress_m``, ``steps``, ``scored_steps``,
    ``ended_by_reward``, ``kind``, plus the ``labels`` columns (world, camera, ...)."""
    rows = []
    for reward, by_rollout in runs.items():
        for r in bank_rollouts:
            run = by_rollout[r.name]
            rows.append({**labels, "reward": reward, "rollout": r.name, "kind": r.kind,
                         "return": run.episode_return, "true_progress_m": r.true_progress_m,
                         "steps": r.length_steps, "scored_steps": len(run.rewards), "ended_by_reward": run.ended})
    return pd.DataFrame(rows)


def score_bank(bank_rollouts: Sequence[BankRollout], scorers: dict[str, Scorer], **labels: Any) -> pd.DataFrame:
    """:func:`returns_rows` for plain scorers (reward name -> rollout -> RewardRun)."""
    runs = {name: {r.name: scorer(r) for r in bank_rollouts} for name, scorer in scorers.items()}
    return returns_rows(bank_rollouts, runs, **labels)


def kendall_tau(returns: np.ndarray, progress: np.ndarray) -> tuple[float, float]:
    """Kendall's tau-b (scipy) between returns and true progress, and its p-value (NaN if either is constant)."""
    from scipy.stats import kendalltau

    if len(returns) < 2 or np.ptp(returns) == 0 or np.ptp(progress) == 0:
        return float("nan"), float("nan")
    result = kendalltau(returns, progress)
    return float(result.statistic), float(result.pvalue)


def summarise_reward(group: pd.DataFrame) -> dict[str, Any]:
    """One reward on one bank (rows of :func:`returns_rows`): tau, whether no rollout earns more than the
    expert (``expert_best``; ``above_expert`` counts those that do), each parking rollout vs the expert."""
    tau, p = kendall_tau(group["return"].to_numpy(float), group["true_progress_m"].to_numpy(float))
    expert = group[group["kind"] == "expert"]
    if len(expert) != 1:
        raise ValueError(f"reward {group['reward'].iloc[0]}: the bank needs one expert rollout, has {len(expert)}")
    expert_return = float(expert["return"].iloc[0])
    others = group[group["kind"] != "expert"]
    best = group.loc[group["return"].idxmax()]
    out: dict[str, Any] = {"kendall_tau": tau, "tau_p": p, "expert_return": expert_return,
                           # ties allowed: an offset drive has the expert's progress, so the oracle ties it
                           "expert_best": bool((others["return"] <= expert_return).all()),
                           "above_expert": int((others["return"] > expert_return).sum()),
                           "best_rollout": str(best["rollout"])}
    parks = group[group["kind"] == "park"]
    for _, row in parks.iterrows():
        key = row["rollout"].replace("%", "").replace("-", "_")
        out[f"{key}_return"] = float(row["return"])
        out[f"{key}_minus_expert"] = float(row["return"]) - expert_return
        out[f"{key}_over_expert"] = float(row["return"]) / expert_return if expert_return > 0 else float("nan")
    out["pays_parking"] = bool((parks["return"] >= expert_return).any()) if len(parks) else False
    return out


GROUP_COLUMNS = ("world", "camera", "reward")


def summarise(returns: pd.DataFrame) -> pd.DataFrame:
    """Per (world, camera, reward) present in ``returns``: :func:`summarise_reward`, in :data:`REWARDS` order."""
    keys = [c for c in GROUP_COLUMNS if c in returns.columns]
    rows = []
    for values, group in returns.groupby(keys, sort=False):
        values = values if isinstance(values, tuple) else (values,)
        rows.append({**dict(zip(keys, values, strict=True)), **summarise_reward(group)})
    table = pd.DataFrame(rows)
    order = {name: i for i, name in enumerate(REWARDS)}
    if "reward" in table.columns:
        # worlds and cameras stay in the order they were scored (named cameras, then the sweep by pitch, height)
        first = {key: i for i, key in enumerate(dict.fromkeys(map(tuple, table[[k for k in keys if k != "reward"]]
                                                                       .to_numpy())))}
        place = [first[tuple(v)] for v in table[[k for k in keys if k != "reward"]].to_numpy()]
        table = table.assign(_place=place, _order=table["reward"].map(lambda r: order.get(r, len(order))))
        table = table.sort_values(["_place", "_order"], kind="stable").drop(columns=["_place", "_order"])
    return table.reset_index(drop=True)


def parking_verdict(row: pd.Series) -> str:
    """One line: does this reward pay parking, and by how much relative to the expert's return."""
    parks = [c[: -len("_minus_expert")] for c in row.index if c.endswith("_minus_expert") and pd.notna(row[c])]
    parts = []
    for park in parks:
        ratio = row.get(f"{park}_over_expert")
        rel = f" ({ratio:.2f}x)" if pd.notna(ratio) else ""
        parts.append(f"{park.replace('_', '-')}% {row[f'{park}_minus_expert']:+.2f}{rel}")
    head = "pays parking" if row["pays_parking"] else "does not pay parking"
    return head + (": " + ", ".join(parts) if parts else "")


# -- the report ------------------------------------------------------------------------------------------
def _fmt(value: Any, digits: int = 2) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (float, np.floating)):
        return "n/a" if not np.isfinite(value) else f"{value:.{digits}f}"
    return str(value)


def markdown_report(summary: pd.DataFrame, cameras: pd.DataFrame | None = None, timing: pd.DataFrame | None = None
                    ) -> str:
    """``rewards.md``: per world, the named cameras' tables (tau, expert best, parking vs the expert), then
    tau per reward across the viewpoint sweep beside the tracker's accuracy."""
    lines = ["# Reward ranking on the rollout bank", "",
             "Kendall tau-b between each reward's episode returns and the true progress over the bank; a "
             "parking rollout's return minus the expert's (x: over the expert's when that is positive); "
             "`pays parking`: a parking rollout earns at least the expert's return.", ""]
    cams = cameras if cameras is not None else pd.DataFrame()
    lines += _overview_lines(summary)
    for world, rows in summary.groupby("world", sort=False):
        lines += [f"## {world}", ""]
        named = rows[~rows["camera"].astype(str).str.startswith("h")]
        for camera, group in named.groupby("camera", sort=False):
            info = _camera_info(cams, world, camera)
            lines += [f"### {camera} demonstration{info}", "",
                      "| reward | tau | expert best | above expert | best rollout | parking |",
                      "| --- | --- | --- | --- | --- | --- |"]
            for _, row in group.iterrows():
                lines.append(f"| {row['reward']} | {_fmt(row['kendall_tau'])} | {_fmt(row['expert_best'])} | "
                             f"{row['above_expert']} | {row['best_rollout']} | {parking_verdict(row)} |")
            lines.append("")
        sweep = rows[rows["camera"].astype(str).str.startswith("h")]
        if len(sweep):
            lines += _sweep_lines(sweep, cams[cams["world"] == world] if len(cams) else cams)
    if timing is not None and len(timing):
        lines += ["## Timing", "", "| world | cameras | wall [s] | cpu [s] |", "| --- | --- | --- | --- |"]
        for _, row in timing.iterrows():
            lines.append(f"| {row['world']} | {row['cameras']} | {row['wall_s']:.0f} | {row['cpu_s']:.0f} |")
        lines.append("")
    return "\n".join(lines)


def _overview_lines(summary: pd.DataFrame) -> list[str]:
    """One row per (world, named camera): tau per reward, and the rewards a parking rollout out-earns the
    expert under (with the larger parking return over the expert's)."""
    named = summary[~summary["camera"].astype(str).str.startswith("h")]
    if "world" not in named.columns or not len(named):
        return []
    rewards = [r for r in REWARDS if r in set(named["reward"])]
    lines = ["## Overview: tau per reward (named cameras)", "",
             "| world | camera | " + " | ".join(rewards) + " | pays parking (best park / expert) |",
             "| --- | --- | " + " | ".join("---" for _ in rewards) + " | --- |"]
    for (world, camera), group in named.groupby(["world", "camera"], sort=False):
        taus = dict(zip(group["reward"], group["kendall_tau"], strict=True))
        paying = []
        for _, row in group[group["pays_parking"].astype(bool)].iterrows():
            ratios = [row[c] for c in row.index if c.endswith("_over_expert") and pd.notna(row[c])]
            paying.append(f"{row['reward']} ({max(ratios):.2f}x)" if ratios else str(row["reward"]))
        lines.append(f"| {world} | {camera} | " + " | ".join(_fmt(taus.get(r, float('nan'))) for r in rewards)
                     + f" | {', '.join(paying) or '-'} |")
    return [*lines, ""]


def _camera_info(cameras: pd.DataFrame, world: str, camera: str) -> str:
    if not len(cameras):
        return ""
    hit = cameras[(cameras["world"] == world) & (cameras["camera"] == camera)]
    if not len(hit):
        return ""
    row = hit.iloc[0]
    return (f" ({row['height_m']:g} m, pitch {row['pitch_deg']:g} deg; tracking {_fmt(row['tracking_accuracy'])}, "
            f"survival bonus {_fmt(row['alive_bonus'], 3)})")


def _sweep_lines(sweep: pd.DataFrame, cameras: pd.DataFrame) -> list[str]:
    rewards = [r for r in REWARDS if r in set(sweep["reward"])]
    lines = ["### Across viewpoints: tau per reward", "",
             "| camera | " + " | ".join(rewards) + " | tracking | pays parking |",
             "| --- | " + " | ".join("---" for _ in rewards) + " | --- | --- |"]
    for camera, group in sweep.groupby("camera", sort=False):
        taus = dict(zip(group["reward"], group["kendall_tau"], strict=True))
        paying = [r for r, p in zip(group["reward"], group["pays_parking"], strict=True) if p]
        hit = cameras[cameras["camera"] == camera] if len(cameras) else cameras
        tracking = _fmt(hit["tracking_accuracy"].iloc[0]) if len(hit) else "n/a"
        lines.append(f"| {camera} | " + " | ".join(_fmt(taus.get(r, float('nan'))) for r in rewards)
                     + f" | {tracking} | {', '.join(paying) or '-'} |")
    return [*lines, ""]


# -- figures ---------------------------------------------------------------------------------------------
REWARD_STYLES = {"oracle": ("k", "-"), "voila": ("tab:blue", "-"), "voila-F": ("tab:cyan", "--"),
                 "voila-V": ("tab:purple", ":"), "voila-shuffled": ("tab:orange", "-."), "survival": ("tab:red", "--"),
                 "gaifo": ("tab:green", "-")}
"""(colour, line style) per reward in the viewpoint figure (VOILA and F alone often coincide: F dominates)."""
KIND_MARKERS = {"expert": "*", "noise": "o", "offset": "s", "park": "P", "zero": "v", "random": "x", "backwards": "<"}


def bank_figure(returns: pd.DataFrame, world: str):
    """Returns against true progress, one panel per (named camera, reward), rollout kinds by marker."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = returns[(returns["world"] == world) & ~returns["camera"].astype(str).str.startswith("h")]
    cameras = list(dict.fromkeys(rows["camera"]))
    rewards = [r for r in REWARDS if r in set(rows["reward"])]
    fig, axes = plt.subplots(len(cameras), len(rewards), figsize=(2.6 * len(rewards), 2.6 * len(cameras)),
                             squeeze=False)
    for i, camera in enumerate(cameras):
        for j, reward in enumerate(rewards):
            ax = axes[i, j]
            group = rows[(rows["camera"] == camera) & (rows["reward"] == reward)]
            for kind, sub in group.groupby("kind"):
                ax.scatter(sub["true_progress_m"], sub["return"], marker=KIND_MARKERS.get(kind, "o"), label=kind,
                           s=60 if kind == "expert" else 25)
            tau, _ = kendall_tau(group["return"].to_numpy(float), group["true_progress_m"].to_numpy(float))
            ax.set_title(f"{reward} ({camera})\ntau {_fmt(tau)}", fontsize=8)
            ax.tick_params(labelsize=7)
            if i == len(cameras) - 1:
                ax.set_xlabel("true progress [m]", fontsize=8)
            if j == 0:
                ax.set_ylabel("episode return", fontsize=8)
    axes[0, -1].legend(fontsize=6, loc="best")
    fig.suptitle(f"{world}: rollout bank, returns vs true progress", fontsize=10)
    fig.tight_layout()
    return fig


def viewpoint_figure(summary: pd.DataFrame, cameras: pd.DataFrame, world: str):
    """tau against the demonstrator's camera height per reward (one panel per pitch), tracking beside."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import envs  # noqa: F401
    from envs import registry

    cams = cameras[(cameras["world"] == world) & cameras["sweep"].astype(bool)].copy()
    # the road sweep's pitch follows its height (envs.road.sweep_rig): one curve; the hallway's is a second axis
    if registry.get_world(world).domain == "road":
        cams["pitch_deg"] = float("nan")
    rows = summary[summary["world"] == world].merge(cams[["camera", "height_m", "pitch_deg"]], on="camera")
    pitches = list(dict.fromkeys(sorted(rows["pitch_deg"].fillna(-999.0)))) if len(rows) else []
    pitches = [float("nan") if p == -999.0 else p for p in pitches]
    fig, axes = plt.subplots(1, len(pitches) + 1, figsize=(4.2 * (len(pitches) + 1), 3.6), squeeze=False)
    def at_pitch(frame: pd.DataFrame, pitch: float) -> pd.DataFrame:
        return frame[frame["pitch_deg"].isna()] if np.isnan(pitch) else frame[frame["pitch_deg"] == pitch]

    for ax, pitch in zip(axes[0], pitches, strict=False):
        at = at_pitch(rows, pitch)
        for reward in [r for r in REWARDS if r in set(at["reward"])]:
            line = at[at["reward"] == reward].sort_values("height_m")
            colour, style = REWARD_STYLES.get(reward, (None, "-"))
            ax.plot(line["height_m"], line["kendall_tau"], marker="o", color=colour, linestyle=style, label=reward,
                    lw=2.2 if reward == "voila" else 1.2)
        ax.axhline(0, color="k", lw=0.5)
        ax.set(xlabel="demonstrator camera height [m]", ylabel="Kendall tau (return vs progress)", ylim=(-1.05, 1.05),
               title="tau by height" if np.isnan(pitch) else f"pitch {pitch:+g} deg")
    axes[0, 0].legend(fontsize=7)
    ax = axes[0, -1]
    for pitch in pitches:
        line = at_pitch(cams, pitch).sort_values("height_m")
        ax.plot(line["height_m"], line["tracking_accuracy"], marker="o",
                label="pitch by height (sweep_rig)" if np.isnan(pitch) else f"pitch {pitch:+g} deg")
    ax.set(xlabel="demonstrator camera height [m]", ylabel="tracking accuracy on the expert", ylim=(-0.02, 1.02),
           title="VOILA's tracker")
    ax.legend(fontsize=7)
    fig.suptitle(f"{world}: rewards across demonstrator viewpoints", fontsize=10)
    fig.tight_layout()
    return fig


# -- the command -----------------------------------------------------------------------------------------
def slug(world_id: str) -> str:
    return world_id.replace("voila/", "").replace("/", "_")


def rae_for(world_id: str, config: Any, progress: bool) -> Any:
    """The suite's shared RAE for this world's domain (trained on its training worlds, cached)."""
    from algorithms.common.rae import load_or_train_rae
    from benchmarks.experiment.suites import HALLWAY_TRAIN, ROAD_TRAIN
    from envs import registry

    info = registry.get_world(world_id)
    worlds = ROAD_TRAIN if info.domain == "road" else HALLWAY_TRAIN
    return load_or_train_rae(list(worlds), info.imitator_rig, config.rae, seed=config.rae_seed, progress=progress)


def score_world(world_id: str, config: Any, sweep: str, seed: int, gaifo: bool = True, progress: bool = True,
                say=print) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Build (or load) the world's bank and score it for every camera: (returns rows, camera rows)."""
    recipe = recipe_for(world_id, seed=seed, reward_px=config.voila.reward.resolution_px,
                        policy_px=config.rae.resolution_px)
    bank = cached_bank(recipe, progress=progress)
    train_bank = encoder = None
    if gaifo:
        # D's agent data: the same behaviours from the next spawn seed (its reward frames are never used)
        train_bank = cached_bank(recipe_for(world_id, seed=seed + 1, reward_px=16, policy_px=config.rae.resolution_px),
                                 progress=progress)
        encoder = rae_for(world_id, config, progress)
    scorer = BankScorer(bank, train_bank, config, encoder, progress=progress)
    returns, cameras, seen = [], [], {}
    for camera in named_cameras(world_id) + sweep_cameras(world_id, sweep):
        rig_key = tuple(sorted((k, v) for k, v in camera.rig.to_dict().items() if k != "name"))
        if rig_key not in seen:  # the road sweep's 1.2 m and 2.8 m rigs are the car's and the truck's
            seen[rig_key] = scorer.score(camera)
        scores = seen[rig_key]
        labels = {"world": world_id, "camera": camera.name}
        returns.append(returns_rows(bank.rollouts, scores.runs, **labels))
        cameras.append({**labels, "height_m": camera.height_m, "pitch_deg": camera.pitch_deg, "sweep": camera.sweep,
                        "rig": camera.rig.name, "worlds_code": bank.code_version, **scores.info})
        say(f"{world_id} {camera.name}: tracking {_fmt(scores.info['tracking_accuracy'])}")
    return pd.concat(returns, ignore_index=True), pd.DataFrame(cameras)


def registry_order(frame: pd.DataFrame) -> pd.DataFrame:
    """Rows sorted by world in registration order (road tracks, then the hallway floors), stable within one."""
    import envs  # noqa: F401
    from envs import registry

    order = {w: i for i, w in enumerate(registry.world_ids())}
    place = frame["world"].map(lambda w: order.get(w, len(order)))
    return frame.assign(_place=place).sort_values("_place", kind="stable").drop(columns="_place").reset_index(drop=True)


def write_report(out: Path) -> list[Path]:
    """Rebuild ``rewards.csv``, ``returns.csv``, ``cameras.csv``, ``rewards.md`` and the figures from every
    world saved under ``out/rows/``."""
    from core.atomic import atomic_path, atomic_write_text

    rows_dir = out / "rows"
    returns_files = sorted(rows_dir.glob("*.returns.csv"))
    if not returns_files:
        raise ValueError(f"{rows_dir}: no scored worlds yet; run python -m benchmarks.diagnostics.rewards --worlds ... --out {out}")
    returns = registry_order(pd.concat([pd.read_csv(p) for p in returns_files], ignore_index=True))
    cameras = registry_order(pd.concat([pd.read_csv(p) for p in sorted(rows_dir.glob("*.cameras.csv"))],
                                       ignore_index=True))
    timing_files = sorted(rows_dir.glob("*.timing.csv"))
    timing = registry_order(pd.concat([pd.read_csv(p) for p in timing_files], ignore_index=True)) if timing_files else None
    summary = summarise(returns)
    written = []
    for name, frame in (("rewards.csv", summary), ("returns.csv", returns), ("cameras.csv", cameras)):
        atomic_write_text(out / name, frame.to_csv(index=False))
        written.append(out / name)
    atomic_write_text(out / "rewards.md", markdown_report(summary, cameras, timing))
    written.append(out / "rewards.md")
    for world in dict.fromkeys(returns["world"]):
        figures = [("bank", bank_figure(returns, world))]
        if cameras[cameras["world"] == world]["sweep"].astype(bool).any():
            figures.append(("viewpoints", viewpoint_figure(summary, cameras, world)))
        for kind, fig in figures:
            path = out / "figures" / f"{slug(world)}-{kind}.png"
            with atomic_path(path) as tmp:
                fig.savefig(tmp, dpi=90)
            import matplotlib.pyplot as plt

            plt.close(fig)
            written.append(path)
    return written


def merge_rows(path: Path, new: pd.DataFrame, cameras: set[str]) -> pd.DataFrame:
    """``new`` plus the rows saved at ``path`` for cameras this run did not score (a later run of a world
    with fewer cameras, e.g. ``--sweep none``, replaces only its own)."""
    if not path.is_file():
        return new
    old = pd.read_csv(path)
    return pd.concat([old[~old["camera"].isin(cameras)], new], ignore_index=True)


def run_world(world_id: str, out: Path, config: Any, sweep: str, seed: int, gaifo: bool, progress: bool,
              say=print) -> float:
    """Score one world and save its rows under ``out/rows/`` (replacing the rows of the cameras scored, keeping
    the others); returns the wall time [s] (printed too, and appended to the world's timing rows)."""
    from core.atomic import atomic_write_text

    wall, cpu = time.perf_counter(), time.process_time()
    returns, cameras = score_world(world_id, config, sweep, seed, gaifo=gaifo, progress=progress, say=say)
    wall_s, cpu_s = time.perf_counter() - wall, time.process_time() - cpu
    rows = out / "rows"
    scored = set(cameras["camera"])
    for kind, frame in (("returns", returns), ("cameras", cameras)):
        atomic_write_text(rows / f"{slug(world_id)}.{kind}.csv",
                          merge_rows(rows / f"{slug(world_id)}.{kind}.csv", frame, scored).to_csv(index=False))
    timing = pd.DataFrame([{"world": world_id, "cameras": len(cameras), "sweep": sweep, "gaifo": gaifo,
                            "wall_s": wall_s, "cpu_s": cpu_s}])
    timing_csv = rows / f"{slug(world_id)}.timing.csv"
    if timing_csv.is_file():
        timing = pd.concat([pd.read_csv(timing_csv), timing], ignore_index=True)
    atomic_write_text(timing_csv, timing.to_csv(index=False))
    say(f"{world_id}: {len(cameras)} cameras scored in {wall_s:.0f} s wall, {cpu_s:.0f} s cpu")
    return wall_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.diagnostics.rewards", description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", default="", help="comma-separated world ids (python -m envs list)")
    parser.add_argument("--out", type=Path, default=Path("results/local/reward-bank"),
                        help="output folder (default results/local/reward-bank, which git ignores; the committed bank "
                             "is results/reward-bank: pass it to add to it)")
    parser.add_argument("--profile", default="quick", help="the suite profile whose rewards are scored (quick)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="an ExperimentConfig override, as in benchmarks.runner.driver (repeatable)")
    parser.add_argument("--sweep", default="full", choices=("full", "reduced", "none"),
                        help="viewpoint sweep: full grid, reduced (hallway: pitch 0 plus +-10 deg at two heights), none")
    parser.add_argument("--seed", type=int, default=1000, help="the bank's spawn seed (GAIfO's D trains on seed + 1)")
    parser.add_argument("--no-gaifo", action="store_true", help="skip GAIfO's discriminator (no RAE needed)")
    parser.add_argument("--report-only", action="store_true", help="rebuild tables and figures from saved rows")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)

    from benchmarks.experiment.profiles import UnknownProfileError, parse_set, resolve_config
    from core.config import ConfigError

    worlds = [w for w in args.worlds.split(",") if w]
    if not worlds and not args.report_only:
        parser.error("give --worlds WORLD[,WORLD...] (e.g. voila/Road-01-v0) or --report-only")
    try:
        config = resolve_config(args.profile, parse_set(args.set))
        import envs  # noqa: F401
        from envs import registry

        for world in worlds:
            registry.get_world(world)
    except (UnknownProfileError, ConfigError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyError as err:
        print(f"error: {err.args[0] if err.args else err}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(1)  # as every cell trains: one thread, same numbers on any machine of one CPU kind
    say = (lambda _msg: None) if args.quiet else print
    for world in worlds:
        run_world(world, args.out, config, args.sweep, args.seed, not args.no_gaifo, not args.quiet, say=say)
    try:
        written = write_report(args.out)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    say("\n".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
