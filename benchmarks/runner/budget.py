"""``python -m benchmarks.runner.budget``: learning curves that size the training budget.

    python -m benchmarks.runner.budget --profile quick --seeds 2 --steps 2000,4000,8000,16000,32000 --workers 2
    python -m benchmarks.runner.budget --profile smoke --steps 40,80 --only voila --domains road   # seconds
    python -m benchmarks.runner.budget --list --profile quick --steps 2000,4000,8000,16000,32000
    python -m benchmarks.runner.budget --redraw results/budget-curves/quick    # summary, figure, suggestion only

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
trajectories, manifest, as :mod:`benchmarks.runner.cells` writes them). The training run itself lives in
``runs/.train/<cell>/`` (checkpoints, logs) and is claimed with the cell's lock file. A rerun skips
finished budgets and resumes a killed run; larger budgets can be added later (smaller ones cannot: the
run is past them). At the root: ``budget.json`` (plan), ``summary.csv`` (one row per budget x cell x
world x episode), ``curves.csv`` (seed-level mean and 95% bootstrap interval per budget),
``curves.md`` (the same as one markdown table), ``figures/budget_curves.png`` and ``suggestion.{json,md}``: where VOILA's curve flattens
(:func:`benchmarks.analysis.curves.flattening_budget`) beside the largest budget whose ``mismatch`` suite fits the wall-time bound
(:func:`benchmarks.runner.sizing.largest_budget_within`), and the smaller of the two, the ``standard`` profile's budget.
"""

from __future__ import annotations

import argparse
import copy
import logging
import os
import socket
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.profiles import (
    GAIFO_STEPS_PER_VOILA_STEP,
    PROFILES,
    Profile,
    UnknownProfileError,
    get_profile,
    parse_set,
    resolve_config,
)
from benchmarks.experiment.store import (
    Invocation,
    Layout,
    StoreError,
    check_results_dir,
    git_commit,
    package_versions,
    read_json,
)
from benchmarks.experiment.suites import DOMAIN_WORLDS, Entry, Suite, UnknownSuiteError
from benchmarks.runner.entries import get_algorithm
from benchmarks.runner.lifecycle import JobHooks, Stage, StageRecord, run_job
from benchmarks.runner.sizing import DEFAULT_STEP_COSTS, StepCosts, draw_curve_report
from core.atomic import write_json
from core.config import ConfigError

SUITE_DIR = "budget-curves"
DEFAULT_STEPS = (2000, 4000, 8000, 16000, 32000)
REFERENCE_BUDGET = 0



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


def curve_configs(profile: Profile, overrides: dict[str, Any], seeds: int,
                  entries: Sequence[CurveEntry]) -> dict[str, ExperimentConfig]:
    """Domain -> the config its curves train with: the profile with that domain's settings (the hallway's
    SAC entropy start, for one), as its suite trains; the stages then set the budgets."""
    return {d: resolve_config(profile, overrides, seeds=seeds, domain=d) for d in dict.fromkeys(e.domain for e in entries)}


def checkpoint_every(budgets: Sequence[int]) -> int:
    """VOILA's checkpoint period for a budget list: a quarter of the smallest budget, at most 500 steps."""
    return max(1, min(500, min(budgets) // 4))


# -- one training run, observed at every budget ------------------------------------------------------
@dataclass
class CurveTask:
    """One (entry, seed) run of a domain: the harness's :class:`~benchmarks.runner.cells.CellTask` plus budgets."""

    cell: Any  # benchmarks.runner.cells.CellTask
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
                           f"{expected_steps}; add the file it reloaded to benchmarks.runner.budget.FINAL_MODELS")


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
        logging.getLogger("benchmarks.runner.budget").info("%s: training to budget %d (resuming from step %d)",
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
    from benchmarks.runner.executors import run_in_processes

    def crashed(task: CurveTask, err: BaseException) -> CurveResult:
        return CurveResult(task.cell.cell_id, task.domain, "failed", error=f"worker crashed: {err}".splitlines()[0])

    return run_in_processes(run_curve, tasks, workers, on_result, crashed)


# -- CLI ---------------------------------------------------------------------------------------------
def run_core_s(entry: CurveEntry, budget_steps: int, costs: StepCosts = DEFAULT_STEP_COSTS) -> float:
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
    p = argparse.ArgumentParser(prog="python -m benchmarks.runner.budget", description=__doc__.split("\n\n")[0])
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
    from benchmarks.runner.executors import default_workers
    from core.quiet import import_quietly

    import_quietly("pybullet")  # its C banner would come before any one-line error
    from benchmarks.runner.driver import (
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
        domain_configs = curve_configs(profile, overrides, args.seeds, entries)
        if args.list:
            print(plan_text(entries, budgets, config))
            return 0
        workers = args.workers if args.workers is not None else default_workers()
        if workers < 1:
            raise ValueError(f"--workers must be >= 1, got {workers}")
        root = args.results_dir / SUITE_DIR / profile.name
        check_results_dir(root)
        suites = {d: curve_suite(d, entries) for d in domain_configs}
        for domain, suite in suites.items():
            validate_suite(suite, domain_configs[domain])
            check_same_experiment(Layout(root / domain), experiment_record(suite, profile.name, domain_configs[domain]))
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
        "config": config.to_dict(), "domain_settings": {d: profile.domain_settings.get(d, {}) for d in domain_configs},
        "note": "each domain applies its domain_settings over config; each cell's config.json holds its stage's "
                "total_steps"})
    tasks: list[CurveTask] = []
    for domain, suite in suites.items():
        layout = Layout(root / domain)
        write_experiment_record(layout, experiment_record(suite, profile.name, domain_configs[domain]))
        for ct in prepare_tasks(suite, profile.name, domain_configs[domain], layout, workers, not args.quiet, say):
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
