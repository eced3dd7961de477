"""``python -m benchmarks.run``: run a suite's grid of cells, then write summary, tables and figures.

    python -m benchmarks.run --suite mismatch --profile quick
    python -m benchmarks.run --suite mismatch --profile paper --backend ray --address auto
    python -m benchmarks.run --list [--suite S --profile P]

Order of work: validate everything (suite, profile, overrides, worlds, results dir; bad input exits 2 with
one line and writes nothing) -> prepare shared artifacts once in this process (expert trajectories,
demonstration videos, the shared RAE) so workers only read caches -> dispatch the unfinished cells ->
summary.csv, tables.{md,csv,tex}, figures/*.png. A failing cell is recorded under failures/ and reported
at the end (exit 1); the other cells are kept.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from algorithms.common.config import ConfigError
from benchmarks.algorithms import UnknownAlgorithmError, get_algorithm
from benchmarks.cells import CellContext, CellResult, CellTask, run_cell
from benchmarks.config import ExperimentConfig
from benchmarks.executors import BACKENDS, default_workers, execute
from benchmarks.figures import expert_key, redraw
from benchmarks.profiles import PROFILES, UnknownProfileError, get_profile, parse_set, resolve_config
from benchmarks.store import Layout, StoreError, check_results_dir, read_json, write_json
from benchmarks.suites import SUITES, Suite, UnknownSuiteError, get_suite
from benchmarks.worlds import demo_rig

BAD_INPUT = (ConfigError, UnknownSuiteError, UnknownProfileError, UnknownAlgorithmError, StoreError, KeyError,
             ValueError)


@dataclass
class RunReport:
    root: Path
    results: list[CellResult] = field(default_factory=list)
    outputs: list[Path] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def failed(self) -> list[CellResult]:
        return [r for r in self.results if r.status == "failed"]


def _torch_threads(config: ExperimentConfig, workers: int) -> int:
    return config.torch_threads or max(1, default_workers() // max(1, workers))


def validate_suite(suite: Suite, config: ExperimentConfig) -> None:
    """Every world and algorithm of ``suite`` exists (raises with a one-line message otherwise)."""
    for entry in suite.entries:
        get_algorithm(entry.algorithm)
    for world in dict.fromkeys(suite.train_worlds + suite.eval_worlds):
        suite.provider.check(world)


def experiment_record(suite: Suite, profile: str, config: ExperimentConfig) -> dict:
    return {"suite": suite.name, "profile": profile, "config_hash": config.content_hash(),
            "config": config.to_dict(), "train_worlds": list(suite.train_worlds),
            "eval_worlds": list(suite.eval_worlds), "entries": [[e.algorithm, e.condition] for e in suite.entries],
            "figure_algorithms": list(suite.figure_algorithms)}


def check_same_experiment(layout: Layout, record: dict) -> None:
    """A results folder holds one experiment: refuse to mix cells of another config into it."""
    if not layout.experiment_json.is_file():
        return
    old = read_json(layout.experiment_json)
    for key in ("config_hash", "eval_worlds", "train_worlds"):
        if old.get(key) != record[key]:
            raise StoreError(f"{layout.root} holds a run with a different {key.replace('_', ' ')} "
                             f"({old.get(key)} vs {record[key]}); pass another --results-dir or delete it")


def prepare_tasks(suite: Suite, profile: str, config: ExperimentConfig, layout: Layout, workers: int,
                  progress: bool, say: Callable[[str], None]) -> list[CellTask]:
    """Shared artifacts for the unfinished cells, then one task per unfinished cell."""
    cells = [c for c in suite.cells(config.seeds) if not layout.is_finished(c.id)]
    if not cells:
        return []
    provider = suite.provider
    entries = {c.algorithm: get_algorithm(c.algorithm) for c in cells}
    splits = {w: provider.split(w) for w in suite.eval_worlds}
    rigs = {w: provider.imitator_rig(w) for w in dict.fromkeys(suite.train_worlds + suite.eval_worlds)}

    say(f"preparing expert trajectories for {len(suite.eval_worlds)} worlds")
    experts = {w: provider.expert_xy(w, seed=config.demo.seed) for w in tqdm(suite.eval_worlds, desc="experts",
                                                                             disable=not progress, leave=False)}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{expert_key(w): xy for w, xy in experts.items()})
    layout.root.mkdir(parents=True, exist_ok=True)
    tmp = layout.root / f".experts.npz.{uuid.uuid4().hex}.tmp"  # unique: two runs may prepare at once
    tmp.write_bytes(buffer.getvalue())
    tmp.replace(layout.root / "experts.npz")

    demo_paths: dict[tuple[str, bool], dict[str, str]] = {}  # (condition, at policy px) -> world -> path
    for key in dict.fromkeys((c.condition, entries[c.algorithm].demo_at_policy_px) for c in cells
                             if entries[c.algorithm].needs_demo):
        condition, policy_px = key
        demo_paths[key] = {}
        for w in suite.train_worlds:
            rig = demo_rig(provider, w, condition)
            say(f"demonstration {w} from rig {rig!r} ({condition}{', lossless at policy px' if policy_px else ''})")
            extra = {"lossless": True} if policy_px else {}  # providers without the option never get it
            res = config.rae.resolution_px if policy_px else config.demo.resolution_px
            demo_paths[key][w] = str(provider.demo_path(w, rig, res, config.demo.seed, **extra))

    encoder_spec = None
    if any(entries[c.algorithm].needs_encoder for c in cells):
        from algorithms.common.rae import load_or_train_rae

        encoder_spec = {"world_ids": list(suite.train_worlds), "rig": rigs[suite.train_worlds[0]],
                        "seed": config.rae_seed}
        say(f"shared RAE on {len(suite.train_worlds)} training world(s) (trained once, cached)")
        load_or_train_rae(encoder_spec["world_ids"], encoder_spec["rig"], config.rae, seed=config.rae_seed,
                          progress=progress)

    threads = _torch_threads(config, workers)
    return [
        CellTask(c.id, entries[c.algorithm], CellContext(
            suite=suite.name, profile=profile, algorithm=c.algorithm, condition=c.condition, seed=c.seed,
            config=config, train_worlds=suite.train_worlds, eval_worlds=suite.eval_worlds, splits=splits,
            imitator_rigs=rigs, expert_xy=experts,
            demo_paths=demo_paths.get((c.condition, entries[c.algorithm].demo_at_policy_px), {}),
            encoder_spec=encoder_spec if entries[c.algorithm].needs_encoder else None, progress=progress),
            results_root=str(layout.root), torch_threads=threads)
        for c in cells
    ]


def validate_run(suite: Suite, profile: str, config: ExperimentConfig, results_dir: Path, workers: int,
                 backend: str) -> Layout:
    """Every check that needs no work done; raises one of :data:`BAD_INPUT` and writes nothing."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; use one of {', '.join(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    layout = Layout(Path(results_dir) / suite.name / profile)
    check_results_dir(layout.root)
    validate_suite(suite, config)
    check_same_experiment(layout, experiment_record(suite, profile, config))
    return layout


def run_validated(suite: Suite, profile: str, config: ExperimentConfig, layout: Layout, workers: int = 1,
                  backend: str = "local", address: str | None = None, progress: bool = True,
                  say: Callable[[str], None] = print, poll_s: float = 2.0) -> RunReport:
    """Prepare shared artifacts, run every unfinished cell, then write summary, tables and figures."""
    started = time.perf_counter()
    write_json(layout.experiment_json, experiment_record(suite, profile, config))
    report = RunReport(layout.root)
    grid = suite.cells(config.seeds)
    for cell in grid:
        if layout.is_finished(cell.id):
            report.results.append(CellResult(cell.id, "skipped"))
            say(report.results[-1].line())
    tasks = prepare_tasks(suite, profile, config, layout, workers, progress, say)
    say(f"{suite.name}/{profile}: {len(tasks)} of {len(grid)} cells to run on {backend} "
        f"with {workers} worker(s) -> {layout.root}")
    bar = tqdm(total=len(tasks), desc=f"{suite.name}/{profile}", unit="cell", disable=not progress or not tasks)

    def on_result(result: CellResult) -> None:
        report.results.append(result)
        bar.update(1)
        tqdm.write(result.line()) if progress else say(result.line())

    execute(tasks, backend, workers, on_result, address=address)
    bar.close()
    _wait_for_busy(report, tasks, say, poll_s=poll_s)
    if layout.finished_cells():
        report.outputs = redraw(layout.root, suite.figure_algorithms)
    report.wall_s = time.perf_counter() - started
    return report


def _wait_for_busy(report: RunReport, tasks: list[CellTask], say: Callable[[str], None], poll_s: float) -> None:
    """Cells another live run holds: wait until it commits them (or its claim goes stale and we run them
    here), so that every run ends with the whole grid in its summary."""
    by_id = {t.cell_id: t for t in tasks}
    busy = [r for r in report.results if r.status == "busy"]
    if busy:
        say(f"waiting for {len(busy)} cell(s) held by another run: {', '.join(r.cell_id for r in busy)}")
    while busy:
        time.sleep(poll_s)
        still = []
        for old in busy:
            new = run_cell(by_id[old.cell_id])  # finished -> skipped; stale claim -> runs it here
            if new.status == "busy":
                still.append(old)
                continue
            report.results[report.results.index(old)] = new
            if new.status != "skipped":
                say(new.line())
        busy = still


def run_suite(suite: Suite, profile: str, config: ExperimentConfig, results_dir: Path, workers: int = 1,
              backend: str = "local", address: str | None = None, progress: bool = True,
              say: Callable[[str], None] = print) -> RunReport:
    """:func:`validate_run` then :func:`run_validated` (the programmatic entry point)."""
    layout = validate_run(suite, profile, config, results_dir, workers, backend)
    return run_validated(suite, profile, config, layout, workers, backend, address, progress, say)


def list_text(suite_name: str | None, profile_name: str, config: ExperimentConfig | None) -> str:
    lines = ["suites:"]
    for s in SUITES.values():
        lines.append(f"  {s.name:<10} {len(s.entries)} entries, train {len(s.train_worlds)} / eval "
                     f"{len(s.eval_worlds)} worlds: {s.description}")
    lines.append("profiles:")
    for p in PROFILES.values():
        budget = ", ".join(f"{k}={p.settings[k]}" for k in ("seeds", "voila.total_steps", "gaifo.total_steps",
                                                             "eval.episodes_per_world") if k in p.settings)
        lines.append(f"  {p.name:<10} {p.description} ({budget})")
    if suite_name is not None and config is not None:
        suite = get_suite(suite_name)
        cells = suite.cells(config.seeds)
        n_ep = config.eval.episodes_per_world
        lines.append(f"grid of {suite.name} on {profile_name}: {len(cells)} cells, each evaluated on "
                     f"{len(suite.eval_worlds)} worlds x {n_ep} episodes ({len(cells) * len(suite.eval_worlds) * n_ep} "
                     "summary rows)")
        lines.append(f"  train worlds: {', '.join(suite.train_worlds)}")
        lines.append(f"  eval worlds:  {', '.join(suite.eval_worlds)}")
        for c in cells:
            steps = {"voila": config.voila.total_steps, "voila-lidar": config.voila.total_steps,
                     "gaifo": config.gaifo.total_steps}.get(c.algorithm)
            lines.append(f"  {c.id:<34} " + (f"{steps} env steps" if steps else "no training"))
    return "\n".join(lines)


def only_entries(suite: Suite, spec: str) -> Suite:
    """``suite`` restricted to the entries ``ALGO[:CONDITION],...`` name (a bare ALGO keeps all its conditions)."""
    wanted = [tuple(item.strip().split(":", 1)) for item in spec.split(",") if item.strip()]
    keep = tuple(e for e in suite.entries
                 if any(w[0] == e.algorithm and (len(w) == 1 or w[1] == e.condition) for w in wanted))
    unmatched = [":".join(w) for w in wanted
                 if not any(w[0] == e.algorithm and (len(w) == 1 or w[1] == e.condition) for e in suite.entries)]
    if unmatched:
        valid = ", ".join(f"{e.algorithm}:{e.condition}" for e in suite.entries)
        raise ValueError(f"--only {', '.join(unmatched)}: not an entry of suite {suite.name}; valid: {valid}")
    return dataclasses.replace(suite, entries=keep)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__.split("\n\n")[0])
    p.add_argument("--suite", default=None, help=f"one of {', '.join(SUITES)} (default mismatch)")
    p.add_argument("--profile", default="quick", help=f"one of {', '.join(PROFILES)} (default quick)")
    p.add_argument("--seeds", type=int, default=None, help="training seeds per entry (default: the profile's)")
    p.add_argument("--workers", type=int, default=None, help="parallel cells (default: the core count)")
    p.add_argument("--backend", default="local", help="local (process pool) or ray")
    p.add_argument("--address", default=None, help="Ray cluster address (e.g. auto); default: a local Ray")
    p.add_argument("--results-dir", type=Path, default=Path("results"), help="root of RESULTS/<suite>/<profile>")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="config override, e.g. --set voila.total_steps=20000 (repeatable)")
    p.add_argument("--worlds", default=None, help="comma-separated eval worlds instead of the suite's")
    p.add_argument("--only", default=None, metavar="ALGO[:CONDITION],...",
                   help="run only these entries of the suite, e.g. gaifo:matched,random")
    p.add_argument("--list", action="store_true", help="show suites, profiles and the grid; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bars (one line per cell still printed)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        profile = get_profile(args.profile)
        config = resolve_config(profile, parse_set(args.overrides), seeds=args.seeds)
        if args.list:
            print(list_text(args.suite if args.suite else None, profile.name, config))
            return 0
        suite = get_suite(args.suite or "mismatch")
        if args.worlds:
            suite = suite.with_eval_worlds(tuple(w.strip() for w in args.worlds.split(",") if w.strip()))
        if args.only:
            suite = only_entries(suite, args.only)
        workers = args.workers if args.workers is not None else default_workers()
        layout = validate_run(suite, profile.name, config, args.results_dir, workers, args.backend)
    except BAD_INPUT as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    report = run_validated(suite, profile.name, config, layout, workers=workers, backend=args.backend,
                           address=args.address, progress=not args.quiet)
    counts = {s: sum(r.status == s for r in report.results) for s in ("ok", "skipped", "busy", "failed")}
    print(f"done in {report.wall_s:.1f} s: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    if report.outputs:
        print(f"summary: {report.root / 'summary.csv'}\ntables:  {report.root / 'tables.md'}\n"
              f"figures: {report.root / 'figures'}")
    if counts["busy"]:
        print(f"{counts['busy']} cell(s) were held by another live run; rerun afterwards to include them")
    if report.failed:
        print(f"{len(report.failed)} cell(s) FAILED (tracebacks under {report.root / 'failures'}):", file=sys.stderr)
        for r in report.failed:
            print(f"  {r.cell_id}: {r.error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
