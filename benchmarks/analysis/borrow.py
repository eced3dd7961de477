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
(:attr:`Borrowed.checks`): the measured evidence that borrowing is exact. The road folder's rows include what
it borrows itself (below): such a relayed row keeps the name of the cell that ran, and its draw is checked
against the road folder's draw of that seed (which the road folder's own borrow checked it against).

The same holds between two folders of one suite whose configs differ only in keys a learner never reads: a
PPO learner (``gaifo``, ``oracle-ppo``) reads no key of SAC's (:data:`SAC_LEARNER_KEYS`), so its cells are
the same runs under ``standard`` and ``standard-v2``, which differ in SAC's entropy start. A folder's
``borrowed.json`` (written by ``python -m benchmarks.analysis.borrow TARGET --from SOURCE --only ALGOS``) names
such a source and the algorithms; :func:`with_borrowed` adds the source's rows of those algorithms' cells the
folder lacks to every table, figure and claim drawn from it (``summary.csv`` keeps the folder's own cells), after
the same checks plus: every config difference is a key none of them reads, and every cell both folders ran is
equal episode by episode (a difference is a :class:`StoreError`, not a warning).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout, StoreError, read_json
from benchmarks.experiment.suites import PPO_LEARNERS, ROAD_TRAIN, height_condition
from benchmarks.experiment.worlds import EnvsProvider, demo_rig
from core.atomic import atomic_write_text, write_json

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
    (so a field added later with its default is not a difference). The seed count is not a difference (more
    seeds extend a run, as in the config's hash): a borrow reads the seeds the borrowing folder has."""
    fa = _flat(ExperimentConfig.from_dict(a).to_dict())
    fb = _flat(ExperimentConfig.from_dict(b).to_dict())
    return sorted(k for k in set(fa) | set(fb) if k != "seeds" and fa.get(k) != fb.get(k))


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


def _experiments(target_root: Path, source_root: Path) -> tuple[dict, dict]:
    """Both folders' ``experiment.json`` records, after checking that both exist and that the worlds they share
    have the same versions (one-line :class:`StoreError` otherwise)."""
    records = []
    for root in (target_root, source_root):
        layout = Layout(Path(root))
        if not layout.experiment_json.is_file():
            raise StoreError(f"{layout.root}: no experiment.json; pass a results folder of a finished run")
        records.append(read_json(layout.experiment_json))
    versions_t, versions_s = (r.get("world_versions", {}) for r in records)
    changed = sorted(w for w in set(versions_t) & set(versions_s) if versions_t[w] != versions_s[w])
    if changed:
        raise StoreError(f"cannot borrow from {source_root}: world versions differ on {', '.join(changed)}")
    return records[0], records[1]


def borrow_rows(target_root: Path, source_root: Path, target_summary: pd.DataFrame) -> Borrowed:
    """The road suite's (``source_root``) matched / mismatched episode rows that the sweep (``target_root``,
    whose episodes are ``target_summary``) lacks, relabelled to ``height-1.2m`` / ``height-2.8m``, on the
    sweep's eval worlds; :class:`StoreError` in one line when the two folders' runs would not be the same."""
    from benchmarks.analysis.tables import read_summary

    target_root, source_root = Path(target_root), Path(source_root)
    source = Layout(source_root)
    target_exp, source_exp = _experiments(target_root, source_root)
    differ = config_differences(target_exp["config"], source_exp["config"])
    if differ:
        raise StoreError(f"cannot borrow from {source_root}: its config differs from {target_root}'s in "
                         f"{', '.join(differ[:5])}{' ...' if len(differ) > 5 else ''}; rerun those cells in the sweep")
    for condition, height in ROAD_CONDITION_HEIGHT_M.items():
        if not same_camera(condition, height):
            raise StoreError(f"cannot borrow from {source_root}: its {condition} camera is not the sweep's "
                             f"{height:.1f} m camera")

    # the road folder's own cells and those it reads from another protocol's folder (its borrowed.json,
    # checked there): a relayed row keeps the name of the cell that ran
    rows, _ = with_borrowed(source, read_summary(source, say=lambda _line: None))
    # the sweep's own seeds only: the road folder may hold more (a question decided at more seeds), which the
    # sweep has no encoder draws for and did not plan
    sweep_seeds = int(target_exp["config"]["seeds"])
    rows = rows[rows["condition"].isin(list(SWEEP_CONDITION)) & rows["world"].isin(target_exp["eval_worlds"])
                & (rows["seed"] < sweep_seeds)].copy()
    ran_here = pd.Series([f"{_label(source_root)}/{a}__{c}__seed{s}" for a, c, s in
                          zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True)], index=rows.index)
    rows["borrowed_from"] = rows["borrowed_from"].fillna(ran_here) if "borrowed_from" in rows.columns else ran_here
    rows["condition"] = rows["condition"].map(SWEEP_CONDITION)
    own = set(zip(target_summary["algorithm"], target_summary["condition"], target_summary["seed"], strict=True))
    key = list(zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True))
    both = rows[[k in own for k in key]]
    borrowed = rows[[k not in own for k in key]]

    # an algorithm none of whose cells the source's encoders.csv lists reads no encoder (the references)
    _check_draws(target_root, source_root, borrowed, whose="the sweep's", fix="rerun it in the sweep",
                skip_without_encoder=True)
    return Borrowed(borrowed.reset_index(drop=True), _checks(both, target_summary))


def _label(root: Path) -> str:
    """``<suite>/<folder>`` of a results folder ``RESULTS/<suite>/<folder>``: how a borrowed row names its source."""
    root = Path(root).resolve()
    return f"{root.parent.name}/{root.name}"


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


# -- cells of learners a config difference does not reach -------------------------------------------------
SAC_LEARNER_KEYS = frozenset(f"voila.{k}" for k in (
    "total_steps", "learning_starts", "batch_size", "buffer_size", "gamma", "learning_rate", "net_arch",
    "train_freq", "gradient_steps", "ent_coef", "checkpoint_every_steps", "max_episode_steps", "device"))
"""The ``voila.*`` keys only SAC's learner reads (VOILA, its controls, ``gaifo-sac``, the SAC oracle). A PPO
learner reads ``gaifo.*`` for its learner and discriminator and, of ``voila.*``, only ``voila.reward.*`` (the
rollout-bank check of its reward)."""
BORROW_RECORD = "borrowed.json"
"""A results folder's declaration of the source folder and algorithms :func:`with_borrowed` reads."""
BORROWED_TABLE = "borrowed.csv"


def unread_by(algorithm: str) -> frozenset[str]:
    """Config keys ``algorithm``'s cells never read: :data:`SAC_LEARNER_KEYS` for a PPO learner
    (:data:`benchmarks.experiment.suites.PPO_LEARNERS`), none for any other (the conservative answer)."""
    return SAC_LEARNER_KEYS if algorithm in PPO_LEARNERS else frozenset()


@dataclass(frozen=True)
class BorrowPlan:
    """What a folder borrows: ``source`` (absolute), ``algorithms``, and the config keys the two differ in."""

    source: Path
    algorithms: tuple[str, ...]
    differing_keys: tuple[str, ...]


def check_unread(target_root: Path, source_root: Path, algorithms: tuple[str, ...]) -> BorrowPlan:
    """Why ``algorithms``' cells of ``source_root`` are runs of ``target_root``'s experiment, or a one-line
    :class:`StoreError`: the same suite, worlds and world versions, demonstrations, and config but for keys none
    of ``algorithms`` reads (:func:`unread_by`)."""
    target, source = Layout(Path(target_root)), Layout(Path(source_root))
    mine, theirs = _experiments(target.root, source.root)
    if not algorithms:
        raise StoreError("borrow: no algorithms given; pass --only ALGO[,ALGO...] (e.g. gaifo,oracle-ppo)")
    for key in ("suite", "train_worlds", "eval_worlds"):
        if mine.get(key) != theirs.get(key):
            raise StoreError(f"cannot borrow from {source.root}: its {key.replace('_', ' ')} differs from "
                             f"{target.root}'s; borrow only from a folder of the same suite and worlds")
    demos = [{w: d.get("sha256") for w, d in (r.get("user_demos") or {}).items()} for r in (mine, theirs)]
    if demos[0] != demos[1]:
        raise StoreError(f"cannot borrow from {source.root}: it trained on other demonstrations (--demo)")
    differ = tuple(config_differences(mine["config"], theirs["config"]))
    for algorithm in algorithms:
        read = [k for k in differ if k not in unread_by(algorithm) and k != "seeds"]
        if read:
            raise StoreError(f"cannot borrow {algorithm} from {source.root}: its cells read {', '.join(read[:3])}, "
                             f"where the folders' configs differ; rerun {algorithm} in {target.root}")
    return BorrowPlan(source.root.resolve(), tuple(algorithms), differ)


def record_borrow(target_root: Path, source_root: Path, algorithms: tuple[str, ...]) -> Path:
    """Check (:func:`check_unread`) and write ``target_root/borrowed.json`` (the source as a path relative to
    the target, so the pair moves together in git)."""
    plan = check_unread(target_root, source_root, algorithms)
    path = Path(target_root) / BORROW_RECORD
    write_json(path, {"source": os.path.relpath(plan.source, Path(target_root).resolve()),
                      "algorithms": list(plan.algorithms), "differing_keys": list(plan.differing_keys),
                      "why": "these algorithms read none of the differing keys: their cells are the same runs"})
    return path


def borrow_plan(layout: Layout) -> BorrowPlan | None:
    """The folder's ``borrowed.json`` re-checked against both folders as they are now; None without one."""
    path = layout.root / BORROW_RECORD
    if not path.is_file():
        return None
    record = read_json(path, fix="delete it, or rewrite it with python -m benchmarks.analysis.borrow")
    source = (layout.root / record["source"]).resolve()
    if not source.is_dir():
        raise StoreError(f"{path} borrows from {source}, which is not there; restore it from git or delete {path}")
    return check_unread(layout.root, source, tuple(record["algorithms"]))


def with_borrowed(layout: Layout, summary: pd.DataFrame) -> tuple[pd.DataFrame, Borrowed | None]:
    """``summary`` (the folder's own episode rows) plus, per its ``borrowed.json``, the source's rows of the
    borrowed algorithms' cells it lacks, with ``borrowed_from`` (``<suite>/<folder>/<cell>``) and the normalised
    score recomputed over the merged rows. Cells both folders hold are compared episode by episode; any
    difference, or a borrowed cell on another encoder draw than the folder's cells of that seed, is a
    one-line :class:`StoreError`. Returns the rows and what was borrowed (None without ``borrowed.json``)."""
    from benchmarks.analysis.behaviour import normalised_column, normalised_score
    from benchmarks.analysis.tables import read_summary

    plan = borrow_plan(layout)
    if plan is None:
        return summary, None
    source = Layout(plan.source)
    rows = read_summary(source, say=lambda _line: None)
    rows = rows[rows["algorithm"].isin(list(plan.algorithms))].copy()
    rows["borrowed_from"] = [f"{_label(source.root)}/{a}__{c}__seed{s}" for a, c, s in
                             zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True)]
    own = set(zip(summary["algorithm"], summary["condition"], summary["seed"], strict=True))
    key = list(zip(rows["algorithm"], rows["condition"], rows["seed"], strict=True))
    both, borrowed = rows[[k in own for k in key]], rows[[k not in own for k in key]]
    checks = _checks(both, summary)
    unequal = checks[~(checks["max_abs_diff_m"] <= EXACT_M)]
    if len(unequal):
        first = unequal.iloc[0]
        raise StoreError(f"{layout.root}: cell {first['source_cell']} differs from this folder's own run of it "
                         f"(largest |Hausdorff difference| {first['max_abs_diff_m']:.3g} m over "
                         f"{first['n_episodes']} episodes), so its entry's cells are not the same runs; delete "
                         f"{layout.root / BORROW_RECORD} and rerun {first['algorithm']} here")
    # a PPO learner always reads the shared encoder, so every borrowed cell must have its draw recorded
    _check_draws(layout.root, source.root, borrowed, whose="this folder's", fix="rerun it here",
                skip_without_encoder=False)
    merged = pd.concat([summary, borrowed], ignore_index=True)
    column = normalised_column("hausdorff_m")
    if column in merged.columns:
        merged[column] = normalised_score(merged)
    return merged, Borrowed(borrowed.reset_index(drop=True), checks)


EXACT_M = 1e-9
"""Largest |Hausdorff difference| [m] between two runs of one cell that still counts as the same run."""


def _check_draws(target_root: Path, source_root: Path, borrowed: pd.DataFrame, whose: str, fix: str,
                skip_without_encoder: bool) -> None:
    """Each borrowed cell (``borrowed``: rows with ``algorithm, seed, borrowed_from``) read an encoder the source's
    ``encoders.csv`` records, and it is the draw ``whose`` cells of that seed read (one-line StoreError ending in
    ``fix``). ``skip_without_encoder``: an algorithm none of whose source cells ``encoders.csv`` lists reads no
    encoder and is not checked (the references); without it every cell must have a recorded draw."""
    target_encoders, source_encoders = _encoders(target_root), _encoders(source_root)
    target_draws, source_draws = ({int(s): set(g["rae_sha256"]) for s, g in table.groupby("rae_seed")}
                                  for table in (target_encoders, source_encoders))
    source_cells = dict(zip(source_encoders["cell"], source_encoders["rae_sha256"], strict=True))
    with_encoder = {cell.split("__", 1)[0] for cell in source_cells}
    source_label = _label(source_root)
    cells = borrowed[["algorithm", "seed", "borrowed_from"]].drop_duplicates().sort_values("borrowed_from")
    for algorithm, seed, cell in cells.itertuples(index=False):
        folder, name = cell.rsplit("/", 1)
        relayed = folder != source_label  # the source read it from a third folder, checked on its seed's draw
        if skip_without_encoder and not relayed and algorithm not in with_encoder:
            continue
        sha = (next(iter(source_draws[seed])) if relayed and len(source_draws.get(seed, ())) == 1
               else source_cells.get(name))
        if sha is None or seed not in target_draws or target_draws[seed] != {sha}:
            raise StoreError(f"cannot borrow {cell}: its encoder ({(sha or 'unrecorded')[:12]}) is not the draw "
                             f"{whose} seed-{seed} cells read; {fix}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.analysis.borrow",
        description="Let a results folder's tables, figures and claims read another folder's cells of learners "
                    "the two configs' differences do not reach (e.g. PPO cells across SAC's entropy start).")
    parser.add_argument("target", type=Path, help="the folder that borrows, e.g. results/mismatch/standard")
    parser.add_argument("--from", dest="source", type=Path, required=True,
                        help="the folder whose cells it reads, e.g. results/mismatch/standard-v2")
    parser.add_argument("--only", required=True, help="algorithms to borrow, e.g. gaifo,oracle-ppo")
    args = parser.parse_args(argv)
    from benchmarks.analysis.tables import read_summary

    algorithms = tuple(a.strip() for a in args.only.split(",") if a.strip())
    try:
        path = record_borrow(args.target, args.source, algorithms)
        layout = Layout(args.target)
        _, borrowed = with_borrowed(layout, read_summary(layout, say=lambda _line: None))
    except (StoreError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table = borrowed.table()
    atomic_write_text(args.target / BORROWED_TABLE, table.to_csv(index=False))
    print(path)
    print(args.target / BORROWED_TABLE)
    print(f"{int((table['kind'] == 'borrowed').sum())} cells borrowed, {int((table['kind'] == 'compared').sum())} "
          f"compared (largest |difference| {table['max_abs_diff_m'].max():.3g} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
