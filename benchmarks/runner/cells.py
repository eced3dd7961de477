"""One suite cell, start to finish, in whatever process runs it: a job of one stage.

A cell gets everything as data (:class:`CellTask`): the resolved config, world splits and rigs, the
expert trajectories and the demonstration paths the parent prepared. :func:`run_cell` hands it to the
harness's one lifecycle (:func:`benchmarks.runner.lifecycle.run_job`: claim, train, evaluate, commit, release),
which writes into ``runs/.partial/<cell>/`` and publishes by one ``os.rename`` (see :mod:`benchmarks.experiment.store`),
so a killed cell leaves no result behind and a rerun does it again, exactly once. What is particular to a
suite cell: its log and its trainer's folder live inside the cell, and its ``meta.json`` below.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass, field
from typing import Any

from benchmarks.experiment.store import git_commit, package_versions
from benchmarks.runner.context import CellContext
from benchmarks.runner.entries import AlgorithmEntry
from benchmarks.runner.lifecycle import JobHooks, StageRecord, run_job
from core.cache import cache_root
from core.machine import cpu_description
from core.numerics import kernel_settings


@dataclass
class CellTask:
    """A cell plus where to put it; the unit an executor sends to a worker."""

    cell_id: str
    entry: AlgorithmEntry
    context: CellContext
    results_root: str
    torch_threads: int = 1


@dataclass
class CellResult:
    cell_id: str
    status: str
    """``ok``, ``skipped`` (finished before), ``busy`` (another live run holds it) or ``failed``."""
    train_s: float = 0.0
    eval_s: float = 0.0
    wall_s: float = 0.0
    hausdorff_by_split: dict[str, float] = field(default_factory=dict)
    error: str = ""
    host: str = ""
    pid: int = 0
    note: str = ""
    """Set when a corrupt committed copy was moved aside before this run redid the cell."""

    def line(self) -> str:
        """The one summary line printed when the cell finishes."""
        if self.status == "ok":
            scores = "  ".join(f"{k} {v:.2f} m" for k, v in sorted(self.hausdorff_by_split.items()))
            return (f"[ok]     {self.cell_id:<32} train {self.train_s:7.1f} s  eval {self.eval_s:6.1f} s  "
                    f"hausdorff {scores}" + (f"  (redone: {self.note})" if self.note else ""))
        if self.status == "failed":
            return f"[FAILED] {self.cell_id:<32} {self.error}"
        if self.status == "busy":
            return f"[busy]   {self.cell_id:<32} claimed by another live run ({self.error})"
        return f"[skip]   {self.cell_id:<32} already finished"


class SuiteCell(JobHooks):
    """A suite cell: one stage, trained from scratch inside the cell folder."""

    def __init__(self, task: CellTask) -> None:
        self.task = task

    def meta(self, record: StageRecord) -> dict[str, Any]:
        ctx, task = self.task.context, self.task
        return {
            "cell": task.cell_id, "suite": ctx.suite, "profile": ctx.profile, "algorithm": ctx.algorithm,
            "condition": ctx.condition, "seed": ctx.seed, "train_worlds": list(ctx.train_worlds),
            "eval_worlds": list(ctx.eval_worlds), "demo_paths": ctx.demo_paths, "demo_sha256": ctx.demo_sha256,
            "rae": ctx.rae_used or None,
            "trained_meta": getattr(record.trained, "meta", {}), "train_s": record.train_s,
            "eval_s": record.evaluation.wall_s, "wall_s": time.perf_counter() - record.started_s,
            "host": socket.gethostname(), "pid": os.getpid(), "torch_threads": task.torch_threads,
            "finished": time.time(), "git": git_commit(), "packages": package_versions(),
            "cache_root": str(cache_root()), "cpu": cpu_description(), "kernels": kernel_settings(),
        }


def run_cell(task: CellTask) -> CellResult:
    """Run one cell unless it is finished or claimed; never raises for the cell's own errors."""
    outcome = run_job(SuiteCell(task))
    result = CellResult(task.cell_id, outcome.status, wall_s=outcome.wall_s, error=outcome.error,
                        host=socket.gethostname(), pid=os.getpid(), note="; ".join(outcome.notes))
    if outcome.records:
        record = outcome.records[-1]
        table = record.evaluation.table
        result.train_s, result.eval_s = record.train_s, record.evaluation.wall_s
        result.hausdorff_by_split = {str(k): float(v) for k, v in table.groupby("split")["hausdorff_m"].mean().items()}
    return result
