"""The suite driver behind ``python -m benchmarks.run``: run a suite's grid of cells, then write summary,
tables and figures.

    python -m benchmarks.run --suite mismatch --profile quick
    python -m benchmarks.run --suite mismatch --profile paper --backend ray --address auto
    python -m benchmarks.run --list [--suite S --profile P]
    python -m benchmarks.run --suite matched --demo voila/Road-01-v0=my_dashcam.mp4   # your own video

Finished cells are verified against their manifest (sha256 of every file) before they count: a damaged
one is named in one line, moved to ``runs/.corrupt/`` and rerun.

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
import os
import sys
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from benchmarks.analysis.figures import expert_key
from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.encoders import cell_encoder, cell_encoders, encoder_notes, supersede_cell
from benchmarks.experiment.profiles import (
    PROFILES,
    UnknownProfileError,
    get_profile,
    parse_set,
    resolve_config,
)
from benchmarks.experiment.store import (
    CellLock,
    Invocation,
    Layout,
    StoreError,
    check_results_dir,
    read_json,
    verify_cell,
)
from benchmarks.experiment.suites import SUITES, Suite, UnknownSuiteError, get_suite
from benchmarks.experiment.world_versions import recorded_versions
from benchmarks.experiment.worlds import demo_rig
from benchmarks.runner.cells import CellResult, CellTask, run_cell
from benchmarks.runner.context import CellContext
from benchmarks.runner.entries import UnknownAlgorithmError, get_algorithm, load_entry
from benchmarks.runner.executors import BACKENDS, BackendError, connect, default_workers, execute
from benchmarks.runner.lifecycle import quarantine_if_corrupt
from benchmarks.runner.plan import Progress, plan_run
from benchmarks.runner.reports import check_report_steps, run_report_steps
from core.atomic import atomic_write_bytes, write_json
from core.config import ConfigError

BAD_INPUT = (ConfigError, UnknownSuiteError, UnknownProfileError, UnknownAlgorithmError, StoreError, KeyError,
             ValueError, BackendError)


class BadDemoError(ValueError):
    """A demonstration video that fails ``envs.demos.check_demo_file`` (message: the file and the fix)."""


def checked_demo_sha256(path: str | Path) -> str:
    """sha256 of a demonstration that loads and passes the shared demo check; else :class:`BadDemoError`."""
    from envs.demos import DemoError, check_demo_file  # lazy: --list and bad-input errors stay fast

    try:
        return check_demo_file(path)
    except DemoError as err:
        raise BadDemoError(str(err)) from None

UserDemos = dict[str, dict[str, str]]
"""``--demo WORLD=PATH``: training world -> {"path": absolute path, "sha256": of the file}."""


@dataclass
class RunReport:
    root: Path
    results: list[CellResult] = field(default_factory=list)
    outputs: list[Path] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def failed(self) -> list[CellResult]:
        return [r for r in self.results if r.status == "failed"]

    def counts(self) -> dict[str, int]:
        """Cells per status: ``ok``, ``skipped``, ``busy``, ``failed``."""
        return {s: sum(r.status == s for r in self.results) for s in ("ok", "skipped", "busy", "failed")}


def _torch_threads(config: ExperimentConfig, workers: int) -> int:
    """Torch threads per cell: ``config.torch_threads`` (default 1), whatever ``workers`` is, so that
    ``--workers 1`` and ``--workers 2`` compute the same numbers (the count is part of the config hash)."""
    del workers
    return config.torch_threads


def validate_suite(suite: Suite, config: ExperimentConfig) -> None:
    """Every world and algorithm of ``suite`` exists, each eval world once and of the suite's domain, and
    every torch device the config names is on this machine (raises with a one-line message otherwise)."""
    for entry in suite.entries:
        get_algorithm(entry.algorithm)
    check_report_steps(suite.report_steps)
    twice = sorted({w for w in suite.eval_worlds if suite.eval_worlds.count(w) > 1})
    if twice:
        raise ValueError(f"--worlds names {', '.join(twice)} more than once; name each world once")
    for world in dict.fromkeys(suite.train_worlds + suite.eval_worlds):
        suite.provider.check(world)
    domain_of = getattr(suite.provider, "domain", None)
    if domain_of is not None:
        other = [w for w in suite.eval_worlds if domain_of(w) != suite.domain]
        if other:
            raise ValueError(f"{', '.join(other)}: not a {suite.domain} world, and suite {suite.name} trains its "
                             f"policies on {suite.domain} worlds; pass --worlds from {suite.domain} only")
    check_devices(config)


def check_devices(config: ExperimentConfig) -> None:
    """The torch devices of the learners and the encoder exist here (a CUDA setting on a CPU machine fails
    now, in one line, not in the first cell after the folder is written)."""
    from algorithms.common.trainer import resolve_device

    for key in ("voila.device", "gaifo.device", "rae.device"):
        section, field_name = key.split(".")
        resolve_device(key, getattr(getattr(config, section), field_name))


def parse_user_demos(items: list[str], suite: Suite) -> UserDemos:
    """``["WORLD=PATH", ...]`` -> :data:`UserDemos`, each video loaded and checked (:func:`checked_demo_sha256`).

    Raises ValueError with one line naming the item and the fix; writes nothing.
    """
    from envs.demos import sidecar_path

    demos: UserDemos = {}
    needs_poses = sorted({e.algorithm for e in suite.entries if get_algorithm(e.algorithm).needs_demo_poses})
    for item in items:
        world, sep, path = item.partition("=")
        world, path = world.strip(), path.strip()
        if not sep or not world or not path:
            raise ValueError(f"--demo {item!r}: expected WORLD=PATH, e.g. --demo voila/Road-01-v0=dashcam.mp4")
        if world not in suite.train_worlds:
            raise ValueError(f"--demo {item!r}: {world} is not a training world of suite {suite.name} "
                             f"(its training worlds: {', '.join(suite.train_worlds)})")
        if world in demos:
            raise ValueError(f"--demo: {world} is given twice; pass one video per training world")
        resolved = Path(path).expanduser().resolve()
        demos[world] = {"path": str(resolved), "sha256": checked_demo_sha256(resolved)}
        if needs_poses and not sidecar_path(resolved).is_file():
            raise ValueError(f"--demo {item!r}: {', '.join(needs_poses)} need the demonstrator's poses, and "
                             f"{sidecar_path(resolved).name} is not beside the video; record it with envs "
                             f"record-demo (which writes both), or leave those entries out with --only")
    return demos


def experiment_record(suite: Suite, profile: str, config: ExperimentConfig, user_demos: UserDemos | None = None) -> dict:
    """What makes a results folder one experiment: suite, profile, config, worlds (and their code), demos."""
    from benchmarks.experiment.world_versions import world_versions
    from envs.demos import code_version

    return {"suite": suite.name, "profile": profile, "config_hash": config.content_hash(),
            "world_versions": world_versions(suite.train_worlds + suite.eval_worlds),
            "worlds_code": code_version(),  # for the record only: folders match on the declared versions
            "config": config.to_dict(), "train_worlds": list(suite.train_worlds),
            "eval_worlds": list(suite.eval_worlds), "entries": [[e.algorithm, e.condition] for e in suite.entries],
            "figure_algorithms": list(suite.figure_algorithms), "user_demos": dict(user_demos or {})}


def write_experiment_record(layout: Layout, record: dict) -> None:
    """Write ``record`` as the folder's ``experiment.json``, keeping the entries an earlier run recorded.

    A run with ``--only`` covers part of the suite; the figures draw the recorded ``entries`` (and
    ``figure_algorithms``) in their order, so a later ``--only`` run must add to them, not replace them.
    Call after :func:`check_same_experiment` (same config and worlds)."""
    old = read_json(layout.experiment_json) if layout.experiment_json.is_file() else {}
    merged = dict(record)
    for key in ("entries", "figure_algorithms"):  # [algorithm, condition] lists / algorithm names
        items = list(old.get(key) or [])
        merged[key] = items + [item for item in record[key] if item not in items]
    write_json(layout.experiment_json, merged)


EXPERIMENT_FIX = ("it is rewritten on the next run: delete it, then rerun with the same --profile, --set and "
                  "--demo options (each cell keeps its own config.json)")


def check_same_experiment(layout: Layout, record: dict) -> None:
    """A results folder holds one experiment: refuse to mix cells of another config (or demo) into it."""
    if not layout.experiment_json.is_file():
        return
    old = read_json(layout.experiment_json, fix=EXPERIMENT_FIX)
    if not isinstance(old, dict):
        raise StoreError(f"{layout.experiment_json} is not an experiment record; {EXPERIMENT_FIX}")
    versions = recorded_versions(old)
    if versions is None:
        raise StoreError(f"{layout.root} was made before results recorded their worlds' versions (its envs source "
                         f"{old.get('worlds_code')} is not one benchmarks.experiment.world_versions knows), so its cells may "
                         "come from other worlds; pass another --results-dir, or delete its experiment.json to "
                         "accept its cells as they are")
    changed = {w: (v, record["world_versions"].get(w)) for w, v in versions.items()
               if w in record["world_versions"] and record["world_versions"][w] != v}
    if changed:
        (world, (was, now)), = list(changed.items())[:1]
        raise StoreError(f"{layout.root} holds a run made on other world versions ({world} v{was}, now v{now}); "
                         "finish it on a commit listed in its invocations.jsonl, or pass another --results-dir")
    for key in ("config_hash", "eval_worlds", "train_worlds"):
        if old.get(key) != record[key]:
            raise StoreError(f"{layout.root} holds a run with a different {key.replace('_', ' ')} "
                             f"({old.get(key)} vs {record[key]}); pass another --results-dir or delete it")
    # a folder from before --demo existed used the recorded expert demos: the same as no --demo
    old_demos = {w: d.get("sha256") for w, d in (old.get("user_demos") or {}).items()}
    new_demos = {w: d["sha256"] for w, d in record["user_demos"].items()}
    if old_demos != new_demos:
        def show(demos: dict) -> str:
            return ", ".join(f"{w}={sha[:12]}" for w, sha in sorted(demos.items())) or "the recorded expert demos"

        raise StoreError(f"{layout.root} holds a run with other demonstrations ({show(old_demos)} vs "
                         f"{show(new_demos)}); pass another --results-dir or the same --demo files")


def write_experts(suite: Suite, config: ExperimentConfig, layout: Layout, progress: bool,
                  say: Callable[[str], None]) -> dict[str, np.ndarray]:
    """Expert paths of every eval world -> ``experts.npz`` (the figures' reference); returns them."""
    say(f"preparing expert trajectories for {len(suite.eval_worlds)} worlds")
    experts = {w: suite.provider.expert_xy(w, seed=config.demo.seed)
               for w in tqdm(suite.eval_worlds, desc="experts", disable=not progress, leave=False)}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{expert_key(w): xy for w, xy in experts.items()})
    atomic_write_bytes(layout.root / "experts.npz", buffer.getvalue())  # two runs may prepare at once
    return experts


def experts_readable(layout: Layout) -> bool:
    """``experts.npz`` exists and every array in it loads (a truncated zip fails here, not in a figure)."""
    try:
        with np.load(layout.root / "experts.npz", allow_pickle=False) as data:
            for key in data.files:
                data[key]
        return True
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return False


EncoderSpecs = dict[int, dict[str, Any]]
"""RAE seed -> the spec of that shared draw (:func:`shared_encoder_spec`); one entry unless the config
draws an encoder per training seed (``encoder_per_seed``)."""


def shared_encoder_spec(suite: Suite, config: ExperimentConfig, progress: bool,
                        say: Callable[[str], None], rae_seed: int | None = None,
                        layout: Layout | None = None) -> dict[str, Any]:
    """Train (once, cached) or load one draw of the suite's shared RAE (seed ``rae_seed``, default
    ``config.rae_seed``); the spec every encoder-using cell of that draw must load.

    With the pose-probe gate on (``encoder_gate_min_r2``), a draw whose probe falls short is redrawn with
    the next gate seed (:func:`benchmarks.diagnostics.encoder_quality.gated_draw`) and the spec says what was tried.
    With the results folder's ``layout``: a draw the folder carries (``encoders/<key>/``) is installed into
    this machine's cache and used instead of retraining (weights differ across CPU kinds), and the draw the
    cells use is copied into it if it is not there yet (:func:`benchmarks.experiment.encoders.carry_encoder`)."""
    from benchmarks.diagnostics.encoder_quality import gated_draw
    from benchmarks.experiment.encoders import carry_encoder

    rae_seed = config.rae_seed if rae_seed is None else rae_seed

    def draw(seed: int) -> dict[str, Any]:
        return _encoder_draw(suite, config, progress, say, seed, layout)

    if config.encoder_gate_min_r2 > 0:
        spec = gated_draw(draw, rae_seed, config.encoder_gate_min_r2, config.encoder_gate_tries, say)
    else:
        spec = draw(rae_seed)
    if layout is not None:
        from core.cache import cache_root

        carry_encoder(layout, cache_root() / "rae" / spec["key"])
    return spec


def _encoder_draw(suite: Suite, config: ExperimentConfig, progress: bool, say: Callable[[str], None],
                  rae_seed: int, layout: Layout | None) -> dict[str, Any]:
    """One draw (seed ``rae_seed``): installed from the folder's carried copy if it has one, else trained
    or loaded from the cache; measured when ``encoder_probe_frames`` asks for it."""
    from algorithms.common.rae import load_or_train_rae, rae_cache_key
    from benchmarks.experiment.encoders import install_carried
    from benchmarks.experiment.store import file_sha256
    from core.cache import cache_root

    rig = suite.provider.imitator_rig(suite.train_worlds[0])
    if layout is not None:
        install_carried(layout, rae_cache_key(list(suite.train_worlds), rig, config.rae, rae_seed), cache_root(), say)
    say(f"shared RAE (seed {rae_seed}) on {len(suite.train_worlds)} training world(s) (trained once, cached)")
    encoder = load_or_train_rae(list(suite.train_worlds), rig, config.rae, seed=rae_seed, progress=progress, say=say)
    # the cells load exactly this one (key = folder name, sha256 of the weights) or fail
    spec = {"world_ids": list(suite.train_worlds), "rig": rig, "seed": rae_seed, "key": encoder.path.name,
            "sha256": file_sha256(encoder.path / "model.pt"), "cache_root": str(cache_root().resolve())}
    if config.encoder_probe_frames:
        from benchmarks.diagnostics.encoder_quality import ProbeRecipe, cached_quality

        heldout = [w for w in suite.eval_worlds if w not in suite.train_worlds][:2]
        say(f"measuring RAE draw {rae_seed}: reconstruction and pose probes on {len(suite.train_worlds)} training "
            f"and {len(heldout)} held-out world(s)")
        quality = cached_quality(encoder, suite.train_worlds, heldout, rig, rae_seed,
                                 ProbeRecipe.for_frames(config.encoder_probe_frames))
        spec["quality"] = {k: v for k, v in quality.items() if k in ("train", "heldout", "recipe", "ridge_alphas")}
    return spec


def encoder_specs(suite: Suite, config: ExperimentConfig, cells: list[Any], progress: bool,
                  say: Callable[[str], None], known: EncoderSpecs | None = None,
                  layout: Layout | None = None) -> EncoderSpecs:
    """The RAE draws ``cells`` need (those of encoder-using entries), trained or loaded once each (carried
    with the results folder ``layout`` when given); draws in ``known`` are reused as they are."""
    specs = dict(known or {})
    for rae_seed in sorted({config.encoder_seed(c.seed) for c in cells if get_algorithm(c.algorithm).needs_encoder}):
        if rae_seed not in specs:
            specs[rae_seed] = shared_encoder_spec(suite, config, progress, say, rae_seed, layout)
    return specs


def redo_other_encoder_cells(suite: Suite, config: ExperimentConfig, layout: Layout, progress: bool,
                             say: Callable[[str], None]) -> EncoderSpecs:
    """``--rerun-other-encoder``: move the finished cells that used another RAE than this machine's draw of
    theirs to ``runs/.superseded/`` (one line each) so they rerun. Returns this machine's encoder specs
    (empty when no entry of the suite uses an encoder)."""
    grid = suite.cells(config.seeds)
    specs = encoder_specs(suite, config, grid, progress, say, layout=layout)
    want = {c.id: specs[config.encoder_seed(c.seed)]["sha256"] for c in grid
            if get_algorithm(c.algorithm).needs_encoder}
    encoders = cell_encoders(layout)
    for cell_id in sorted(c for c, sha in zip(encoders["cell"], encoders["rae_sha256"], strict=True)
                          if c in want and sha != want[c]):
        lock = CellLock.acquire(layout.lock(cell_id))
        if lock is None:  # another live run holds it: it is redoing it or will see it
            continue
        try:  # read again under the lock: another run may have redone it since
            old = cell_encoder(layout, cell_id)[0].get("sha256")
            if old is None or old == want[cell_id]:
                continue
            dest = supersede_cell(layout, cell_id, old)
        finally:
            lock.release()
        say(f"[encoders] {cell_id}: trained on RAE {old[:8]}..., not this machine's {want[cell_id][:8]}...; "
            f"moved to {dest.relative_to(layout.root)} and rerun")
    return specs


def prepare_tasks(suite: Suite, profile: str, config: ExperimentConfig, layout: Layout, workers: int,
                  progress: bool, say: Callable[[str], None], user_demos: UserDemos | None = None,
                  encoder_spec: EncoderSpecs | None = None) -> list[CellTask]:
    """Shared artifacts for the unfinished cells, then one task per unfinished cell.

    Every demonstration (recorded or ``--demo``) passes :func:`checked_demo_sha256` before any cell
    trains; its sha256 goes to the cells, which check it again and record it in meta.json. The shared RAE
    draws are those of ``encoder_spec`` (already prepared) plus any other draw a cell needs, trained or
    loaded here (:func:`encoder_specs`).
    """
    user_demos = user_demos or {}
    cells = [c for c in suite.cells(config.seeds) if not layout.is_finished(c.id)]
    if not cells:
        return []
    provider = suite.provider
    entries = {c.algorithm: get_algorithm(c.algorithm) for c in cells}
    splits = {w: provider.split(w) for w in suite.eval_worlds}
    rigs = {w: provider.imitator_rig(w) for w in dict.fromkeys(suite.train_worlds + suite.eval_worlds)}

    experts = write_experts(suite, config, layout, progress, say)

    demo_paths: dict[tuple[str, bool], dict[str, str]] = {}  # (condition, at policy px) -> world -> path
    demo_sha256: dict[str, str] = {}  # path -> sha256
    for key in dict.fromkeys((c.condition, entries[c.algorithm].demo_at_policy_px) for c in cells
                             if entries[c.algorithm].needs_demo):
        condition, policy_px = key
        demo_paths[key] = {}
        for w in suite.train_worlds:
            if w in user_demos:
                say(f"demonstration {w}: your video {user_demos[w]['path']} ({condition})")
                demo_paths[key][w] = user_demos[w]["path"]
                demo_sha256[user_demos[w]["path"]] = user_demos[w]["sha256"]
                continue
            rig = demo_rig(provider, w, condition)
            say(f"demonstration {w} from rig {rig!r} ({condition}{', lossless at policy px' if policy_px else ''})")
            if policy_px:
                # GAIfO's discriminator compares the demo's motion with the learner's own frames: one frame per
                # control step, bit-exact (lossless) at the policy's resolution, or at the render the policy's
                # frames are resampled from (rae.render_px; loading resamples it the same way)
                path = str(provider.demo_path(w, rig, config.rae.render_px or config.rae.resolution_px, config.demo.seed,
                                              lossless=True, run_up_m=config.demo.run_up_m))
            else:
                path = str(provider.demo_path(w, rig, config.demo.resolution_px, config.demo.seed,
                                              frames_per_step=config.demo.frames_per_step,
                                              run_up_m=config.demo.run_up_m))
            demo_paths[key][w] = path
            if path not in demo_sha256:
                demo_sha256[path] = checked_demo_sha256(path)

    specs = encoder_specs(suite, config, cells, progress, say, known=encoder_spec, layout=layout)

    threads = _torch_threads(config, workers)
    return [
        CellTask(c.id, entries[c.algorithm], CellContext(
            suite=suite.name, profile=profile, algorithm=c.algorithm, condition=c.condition, seed=c.seed,
            config=config, train_worlds=suite.train_worlds, eval_worlds=suite.eval_worlds, splits=splits,
            imitator_rigs=rigs, expert_xy=experts,
            demo_paths=demo_paths.get((c.condition, entries[c.algorithm].demo_at_policy_px), {}),
            demo_sha256={w: demo_sha256[p]
                         for w, p in demo_paths.get((c.condition, entries[c.algorithm].demo_at_policy_px), {}).items()},
            encoder_spec=specs[config.encoder_seed(c.seed)] if entries[c.algorithm].needs_encoder else None,
            progress=progress),
            results_root=str(layout.root), torch_threads=threads)
        for c in cells
    ]


def validate_run(suite: Suite, profile: str, config: ExperimentConfig, results_dir: Path, workers: int,
                 backend: str, user_demos: UserDemos | None = None) -> Layout:
    """Every check that needs no work done; raises one of :data:`BAD_INPUT` and writes nothing."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; use one of {', '.join(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    layout = Layout(Path(results_dir) / suite.name / profile)
    check_results_dir(layout.root)
    validate_suite(suite, config)
    check_same_experiment(layout, experiment_record(suite, profile, config, user_demos))
    return layout


def check_finished_cells(layout: Layout, cell_ids: list[str], say: Callable[[str], None]) -> None:
    """Verify every committed cell of the grid; move a damaged one aside (one line each) so it reruns.

    A cell another live run holds is left to that run (its ``run_cell`` checks again under the lock).
    A cell without a manifest is damaged like any other: it cannot be verified.
    """
    layout.check_cell_paths(cell_ids)
    for cell_id in cell_ids:
        if not layout.is_committed(cell_id):
            continue
        if verify_cell(layout.cell(cell_id)).ok:
            continue
        lock = CellLock.acquire(layout.lock(cell_id))
        if lock is None:
            continue
        try:
            note = quarantine_if_corrupt(layout, cell_id)
        finally:
            lock.release()
        if note:
            say(f"[corrupt] {note}")


def run_validated(suite: Suite, profile: str, config: ExperimentConfig, layout: Layout, workers: int = 1,
                  backend: str = "local", address: str | None = None, progress: bool = True,
                  say: Callable[[str], None] = print, poll_s: float = 2.0,
                  user_demos: UserDemos | None = None, rerun_other_encoder: bool = False) -> RunReport:
    """Prepare shared artifacts, run every unfinished cell, then write summary, tables and figures.

    Finished cells trained on another shared RAE than this machine's (``benchmarks.experiment.encoders``) are named
    in one line; with ``rerun_other_encoder`` they are moved to ``runs/.superseded/`` and redone.
    """
    started = time.perf_counter()
    write_experiment_record(layout, experiment_record(suite, profile, config, user_demos))
    invocation = Invocation(layout.root, workers, backend=backend, suite=suite.name, profile=profile)
    report = RunReport(layout.root)
    try:
        grid = suite.cells(config.seeds)
        check_finished_cells(layout, [c.id for c in grid], say)
        specs = redo_other_encoder_cells(suite, config, layout, progress, say) if rerun_other_encoder else {}
        unfinished = []
        for cell in grid:  # verified once here: is_finished hashes the cell's files
            if layout.is_finished(cell.id):
                report.results.append(CellResult(cell.id, "skipped"))
                say(report.results[-1].line())
            else:
                unfinished.append(cell)
        plan = plan_run(unfinished, len(grid) - len(unfinished), suite, config, layout, workers)
        if unfinished:
            say(plan.text())
        tasks = prepare_tasks(suite, profile, config, layout, workers, progress, say, user_demos, specs)
        current = {**{t.context.encoder_spec["key"]: t.context.encoder_spec["sha256"] for t in tasks
                      if t.context.encoder_spec}, **{s["key"]: s["sha256"] for s in specs.values()}}
        for note in encoder_notes(cell_encoders(layout), current):
            say(note)
        say(f"{suite.name}/{profile}: {len(tasks)} of {len(grid)} cells to run on {backend} "
            f"with {workers} worker(s) -> {layout.root}")
        bar = tqdm(total=len(tasks), desc=f"{suite.name}/{profile}", unit="cell", disable=not progress or not tasks)

        counter = Progress(plan)

        def on_result(result: CellResult) -> None:
            report.results.append(result)
            bar.update(1)
            line = result.line() if progress else f"{result.line()}\n{counter.update(result.cell_id)}"
            tqdm.write(line) if progress else say(line)

        execute(tasks, backend, workers, on_result, address=address)
        bar.close()
        _wait_for_busy(report, tasks, say, poll_s=poll_s)
        if layout.finished_cells() and not experts_readable(layout):  # nothing ran, and the old copy is damaged
            say(f"{layout.root / 'experts.npz'} is missing or damaged: rewriting it")
            write_experts(suite, config, layout, progress, say)
        if layout.finished_cells():
            report.outputs = run_report_steps(layout.root, suite, progress)
            for note in encoder_notes(cell_encoders(layout)):
                say(note)  # again at the end, where it is read
    except BaseException as err:  # the run's line says it ended, and how, whatever stopped it
        invocation.finish(**report.counts(), error=f"{type(err).__name__}: {err}".splitlines()[0][:300])
        raise
    report.wall_s = time.perf_counter() - started
    invocation.finish(**report.counts())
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
              say: Callable[[str], None] = print, user_demos: UserDemos | None = None) -> RunReport:
    """:func:`validate_run`, :func:`~benchmarks.runner.executors.connect`, then :func:`run_validated`."""
    layout = validate_run(suite, profile, config, results_dir, workers, backend, user_demos)
    shutdown = connect(backend, workers, address)
    try:
        return run_validated(suite, profile, config, layout, workers, backend, address, progress, say,
                             user_demos=user_demos)
    finally:
        shutdown()


def list_text(suite: Suite | None, profile_name: str, config: ExperimentConfig | None) -> str:
    """Suites and profiles, then the grid ``suite`` would run (after --worlds and --only) on that profile."""
    lines = ["suites:"]
    for s in SUITES.values():
        lines.append(f"  {s.name:<10} {len(s.entries)} entries, train {len(s.train_worlds)} / eval "
                     f"{len(s.eval_worlds)} worlds: {s.description}")
    lines.append("profiles:")
    for p in PROFILES.values():
        budget = ", ".join(f"{k}={p.settings[k]}" for k in ("seeds", "voila.total_steps", "gaifo.total_steps",
                                                             "eval.episodes_per_world") if k in p.settings)
        lines.append(f"  {p.name:<10} {p.description} ({budget})")
    if suite is not None and config is not None:
        cells = suite.cells(config.seeds)
        n_ep = config.eval.episodes_per_world
        lines.append(f"grid of {suite.name} on {profile_name}: {len(cells)} cells, each evaluated on "
                     f"{len(suite.eval_worlds)} worlds x {n_ep} episodes ({len(cells) * len(suite.eval_worlds) * n_ep} "
                     "summary rows)")
        lines.append(f"  train worlds: {', '.join(suite.train_worlds)}")
        lines.append(f"  eval worlds:  {', '.join(suite.eval_worlds)}")
        for c in cells:
            steps = get_algorithm(c.algorithm).train_steps(config)
            lines.append(f"  {c.id:<34} " + (f"{steps} env steps" if steps else "no training"))
    return "\n".join(lines)


def only_entries(suite: Suite, spec: str) -> Suite:
    """``suite`` restricted to the entries ``ALGO[:CONDITION],...`` name (a bare ALGO keeps all its conditions)."""
    wanted = [tuple(item.strip().split(":", 1)) for item in spec.split(",") if item.strip()]
    if not wanted:
        raise ValueError(f"--only {spec!r}: names no entry; pass ALGO[:CONDITION],... e.g. --only voila:mismatched")
    keep = tuple(e for e in suite.entries
                 if any(w[0] == e.algorithm and (len(w) == 1 or w[1] == e.condition) for w in wanted))
    unmatched = [":".join(w) for w in wanted
                 if not any(w[0] == e.algorithm and (len(w) == 1 or w[1] == e.condition) for e in suite.entries)]
    if unmatched:
        valid = ", ".join(f"{e.algorithm}:{e.condition}" for e in suite.entries)
        raise ValueError(f"--only {', '.join(unmatched)}: not an entry of suite {suite.name}; valid: {valid}")
    return dataclasses.replace(suite, entries=keep)


def parse_only_seeds(spec: str) -> tuple[int, ...]:
    """``--only-seeds 5`` or ``0,5`` -> (0, 5): training seeds to run (each >= 0)."""
    try:
        seeds = tuple(sorted({int(item) for item in spec.split(",") if item.strip()}))
    except ValueError:
        raise ValueError(f"--only-seeds {spec}: expected seed numbers, e.g. --only-seeds 5 or 0,5") from None
    if not seeds or seeds[0] < 0:
        raise ValueError(f"--only-seeds {spec}: expected seed numbers >= 0, e.g. --only-seeds 5 or 0,5")
    return seeds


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
    p.add_argument("--demo", dest="demos", action="append", default=[], metavar="WORLD=PATH",
                   help="your own video as the demonstration of training world WORLD for every "
                        "demo-using cell (repeatable; checked, and its sha256 recorded)")
    p.add_argument("--entry", dest="entries", action="append", default=[], metavar="MODULE:NAME",
                   help="an algorithm declared outside the harness (an AlgorithmEntry), run in the suite beside "
                        "the built-in entries, e.g. --entry examples.density_only:ENTRY (repeatable)")
    p.add_argument("--only", default=None, metavar="ALGO[:CONDITION],...",
                   help="run only these entries of the suite, e.g. gaifo:matched,random")
    p.add_argument("--only-seeds", default=None, metavar="SEED,...",
                   help="run only these training seeds, e.g. 5 or 0,5 (the folder's seed count grows to cover them)")
    p.add_argument("--rerun-other-encoder", action="store_true",
                   help="redo the finished cells trained on another shared RAE than this machine's (the RAE's "
                        "weights differ across CPU kinds; the old folders move to runs/.superseded/)")
    p.add_argument("--list", action="store_true", help="show suites, profiles and the grid; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bars (one line per cell still printed)")
    return p


INTERRUPTED_EXIT = 130
"""Exit status of a run stopped by Ctrl-C or SIGTERM (128 + SIGINT, as a shell reports it)."""


def stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM (a scheduler's or ``kill``'s stop) end a run: no new cell starts, the workers
    end, one line says how to resume. Set here even where the process was started with SIGINT ignored (a
    background job of a script), which Python would otherwise keep: ``kill -INT`` must stop a run too."""
    import signal

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)


def exit_at_once_on_second_signal() -> None:
    """While an interrupted run reports, a second Ctrl-C or SIGTERM exits at once (the workers are already
    stopped; a cell in ``runs/.partial/`` is redone by the next run)."""
    import signal

    def now(signum: int, frame: Any) -> None:
        os._exit(INTERRUPTED_EXIT)

    signal.signal(signal.SIGINT, now)
    signal.signal(signal.SIGTERM, now)


def main(argv: list[str] | None = None) -> int:
    from core.quiet import import_quietly

    import_quietly("pybullet")  # its C banner would come before any one-line error
    args = build_parser().parse_args(argv)
    try:
        profile = get_profile(args.profile)
        suite = get_suite(args.suite or "mismatch")
        only_seeds = parse_only_seeds(args.only_seeds) if args.only_seeds is not None else None
        seeds = args.seeds
        if only_seeds:  # the seed count covers the seeds asked for; the grid runs those alone
            seeds = max(seeds or resolve_config(profile, domain=suite.domain).seeds, only_seeds[-1] + 1)
            suite = dataclasses.replace(suite, only_seeds=only_seeds)
        config = resolve_config(profile, parse_set(args.overrides), seeds=seeds, domain=suite.domain)
        if args.worlds is not None:
            worlds = tuple(w.strip() for w in args.worlds.split(",") if w.strip())
            if not worlds:
                raise ValueError(f"--worlds {args.worlds!r}: names no world; pass WORLD,... e.g. --worlds "
                                 "voila/Road-01-v0 (python -m envs list shows them)")
            suite = suite.with_eval_worlds(worlds)
        for spec in args.entries:  # before --only, which may name them
            entry = load_entry(spec)
            suite = suite.with_algorithm(entry.name, entry.needs_demo)
        if args.only is not None:
            suite = only_entries(suite, args.only)
        if args.list:  # the grid this command would run (no --suite: the suites and profiles only)
            print(list_text(suite if args.suite else None, profile.name, config))
            return 0
        workers = args.workers if args.workers is not None else default_workers()
        user_demos = parse_user_demos(args.demos, suite)
        layout = validate_run(suite, profile.name, config, args.results_dir, workers, args.backend, user_demos)
        shutdown = connect(args.backend, workers, args.address)  # before anything is written
    except BAD_INPUT as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    stop_on_signals()
    try:
        # progress bars only on a terminal: in a log file two workers' bars interleave into a wall of text,
        # so there each finished cell is one line
        report = run_validated(suite, profile.name, config, layout, workers=workers, backend=args.backend,
                               address=args.address, progress=not args.quiet and sys.stderr.isatty(),
                               user_demos=user_demos,
                               rerun_other_encoder=args.rerun_other_encoder)
    except (BadDemoError, StoreError) as err:  # e.g. a recorded demonstration that fails its check
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        exit_at_once_on_second_signal()
        grid = [c.id for c in suite.cells(config.seeds)]
        finished = sum(layout.is_finished(c) for c in grid)
        print(f"\ninterrupted: {finished} of {len(grid)} cells finished, {len(grid) - finished} left; rerun the "
              "same command to resume", file=sys.stderr)
        return INTERRUPTED_EXIT
    finally:
        shutdown()
    counts = report.counts()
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
