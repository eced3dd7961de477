"""What a training run wrote, by sha256: a run resumes only from files it recorded writing.

A run folder in progress (a cell's ``.partial/`` staging, a trainer's ``--out``) holds checkpoints and a
final model that a rerun resumes from. Without a record, any file placed there (copied from another run,
left by an older version, edited) would be taken as this run's training. :class:`WrittenFiles` keeps
``written.json`` in the run folder: relative path -> sha256 of every checkpoint and policy file the
trainer wrote, added after the file is complete and removed when the trainer deletes it. A file that is
not in it, or whose bytes differ, is not resumed from (the trainer sets it aside and trains again from
the newest file it can trust, or from scratch: the same numbers, later).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from pathlib import Path

from core.atomic import atomic_write_text
from core.cache import file_sha256

LEDGER = "written.json"


class WrittenFiles:
    """The ledger of one run folder ``run_dir`` (``run_dir/written.json``)."""

    def __init__(self, run_dir: str | os.PathLike):
        self.root = Path(run_dir)
        self.path = self.root / LEDGER

    def _read(self) -> dict[str, str]:
        try:
            data = json.loads(self.path.read_text())
        except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
            return {}  # none yet, or damaged: nothing is trusted (a rerun trains again)
        return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}

    def _rel(self, path: str | os.PathLike) -> str:
        return Path(path).resolve().relative_to(self.root.resolve()).as_posix()

    def add(self, paths: Iterable[str | os.PathLike]) -> None:
        """Record ``paths`` (complete files under the run folder) as written by this run."""
        entries = self._read()
        for path in paths:
            entries[self._rel(path)] = file_sha256(path)
        atomic_write_text(self.path, json.dumps(entries, indent=1, sort_keys=True))

    def remove(self, paths: Iterable[str | os.PathLike]) -> None:
        entries = self._read()
        for path in paths:
            entries.pop(self._rel(path), None)
        atomic_write_text(self.path, json.dumps(entries, indent=1, sort_keys=True))

    def untrusted(self, paths: Iterable[str | os.PathLike]) -> list[Path]:
        """The ``paths`` that exist but were not written by this run as they are now."""
        entries = self._read()
        out = []
        for path in (Path(p) for p in paths):
            if path.is_file() and entries.get(self._rel(path)) != file_sha256(path):
                out.append(path)
        return out

    def set_aside(self, paths: Iterable[str | os.PathLike]) -> list[Path]:
        """Move ``paths`` to ``run_dir/.unverified/<UTC time>/`` (kept, never deleted); returns the new paths."""
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        moved = []
        for path in (Path(p) for p in paths):
            if not path.exists():
                continue
            dest = self.root / ".unverified" / stamp / self._rel(path)
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, dest)
            moved.append(dest)
        return moved
