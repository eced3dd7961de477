"""``python -m benchmarks.diagnostics.heights DIR``: the camera-height sweep's reward diagnostics and figure.

    python -m benchmarks.run --suite height-sweep --profile standard --seeds 3 --workers 2
    python -m benchmarks.diagnostics.heights results/height-sweep/standard            # diagnostics + figure
    python -m benchmarks.diagnostics.heights results/height-sweep/standard --no-diagnostics   # figure from saved ones
    python -m benchmarks.diagnostics.heights results/height-sweep/standard --profile standard  # before the run: reward only
    python -m benchmarks.diagnostics.heights results/height-sweep/standard --no-diagnostics \
        --borrow results/mismatch/standard      # the road suite's cells stand for the 1.2 / 2.8 m ones not run

For every height of :data:`benchmarks.experiment.suites.HEIGHT_SWEEP_M` and every training world, VOILA's reward is
diagnosed (``algorithms.voila.diagnose.diagnose_world``: retrieval, tracking, alive margin, ...) with
the demonstration the suite trains on (the run's ``experiment.json``: reward config, demo resolution,
frames per step, run-up, seed) recorded from ``envs.road.sweep_rig(height)`` and the imitator's car
camera; each result is saved as ``DIR/diagnostics/<condition>__<world>.json`` (computed once, reused) and
all of them in ``DIR/diagnostics.csv``. Then ``DIR/height_sweep.csv`` (held-out Hausdorff per learner and
height, seed-level 95% intervals), ``DIR/height_differences.{csv,md}`` (each learner minus each control and
reference per height, with its interval and verdict: :func:`height_differences`), ``DIR/height_gap_effects.{csv,md}``
(each learner and control at each height minus itself at 1.2 m, paired by seed: :func:`height_gap_effects`) and
``DIR/figures/height_sweep.png``
(:func:`benchmarks.analysis.figures.height_sweep`), over the folder's own cells, those its ``borrowed.json``
names and, with ``--borrow``, the road suite's 1.2 / 2.8 m and ``none`` cells it lacks
(``DIR/borrowed_from_road.{csv,md}``). A folder with no sweep run yet (no experiment.json) and
``--profile``: the reward diagnostics alone, with that profile's config, and
``DIR/figures/reward_by_height.png`` (:func:`benchmarks.analysis.figures.reward_by_height`): the reward measured before
anything is trained on it; the suite reuses them (same reward and demo settings in every profile but smoke).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.analysis.differences import BETTER, WORSE, learner_differences
from benchmarks.analysis.metrics import summarise
from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout, StoreError, read_json
from benchmarks.experiment.suites import HEIGHT_SWEEP_M, ROAD_TRAIN, condition_height_m, height_condition
from benchmarks.experiment.world_versions import LEGACY_WORLDS_CODE, world_version
from core.atomic import atomic_write_text, write_json

ROAD_BORROWED_TABLE, ROAD_BORROWED_NOTE = "borrowed_from_road.csv", "borrowed_from_road.md"
"""What ``--borrow`` read from the road suite's folder and how the cells both hold compare (one row per cell; the
same in words). ``borrowed.csv`` is the other borrow's: cells of learners another protocol's sweep ran."""
IMITATOR_HEIGHT_M = 1.2
"""The car camera's height [m]: the sweep's gap is measured from it."""
DIAGNOSTIC_COLUMNS = ("retrieval_accuracy", "tracking_accuracy", "alive_margin", "first_frame_within",
                      "reward_on_path", "reward_offset", "reward_rotated", "reward_beats_offset", "density_on",
                      "density_unrelated", "lost_on_path")


def sweep_rig_text(height_m: float) -> str:
    """The ``diagnose --demo-rig`` form of ``envs.road.sweep_rig(height_m)`` (height, pitch, fov)."""
    from envs.road import sweep_rig

    rig = sweep_rig(height_m)
    return f"height={rig.height_m},pitch={rig.pitch_deg},fov={rig.fov_deg}"


def diagnose_height(world_id: str, height_m: float, config: ExperimentConfig, progress: bool = False) -> dict[str, Any]:
    """VOILA's reward diagnostics for the demo from ``height_m`` and the car camera on ``world_id``."""
    from algorithms.voila.diagnose import diagnose_world

    result = diagnose_world(world_id, sweep_rig_text(height_m), "car", config.voila.reward,
                            seed=config.demo.seed, demo_resolution_px=config.demo.resolution_px,
                            progress=progress, frames_per_step=config.demo.frames_per_step,
                            run_up_m=config.demo.run_up_m)
    result.pop("_series", None)
    result.update(condition=height_condition(height_m), height_m=float(height_m),
                  height_gap_m=round(float(height_m) - IMITATOR_HEIGHT_M, 6))
    return result


def saved_world_version(saved: dict[str, Any]) -> int | None:
    """The world version a saved diagnosis was made on: its ``world_version``, or for one saved before
    versions were declared, the version its ``worlds_code`` hash maps to; None when neither says."""
    if "world_version" in saved:
        return int(saved["world_version"])
    return LEGACY_WORLDS_CODE.get(saved.get("worlds_code"))


def run_diagnostics(root: Path, config: ExperimentConfig, heights: Sequence[float] = HEIGHT_SWEEP_M,
                    worlds: Sequence[str] = ROAD_TRAIN, progress: bool = True, say=print) -> pd.DataFrame:
    """Diagnose every (height, world) not yet saved under ``root/diagnostics/`` on the world's declared
    version (its id's ``-vN``: a diagnosis saved on another version, e.g. the road under a former spawn law,
    is diagnosed again; an edit of the envs code that changes no world reuses it); returns all as a frame."""
    from envs.demos import code_version

    folder = Path(root) / "diagnostics"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for height in heights:
        for world in worlds:
            path = folder / f"{height_condition(height)}__{world.replace('/', '_')}.json"
            saved = read_json(path, fix="delete it to diagnose again") if path.is_file() else None
            version = world_version(world)
            if saved is None or saved_world_version(saved) != version:
                why = "" if saved is None else f" again (saved on world version {saved_world_version(saved)})"
                say(f"diagnosing {world} from a {height:.1f} m camera{why}")
                saved = {**diagnose_height(world, height, config, progress=progress), "world_version": version,
                         "worlds_code": code_version()}  # the hash for the record only
                write_json(path, saved)
            rows.append(saved)
    table = pd.DataFrame(rows)
    atomic_write_text(Path(root) / "diagnostics.csv", table.to_csv(index=False))
    return table


def load_diagnostics(root: Path) -> pd.DataFrame:
    """Every saved diagnostics JSON under ``root/diagnostics/`` as a frame (empty if none)."""
    paths = sorted((Path(root) / "diagnostics").glob("*.json"))
    return pd.DataFrame([read_json(p, fix="delete it to diagnose again") for p in paths])


def diagnostics_by_height(table: pd.DataFrame) -> pd.DataFrame:
    """Mean over the training worlds per height: ``height_m, height_gap_m`` + :data:`DIAGNOSTIC_COLUMNS`."""
    present = [c for c in DIAGNOSTIC_COLUMNS if c in table.columns]
    return table.groupby(["height_m", "height_gap_m"], as_index=False)[present].mean()


def height_scores(summary: pd.DataFrame, split: str = "heldout", seed: int = 0) -> pd.DataFrame:
    """Per (algorithm, condition) of the sweep: seed-level mean Hausdorff on ``split`` worlds with its 95%
    bootstrap interval (:func:`benchmarks.analysis.metrics.summarise`), plus ``height_m`` / ``height_gap_m`` (NaN for
    references, whose condition is ``none``)."""
    rows = summary[summary["split"] == split]
    if rows.empty:
        raise ValueError(f"height_scores: no rows on split {split!r} (have {sorted(set(summary['split']))})")
    table = summarise(rows, ["algorithm", "condition"], seed=seed)
    table["height_m"] = [condition_height_m(c) for c in table["condition"]]
    table["height_gap_m"] = table["height_m"] - IMITATOR_HEIGHT_M
    return table


SWEEP_LEARNERS = ("voila", "gaifo", "gaifo-sac")
SWEEP_COMPARISONS = ("gaifo", "gaifo-sac", "survival", "voila-shuffled", "straight", "random")
"""What each learner is judged against at every height: VOILA against both GAIfO entries (the paper's
comparison, same height's demonstration), the controls (same height's demonstration) and the references
(condition ``none``, the same cells at every height). A learner is never compared with itself."""
GAP_LEARNERS = ("voila", "gaifo", "gaifo-sac", "survival", "voila-shuffled")
"""Entries whose change with the camera-height gap :func:`height_gap_effects` measures (the controls too: a
learner that degrades with the gap no more than its shuffled control does has not lost what it imitated)."""


def height_differences(summary: pd.DataFrame, split: str = "heldout", seed: int = 0) -> pd.DataFrame:
    """Per height, learner (:data:`SWEEP_LEARNERS`) and comparison (:data:`SWEEP_COMPARISONS`): the learner's
    mean Hausdorff on ``split`` minus the comparison's, with its 95% seed-bootstrap interval (paired by seed
    where both share seeds) and verdict, the unpaired interval and the power figures beside it
    (:func:`benchmarks.analysis.differences.learner_differences`), sorted by height, learner, comparison. Columns
    ``height_m, height_gap_m, learner, against, diff_m, ci_low_m, ci_high_m, verdict, paired,
    unpaired_ci_low_m, unpaired_ci_high_m, unpaired_verdict, mdd_m, seeds_needed``."""
    table = learner_differences(summary, SWEEP_LEARNERS, SWEEP_COMPARISONS, [split], seed=seed)
    heights = {height_condition(h): h for h in HEIGHT_SWEEP_M}
    table = table[table["condition"].isin(list(heights)) & (table["learner"] != table["against"])].copy()
    table["height_m"] = table["condition"].map(heights)
    table["height_gap_m"] = (table["height_m"] - IMITATOR_HEIGHT_M).round(6)
    order = {"learner": {name: i for i, name in enumerate(SWEEP_LEARNERS)},
             "against": {name: i for i, name in enumerate(SWEEP_COMPARISONS)}}
    table = table.sort_values(["height_m", "learner", "against"],
                              key=lambda col: col.map(order[col.name]) if col.name in order else col)
    return table[["height_m", "height_gap_m", "learner", "against", "diff_m", "ci_low_m", "ci_high_m",
                  "verdict", "paired", "unpaired_ci_low_m", "unpaired_ci_high_m", "unpaired_verdict", "mdd_m",
                  "seeds_needed"]].reset_index(drop=True)


GAP_COLUMNS = ["learner", "height_m", "height_gap_m", "diff_m", "ci_low_m", "ci_high_m", "n_seeds", "verdict",
               "paired", "mdd_m", "seeds_needed"]


def height_gap_effects(summary: pd.DataFrame, split: str = "heldout", seed: int = 0) -> pd.DataFrame:
    """What the height gap costs each entry of :data:`GAP_LEARNERS`: its mean Hausdorff on ``split`` from the
    demonstration at each height above the imitator's minus its own from the 1.2 m one, with the 95% interval
    paired by seed (seed s of every height trains on the same encoder draw and meets the same evaluation
    spawns) and its verdict, as :func:`benchmarks.analysis.differences.difference_row` gives them (*worse*: the
    gap lengthens the distance). Columns :data:`GAP_COLUMNS`; entries without a 1.2 m cell are left out."""
    from benchmarks.analysis.differences import difference_row
    from benchmarks.analysis.metrics import compare, seed_scores

    rows = summary[summary["split"] == split]
    base_condition = height_condition(IMITATOR_HEIGHT_M)
    out = []
    for learner in GAP_LEARNERS:
        mine = rows[rows["algorithm"] == learner]
        base = mine[mine["condition"] == base_condition]
        if base.empty:
            continue
        base_scores = seed_scores(base, "hausdorff_m")
        for height in HEIGHT_SWEEP_M:
            other = mine[mine["condition"] == height_condition(height)]
            if height == IMITATOR_HEIGHT_M or other.empty:
                continue
            difference = compare(seed_scores(other, "hausdorff_m"), base_scores, seed=seed)
            out.append({"learner": learner, "height_m": height, "height_gap_m": round(height - IMITATOR_HEIGHT_M, 6),
                        **difference_row(difference)})
    return pd.DataFrame(out, columns=GAP_COLUMNS)  # difference_row's unpaired columns are left out


def interval_text(row) -> str:
    """``diff [low, high]`` in metres with signs, bold where the verdict is decided either way."""
    text = f"{row.diff_m:+.1f} [{row.ci_low_m:+.1f}, {row.ci_high_m:+.1f}]"
    return f"**{text}**" if row.verdict in (BETTER, WORSE) else text


def gap_effects_markdown(effects: pd.DataFrame) -> str:
    """One row per entry, one column per height above 1.2 m: ``diff [low, high] (n)`` in metres (positive: the
    gap lengthens the distance), bold where the interval excludes 0."""
    heights = [h for h in HEIGHT_SWEEP_M if h != IMITATOR_HEIGHT_M]
    lines = ["| entry | " + " | ".join(f"{h:.1f} m - 1.2 m" for h in heights) + " |",
             "| --- | " + " | ".join("---" for _ in heights) + " |"]
    for learner in [g for g in GAP_LEARNERS if g in set(effects["learner"])]:
        texts = {}
        for r in effects[effects["learner"] == learner].itertuples():
            texts[r.height_m] = f"{interval_text(r)} ({r.n_seeds})"
        lines.append(f"| {learner} | " + " | ".join(texts.get(h, "") for h in heights) + " |")
    return "\n".join(lines) + "\n"


def differences_markdown(differences: pd.DataFrame) -> str:
    """One row per (height, learner), one column per comparison: ``diff [low, high]`` in metres, bold where it
    is decided (negative: the learner is closer to the expert path; positive: further)."""
    frame = differences.assign(text=differences.apply(interval_text, axis=1) if len(differences) else [])
    against = [a for a in SWEEP_COMPARISONS if a in set(frame["against"])]
    lines = ["| height [m] | learner | " + " | ".join(f"- {a} [m]" for a in against) + " |",
             "| --- | --- | " + " | ".join("---" for _ in against) + " |"]
    for (height, learner), group in frame.groupby(["height_m", "learner"], sort=False):  # height_differences' order
        texts = dict(zip(group["against"], group["text"], strict=True))
        lines.append(f"| {height:.1f} | {learner} | " + " | ".join(texts.get(a, "") for a in against) + " |")
    return "\n".join(lines) + "\n"


def borrowed_markdown(borrowed, source: Path) -> str:
    """What the sweep's tables read from the road suite (``borrowed_from_road.csv``'s reading): the cells borrowed per
    entry, and the cells both folders have with the largest per-episode difference."""
    lines = [f"# Cells read from {source}", "",
             "The sweep's 1.2 m and 2.8 m cameras are the road suite's car and truck rigs, so those cells, and the "
             "oracles and references (no demonstration), are the same runs (same config, demonstration and "
             "encoder draw; checked by `benchmarks.analysis.borrow`). "
             "Where the sweep has no cell of its own, its tables use the road suite's on the same held-out "
             "tracks; where it has one, the two are compared episode by episode.", "",
             "| entry | condition | seeds borrowed | cells | of them run in |", "| --- | --- | --- | --- | --- |"]
    for (algorithm, condition), group in borrowed.rows.groupby(["algorithm", "condition"], sort=True):
        seeds = ", ".join(str(s) for s in sorted(set(group["seed"])))
        # a cell the road folder itself read from another protocol's folder names the folder that ran it
        folders = group["borrowed_from"].drop_duplicates().str.rsplit("/", n=1).str[0]
        ran_in = ", ".join(f"{folder} ({n})" for folder, n in sorted(folders.value_counts().items()))
        lines.append(f"| {algorithm} | {condition} | {seeds} | {group['borrowed_from'].nunique()} | {ran_in} |")
    checks = borrowed.checks
    compared = (f"Compared where both have the cell: {len(checks)} cells, {int(checks['n_episodes'].sum())} episodes, "
                f"largest |Hausdorff difference| {checks['max_abs_diff_m'].max():.1e} m." if len(checks)
                else "No cell is in both folders.")
    return "\n".join([*lines, "", compared, ""])


def draw_height_report(root: Path, diagnose: bool = True, progress: bool = True, say=print,
                       borrow: Path | None = None) -> list[Path]:
    """Diagnostics (unless ``diagnose`` is False), ``height_sweep.csv`` and ``figures/height_sweep.png``.
    borrow: the road suite's folder to read the 1.2 m / 2.8 m and ``none`` cells the sweep lacks from
    (:func:`benchmarks.analysis.borrow.borrow_rows`; ``borrowed.{csv,md}`` say which, and how the cells both
    have compare)."""
    from benchmarks.analysis.figures import height_sweep, save_figure
    from benchmarks.analysis.tables import collect_summary, read_summary

    root = Path(root)
    layout = Layout(root)
    if not layout.experiment_json.is_file():
        raise StoreError(f"{root}: no experiment.json; run python -m benchmarks.run --suite height-sweep first")
    config = ExperimentConfig.from_dict(read_json(layout.experiment_json)["config"])
    summary = collect_summary(layout) if layout.finished_cells() else (
        read_summary(layout) if layout.summary_csv.is_file() else pd.DataFrame())
    if summary.empty:
        raise StoreError(f"{root}: no finished cells and no summary.csv; run the suite first")
    from benchmarks.analysis.borrow import borrow_rows, with_borrowed

    written = []
    # the cells this folder's borrowed.json reads from the sweep of another protocol (the suite report writes
    # their table, borrowed.csv), then those it lacks from the road suite's folder
    summary, _ = with_borrowed(layout, summary)
    summary["borrowed_from"] = summary["borrowed_from"].fillna("") if "borrowed_from" in summary else ""
    if borrow is not None:
        borrowed = borrow_rows(root, Path(borrow), summary)
        summary = pd.concat([summary, borrowed.rows], ignore_index=True)
        atomic_write_text(root / ROAD_BORROWED_TABLE, borrowed.table().to_csv(index=False))
        atomic_write_text(root / ROAD_BORROWED_NOTE, borrowed_markdown(borrowed, Path(borrow)))
        apart = borrowed.checks[borrowed.checks["max_abs_diff_m"] > 1e-9]
        if len(apart):  # same inputs, other arithmetic (another CPU kind): the borrowed cells are other draws
            say(f"note: {len(apart)} cell(s) in both folders differ (up to {apart['max_abs_diff_m'].max():.3g} m); "
                f"{ROAD_BORROWED_TABLE} lists them")
        written += [root / ROAD_BORROWED_TABLE, root / ROAD_BORROWED_NOTE]
    diagnostics = run_diagnostics(root, config, progress=progress, say=say) if diagnose else load_diagnostics(root)
    if diagnostics.empty:
        raise StoreError(f"{root}: no diagnostics under {root / 'diagnostics'}; run without --no-diagnostics")
    scores = height_scores(summary)
    # how many of each row's cells another folder ran
    counts = (summary[summary["borrowed_from"] != ""].groupby(["algorithm", "condition"])["borrowed_from"]
              .nunique().rename("borrowed_cells"))
    scores = scores.join(counts, on=["algorithm", "condition"]).fillna({"borrowed_cells": 0})
    scores["borrowed_cells"] = scores["borrowed_cells"].astype(int)
    atomic_write_text(root / "height_sweep.csv", scores.to_csv(index=False))
    differences = height_differences(summary)
    atomic_write_text(root / "height_differences.csv", differences.to_csv(index=False))
    atomic_write_text(root / "height_differences.md", differences_markdown(differences))
    effects = height_gap_effects(summary)
    atomic_write_text(root / "height_gap_effects.csv", effects.to_csv(index=False))
    atomic_write_text(root / "height_gap_effects.md", gap_effects_markdown(effects))
    figure = save_figure(height_sweep(scores, diagnostics_by_height(diagnostics)), root / "figures" / "height_sweep.png")
    return written + [root / "diagnostics.csv", root / "height_sweep.csv", root / "height_differences.csv",
                      root / "height_differences.md", root / "height_gap_effects.csv", root / "height_gap_effects.md",
                      figure]


def diagnose_only(root: Path, profile: str, progress: bool = True, say=print) -> list[Path]:
    """Reward diagnostics per height with ``profile``'s config, before any sweep run: diagnostics.csv and
    figures/reward_by_height.png under ``root``."""
    from benchmarks.analysis.figures import reward_by_height, save_figure
    from benchmarks.experiment.profiles import resolve_config

    diagnostics = run_diagnostics(Path(root), resolve_config(profile), progress=progress, say=say)
    figure = save_figure(reward_by_height(diagnostics_by_height(diagnostics)), Path(root) / "figures" / "reward_by_height.png")
    return [Path(root) / "diagnostics.csv", figure]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.diagnostics.heights", description=__doc__.split("\n\n")[0])
    parser.add_argument("dir", type=Path, help="the sweep's results folder, e.g. results/height-sweep/standard")
    parser.add_argument("--no-diagnostics", action="store_true", help="draw from saved diagnostics only")
    parser.add_argument("--profile", default=None,
                        help="for a folder with no sweep run yet: diagnose the reward with this profile's config")
    parser.add_argument("--borrow", type=Path, default=None, metavar="ROAD_DIR",
                        help="the road suite's folder (e.g. results/mismatch/standard): its matched / mismatched "
                             "and none cells stand for the sweep's 1.2 m / 2.8 m and none cells it has not run "
                             "(checked to be the same runs)")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    before_run = args.profile is not None and not Layout(args.dir).experiment_json.is_file()
    if not args.dir.is_dir() and not before_run:
        print(f"error: {args.dir} is not a results folder; pass RESULTS/height-sweep/<profile> "
              "(or add --profile P to diagnose the reward before the sweep runs)", file=sys.stderr)
        return 2
    try:
        if before_run:
            written = diagnose_only(args.dir, args.profile, progress=not args.quiet)
        else:
            if args.borrow is not None and not args.borrow.is_dir():
                print(f"error: --borrow {args.borrow} is not a results folder; pass RESULTS/mismatch/<profile>",
                      file=sys.stderr)
                return 2
            written = draw_height_report(args.dir, diagnose=not args.no_diagnostics, progress=not args.quiet,
                                         borrow=args.borrow)
    except (StoreError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print("\n".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
