"""The one life of every harness job: claim -> stages (train, evaluate, commit) -> release.

A *job* is one training run of one (algorithm, condition, seed): a suite cell is a job of one stage, a
budget curve is a job of one stage per budget, each stage continuing the same training run. Every stage
publishes one committed cell (``runs/<cell>/``, see :mod:`benchmarks.experiment.store`): it trains to its config's
budget, evaluates the trained policy on the eval worlds, writes ``config.json``, ``episodes.csv``,
``trajectories.npz``, ``metrics.json``, ``meta.json`` and, last, ``manifest.json`` into
``runs/.partial/<cell>/``, and commits by one rename. The runner, :func:`run_job`, owns the claim (the
job's lock file), the log, the failure record (``failures/<job>.txt``) and the release; a job says only
what differs (:class:`JobHooks`): its stages, what happens around training, and what its cells record.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from benchmarks.analysis.metrics import hausdorff_m
from benchmarks.experiment.spawns import eval_seeds
from benchmarks.experiment.store import (
    EPISODE_COLUMNS,
    CellLock,
    Layout,
    commit_cell,
    quarantine_cell,
    verify_cell,
    write_manifest,
)
from core.atomic import atomic_write_text, write_json

STALE_STAGING_FILES = ("metrics.json", "episodes.csv", "trajectories.npz", "meta.json", "manifest.json")
"""Left in a staging folder by an attempt killed before it committed: never part of a new commit."""


def set_seeds(seed: int, threads: int) -> None:
    """Seed python/numpy/torch and fix torch's thread count (recorded in meta.json as ``torch_threads``):
    the same cell gives the same numbers in any worker of any run."""
    import random

    random.seed(seed)
    np.random.seed(seed % 2**32)
    try:
        import torch

        torch.manual_seed(seed)
        torch.set_num_threads(threads)
        if torch.get_num_threads() != threads:
            raise RuntimeError(f"torch runs {torch.get_num_threads()} threads, the config asks for {threads}")
    except ImportError:  # references do not need torch
        pass


def episodes_frame(ctx: Any, world_id: str, world_index: int, seeds: Sequence[int],
                   episodes: Sequence[Any]) -> pd.DataFrame:
    """``episodes.csv`` rows of one world: one per episode, in :data:`~benchmarks.experiment.store.EPISODE_COLUMNS`.

    ``ctx`` is the cell's :class:`~benchmarks.runner.cells.CellContext`, ``episodes`` its entry's ``EvalEpisode``
    list (``xy`` float [T, 2] each), scored against ``ctx.expert_xy[world_id]`` [N, 2]."""
    rows = []
    for i, (s, ep) in enumerate(zip(seeds, episodes, strict=True)):
        rows.append({
            "suite": ctx.suite, "profile": ctx.profile, "algorithm": ctx.algorithm, "condition": ctx.condition,
            "world": world_id, "split": ctx.splits[world_id], "seed": ctx.seed, "episode": i,
            "hausdorff_m": hausdorff_m(ep.xy, ctx.expert_xy[world_id]), "collided": ep.collided,
            "length_steps": ep.length_steps, "return": ep.return_, "eval_seed": s,
            "trajectory_key": f"w{world_index:02d}_e{i:02d}",
        })
    return pd.DataFrame(rows, columns=list(EPISODE_COLUMNS))


@dataclass
class Evaluation:
    """A trained policy's episodes on every eval world of a cell."""

    table: pd.DataFrame
    """One row per world x episode (:func:`episodes_frame`)."""
    trajectories: dict[str, np.ndarray]
    """``trajectory_key`` -> the episode's path, float [T, 2] in metres."""
    wall_s: float
    cpu_s: float


def evaluate_trained(entry: Any, trained: Any, ctx: Any, label: str) -> Evaluation:
    """Run ``entry.evaluate`` on every eval world from the spawns of :func:`benchmarks.experiment.spawns.eval_seeds`."""
    t0, c0 = time.perf_counter(), time.process_time()
    frames, trajectories = [], {}
    n_ep = ctx.config.eval.episodes_per_world
    bar = tqdm(total=n_ep * len(ctx.eval_worlds), desc=f"eval {label}", unit="ep", leave=False,
               disable=not ctx.progress)
    for wi, world_id in enumerate(ctx.eval_worlds):
        seeds = eval_seeds(ctx.seed, world_id, n_ep, ctx.config.eval.spawns)
        episodes = entry.evaluate(trained, ctx, world_id, seeds)
        if len(episodes) != len(seeds):
            raise RuntimeError(f"{ctx.algorithm}.evaluate returned {len(episodes)} episodes for "
                               f"{len(seeds)} seeds on {world_id}")
        frame = episodes_frame(ctx, world_id, wi, seeds, episodes)
        frames.append(frame)
        trajectories.update({k: ep.xy for k, ep in zip(frame["trajectory_key"], episodes, strict=True)})
        bar.update(len(seeds))
    bar.close()
    return Evaluation(pd.concat(frames, ignore_index=True), trajectories,
                      time.perf_counter() - t0, time.process_time() - c0)


def quarantine_if_corrupt(layout: Layout, cell_id: str) -> str:
    """With the cell's lock held: move a committed cell that fails :func:`verify_cell` to ``runs/.corrupt``.

    Returns "" when there was nothing to do, else one line naming the cell, the problem and the new place.
    """
    if not layout.is_committed(cell_id):
        return ""
    check = verify_cell(layout.cell(cell_id))
    if check.ok:
        return ""
    dest = quarantine_cell(layout, cell_id)
    return f"{cell_id}: {check.problem}; moved to {dest.relative_to(layout.root)} and rerun"


@dataclass
class Stage:
    """One committed cell of a job: train ``config``'s budget (continuing the job's run), evaluate, commit."""

    cell_id: str
    config: Any
    """The :class:`~benchmarks.experiment.config.ExperimentConfig` this stage trains and evaluates with."""
    budget_steps: int | None = None
    """The training budget the stage reaches (budget curves); None for a suite cell."""


@dataclass
class StageRecord:
    """What one stage did, handed to the hooks that write its ``metrics.json`` and ``meta.json``."""

    stage: Stage
    staging: Path
    trained: Any
    evaluation: Evaluation
    started_s: float
    """``time.perf_counter()`` when the stage began (after the claim): its wall time is measured from here."""
    train_s: float
    train_cpu_s: float
    notes: dict[str, Any] = field(default_factory=dict)
    """Whatever :meth:`JobHooks.after_train` returned (e.g. the step the trainer resumed from)."""


@dataclass
class JobOutcome:
    """The runner's account of a job; each job turns it into its own result line."""

    status: str = "skipped"
    """``ok`` (every stage due was committed), ``skipped`` (none was due, or another run committed it
    first), ``busy`` (another live run holds the job) or ``failed``."""
    committed: list[Stage] = field(default_factory=list)
    records: list[StageRecord] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """One line per damaged committed cell that was moved aside and redone."""
    error: str = ""
    wall_s: float = 0.0


class JobHooks:
    """What one kind of job says to :func:`run_job`; the defaults are a suite cell's."""

    task: Any
    """The job's :class:`~benchmarks.runner.cells.CellTask` (entry, context, results root, torch threads)."""

    def job_id(self) -> str:
        """The lock and failure-record name of the job."""
        return self.task.cell_id

    def stages(self) -> Sequence[Stage]:
        return (Stage(self.task.cell_id, self.task.context.config),)

    def log_path(self, layout: Layout, staging: Path) -> Path | None:
        """Where the job's log goes: None = ``log.txt`` in each stage's staging folder, committed with it."""
        return None

    def train_dir(self, layout: Layout, staging: Path) -> Path:
        """Where the trainer writes (checkpoints, logs): by default inside the cell, committed with it."""
        return staging / "train"

    def before_train(self, stage: Stage, train_dir: Path) -> None:
        """Called with the lock held, right before the stage trains."""

    def after_train(self, stage: Stage, trained: Any) -> dict[str, Any]:
        """Checks on the trained policy; what it returns reaches :attr:`StageRecord.notes`."""
        return {}

    def extra_columns(self, record: StageRecord) -> dict[str, Any]:
        """Constant columns appended to the stage's ``episodes.csv`` (after the standard ones)."""
        return {}

    def metrics(self, record: StageRecord) -> dict[str, Any]:
        table = record.evaluation.table
        return {
            "hausdorff_m_mean": float(table["hausdorff_m"].mean()),
            "hausdorff_m_by_split": {str(k): float(v) for k, v in table.groupby("split")["hausdorff_m"].mean().items()},
            "hausdorff_m_by_world": {str(k): float(v) for k, v in table.groupby("world")["hausdorff_m"].mean().items()},
            "collision_rate": float(table["collided"].mean()),
            "n_episodes": len(table),
        }

    def meta(self, record: StageRecord) -> dict[str, Any]:
        raise NotImplementedError


def _open_log(path: Path) -> logging.Handler:
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    logging.getLogger().addHandler(handler)
    logging.getLogger().setLevel(logging.INFO)
    return handler


def _close_log(handler: logging.Handler | None) -> None:
    if handler is not None:
        logging.getLogger().removeHandler(handler)
        handler.close()


def run_job(hooks: JobHooks) -> JobOutcome:
    """Run every due stage of one job unless another live run holds it; never raises for the job's errors
    (they are recorded under ``failures/<job>.txt`` and returned as ``failed``)."""
    task, ctx = hooks.task, hooks.task.context
    layout = Layout(Path(task.results_root))
    job_id = hooks.job_id()
    outcome = JobOutcome()
    stages = list(hooks.stages())
    if all(layout.is_finished(s.cell_id) for s in stages):
        return outcome
    lock = CellLock.acquire(layout.lock(job_id))
    if lock is None:
        outcome.status, outcome.error = "busy", layout.lock(job_id).name
        return outcome
    started = time.perf_counter()
    job_log: logging.Handler | None = None
    stage_log: logging.Handler | None = None
    log = logging.getLogger("benchmarks.cell")
    try:
        for stage in stages:
            stage_started = time.perf_counter()
            note = quarantine_if_corrupt(layout, stage.cell_id)  # damaged after its commit: redo it
            if note:
                outcome.notes.append(note)
            if layout.is_finished(stage.cell_id):  # finished before, or by another run while we waited
                continue
            staging = layout.partial / stage.cell_id
            staging.mkdir(parents=True, exist_ok=True)
            for stale in STALE_STAGING_FILES:
                (staging / stale).unlink(missing_ok=True)
            shared_log = hooks.log_path(layout, staging)
            if shared_log is None:
                stage_log = _open_log(staging / "log.txt")
            elif job_log is None:
                shared_log.parent.mkdir(parents=True, exist_ok=True)
                job_log = _open_log(shared_log)
            log.info("cell %s start (pid %d on %s)", stage.cell_id, os.getpid(), socket.gethostname())

            ctx.config = stage.config
            ctx.train_dir = hooks.train_dir(layout, staging)
            ctx.train_dir.mkdir(parents=True, exist_ok=True)
            write_json(staging / "config.json", ctx.config.to_dict())
            set_seeds(ctx.seed, task.torch_threads)
            hooks.before_train(stage, ctx.train_dir)

            t0, c0 = time.perf_counter(), time.process_time()
            trained = task.entry.train(ctx)
            train_s, train_cpu_s = time.perf_counter() - t0, time.process_time() - c0
            log.info("trained in %.1f s", train_s)
            notes = hooks.after_train(stage, trained)

            evaluation = evaluate_trained(task.entry, trained, ctx, stage.cell_id)
            record = StageRecord(stage, staging, trained, evaluation, stage_started, train_s, train_cpu_s, notes)
            for column, value in hooks.extra_columns(record).items():
                evaluation.table[column] = value
            log.info("evaluated in %.1f s: mean hausdorff %.2f m", evaluation.wall_s,
                     float(evaluation.table["hausdorff_m"].mean()))
            atomic_write_text(staging / "episodes.csv", evaluation.table.to_csv(index=False))
            np.savez_compressed(staging / "trajectories.npz", **evaluation.trajectories)
            write_json(staging / "metrics.json", hooks.metrics(record))
            meta = hooks.meta(record)
            # trainers record their out_dir: name it where it will live once the cell is committed
            text = json.dumps(meta, indent=2, sort_keys=True, default=str).replace(
                str(staging), str(layout.cell(stage.cell_id)))
            atomic_write_text(staging / "meta.json", text + "\n")
            log.info("cell %s done", stage.cell_id)
            _close_log(stage_log)
            stage_log = None
            if not lock.held():
                raise RuntimeError("lost the job's lock to another run (judged stale); result discarded")
            write_manifest(staging)  # last: it lists every file above, byte for byte
            outcome.records.append(record)
            if commit_cell(staging, layout.cell(stage.cell_id)):
                outcome.committed.append(stage)
        # every stage due is committed now: by this run ("ok") or, all of them, by another ("skipped")
        outcome.status = "ok" if outcome.committed else "skipped"
        (layout.failures / f"{job_id}.txt").unlink(missing_ok=True)
        outcome.wall_s = time.perf_counter() - started
        return outcome
    except Exception as err:  # a job's failure is data: record it, keep the other jobs going
        outcome.status = "failed"
        outcome.error = f"{type(err).__name__}: {err}".splitlines()[0][:300]
        outcome.wall_s = time.perf_counter() - started
        atomic_write_text(layout.failures / f"{job_id}.txt", traceback.format_exc())
        return outcome
    finally:
        _close_log(stage_log)
        _close_log(job_log)
        lock.release()
