"""Where cached artefacts (RAE weights, demonstrations) live: ``$VOILA_CACHE`` or ``~/.cache/voila-bench``."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache root: ``cache_dir`` if given, else ``$VOILA_CACHE``, else ``~/.cache/voila-bench``."""
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get("VOILA_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "voila-bench"  # an empty VOILA_CACHE counts as unset


def content_key(payload: Any, *blobs: bytes, length: int = 16) -> str:
    """A short hex key over a JSON-able ``payload`` plus raw ``blobs`` (e.g. frame bytes)."""
    digest = hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode())
    for blob in blobs:
        digest.update(blob)
    return digest.hexdigest()[:length]


def file_sha256(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks (videos and weights are never held whole)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
