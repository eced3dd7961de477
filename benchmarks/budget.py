"""``python -m benchmarks.budget``: learning curves that size the training budget.

    python -m benchmarks.budget --profile quick --seeds 2 --steps 2000,4000,8000,16000,32000 --workers 2
    python -m benchmarks.budget --profile smoke --steps 40,80 --only voila --domains road   # seconds
    python -m benchmarks.budget --list --profile quick --steps 2000,4000,8000,16000,32000
    python -m benchmarks.budget --redraw results/budget-curves/quick    # summary, figure, suggestion only

On the training worlds only, every curve entry (:data:`CURVES`: VOILA under both conditions, the
``survival`` control and GAIfO on the road, camera VOILA from the human video in the hallway, plus the
untrained ``random`` and ``straight`` references) is trained **once per seed**; the run stops at each budget, is evaluated
there (whole episodes, Hausdorff distance to the expert on the training worlds) and then continues from
its own resumable checkpoint to the next budget. GAIfO gets ten times each budget's environment steps, as
in every profile. So the curve is one training run observed at its checkpoints, not a separate run per
budget; resumes are exact (``algorithms.common.checkpoints``), so the model evaluated at budget b is the
model an uninterrupted run has after b steps. (An off-policy checkpoint waits for an episode end, so each
resume redoes the steps since the last checkpoint before the budget: ``redone_steps`` in each meta.json.)
Each budget is evaluated as a suite cell would be at that budget: VOILA's final model, GAIfO's policy
with the best on-policy return so far (its trainer's selection).

Results folder ``RESULTS/budget-curves/<profile>/``, one store per domain (``road/``, ``hallway/``), each
with the harness's ``experiment.json`` (resolved base config and its hash; budgets replace
``voila.total_steps``/``gaifo.total_steps``) and one committed cell per (entry, seed, budget) under
``runs/<cell>__steps<budget>/`` (stage config, git commit, package versions, metrics, episodes,
trajectories, manifest, as :mod:`benchmarks.cells` writes them). The training run itself lives in
``runs/.train/<cell>/`` (checkpoints, logs) and is claimed with the cell's lock file. A rerun skips
finished budgets and resumes a killed run; larger budgets can be added later (smaller ones cannot: the
run is past them). At the root: ``budget.json`` (plan), ``summary.csv`` (one row per budget x cell x
world x episode), ``curves.csv`` (seed-level mean and 95% bootstrap interval per budget),
``curves.md`` (the same as one markdown table), ``figures/budget_curves.png`` and ``suggestion.{json,md}``: where VOILA's curve flattens
(:func:`flattening_budget`) beside the largest budget whose ``mismatch`` suite fits the wall-time bound
(:func:`largest_budget_within`), and the smaller of the two, the ``standard`` profile's budget.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import logging
import os
import socket
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from benchmarks.algorithms import get_algorithm
from benchmarks.config import ExperimentConfig
from benchmarks.lifecycle import JobHooks, Stage, StageRecord, run_job
from benchmarks.metrics import summarise
from benchmarks.profiles import (
    GAIFO_STEPS_PER_VOILA_STEP,
    PROFILES,
    UnknownProfileError,
    get_profile,
    parse_set,
    resolve_config,
)
from benchmarks.store import (
    EPISODE_COLUMNS,
    Invocation,
    Layout,
    StoreError,
    check_results_dir,
    git_commit,
    package_versions,
    read_json,
)
from benchmarks.suites import HALLWAY_TRAIN, ROAD_TRAIN, Entry, Suite, UnknownSuiteError, get_suite
from core.atomic import atomic_write_text, write_json
from core.config import ConfigError

SUITE_DIR = "budget-curves"
BUDGET_COLUMNS = ("domain", "budget_steps", "env_steps")
"""Columns a budget cell adds to :data:`benchmarks.store.EPISODE_COLUMNS`: ``budget_steps`` is the budget
in VOILA's (SAC) steps, ``env_steps`` what the learner actually took (GAIfO: ten times, rounded up to
whole PPO rollouts); references are evaluated once, at budget 0."""
DEFAULT_STEPS = (2000, 4000, 8000, 16000, 32000)
REFERENCE_BUDGET = 0

DOMAIN_WORLDS = {"road": ROAD_TRAIN, "hallway": HALLWAY_TRAIN}
"""Training worlds per domain: the curves train and evaluate on these only (never on held-out worlds)."""


@dataclass(frozen=True)
class CurveEntry:
    """One curve: an algorithm under a condition in a domain."""

    domain: str
    algorithm: str
    condition: str

    @property
    def steps_per_budget_step(self) -> int:
        """Environment steps per budget step: the PPO learners (GAIfO, ``oracle-ppo``) get ten times VOILA's
        (paper Sec. V), the SAC learners one, untrained references 0."""
        return {"gaifo": GAIFO_STEPS_PER_VOILA_STEP, "voila": 1, None: 0}[get_algorithm(self.algorithm).budget]


CURVES: tuple[CurveEntry, ...] = (
    *(CurveEntry("road", a, c) for a in ("voila", "survival", "gaifo") for c in ("matched", "mismatched")),
    CurveEntry("road", "oracle", "none"),  # VOILA's SAC on the true progress: it sizes the road's budget
    CurveEntry("road", "oracle-ppo", "none"),
    CurveEntry("road", "random", "none"),
    CurveEntry("road", "straight", "none"),  # the zero action: a learner must beat it too
    CurveEntry("hallway", "voila", "mismatched"),  # camera VOILA from the human's hand-held video (Table I)
    CurveEntry("hallway", "oracle", "none"),  # sizes the hallway's budget
    CurveEntry("hallway", "random", "none"),
)
FLATTEN_ALGORITHM = "voila"
"""Whose curve sizes the budget (both its road conditions must have flattened)."""


def curve_suite(domain: str, entries: Sequence[CurveEntry]) -> Suite:
    """The harness suite of one domain's curves: train and evaluate on the training worlds only."""
    if domain not in DOMAIN_WORLDS:
        raise ValueError(f"unknown domain {domain!r}; use one of {', '.join(DOMAIN_WORLDS)}")
    worlds = DOMAIN_WORLDS[domain]
    picked = tuple(Entry(e.algorithm, e.condition) for e in entries if e.domain == domain)
    return Suite(f"{SUITE_DIR}-{domain}", f"budget-sizing learning curves on the {domain} training worlds",
                 worlds, worlds, picked, figure_algorithms=tuple(dict.fromkeys(e.algorithm for e in picked)),
                 domain=domain)


def select_curves(only: str | None, domains: str | None) -> tuple[CurveEntry, ...]:
    """:data:`CURVES` restricted by ``--only ALGO[:CONDITION],...`` and ``--domains D,...`` (one-line errors)."""
    chosen = CURVES
    if domains:
        wanted = [d.strip() for d in domains.split(",") if d.strip()]
        bad = [d for d in wanted if d not in DOMAIN_WORLDS]
        if bad:
            raise ValueError(f"--domains {','.join(bad)}: unknown; use some of {', '.join(DOMAIN_WORLDS)}")
        chosen = tuple(e for e in chosen if e.domain in wanted)
    if only:
        items = [tuple(i.strip().split(":", 1)) for i in only.split(",") if i.strip()]

        def hit(item: tuple[str, ...], e: CurveEntry) -> bool:
            return item[0] == e.algorithm and (len(item) == 1 or item[1] == e.condition)

        missing = [":".join(i) for i in items if not any(hit(i, e) for e in chosen)]
        if missing:
            valid = ", ".join(dict.fromkeys(f"{e.algorithm}:{e.condition}" for e in chosen))
            raise ValueError(f"--only {', '.join(missing)}: not a curve entry; valid: {valid}")
        chosen = tuple(e for e in chosen if any(hit(i, e) for i in items))
    if not chosen:
        raise ValueError("no curve entry left after --only/--domains; see --list")
    return chosen


def parse_steps(text: str) -> tuple[int, ...]:
    """``"2000,4000"`` -> (2000, 4000): positive, strictly increasing budgets [SAC steps]."""
    try:
        steps = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise ValueError(f"--steps {text!r}: expected comma-separated integers, e.g. --steps 2000,4000,8000") from None
    if not steps or any(s < 1 for s in steps) or any(b <= a for a, b in zip(steps, steps[1:], strict=False)):
        raise ValueError(f"--steps {text!r}: budgets must be positive and strictly increasing, e.g. 2000,4000,8000")
    return steps


def budget_cell_id(cell_id: str, budget_steps: int) -> str:
    """``voila__matched__seed0`` at 2000 steps -> ``voila__matched__seed0__steps2000``."""
    return f"{cell_id}__steps{budget_steps}"


def stage_config(base: ExperimentConfig, budget_steps: int, checkpoint_every_steps: int) -> ExperimentConfig:
    """The config one stage trains with: ``base`` with VOILA's budget ``budget_steps`` (GAIfO: ten times)
    and checkpoints often enough that a resume redoes few steps (checkpoints never change results)."""
    config = copy.deepcopy(base)
    config.override("voila.total_steps", budget_steps)
    config.override("voila.checkpoint_every_steps", checkpoint_every_steps)
    config.override("gaifo.total_steps", GAIFO_STEPS_PER_VOILA_STEP * budget_steps)
    # one checkpoint per PPO rollout: a resume redoes at most the rollout in progress
    config.override("gaifo.checkpoint_every_steps", config.gaifo.n_envs * config.gaifo.n_steps)
    return config


def checkpoint_every(budgets: Sequence[int]) -> int:
    """VOILA's checkpoint period for a budget list: a quarter of the smallest budget, at most 500 steps."""
    return max(1, min(500, min(budgets) // 4))


# -- one training run, observed at every budget ------------------------------------------------------
@dataclass
class CurveTask:
    """One (entry, seed) run of a domain: the harness's :class:`~benchmarks.cells.CellTask` plus budgets."""

    cell: Any  # benchmarks.cells.CellTask
    domain: str
    budgets: tuple[int, ...]
    checkpoint_every_steps: int


@dataclass
class CurveResult:
    cell_id: str
    domain: str
    status: str
    """``ok`` (every budget committed), ``skipped`` (all were), ``busy`` (another run holds it), ``failed``."""
    done: list[int] = field(default_factory=list)
    train_s: float = 0.0
    eval_s: float = 0.0
    error: str = ""

    def line(self) -> str:
        name = f"{self.domain}/{self.cell_id}"
        if self.status == "failed":
            return f"[FAILED] {name:<40} {self.error}"
        if self.status == "busy":
            return f"[busy]   {name:<40} claimed by another live run"
        if self.status == "skipped":
            return f"[skip]   {name:<40} every budget already evaluated"
        return (f"[ok]     {name:<40} budgets {','.join(map(str, self.done))}  train {self.train_s:7.1f} s  "
                f"eval {self.eval_s:6.1f} s")


FINAL_MODELS = ("final/model.zip",)
"""Final-model files a trainer reloads *instead of* resuming (the shared ``Trainer``: ``final/model.zip``,
reloaded when it holds at least ``total_steps``). A stage past
the one that wrote it must resume from the checkpoint (replay buffer, RNGs) instead, so it is moved to
``finals/`` first; :func:`_check_resume` fails loudly if a trainer resumed from anything else."""


def _progress_path(train_dir: Path) -> Path:
    return train_dir / "budget_progress.json"


def _read_progress(train_dir: Path) -> dict[str, Any]:
    path = _progress_path(train_dir)
    return read_json(path, fix=f"delete {train_dir} to retrain this run") if path.is_file() else {}


def _set_aside_final_model(train_dir: Path, trained_budget: int | None) -> None:
    for name in FINAL_MODELS:
        path = train_dir / name
        if path.is_file():
            dest = train_dir / "finals" / f"{path.stem}_{trained_budget}{path.suffix}"
            dest.parent.mkdir(exist_ok=True)
            os.replace(path, dest)


def _resume_point(train_dir: Path) -> int:
    """Steps of the newest checkpoint the trainer will resume from (0 = from scratch): the newest one its
    run recorded writing (``written.json``; a set killed before it was recorded is not resumed from)."""
    from algorithms.common.checkpoints import checkpoints_newest_first
    from algorithms.common.ledger import WrittenFiles

    ledger = WrittenFiles(train_dir)
    for ckpt in checkpoints_newest_first(train_dir / "checkpoints"):
        files = [p for p in (ckpt.model_path, ckpt.extra_path, ckpt.replay_buffer_path) if p is not None]
        if not ledger.untrusted(files):
            return int(ckpt.steps)
    return 0


def _check_resume(meta: dict[str, Any], expected_steps: int, cell: str) -> None:
    """The trainer resumed where the checkpoint says (VOILA's ``resumed_from_step``; GAIfO's
    ``resumed_from`` path), not from a final model, which would drop the replay buffer and RNG state."""
    if "resumed_from_step" in meta:
        got = int(meta["resumed_from_step"])
    elif "resumed_from" in meta:
        got = 0 if meta["resumed_from"] is None else int(str(meta["resumed_from"]).rsplit("_", 2)[-2])
    else:
        return  # a trainer that does not say: nothing to check
    if got != expected_steps:
        raise RuntimeError(f"{cell}: the trainer resumed from step {got}, its newest checkpoint is at step "
                           f"{expected_steps}; add the file it reloaded to benchmarks.budget.FINAL_MODELS")


def _budgets_of(algorithm: str, budgets: Sequence[int]) -> tuple[int, ...]:
    """An untrained reference is evaluated once, at budget 0; a learner (the oracles too) at every budget."""
    return (REFERENCE_BUDGET,) if get_algorithm(algorithm).budget is None else tuple(budgets)


class CurveRun(JobHooks):
    """One (entry, seed) run of a domain as a job of one stage per budget: every stage continues the same
    training run (``runs/.train/<cell>/``) from its newest recorded checkpoint, and says so in its meta."""

    def __init__(self, task: CurveTask) -> None:
        self.task, self.curve = task.cell, task
        self.base = task.cell.context.config
        self.budgets = _budgets_of(task.cell.context.algorithm, task.budgets)
        self.progress: dict[str, Any] = {}
        self.expected = 0

    def stages(self) -> list[Stage]:
        every = self.curve.checkpoint_every_steps
        return [Stage(budget_cell_id(self.task.cell_id, b), stage_config(self.base, b, every) if b else self.base, b)
                for b in self.budgets]

    def _train_dir(self, layout: Layout) -> Path:
        return layout.runs / ".train" / self.task.cell_id

    def log_path(self, layout: Layout, staging: Path) -> Path:
        return self._train_dir(layout) / "log.txt"

    def train_dir(self, layout: Layout, staging: Path) -> Path:
        return self._train_dir(layout)

    def before_train(self, stage: Stage, train_dir: Path) -> None:
        budget = int(stage.budget_steps or 0)
        self.progress = _read_progress(train_dir)
        trained = self.progress.get("budget_steps")
        if trained is not None and trained > budget:
            raise RuntimeError(f"budget {budget} was added after this run trained to {trained} steps; budgets "
                               "can only extend a run: pass another --results-dir for smaller ones")
        if trained is not None and trained < budget:
            _set_aside_final_model(train_dir, trained)
        self.expected = _resume_point(train_dir)
        self.train_path = train_dir
        logging.getLogger("benchmarks.budget").info("%s: training to budget %d (resuming from step %d)",
                                                    self.task.cell_id, budget, self.expected)

    def after_train(self, stage: Stage, trained: Any) -> dict[str, Any]:
        budget = int(stage.budget_steps or 0)
        meta = dict(getattr(trained, "meta", {}) or {})
        if budget and self.progress.get("budget_steps") != budget:  # trained now, not a reload of this budget
            _check_resume(meta, self.expected, stage.cell_id)
        env_steps = int(meta.get("total_steps", 0)) if budget else 0
        write_json(_progress_path(self.train_path), {"budget_steps": budget, "env_steps": env_steps})
        return {"trained_meta": meta, "env_steps": env_steps, "resumed_from_step": self.expected,
                "redone_steps": max(0, int(self.progress.get("env_steps", 0)) - self.expected) if budget else 0}

    def extra_columns(self, record: StageRecord) -> dict[str, Any]:
        return {"domain": self.curve.domain, "budget_steps": int(record.stage.budget_steps or 0),
                "env_steps": record.notes["env_steps"]}

    def metrics(self, record: StageRecord) -> dict[str, Any]:
        table = record.evaluation.table
        return {"hausdorff_m_mean": float(table["hausdorff_m"].mean()),
                "hausdorff_m_by_world": {str(k): float(v) for k, v in table.groupby("world")["hausdorff_m"].mean().items()},
                "collision_rate": float(table["collided"].mean()), "n_episodes": len(table)}

    def meta(self, record: StageRecord) -> dict[str, Any]:
        ctx, ct, notes, ev = self.task.context, self.task, record.notes, record.evaluation
        return {
            "cell": record.stage.cell_id, "run": ct.cell_id, "domain": self.curve.domain, "algorithm": ctx.algorithm,
            "condition": ctx.condition, "seed": ctx.seed, "budget_steps": int(record.stage.budget_steps or 0),
            "env_steps": notes["env_steps"], "resumed_from_step": notes["resumed_from_step"],
            "redone_steps": notes["redone_steps"],
            "train_worlds": list(ctx.train_worlds), "eval_worlds": list(ctx.eval_worlds),
            "demo_sha256": ctx.demo_sha256, "rae": ctx.rae_used or None, "trained_meta": notes["trained_meta"],
            "train_s": record.train_s, "eval_s": ev.wall_s, "train_cpu_s": record.train_cpu_s, "eval_cpu_s": ev.cpu_s,
            "eval_steps": int(ev.table["length_steps"].sum()),
            "train_dir": str(self.train_path), "host": socket.gethostname(), "pid": os.getpid(),
            "torch_threads": ct.torch_threads, "finished": time.time(), "git": git_commit(),
            "packages": package_versions()}


def run_curve(task: CurveTask) -> CurveResult:
    """Train one (entry, seed) run up to each budget in turn, evaluating and committing each; never raises
    for the run's own errors (recorded under ``failures/``, like a harness cell)."""
    outcome = run_job(CurveRun(task))
    result = CurveResult(task.cell.cell_id, task.domain, outcome.status, error=outcome.error)
    if outcome.status == "ok" or outcome.records:
        result.done = [int(r.stage.budget_steps or 0) for r in outcome.records]
        result.train_s = sum(r.train_s for r in outcome.records)
        result.eval_s = sum(r.evaluation.wall_s for r in outcome.records)
    return result


def execute(tasks: Sequence[CurveTask], workers: int, on_result: Callable[[CurveResult], None]) -> list[CurveResult]:
    """Runs in ``workers`` spawned processes (one (entry, seed) run each at a time); 1 = in this process."""
    from benchmarks.executors import run_in_processes

    def crashed(task: CurveTask, err: BaseException) -> CurveResult:
        return CurveResult(task.cell.cell_id, task.domain, "failed", error=f"worker crashed: {err}".splitlines()[0])

    return run_in_processes(run_curve, tasks, workers, on_result, crashed)


# -- reading the curves back -------------------------------------------------------------------------
def collect_curves(root: Path) -> pd.DataFrame:
    """Every committed budget cell's episodes under ``root/<domain>/runs/`` (verified), one frame."""
    from benchmarks.store import verify_cell

    frames = []
    for domain in DOMAIN_WORLDS:
        layout = Layout(Path(root) / domain)
        for cell in layout.finished_cells():
            check = verify_cell(layout.cell(cell))
            if not check.ok:
                raise StoreError(f"budget cell {domain}/{cell} is damaged: {check.problem}; rerun python -m "
                                 "benchmarks.budget with the same options (it redoes it)")
            frames.append(pd.read_csv(layout.cell(cell) / "episodes.csv"))
    columns = [*EPISODE_COLUMNS, *BUDGET_COLUMNS]
    if not frames:
        return pd.DataFrame(columns=columns)
    summary = pd.concat(frames, ignore_index=True)[columns]
    return summary.sort_values(["domain", "algorithm", "condition", "budget_steps", "seed", "world", "episode"],
                               kind="stable", ignore_index=True)


def curve_table(summary: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Per (domain, algorithm, condition, budget): seed-level mean Hausdorff [m] over the training worlds
    with a 95% bootstrap interval over seeds (:func:`benchmarks.metrics.summarise`), plus ``env_steps``."""
    table = summarise(summary, ["domain", "algorithm", "condition", "budget_steps"], seed=seed)
    steps = summary.groupby(["domain", "algorithm", "condition", "budget_steps"])["env_steps"].max()
    return table.join(steps, on=["domain", "algorithm", "condition", "budget_steps"])


def curves_markdown(table: pd.DataFrame) -> str:
    """:func:`curve_table` as one markdown table: a row per (domain, algorithm, condition), a column per
    budget [SAC steps; GAIfO 10x], cells ``mean [95% CI] (n seeds)`` in metres."""
    budgets = sorted(int(b) for b in set(table["budget_steps"]) if b > 0)
    lines = ["| domain | entry | " + " | ".join(f"{b} steps" for b in budgets) + " |",
             "| --- | --- | " + " | ".join("---" for _ in budgets) + " |"]
    for (domain, algorithm, condition), group in table.groupby(["domain", "algorithm", "condition"], sort=True):
        by_budget = {int(r.budget_steps): r for r in group.itertuples(index=False)}
        if set(by_budget) == {0}:  # an untrained reference: one number for every budget
            r = by_budget[0]
            cells = [f"{r.mean_m:.1f} ({r.n_seeds})"] * len(budgets)
        else:
            cells = []
            for b in budgets:
                r = by_budget.get(b)
                if r is None:
                    cells.append("")
                elif r.n_seeds > 1 and np.isfinite(r.ci_low_m):
                    cells.append(f"{r.mean_m:.1f} [{r.ci_low_m:.1f}, {r.ci_high_m:.1f}] ({r.n_seeds})")
                else:
                    cells.append(f"{r.mean_m:.1f} ({r.n_seeds})")
        lines.append(f"| {domain} | {algorithm} ({condition}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def flattening_budget(budgets: Sequence[int], means_m: Sequence[float], abs_tol_m: float = 1.0,
                      rel_tol: float = 0.05) -> int | None:
    """The smallest budget after which the curve stops improving, or None if it never does.

    budgets [K] increasing, means_m [K] (lower is better). Budget k has flattened when no later budget is
    better by more than ``max(abs_tol_m, rel_tol * means_m[k])``; the last budget has no later one to
    judge it by, so a curve still improving at its second-to-last budget gives None ("not yet flat").
    """
    b = np.asarray(budgets, dtype=float)
    m = np.asarray(means_m, dtype=float)
    if b.shape != m.shape or b.ndim != 1:
        raise ValueError(f"flattening_budget: budgets {b.shape} and means {m.shape} must be equal 1-d arrays")
    if len(b) < 2 or not np.all(np.isfinite(m)):
        return None
    for k in range(len(b) - 1):
        tol = max(abs_tol_m, rel_tol * abs(m[k]))
        if m[k] - m[k + 1:].min() <= tol:
            return int(b[k])
    return None


ORACLE_SHARE = 0.9
"""A domain's budget is where its oracle's training-world curve first reaches this share of its best
normalised score (its best improvement over random among the budgets tried)."""


def oracle_budget(budgets: Sequence[int], oracle_m: Sequence[float], random_m: float,
                  share: float = ORACLE_SHARE) -> int | None:
    """The smallest budget whose normalised score reaches ``share`` of the best one, or None.

    budgets [K] increasing, oracle_m [K] the oracle's mean distance to the expert path there (lower is
    better), random_m the random reference's. Normalised score at k: (random_m - oracle_m[k]) /
    (random_m - min(oracle_m)); None when the oracle never beats random (nothing learned to size on) or a
    mean is missing.
    """
    b = np.asarray(budgets, dtype=float)
    m = np.asarray(oracle_m, dtype=float)
    if b.shape != m.shape or b.ndim != 1 or len(b) == 0:
        raise ValueError(f"oracle_budget: budgets {b.shape} and means {m.shape} must be equal non-empty 1-d arrays")
    if not (np.all(np.isfinite(m)) and np.isfinite(random_m)):
        return None
    best_gain = random_m - m.min()
    if best_gain <= 0:
        return None
    reached = (random_m - m) >= share * best_gain
    return int(b[int(np.argmax(reached))])


DOMAIN_SUITES = {"road": "mismatch", "hallway": "hallway"}
"""The suite whose wall time bounds each domain's budget."""


def oracle_suggestion(table: pd.DataFrame, costs: StepCosts, bound_config: ExperimentConfig | None = None
                      ) -> dict[str, dict[str, Any]]:
    """Per domain with an ``oracle`` curve and a ``random`` reference: the oracle's 90% budget, the wall
    bound of the domain's suite, the smaller of the two and which applied.

    table: :func:`curve_table` rows. bound_config: the config the bound is computed for (default: the
    ``standard`` profile of that domain, 5 seeds)."""
    out: dict[str, dict[str, Any]] = {}
    for domain, suite_name in DOMAIN_SUITES.items():
        rows = table[table["domain"] == domain]
        oracle = rows[rows["algorithm"] == "oracle"].sort_values("budget_steps")
        random = rows[rows["algorithm"] == "random"]
        if oracle.empty or random.empty:
            continue
        random_m = float(random["mean_m"].iloc[0])
        budgets, means = oracle["budget_steps"].astype(int).tolist(), oracle["mean_m"].tolist()
        at_90 = oracle_budget(budgets, means, random_m)
        config = (copy.deepcopy(bound_config) if bound_config is not None
                  else resolve_config("standard", domain=domain))
        config.override("seeds", BOUND_SEEDS)
        suite = get_suite(suite_name)
        bound = largest_budget_within(WALL_BOUND_H, suite, config, BOUND_WORKERS, costs)
        if at_90 is None:
            chosen, rule = None, "the oracle does not beat random at any budget tried: nothing to size on"
        elif at_90 <= bound:
            chosen, rule = at_90, f"where the oracle reaches {ORACLE_SHARE:.0%} of its best normalised score"
        else:
            chosen, rule = bound, (f"the wall-time bound ({suite_name}, {BOUND_SEEDS} seeds, {BOUND_WORKERS} "
                                   f"workers, <= {WALL_BOUND_H:g} h) is below the oracle's {ORACLE_SHARE:.0%} budget")
        out[domain] = {"oracle_budgets": budgets, "oracle_mean_m": means, "random_mean_m": random_m,
                       "best_oracle_m": float(min(means)), "oracle_90_steps": at_90, "bound_steps": bound,
                       "standard_voila_steps": chosen, "rule": rule,
                       "estimated_suite_h": (suite_wall_s(suite, config, chosen, BOUND_WORKERS, costs) / 3600
                                             if chosen else None)}
    return out


def oracle_suggestion_text(per_domain: dict[str, dict[str, Any]]) -> list[str]:
    """One line per domain of :func:`oracle_suggestion`."""
    lines = []
    for domain, d in per_domain.items():
        curve = ", ".join(f"{b}: {m:.1f} m" for b, m in zip(d["oracle_budgets"], d["oracle_mean_m"], strict=True))
        chosen = (f"{d['standard_voila_steps']} SAC steps (suite ~{d['estimated_suite_h']:.1f} h)"
                  if d["standard_voila_steps"] else "none")
        lines.append(f"{domain}: oracle {curve} (random {d['random_mean_m']:.1f} m); {ORACLE_SHARE:.0%} budget "
                     f"{d['oracle_90_steps']}, wall bound {d['bound_steps']}: standard {chosen}, {d['rule']}")
    return lines


# -- what a suite costs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class StepCosts:
    """Costs on one core [s per env step]; defaults: what the quick curve run measured in CPU seconds
    (``results/budget-curves/quick/suggestion.json``, road only, 54 budget cells; one torch thread per
    cell, 2-core machine).

    ``sac_s``: VOILA trainer step (two renders, XFeat, one SAC gradient step, its checkpoints): 45 ms.
    ``ppo_s``: GAIfO step (render, encode, PPO + D): 4.9 ms. ``eval_s``: evaluation step (one 64 px render,
    encode, policy, episode resets): 7.8 ms. ``prepare_s``: the driver's serial set-up (demos, RAE,
    calibration) before any cell. (The curves on the former spawns,
    ``results/archive/budget-curves-old-spawns/``, read 117 / 15.4 / 24 ms and 173-step episodes.)
    """

    sac_s: float = 0.0449
    ppo_s: float = 0.00486
    eval_s: float = 0.00784
    episode_steps: float = 137.6
    """Mean evaluation episode length [steps] of the learners at the curves' largest budget (road time
    limit 200)."""
    prepare_s: float = 600.0
    source: str = "defaults: the quick budget curves of results/budget-curves/quick/ (CPU seconds)"


def measured_costs(summary: pd.DataFrame, metas: Sequence[dict[str, Any]], default: StepCosts = StepCosts()) -> StepCosts:
    """Step costs measured by a curve run (its budget cells' meta.json): seconds per new env step of each
    stage, and seconds per evaluation step; what a run did not measure keeps ``default``.

    CPU seconds (``train_cpu_s`` / ``eval_cpu_s``, one torch thread per cell) where the cells recorded them:
    they are what one core of an idle machine spends, whatever else was running; wall seconds (cells from
    before CPU time was recorded) include the machine's load, so a curve run beside other work reads slow."""
    learned = [m for m in metas if m["budget_steps"]]
    cpu = [m for m in learned if "train_cpu_s" in m]
    chosen, train_key, eval_key = (cpu, "train_cpu_s", "eval_cpu_s") if cpu else (learned, "train_s", "eval_s")

    def rate(algorithms: tuple[str, ...]) -> float | None:
        secs = steps = 0.0
        for m in chosen:
            if m["algorithm"] in algorithms and m[train_key] > 0:
                new = m["env_steps"] - m["resumed_from_step"]
                if new > 0:
                    secs, steps = secs + m[train_key], steps + new
        return secs / steps if steps else None

    sac, ppo = rate(("voila", "survival", "voila-shuffled")), rate(("gaifo",))
    eval_steps = sum(m.get("eval_steps", 0) for m in chosen)
    eval_s = sum(m[eval_key] for m in chosen) / eval_steps if eval_steps else None
    # episode length of the policies a suite would evaluate: road learners at their largest budget
    road = summary[(summary["domain"] == "road") & (summary["budget_steps"] > 0)] if len(summary) else summary
    lengths = road[road["budget_steps"] == road["budget_steps"].max()]["length_steps"] if len(road) else road
    return dataclasses.replace(
        default, sac_s=sac or default.sac_s, ppo_s=ppo or default.ppo_s, eval_s=eval_s or default.eval_s,
        episode_steps=float(lengths.mean()) if len(lengths) else default.episode_steps,
        source=(f"measured by this curve run ({'CPU' if cpu else 'wall'} seconds of {len(chosen)} budget cells)"
                if (sac or ppo or eval_s) else default.source))


def suite_wall_s(suite: Suite, config: ExperimentConfig, voila_steps: int, workers: int = 2,
                 costs: StepCosts = StepCosts()) -> float:
    """Estimated wall time [s] of ``suite`` at ``voila_steps`` (GAIfO ten times) with ``config``'s seeds and
    evaluation: the driver's set-up, then the cells' core-seconds spread over ``workers`` (longest-first
    packing, the cells are independent)."""
    eval_s = len(suite.eval_worlds) * config.eval.episodes_per_world * costs.episode_steps * costs.eval_s
    cells = []
    train_s = {"voila": voila_steps * costs.sac_s, "gaifo": GAIFO_STEPS_PER_VOILA_STEP * voila_steps * costs.ppo_s,
               None: 0.0}
    for cell in suite.cells(config.seeds):
        cells.append(train_s[get_algorithm(cell.algorithm).budget] + eval_s)
    loads = [0.0] * max(1, workers)
    for c in sorted(cells, reverse=True):
        loads[loads.index(min(loads))] += c
    return costs.prepare_s + max(loads)


def largest_budget_within(hours: float, suite: Suite, config: ExperimentConfig, workers: int = 2,
                          costs: StepCosts = StepCosts(), step: int = 500) -> int:
    """The largest VOILA budget (a multiple of ``step``) whose ``suite`` fits in ``hours`` (0 if none)."""
    budget = 0
    while suite_wall_s(suite, config, budget + step, workers, costs) <= hours * 3600.0:
        budget += step
    return budget


WALL_BOUND_H = 2.0
BOUND_SEEDS = 5
BOUND_WORKERS = 2


def suggestion(table: pd.DataFrame, costs: StepCosts, bound_config: ExperimentConfig | None = None) -> dict[str, Any]:
    """Where VOILA's road curves flatten, the 2-hour ``mismatch`` bound, and the smaller (the budget).

    table: :func:`curve_table` rows. bound_config: the config the bound is computed for (default: the
    ``standard`` profile: its evaluation episodes, 5 seeds).
    """
    flat: dict[str, int | None] = {}
    road = table[(table["domain"] == "road") & (table["algorithm"] == FLATTEN_ALGORITHM)]
    for condition, group in road.groupby("condition"):
        group = group.sort_values("budget_steps")
        flat[str(condition)] = flattening_budget(group["budget_steps"].tolist(), group["mean_m"].tolist())
    tried = sorted(int(b) for b in set(road["budget_steps"])) if len(road) else []
    config = copy.deepcopy(bound_config) if bound_config is not None else resolve_config("standard")
    config.override("seeds", BOUND_SEEDS)
    bound = largest_budget_within(WALL_BOUND_H, get_suite("mismatch"), config, BOUND_WORKERS, costs)
    flattened = bool(flat) and all(v is not None for v in flat.values())
    flatten = max(v for v in flat.values() if v is not None) if flattened else None
    if flattened:
        flat_note = "flattens"
        chosen, which = min(flatten, bound), "where VOILA flattens" if flatten <= bound else "the wall-time bound"
    else:
        flat_note = "has not flattened by the largest budget tried"
        largest = tried[-1] if tried else bound
        if bound <= largest:
            chosen, which = bound, "the wall-time bound (VOILA still improving)"
        else:
            chosen, which = largest, "the largest budget tried: VOILA had not flattened, try larger budgets"
    return {"by_oracle": oracle_suggestion(table, costs, bound_config),
            "flatten_by_condition": flat, "flatten_steps": flatten, "flatten_note": flat_note,
            "budgets_tried": tried, "bound_steps": bound, "bound": f"mismatch with controls, {BOUND_SEEDS} seeds, "
            f"{BOUND_WORKERS} workers, <= {WALL_BOUND_H:g} h", "costs": dataclasses.asdict(costs),
            "standard_voila_steps": chosen, "standard_gaifo_steps": GAIFO_STEPS_PER_VOILA_STEP * chosen,
            "bound_applied": which,
            "estimated_mismatch_h": suite_wall_s(get_suite("mismatch"), config, chosen, BOUND_WORKERS, costs) / 3600}


def suggestion_text(s: dict[str, Any]) -> str:
    flat = ", ".join(f"{c}: {v if v is not None else 'not flat'}" for c, v in s["flatten_by_condition"].items())
    return "\n".join([
        f"VOILA's road curve {s['flatten_note']}"
        + (f": {s['flatten_steps']} SAC steps" if s["flatten_steps"] is not None else f" ({s['budgets_tried'][-1:]})")
        + f" ({flat or 'no VOILA road curve'}; flat = no later budget better by more than max(1 m, 5%))",
        f"wall-time bound ({s['bound']}): {s['bound_steps']} SAC steps, from step costs {s['costs']['source']} "
        f"(SAC {s['costs']['sac_s'] * 1000:.0f} ms, PPO {s['costs']['ppo_s'] * 1000:.1f} ms, eval "
        f"{s['costs']['eval_s'] * 1000:.0f} ms per step on one core)",
        (f"suggested standard budget: {s['standard_voila_steps']} SAC / {s['standard_gaifo_steps']} PPO steps "
         f"({s['bound_applied']} applied; mismatch estimated at {s['estimated_mismatch_h']:.1f} h)")
        if s["standard_voila_steps"] else
        "suggested standard budget: none: not even 500 SAC steps fit the bound at these step costs "
        "(measured on a loaded machine? rerun the curves on an idle one, or raise the bound)",
        *(["per domain, by the oracle (the rule of the paired protocol):",
           *("  " + line for line in oracle_suggestion_text(s.get("by_oracle", {})))] if s.get("by_oracle") else []),
    ])


def draw_curve_report(root: Path, seed: int = 0) -> list[Path]:
    """summary.csv, curves.csv, figures/budget_curves.png and suggestion.{json,md} from the committed cells."""
    from benchmarks.figures import budget_curves, save_figure

    root = Path(root)
    summary = collect_curves(root)
    if summary.empty:
        raise StoreError(f"{root}: no evaluated budgets yet; run python -m benchmarks.budget first")
    table = curve_table(summary, seed=seed)
    metas = [read_json(Layout(root / d).cell(c) / "meta.json") for d in DOMAIN_WORLDS
             for c in Layout(root / d).finished_cells()]
    s = suggestion(table, measured_costs(summary, metas))
    written = [root / "summary.csv", root / "curves.csv", root / "suggestion.json", root / "suggestion.md",
               root / "curves.md"]
    atomic_write_text(written[0], summary.to_csv(index=False))
    atomic_write_text(written[1], table.to_csv(index=False))
    atomic_write_text(written[4], curves_markdown(table))
    write_json(written[2], s)
    atomic_write_text(written[3], suggestion_text(s) + "\n")
    written.append(save_figure(budget_curves(table, flatten_steps=s["flatten_steps"]), root / "figures" / "budget_curves.png"))
    return written


# -- CLI ---------------------------------------------------------------------------------------------
def run_core_s(entry: CurveEntry, budget_steps: int, costs: StepCosts = StepCosts()) -> float:
    """Training core-seconds of one curve run up to ``budget_steps`` (evaluation not included)."""
    per_step = costs.ppo_s if entry.algorithm == "gaifo" else costs.sac_s
    return entry.steps_per_budget_step * budget_steps * per_step


def plan_text(entries: Sequence[CurveEntry], budgets: Sequence[int], config: ExperimentConfig) -> str:
    lines = [f"budget curves: {config.seeds} seed(s), budgets {', '.join(map(str, budgets))} SAC steps "
             f"(GAIfO x{GAIFO_STEPS_PER_VOILA_STEP}), evaluated on the training worlds, "
             f"{config.eval.episodes_per_world} episode(s) per world"]
    total = 0.0
    for e in entries:
        steps = e.steps_per_budget_step * budgets[-1]
        core_s = config.seeds * run_core_s(e, budgets[-1])
        total += core_s
        lines.append(f"  {e.domain:<8} {e.algorithm + ':' + e.condition:<22} "
                     + (f"one run per seed to {steps} env steps (~{core_s / 3600:.1f} core-h)" if steps
                        else "no training (evaluated once)"))
    lines.append(f"  about {total / 3600:.1f} core-hours of training at the default step costs (plus evaluation)")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks.budget", description=__doc__.split("\n\n")[0])
    p.add_argument("--profile", default="quick", help=f"base config: one of {', '.join(PROFILES)} (default quick)")
    p.add_argument("--seeds", type=int, default=2, help="training seeds per entry (default 2)")
    p.add_argument("--steps", default=",".join(map(str, DEFAULT_STEPS)),
                   help="increasing VOILA budgets [SAC steps], GAIfO gets 10x (default 2000,...,32000)")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: the core count)")
    p.add_argument("--results-dir", type=Path, default=Path("results"), help="root of RESULTS/budget-curves/<profile>")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="config override of the base config, e.g. --set eval.episodes_per_world=2")
    p.add_argument("--only", default=None, metavar="ALGO[:CONDITION],...", help="some curve entries only")
    p.add_argument("--domains", default=None, metavar="D,...", help=f"some of {', '.join(DOMAIN_WORLDS)}")
    p.add_argument("--list", action="store_true", help="show the plan; run nothing")
    p.add_argument("--redraw", type=Path, default=None, metavar="DIR", help="summary, figure, suggestion of DIR only")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    from benchmarks.executors import default_workers
    from core.quiet import import_quietly

    import_quietly("pybullet")  # its C banner would come before any one-line error
    from benchmarks.run import (
        check_same_experiment,
        experiment_record,
        prepare_tasks,
        validate_suite,
        write_experiment_record,
    )

    args = build_parser().parse_args(argv)
    if args.redraw is not None:
        try:
            written = draw_curve_report(args.redraw)
        except StoreError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        print((args.redraw / "suggestion.md").read_text(), end="")
        print("\n".join(str(p) for p in written))
        return 0
    try:
        overrides = parse_set(args.overrides)
        fixed = [k for k in overrides if k in ("voila.total_steps", "gaifo.total_steps", "seeds")]
        if fixed:
            raise ValueError(f"--set {fixed[0]}: the curves set it; use --steps / --seeds instead")
        budgets = parse_steps(args.steps)
        if args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        profile = get_profile(args.profile)
        config = resolve_config(profile, overrides, seeds=args.seeds)
        entries = select_curves(args.only, args.domains)
        if args.list:
            print(plan_text(entries, budgets, config))
            return 0
        workers = args.workers if args.workers is not None else default_workers()
        if workers < 1:
            raise ValueError(f"--workers must be >= 1, got {workers}")
        root = args.results_dir / SUITE_DIR / profile.name
        check_results_dir(root)
        suites = {d: curve_suite(d, entries) for d in dict.fromkeys(e.domain for e in entries)}
        for domain, suite in suites.items():
            validate_suite(suite, config)
            check_same_experiment(Layout(root / domain), experiment_record(suite, profile.name, config))
        old = read_json(root / "budget.json") if (root / "budget.json").is_file() else {}
        every = int(old.get("checkpoint_every_steps", checkpoint_every(budgets)))
    except (ConfigError, UnknownProfileError, UnknownSuiteError, StoreError, KeyError, ValueError) as err:
        print(f"error: {err.args[0] if isinstance(err, KeyError) and err.args else err}", file=sys.stderr)
        return 2

    started = time.perf_counter()
    invocation = Invocation(root, workers, profile=profile.name, budgets_steps=list(budgets))
    say = print
    all_budgets = sorted(set(old.get("budgets_steps", [])) | set(budgets))
    write_json(root / "budget.json", {
        "budgets_steps": all_budgets, "gaifo_steps_per_budget_step": GAIFO_STEPS_PER_VOILA_STEP,
        "checkpoint_every_steps": every, "profile": profile.name, "seeds": config.seeds,
        "entries": sorted({*map(tuple, old.get("entries", [])),
                           *((e.domain, e.algorithm, e.condition) for e in entries)}),
        "config": config.to_dict(), "note": "each cell's config.json holds its stage's total_steps"})
    tasks: list[CurveTask] = []
    for domain, suite in suites.items():
        layout = Layout(root / domain)
        write_experiment_record(layout, experiment_record(suite, profile.name, config))
        for ct in prepare_tasks(suite, profile.name, config, layout, workers, not args.quiet, say):
            tasks.append(CurveTask(ct, domain, budgets, every))
    # longest runs first, so the last worker is not left alone with a long one
    tasks.sort(key=lambda t: -run_core_s(CurveEntry(t.domain, t.cell.context.algorithm, t.cell.context.condition),
                                         budgets[-1]))
    say(f"{len(tasks)} run(s) x {len(budgets)} budget(s) on {workers} worker(s) -> {root}")
    bar = tqdm(total=len(tasks), desc="budget curves", unit="run", disable=args.quiet or not tasks)

    def on_result(r: CurveResult) -> None:
        bar.update(1)
        tqdm.write(r.line()) if not args.quiet else say(r.line())

    results = execute(tasks, workers, on_result)
    bar.close()
    invocation.finish(**{s: sum(r.status == s for r in results) for s in ("ok", "skipped", "busy", "failed")})
    try:
        draw_curve_report(root)
        print((root / "suggestion.md").read_text(), end="")
    except StoreError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    failed = [r for r in results if r.status == "failed"]
    print(f"done in {time.perf_counter() - started:.1f} s; figure: {root / 'figures' / 'budget_curves.png'}")
    if failed:
        print(f"{len(failed)} run(s) FAILED (tracebacks under {root}/<domain>/failures):", file=sys.stderr)
        for r in failed:
            print(f"  {r.domain}/{r.cell_id}: {r.error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
