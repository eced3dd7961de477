"""What a cell's algorithm may use: :class:`CellContext`, the data a worker gets for one cell."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import file_sha256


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
            self.rae_used["quality"] = spec["quality"]  # how good this draw is (benchmarks.diagnostics.encoder_quality)
        if spec.get("gate"):
            self.rae_used["gate"] = spec["gate"]  # the draws the pose-probe gate tried before this one
        return FrozenEncoder.load(folder, device=self.config.rae.device)
