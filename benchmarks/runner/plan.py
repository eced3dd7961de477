"""What a run will cost, said before it spends it, and how far it has got while it runs.

Each cell's cost is its algorithm's mean wall seconds (training + evaluation, ``meta.json``) over the cells of
the folder that already finished (the same config, so the same work), else the step-cost table the budget
sizing uses (:data:`benchmarks.runner.sizing.DEFAULT_STEP_COSTS`: seconds per training and evaluation step).
The wall time spreads the cells over the workers longest first, as the pool does; the serial set-up before the
first cell (demonstrations, encoder draws) is not in it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout
from benchmarks.experiment.suites import Cell, Suite
from benchmarks.runner.entries import get_algorithm
from benchmarks.runner.sizing import DEFAULT_STEP_COSTS, StepCosts, evaluation_s, packed_wall_s


def measured_cell_s(layout: Layout) -> dict[str, float]:
    """Algorithm -> mean wall seconds (train + eval) of the folder's finished cells (unreadable metas skipped)."""
    spent: dict[str, list[float]] = {}
    for cell_id in layout.finished_cells():
        try:
            meta = json.loads((layout.cell(cell_id) / "meta.json").read_text())
            seconds = float(meta["train_s"]) + float(meta["eval_s"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        spent.setdefault(str(meta.get("algorithm", cell_id.split("__")[0])), []).append(seconds)
    return {algorithm: sum(s) / len(s) for algorithm, s in spent.items()}


def default_cell_s(algorithm: str, suite: Suite, config: ExperimentConfig,
                   costs: StepCosts = DEFAULT_STEP_COSTS) -> float:
    """One cell's seconds from the step-cost table: its training steps, then every evaluation episode."""
    entry = get_algorithm(algorithm)
    per_step = costs.ppo_s if entry.budget == "gaifo" else costs.sac_s
    return entry.train_steps(config) * per_step + evaluation_s(suite, config, costs)


@dataclass(frozen=True)
class RunPlan:
    """The cells a run will train, with their estimated seconds, and those it skips."""

    to_run: dict[str, float]
    """cell id -> estimated wall seconds on one core."""
    skipped: int
    workers: int
    calibrated: tuple[str, ...] = field(default_factory=tuple)
    """Algorithms whose estimate comes from this folder's finished cells (the others: the step-cost table)."""

    @property
    def core_hours(self) -> float:
        return sum(self.to_run.values()) / 3600

    @property
    def wall_s(self) -> float:
        """The cells packed longest first onto the workers (the pool's order is the grid's; close enough)."""
        return packed_wall_s(list(self.to_run.values()), self.workers)

    def text(self) -> str:
        source = (f"calibrated by this folder's finished {', '.join(self.calibrated)} cells, the rest from the "
                  "step-cost table" if self.calibrated else "from the step-cost table")
        return (f"plan: {len(self.to_run)} cell(s) to train, {self.skipped} already finished; about "
                f"{self.core_hours:.1f} core-hours, {format_duration(self.wall_s)} on {self.workers} worker(s) "
                f"({source}; the set-up before the first cell is extra)")


def plan_run(cells: Sequence[Cell], skipped: int, suite: Suite, config: ExperimentConfig, layout: Layout,
             workers: int) -> RunPlan:
    """The :class:`RunPlan` of training ``cells`` (the unfinished ones) in ``layout``'s folder."""
    measured = measured_cell_s(layout)
    to_run = {c.id: measured.get(c.algorithm) or default_cell_s(c.algorithm, suite, config) for c in cells}
    calibrated = tuple(sorted({c.algorithm for c in cells if c.algorithm in measured}))
    return RunPlan(to_run, skipped, workers, calibrated)


def format_duration(seconds: float) -> str:
    """3725 -> ``1 h 02 min``; 125 -> ``2 min``; under a minute -> ``< 1 min``."""
    minutes = int(round(seconds / 60))
    if minutes < 1:
        return "< 1 min"
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


class Progress:
    """``cells done / total, elapsed, about T left`` after each finished cell: one plain line, readable in a log
    file as on a terminal. The time left scales the plan's remaining estimate by how the finished cells ran
    against theirs."""

    def __init__(self, plan: RunPlan, clock=time.monotonic) -> None:
        self.plan, self.clock = plan, clock
        self.started = clock()
        self.done: list[str] = []

    def update(self, cell_id: str) -> str:
        self.done.append(cell_id)
        elapsed = self.clock() - self.started
        total = sum(self.plan.to_run.values()) or 1.0
        finished = sum(self.plan.to_run.get(c, 0.0) for c in self.done)
        left = elapsed * (total - finished) / finished if finished > 0 else float("nan")
        tail = f", about {format_duration(left)} left" if len(self.done) < len(self.plan.to_run) and left == left else ""
        return f"progress: {len(self.done)}/{len(self.plan.to_run)} cells, {format_duration(elapsed)} elapsed{tail}"
