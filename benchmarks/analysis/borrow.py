"""Episode rows the height sweep's tables read from the road suite's folder, where the cells are the same runs.

The sweep films its 1.2 m and 2.8 m demonstrations from cameras equal to the road worlds' car and truck rigs
(``envs.road.sweep_rig``), so a sweep cell at those heights trains on the same demonstration, config and
encoder draw as the road suite's ``matched`` / ``mismatched`` cell of the same algorithm and seed, and meets
the same common evaluation spawns on the held-out tracks: it is the same run. So is every ``none`` cell (the
oracles and the references use no demonstration). :func:`borrow_rows` lets the
sweep's tables use the road suite's cells where the sweep has not run its own, each row naming the cell it
came from (``borrowed_from``), after checking what makes them the same run (one-line :class:`StoreError`
naming the difference otherwise):

- the two folders' experiment configs are equal, and so are the versions of every world they share;
- the source condition's rig equals the sweep rig at that height in every field but its name, on every
  training world;
- each borrowed cell's encoder (``encoders.csv``: ``rae_sha256``) is the draw the sweep's cells of that seed
  read (an algorithm none of whose cells ``encoders.csv`` lists, a reference, reads none: nothing to check).

Where both folders have a cell, nothing is borrowed and the two are compared episode by episode
(:attr:`Borrowed.checks`): the measured evidence that borrowing is exact.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout, StoreError, read_json
from benchmarks.experiment.suites import ROAD_TRAIN, height_condition
from benchmarks.experiment.worlds import EnvsProvider, demo_rig

ROAD_CONDITION_HEIGHT_M = {"matched": 1.2, "mismatched": 2.8}
"""The road suite's conditions whose demonstrator cameras the sweep films at these heights [m]."""
SWEEP_CONDITION = {**{c: height_condition(h) for c, h in ROAD_CONDITION_HEIGHT_M.items()}, "none": "none"}
"""Road suite condition -> the sweep's condition of the same runs."""
CHECK_COLUMNS = ["algorithm", "condition", "seed", "source_cell", "n_episodes", "max_abs_diff_m"]


@dataclass(frozen=True)
class Borrowed:
    """rows: the source's episode rows for the cells the sweep lacks, relabelled to the sweep's condition
    (``height-1.2m`` ...), its eval worlds only, with a ``borrowed_from`` column (``<suite>/<profile>/<cell>``).
    checks: per cell both folders have, episodes compared and the largest |Hausdorff difference| [m]
    (:data:`CHECK_COLUMNS`)."""

    rows: pd.DataFrame
    checks: pd.DataFrame

    def table(self) -> pd.DataFrame:
        """One row per cell (``borrowed.csv``): ``kind`` ``borrowed`` (read from the source; no difference to
        take) or ``compared`` (both folders have it), then :data:`CHECK_COLUMNS`."""
        cells = pd.DataFrame([{"algorithm": a, "condition": c, "seed": int(s), "source_cell": cell,
                               "n_episodes": int(len(g)), "max_abs_diff_m": float("nan")}
                              for (a, c, s, cell), g in self.rows.groupby(
                                  ["algorithm", "condition", "seed", "borrowed_from"], sort=True)],
                             columns=CHECK_COLUMNS)
        parts = [t for t in (self.checks.assign(kind="compared"), cells.assign(kind="borrowed")) if len(t)]
        return (pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=[*CHECK_COLUMNS, "kind"])
                )[["kind", *CHECK_COLUMNS]]


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in d.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def config_differences(a: dict, b: dict) -> list[str]:
    """Dotted keys where two experiment configs differ, after each is read as an :class:`ExperimentConfig`
    (so a field added later with its default is not a difference)."""
    fa = _flat(ExperimentConfig.from_dict(a).to_dict())
    fb = _flat(ExperimentConfig.from_dict(b).to_dict())
    return sorted(k for k in set(fa) | set(fb) if fa.get(k) != fb.get(k))


def same_camera(source_condition: str, height_m: float, worlds=ROAD_TRAIN) -> bool:
    """True when ``source_condition``'s demonstrator rig equals ``envs.road.sweep_rig(height_m)`` in every
    field but the name, on every world of ``worlds``."""
    from benchmarks.experiment.suites import HeightSweepProvider
    from envs.registry import get_rig

    road, sweep = EnvsProvider(), HeightSweepProvider()
    for world in worlds:
        a = get_rig(world, demo_rig(road, world, source_condition))
        b = get_rig(world, sweep.condition_rig(world, height_condition(height_m)))
        if dataclasses.replace(a, name=b.name) != b:
            return False
    return True


def _encoders(root: Path) -> pd.DataFrame:
    """The folder's ``encoders.csv`` (``cell, rae_seed, rae_sha256, ...``); empty when no cell read an encoder."""
    path = root / "encoders.csv"
    return pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["cell", "rae_seed", "rae_sha256"])


def borrow_rows(target_root: Path, source_root: Path, target_summary: pd.DataFrame) -> Borrowed:
    """The road suite's (``source_root``) matched / mismatched episode rows that the sweep (``target_root``,
    whose episodes are ``target_summary``) lacks, relabelled to ``height-1.2m`` / ``height-2.8m``, on the
    sweep's eval worlds; :class:`StoreError` in one line when the two folders' runs would not be the same."""
    from benchmarks.analysis.tables import read_summary

    target_root, source_root = Path(target_root), Path(source_root)
    target, source = Layout(target_root), Layout(source_root)
    for layout in (target, source):
        if not layout.experiment_json.is_file():
            raise StoreError(f"{layout.root}: no experiment.json; pass a results folder of a finished run")
    target_exp, source_exp = read_json(target.experiment_json), read_json(source.experiment_json)
    differ = config_differences(target_exp["config"], source_exp["config"])
    if differ:
        raise StoreError(f"cannot borrow from {source_root}: its config differs from {target_root}'s in "
                         f"{', '.join(differ[:5])}{' ...' if len(differ) > 5 else ''}; rerun those cells in the sweep")
    versions_t, versions_s = target_exp.get("world_versions", {}), source_exp.get("world_versions", {})
    changed = sorted(w for w in set(versions_t) & set(versions_s) if versions_t[w] != versions_s[w])
    if changed:
        raise StoreError(f"cannot borrow from {source_root}: world versions differ on {', '.join(changed)}")
    for condition, height in ROAD_CONDITION_HEIGHT_M.items():
        if not same_camera(condition, height):
            raise StoreError(f"cannot borrow from {source_root}: its {condition} camera is not the sweep's "
                             f"{height:.1f} m camera")

    rows = read_summary(source, say=lambda _line: None)
    rows = rows[rows["condition"].isin(list(SWEEP_CONDITION)) & rows["world"].isin(target_exp["eval_worlds"])].copy()
    label = f"{source_exp['suite']}/{source_exp['profile']}"
    rows["borrowed_from"] = [f"{label}/{a}__{c}__seed{s}" for a, c, s in
                             zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True)]
    rows["condition"] = rows["condition"].map(SWEEP_CONDITION)
    own = set(zip(target_summary["algorithm"], target_summary["condition"], target_summary["seed"], strict=True))
    key = list(zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True))
    both = rows[[k in own for k in key]]
    borrowed = rows[[k not in own for k in key]]

    target_encoders, source_encoders = _encoders(target_root), _encoders(source_root)
    target_draws = {int(s): set(g["rae_sha256"]) for s, g in target_encoders.groupby("rae_seed")}
    source_cells = dict(zip(source_encoders["cell"], source_encoders["rae_sha256"], strict=True))
    # an algorithm none of whose cells the source's encoders.csv lists reads no encoder (the references)
    with_encoder = {cell.split("__", 1)[0] for cell in source_cells}
    cells = borrowed[["algorithm", "seed", "borrowed_from"]].drop_duplicates().sort_values("borrowed_from")
    for algorithm, seed, cell in cells.itertuples(index=False):
        if algorithm not in with_encoder:
            continue
        sha = source_cells.get(cell.rsplit("/", 1)[1])
        if sha is None or seed not in target_draws or target_draws[seed] != {sha}:
            raise StoreError(f"cannot borrow {cell}: its encoder ({(sha or 'unrecorded')[:12]}) is not the draw the "
                             f"sweep's seed-{seed} cells read; rerun it in the sweep")
    return Borrowed(borrowed.reset_index(drop=True), _checks(both, target_summary))


def _checks(both: pd.DataFrame, target_summary: pd.DataFrame) -> pd.DataFrame:
    """Per cell both folders have: the episodes matched on (world, episode) and the largest |difference|."""
    out = []
    index = ["world", "episode"]
    for (algorithm, condition, seed), source in both.groupby(["algorithm", "condition", "seed"], sort=True):
        mine = target_summary[(target_summary["algorithm"] == algorithm) & (target_summary["condition"] == condition)
                              & (target_summary["seed"] == seed)]
        joined = source.set_index(index)["hausdorff_m"].to_frame("source").join(
            mine.set_index(index)["hausdorff_m"].to_frame("own"), how="inner")
        diff = np.abs(joined["source"].to_numpy(np.float64) - joined["own"].to_numpy(np.float64))
        out.append({"algorithm": algorithm, "condition": condition, "seed": int(seed),
                    "source_cell": source["borrowed_from"].iloc[0], "n_episodes": int(len(joined)),
                    "max_abs_diff_m": float(diff.max()) if len(diff) else float("nan")})
    return pd.DataFrame(out, columns=CHECK_COLUMNS)
