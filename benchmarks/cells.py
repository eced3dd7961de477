"""One cell, start to finish, in whatever process runs it: claim, train, evaluate, score, commit.

A cell gets everything as data (:class:`CellTask`): the resolved config, world splits and rigs, the
expert trajectories and the demonstration paths the parent prepared. It writes into
``runs/.partial/<cell>/`` and publishes by one ``os.rename`` (see :mod:`benchmarks.store`), so a killed
cell leaves no result behind and a rerun does it again, exactly once.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
import traceback
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from benchmarks.algorithms import AlgorithmEntry, EvalEpisode
from benchmarks.config import ExperimentConfig
from benchmarks.metrics import hausdorff_m
from benchmarks.store import (
    EPISODE_COLUMNS,
    CellLock,
    Layout,
    commit_cell,
    file_sha256,
    git_commit,
    package_versions,
    quarantine_cell,
    verify_cell,
    write_manifest,
)
from core.atomic import atomic_write_text, write_json
from core.machine import cpu_description
from core.numerics import kernel_settings


class SharedArtifactError(RuntimeError):
    """A cell cannot see, or sees another version of, an artefact the driver prepared (RAE, demo)."""


@dataclass
class CellContext:
    """What an algorithm's ``train``/``evaluate`` may use. Picklable: it travels to workers."""

    suite: str
    profile: str
    algorithm: str
    condition: str
    seed: int
    config: ExperimentConfig
    train_worlds: tuple[str, ...]
    eval_worlds: tuple[str, ...]
    splits: dict[str, str]
    imitator_rigs: dict[str, str]
    demo_paths: dict[str, str]
    """Training world -> demonstration video (empty for references)."""
    expert_xy: dict[str, np.ndarray]
    """Eval world -> expert path float64 [N, 2]."""
    demo_sha256: dict[str, str] = field(default_factory=dict)
    """Training world -> sha256 of its video as the driver checked it (the cell checks it again)."""
    encoder_spec: dict[str, Any] | None = None
    """The shared RAE the driver prepared: ``world_ids``, ``rig``, ``seed`` (its arguments) and ``key``,
    ``sha256`` (its cache folder name and the sha256 of its ``model.pt``), ``cache_root`` (the driver's)."""
    train_dir: Path = Path(".")
    progress: bool = True
    rae_used: dict[str, Any] = field(default_factory=dict)
    """Filled by :meth:`load_encoder`: the key, sha256 and folder of the RAE this cell loaded (meta.json)."""

    def demo_path_list(self) -> list[Path]:
        """Demonstrations in ``train_worlds`` order, each checked against the sha256 the driver saw."""
        paths = [Path(self.demo_paths[w]) for w in self.train_worlds]
        for world, path in zip(self.train_worlds, paths, strict=True):
            want = self.demo_sha256.get(world)
            if want is None:
                continue
            if not path.is_file():
                raise SharedArtifactError(f"demonstration {path} ({world}) is not visible to this worker; "
                                          "put demos and VOILA_CACHE on storage every node sees")
            if file_sha256(path) != want:
                raise SharedArtifactError(f"demonstration {path} ({world}) changed since the run started "
                                          f"(sha256 {want[:12]}... expected); restore it or start a new run")
        return paths

    def load_encoder(self) -> Any:
        """The driver's RAE from this worker's cache; never trains one (a cache miss is an error)."""
        if self.encoder_spec is None:
            raise RuntimeError(f"cell {self.algorithm}: no shared encoder was prepared for this cell")
        from algorithms.common.rae import FrozenEncoder
        from core.cache import cache_root

        spec = self.encoder_spec
        folder = cache_root() / "rae" / spec["key"]
        if not (folder / "model.pt").is_file():
            raise SharedArtifactError(
                f"the shared RAE {spec['key']} is not in this worker's cache {folder.parent} (VOILA_CACHE="
                f"{os.environ.get('VOILA_CACHE', 'unset')}; the driver's is {spec['cache_root']}); "
                "put VOILA_CACHE on storage every node sees")
        sha = file_sha256(folder / "model.pt")
        if sha != spec["sha256"]:
            raise SharedArtifactError(f"the RAE in {folder} is not the driver's (model.pt sha256 {sha[:12]}... vs "
                                      f"{spec['sha256'][:12]}...); clear that cache folder and rerun")
        self.rae_used = {"key": spec["key"], "sha256": sha, "folder": str(folder), "seed": spec.get("seed")}
        if spec.get("quality"):
            self.rae_used["quality"] = spec["quality"]  # how good this draw is (benchmarks.encoder_quality)
        return FrozenEncoder.load(folder, device=self.config.rae.device)


@dataclass
class CellTask:
    """A cell plus where to put it; the unit an executor sends to a worker."""

    cell_id: str
    entry: AlgorithmEntry
    context: CellContext
    results_root: str
    torch_threads: int = 1
    stale_after_s: float = 600.0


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


COMMON_SPAWNS_ENTROPY = 0x5EED_E7A1
"""Entropy of the ``eval.spawns="common"`` list: a constant, so the list is a function of the world only
(and differs from every training seed's ``per-seed`` list)."""


def eval_seeds(seed: int, world_id: str, n_episodes: int, spawns: str = "per-seed") -> list[int]:
    """Episode seeds (spawns) for one world, ``n_episodes`` of them.

    ``per-seed``: a function of (training seed, world), so every algorithm with the same training seed is
    evaluated from the same spawns. ``common``: a function of the world only, so every cell of a suite meets
    the same episodes whatever its seed (``seed`` is ignored)."""
    if spawns not in ("common", "per-seed"):
        raise ValueError(f"eval spawns {spawns!r} unknown; use 'common' or 'per-seed'")
    head = COMMON_SPAWNS_ENTROPY if spawns == "common" else seed
    seq = np.random.SeedSequence([head, zlib.crc32(world_id.encode())])
    return [int(s) for s in seq.generate_state(n_episodes, dtype=np.uint32)]


def _set_seeds(seed: int, threads: int) -> None:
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


def _cache_root() -> Path:
    from core.cache import cache_root

    return cache_root()


def _episodes_frame(ctx: CellContext, world_id: str, world_index: int, seeds: list[int],
                    episodes: list[EvalEpisode]) -> pd.DataFrame:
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


def run_cell(task: CellTask) -> CellResult:
    """Run one cell unless it is finished or claimed; never raises for the cell's own errors."""
    layout = Layout(Path(task.results_root))
    ctx = task.context
    result = CellResult(task.cell_id, "skipped", host=socket.gethostname(), pid=os.getpid())
    if layout.is_finished(task.cell_id):
        return result
    lock = CellLock.acquire(layout.lock(task.cell_id), stale_after_s=task.stale_after_s)
    if lock is None:
        result.status, result.error = "busy", layout.lock(task.cell_id).name
        return result
    started = time.perf_counter()
    staging = layout.partial / task.cell_id
    handler: logging.Handler | None = None
    try:
        if layout.is_finished(task.cell_id):  # finished by another run while we were getting the lock
            return result
        result.note = quarantine_if_corrupt(layout, task.cell_id)  # damaged after its commit: redo it
        staging.mkdir(parents=True, exist_ok=True)
        for stale in ("metrics.json", "episodes.csv", "trajectories.npz", "meta.json", "manifest.json"):
            (staging / stale).unlink(missing_ok=True)  # left by an attempt that was killed before committing
        handler = logging.FileHandler(staging / "log.txt")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        logging.getLogger().addHandler(handler)
        logging.getLogger().setLevel(logging.INFO)
        log = logging.getLogger("benchmarks.cell")
        log.info("cell %s start (pid %d on %s)", task.cell_id, os.getpid(), socket.gethostname())

        ctx.train_dir = staging / "train"
        ctx.train_dir.mkdir(exist_ok=True)
        write_json(staging / "config.json", ctx.config.to_dict())
        _set_seeds(ctx.seed, task.torch_threads)

        t0 = time.perf_counter()
        trained = task.entry.train(ctx)
        result.train_s = time.perf_counter() - t0
        log.info("trained in %.1f s", result.train_s)

        t0 = time.perf_counter()
        frames, trajectories = [], {}
        n_ep = ctx.config.eval.episodes_per_world
        bar = tqdm(total=n_ep * len(ctx.eval_worlds), desc=f"eval {task.cell_id}", unit="ep", leave=False,
                   disable=not ctx.progress)
        for wi, world_id in enumerate(ctx.eval_worlds):
            seeds = eval_seeds(ctx.seed, world_id, n_ep, ctx.config.eval.spawns)
            episodes = task.entry.evaluate(trained, ctx, world_id, seeds)
            if len(episodes) != len(seeds):
                raise RuntimeError(f"{ctx.algorithm}.evaluate returned {len(episodes)} episodes for "
                                   f"{len(seeds)} seeds on {world_id}")
            frame = _episodes_frame(ctx, world_id, wi, seeds, episodes)
            frames.append(frame)
            trajectories.update({k: ep.xy for k, ep in zip(frame["trajectory_key"], episodes, strict=True)})
            bar.update(len(seeds))
        bar.close()
        result.eval_s = time.perf_counter() - t0
        table = pd.concat(frames, ignore_index=True)
        result.hausdorff_by_split = {str(k): float(v) for k, v in table.groupby("split")["hausdorff_m"].mean().items()}
        log.info("evaluated in %.1f s: %s", result.eval_s, result.hausdorff_by_split)

        atomic_write_text(staging / "episodes.csv", table.to_csv(index=False))
        np.savez_compressed(staging / "trajectories.npz", **trajectories)
        result.wall_s = time.perf_counter() - started
        write_json(staging / "metrics.json", {
            "hausdorff_m_mean": float(table["hausdorff_m"].mean()),
            "hausdorff_m_by_split": result.hausdorff_by_split,
            "hausdorff_m_by_world": {str(k): float(v) for k, v in table.groupby("world")["hausdorff_m"].mean().items()},
            "collision_rate": float(table["collided"].mean()),
            "n_episodes": len(table),
        })
        meta = {
            "cell": task.cell_id, "suite": ctx.suite, "profile": ctx.profile, "algorithm": ctx.algorithm,
            "condition": ctx.condition, "seed": ctx.seed, "train_worlds": list(ctx.train_worlds),
            "eval_worlds": list(ctx.eval_worlds), "demo_paths": ctx.demo_paths, "demo_sha256": ctx.demo_sha256,
            "rae": ctx.rae_used or None,
            "trained_meta": getattr(trained, "meta", {}), "train_s": result.train_s, "eval_s": result.eval_s,
            "wall_s": result.wall_s, "host": result.host, "pid": result.pid, "torch_threads": task.torch_threads,
            "finished": time.time(), "git": git_commit(), "packages": package_versions(),
            "cache_root": str(_cache_root()), "cpu": cpu_description(), "kernels": kernel_settings(),
        }
        # trainers record their out_dir: name it where it will live once the cell is committed
        text = json.dumps(meta, indent=2, sort_keys=True, default=str).replace(str(staging), str(layout.cell(task.cell_id)))
        atomic_write_text(staging / "meta.json", text + "\n")
        log.info("cell %s done", task.cell_id)
        logging.getLogger().removeHandler(handler)
        handler.close()
        handler = None
        if not lock.held():
            raise RuntimeError("lost the cell's lock to another run (judged stale); result discarded")
        write_manifest(staging)  # last: it lists every file above, byte for byte
        if commit_cell(staging, layout.cell(task.cell_id)):
            (layout.failures / f"{task.cell_id}.txt").unlink(missing_ok=True)
            result.status = "ok"
        return result
    except Exception as err:  # a cell's failure is data: record it, keep the other cells going
        result.status = "failed"
        result.error = f"{type(err).__name__}: {err}".splitlines()[0][:300]
        result.wall_s = time.perf_counter() - started
        atomic_write_text(layout.failures / f"{task.cell_id}.txt", traceback.format_exc())
        return result
    finally:
        if handler is not None:
            logging.getLogger().removeHandler(handler)
            handler.close()
        lock.release()
