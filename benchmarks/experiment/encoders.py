"""Which shared encoder (RAE weights) each finished cell of a results folder used, and redoing a mix.

The driver trains the shared RAE once per machine from a seeded config and caches it under a content key,
but its weights are bit-equal only on one CPU kind (:mod:`core.machine`). A suite resumed on another kind
of machine then trains its new cells on other weights under the same key, and its table would compare
methods across two encoders without saying so. :func:`encoder_mix` finds that, the driver says it in one
line, ``encoders.csv`` records it, and ``--rerun-other-encoder`` redoes the cells that used another encoder
(their folders go to ``runs/.superseded/``, never deleted).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.experiment.store import Layout, StoreError, move_cell_aside, read_json
from core.atomic import atomic_write_text

POSE_TARGETS = ("lateral_m", "heading_rad", "speed_mps")
"""What the pose probes (:mod:`benchmarks.diagnostics.encoder_quality`) predict: offset from the route's
centre line (positive left), heading relative to the route's direction of travel, and speed."""


def quality_columns(record: dict[str, Any] | None) -> dict[str, float]:
    """Flat columns of a quality record for ``encoders.csv``: ``recon_mse_<set>`` and
    ``r2_<input>_<target>_<set>`` (NaN where the record has none)."""
    out: dict[str, float] = {}
    for where in ("train", "heldout"):
        part = (record or {}).get(where) or {}
        out[f"recon_mse_{where}"] = float(part.get("reconstruction_mse", math.nan))
        for kind in ("latent", "stacked"):
            for target in POSE_TARGETS:
                out[f"r2_{kind}_{target}_{where}"] = float((part.get("probe_r2") or {}).get(kind, {}).get(target, math.nan))
    return out


QUALITY_COLUMNS = tuple(quality_columns(None))
"""The quality columns of ``encoders.csv``, in order."""


ENCODER_COLUMNS = ("cell", "rae_seed", "rae_key", "rae_sha256", "rae_cpu", *QUALITY_COLUMNS)
"""``encoders.csv``: one row per finished cell that loaded the shared RAE (references load none). ``rae_seed``
is the draw's seed (empty for cells made before cells recorded it: their suites used one draw); the quality
columns (:data:`QUALITY_COLUMNS`: reconstruction error and pose-probe R^2 on
training and held-out worlds) are empty where the run did not measure its draws (``encoder_probe_frames``)."""


def cell_encoder(layout: Layout, cell_id: str) -> tuple[dict, dict]:
    """(the ``rae`` entry, the ``cpu`` entry) of a finished cell's meta.json; empty dicts where it has none."""
    meta_path = layout.cell(cell_id) / "meta.json"
    if not meta_path.is_file():
        return {}, {}
    meta = read_json(meta_path, fix=f"rerun cell {cell_id} (move its folder out of runs/)")
    return meta.get("rae") or {}, meta.get("cpu") or {}


def cell_encoders(layout: Layout) -> pd.DataFrame:
    """One row per finished cell with an encoder (columns :data:`ENCODER_COLUMNS`), from its meta.json.

    ``rae_cpu`` is the cell's CPU model (the RAE itself was trained by the driver on the same machine).
    """
    rows = []
    for cell_id in layout.finished_cells():
        rae, cpu = cell_encoder(layout, cell_id)
        if rae.get("sha256"):
            rows.append({"cell": cell_id, "rae_seed": rae.get("seed"), "rae_key": rae.get("key"),
                         "rae_sha256": rae["sha256"], "rae_cpu": cpu.get("model"),
                         **quality_columns(rae.get("quality"))})
    return pd.DataFrame(rows, columns=list(ENCODER_COLUMNS))


def encoder_mix(encoders: pd.DataFrame) -> dict[str, list[str]]:
    """sha256 -> the cells that used it, the most used first; one entry when the folder is consistent."""
    groups = {sha: sorted(group["cell"]) for sha, group in encoders.groupby("rae_sha256")}
    return dict(sorted(groups.items(), key=lambda item: (-len(item[1]), item[0])))


def mix_message(mix: dict[str, list[str]], current_sha256: str | None = None) -> str:
    """One line when the finished cells used more than one shared RAE, or one other than this machine's
    (``current_sha256``, when the run prepared it); "" otherwise. It names each and how to redo the others."""
    others = {sha: cells for sha, cells in mix.items() if sha != current_sha256}
    if len(mix) < 2 and (current_sha256 is None or not others):
        return ""
    used = ", ".join(f"{sha[:8]}... ({len(cells)} cell(s), e.g. {cells[0]})" for sha, cells in mix.items())
    now = f", and this machine's is {current_sha256[:8]}..." if current_sha256 else ""
    return (f"[encoders] finished cells were trained on {len(mix)} shared RAE(s) of one config: {used}{now} "
            "(its weights differ across CPU kinds); --rerun-other-encoder redoes the cells of the others on this "
            "machine's RAE (their folders move to runs/.superseded/)")


# -- encoders carried with the results ------------------------------------------------------------------
CARRIED = "encoders"
"""Results-folder subfolder holding every RAE draw its cells used: ``encoders/<cache key>/`` with the cache
entry's ``model.pt``, ``config.json``, ``meta.json`` and a ``manifest.json`` (the sha256 of ``model.pt``).
The whole ``model.pt`` is carried, decoder included (7.2 MB per draw at ``standard``): its sha256 is the
identity every cell recorded, and the reconstruction error stays measurable on any machine."""
CARRIED_FILES = ("model.pt", "config.json", "meta.json")


def carried_folder(layout: Layout, key: str) -> Path:
    return layout.root / CARRIED / key


def carried_sha256(layout: Layout, key: str) -> str | None:
    """The sha256 of the carried draw ``key`` if it is whole (its model.pt matches its manifest), else None."""
    from core.cache import file_sha256

    folder = carried_folder(layout, key)
    if not (folder / "manifest.json").is_file():
        return None
    try:
        want = read_json(folder / "manifest.json")["model_sha256"]
    except (StoreError, KeyError, TypeError):
        return None
    if not all((folder / name).is_file() for name in CARRIED_FILES) or file_sha256(folder / "model.pt") != want:
        return None
    return want


def carry_encoder(layout: Layout, encoder_dir: Path) -> Path | None:
    """Copy the cached draw at ``encoder_dir`` into the results folder (once; atomic by rename), unless the
    folder's finished cells recorded other weights under its key (a folder resumed on another machine keeps
    the draw its cells used). Returns the carried folder, or None when not carried."""
    import shutil
    import tempfile

    from core.cache import file_sha256

    key = Path(encoder_dir).name
    dest = carried_folder(layout, key)
    if dest.exists():
        return dest
    sha = file_sha256(Path(encoder_dir) / "model.pt")
    encoders = cell_encoders(layout)
    if (encoders.loc[encoders["rae_key"] == key, "rae_sha256"] != sha).any():
        return None
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=dest.parent))
    for name in CARRIED_FILES:
        shutil.copyfile(Path(encoder_dir) / name, tmp / name)
    atomic_write_text(tmp / "manifest.json", f'{{"model_sha256": "{sha}"}}\n')
    try:
        tmp.rename(dest)
    except OSError:  # another run carried it first
        shutil.rmtree(tmp, ignore_errors=True)
    return dest


def install_carried(layout: Layout, key: str, cache_root: Path, say: Callable[[str], None] = print) -> bool:
    """Put the folder's carried draw ``key`` into this machine's RAE cache (``cache_root/rae/<key>``) so it is
    loaded instead of retrained; a local entry with other weights under that key is moved to
    ``rae/.other/`` (kept). True when the cache now holds the carried draw."""
    import shutil
    import tempfile
    import time

    from core.cache import file_sha256

    sha = carried_sha256(layout, key)
    if sha is None:
        return False
    target = Path(cache_root) / "rae" / key
    if (target / "model.pt").is_file() and file_sha256(target / "model.pt") == sha:
        return True
    if target.exists():
        other = target.parent / ".other" / f"{key}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
        other.parent.mkdir(parents=True, exist_ok=True)
        target.rename(other)
        say(f"[encoders] this machine's RAE {key} has other weights than the ones {layout.root} carries; "
            f"moved to {other} and using the carried draw")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key}-", dir=target.parent))
    for name in CARRIED_FILES:
        shutil.copyfile(carried_folder(layout, key) / name, tmp / name)
    try:
        tmp.rename(target)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
    say(f"[encoders] RAE {key} ({sha[:8]}...) taken from {layout.root / CARRIED}, not retrained")
    return True


def encoder_notes(encoders: pd.DataFrame, current: dict[str, str] | None = None) -> list[str]:
    """:func:`mix_message` per RAE draw (cache key): a suite with an encoder per seed uses several draws by
    design; what must not happen is one draw (key) with several weights. current: key -> this machine's
    sha256 of that draw, where the run prepared it."""
    current = current or {}
    notes = []
    for key, group in encoders.groupby("rae_key", sort=True, dropna=False):
        if note := mix_message(encoder_mix(group), current.get(key)):
            notes.append(note)
    return notes


def supersede_cell(layout: Layout, cell_id: str, sha256: str) -> Path:
    """:func:`benchmarks.experiment.store.move_cell_aside` to ``runs/.superseded/<cell>-rae-<sha8>-...`` (a cell redone on
    another encoder); call it only while holding the cell's lock."""
    return move_cell_aside(layout, cell_id, layout.superseded, tag=f"rae-{sha256[:8]}")


def write_encoders(encoders: pd.DataFrame, root: Path) -> list[Path]:
    """``encoders.csv`` under ``root`` (nothing when no cell loaded an encoder)."""
    if encoders.empty:
        return []
    path = Path(root) / "encoders.csv"
    atomic_write_text(path, encoders.to_csv(index=False))
    return [path]
