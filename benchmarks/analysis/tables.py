"""Summary and tables: ``summary.csv`` from the finished cells, ``tables.{csv,md,tex}`` from the summary.

The tidy table has one row per (algorithm, condition, world) plus, per (algorithm, condition), one row per
split (``world = "all <split>"``) and one aggregate row (``world = split = "all"``): mean Hausdorff
distance [m] and its interquartile mean (IQM), each with a 95% bootstrap interval over seeds: every seed
is first scored by its mean over its episodes on a world (:mod:`benchmarks.analysis.metrics`), and split rows are
stratified over their worlds. ``n_seeds`` and ``n_episodes`` say how much data each row rests on.

The summary also carries what each episode did (:mod:`benchmarks.analysis.behaviour`, from the cells' stored
trajectories, so a redraw adds them to committed folders without training): ``progress_m``, ``completed``,
``parked``, ``cross_track_m``, ``ndtw`` and ``normalised_hausdorff``; ``behaviour.{csv,md}`` tables them
per entry and split with the same seed-bootstrap intervals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.behaviour import (
    BEHAVIOUR_COLUMNS,
    MIN_ORACLE_GAIN_SHARE,
    PARKED_PATH_M,
    PARKED_WINDOW_STEPS,
    behaviour_frame,
    has_entry,
    normalised_column,
    normalised_score,
    unscored_worlds,
)
from benchmarks.analysis.metrics import SUMMARY_COLUMNS, summarise
from benchmarks.experiment.store import EPISODE_COLUMNS, Layout, StoreError, verify_cell
from core.atomic import atomic_write_text

TABLE_COLUMNS = ("algorithm", "condition", "world", "split", *SUMMARY_COLUMNS)


def collect_summary(layout: Layout) -> pd.DataFrame:
    """Concatenate ``runs/*/episodes.csv`` of every finished cell (one row per cell x world x episode), with
    the behaviour columns (:func:`with_behaviour`) after the episode columns.

    Every cell is verified first (:func:`benchmarks.experiment.store.verify_cell`): a damaged one raises
    :class:`StoreError` naming it, so a summary never silently loses or mangles rows.
    """
    cells = layout.finished_cells()
    bad = [(c, check.problem) for c in cells if not (check := verify_cell(layout.cell(c))).ok]
    if bad:
        more = f" (and {len(bad) - 1} more cell(s))" if len(bad) > 1 else ""
        raise StoreError(f"cell {bad[0][0]} is damaged: {bad[0][1]}{more}; rerun python -m benchmarks.run with "
                         "the same options: it moves damaged cells to runs/.corrupt/ and redoes them")
    frames = [pd.read_csv(layout.cell(c) / "episodes.csv").assign(_cell=c) for c in cells]
    if not frames:
        return pd.DataFrame(columns=list(EPISODE_COLUMNS))
    summary = pd.concat(frames, ignore_index=True)
    summary = summary.sort_values(["algorithm", "condition", "seed", "world", "episode"], kind="stable",
                                  ignore_index=True)
    return with_behaviour(summary, layout).drop(columns="_cell")


# -- summary.csv on disk: written with a record of itself, read only when it matches ------------------
SUMMARY_RECORD = "summary.json"
"""Beside ``summary.csv``: its sha256, row count and columns, written after it. A summary that does not match
its record (truncated mid-row, edited, cut columns) is rebuilt from the verified cells, or refused."""
SUMMARY_KEY_COLUMNS = ("algorithm", "condition", "world", "split", "seed", "hausdorff_m")
"""What the claims and tables read from every row."""


def write_summary(layout: Layout, summary: pd.DataFrame) -> list[Path]:
    """``summary.csv`` and then its record ``summary.json``; returns both paths."""
    import hashlib
    import json

    text = summary.to_csv(index=False)
    atomic_write_text(layout.summary_csv, text)
    record = {"sha256": hashlib.sha256(text.encode()).hexdigest(), "rows": int(len(summary)),
              "columns": [str(c) for c in summary.columns]}
    path = layout.root / SUMMARY_RECORD
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")
    return [layout.summary_csv, path]


def summary_problem(layout: Layout) -> str:
    """Why ``summary.csv`` cannot be read as it is ("" if it can): missing, not matching its record, or (no
    record: a folder from before records) not a whole table of episode rows."""
    import hashlib
    import json

    path = layout.summary_csv
    if not path.is_file():
        return "summary.csv is missing"
    record_path = layout.root / SUMMARY_RECORD
    if record_path.is_file():
        try:
            record = json.loads(record_path.read_text())
            want = str(record["sha256"])
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError):
            return f"{SUMMARY_RECORD} is damaged"
        if hashlib.sha256(path.read_bytes()).hexdigest() != want:
            return f"summary.csv does not match the sha256 in {SUMMARY_RECORD} (truncated or edited)"
        return ""
    import csv

    try:
        text = path.read_text()
        rows = list(csv.reader(text.splitlines()))
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, csv.Error) as err:
        return f"summary.csv does not parse ({str(err).splitlines()[0][:120]})"
    missing = [c for c in SUMMARY_KEY_COLUMNS if c not in table.columns]
    if missing:
        return f"summary.csv lacks the columns {', '.join(missing)}"
    short = sum(len(r) != len(rows[0]) for r in rows[1:])
    if table.empty or short or not text.endswith("\n") or table[list(SUMMARY_KEY_COLUMNS)].isna().any().any():
        return "summary.csv has no rows or a row cut short"
    return ""


def read_summary(layout: Layout, say=print) -> pd.DataFrame:
    """The folder's episode rows: ``summary.csv`` when it is whole; rebuilt from the verified cells (and
    rewritten, one line through ``say``) when it is not and ``runs/`` holds cells; else :class:`StoreError`
    in one line naming the problem and the fix."""
    problem = summary_problem(layout)
    if not problem:
        return pd.read_csv(layout.summary_csv)
    if layout.finished_cells():
        summary = collect_summary(layout)
        write_summary(layout, summary)
        say(f"{layout.root}: {problem}; rebuilt it from the {len(layout.finished_cells())} verified cells")
        return summary
    raise StoreError(f"{layout.root}: {problem}, and there are no cells under {layout.runs} to rebuild it from; "
                     "restore it from git (git checkout -- <folder>/summary.csv) or rerun the suite")


def expert_key(world_id: str) -> str:
    """The ``experts.npz`` key of a world: ``voila/Road-01-v0`` -> ``voila__Road-01-v0``."""
    return world_id.replace("/", "__")


def load_arrays(path: Path, fix: str) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` (never unpickled); a truncated or corrupt file is a one-line
    :class:`StoreError` naming it and ``fix``."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        raise StoreError(f"{path} is truncated or corrupt (or holds pickled objects); {fix}") from None


def _expert_paths(layout: Layout) -> dict[str, np.ndarray]:
    """World id -> the expert's path [M, 2] from the folder's ``experts.npz`` (none when it has none)."""
    path = layout.root / "experts.npz"
    if not path.is_file():
        return {}
    arrays = load_arrays(path, "rerun python -m benchmarks.run with the same options (it rewrites it)")
    return {key.replace("__", "/", 1): xy for key, xy in arrays.items()}


def _stored_paths(summary: pd.DataFrame, layout: Layout) -> list[np.ndarray | None]:
    """Per summary row (its ``_cell`` and ``trajectory_key``), the stored path [T, 2], or None."""
    paths, by_cell = [], {}
    for cell, key in zip(summary["_cell"], summary["trajectory_key"], strict=True):
        if cell not in by_cell:
            npz = layout.cell(cell) / "trajectories.npz"
            by_cell[cell] = load_arrays(npz, f"rerun cell {cell} (move its folder out of runs/)") \
                if npz.is_file() else {}
        paths.append(by_cell[cell].get(str(key)))
    return paths


def _limits_or_empty(summary: pd.DataFrame, layout: Layout) -> dict[str, int]:
    """:func:`time_limits` of the folder's worlds with its ``eval.max_steps``; empty when a world is not
    registered (the tests' stand-ins: no time limit known, no parked flag)."""
    from benchmarks.experiment.store import read_json
    from envs.registry import UnknownWorldError

    record = read_json(layout.experiment_json) if layout.experiment_json.is_file() else {}
    try:
        return time_limits(summary, int(record.get("config", {}).get("eval", {}).get("max_steps", 0)))
    except UnknownWorldError:
        return {}


def with_behaviour(summary: pd.DataFrame, layout: Layout) -> pd.DataFrame:
    """``summary`` (episode rows with ``_cell``) plus :data:`benchmarks.analysis.behaviour.BEHAVIOUR_COLUMNS` from
    the cells' trajectories and ``normalised_hausdorff`` (:func:`benchmarks.analysis.behaviour.normalised_score`:
    NaN without ``oracle`` rows)."""
    frame = behaviour_frame(summary, _stored_paths(summary, layout), _expert_paths(layout),
                            _limits_or_empty(summary, layout))
    summary = pd.concat([summary.drop(columns=[c for c in frame.columns if c in summary.columns]), frame], axis=1)
    summary[normalised_column("hausdorff_m")] = normalised_score(summary)
    return summary


def hausdorff_table(summary: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """The tidy table (columns :data:`TABLE_COLUMNS`) from a summary frame."""
    if summary.empty:
        return pd.DataFrame(columns=list(TABLE_COLUMNS))
    per_world = summarise(summary, ["algorithm", "condition", "world", "split"], seed=seed)
    per_split = summarise(summary, ["algorithm", "condition", "split"], seed=seed)
    per_split.insert(2, "world", "all " + per_split["split"].astype(str))
    overall = summarise(summary, ["algorithm", "condition"], seed=seed)
    overall.insert(2, "world", "all")
    overall.insert(3, "split", "all")
    table = pd.concat([per_world, per_split, overall], ignore_index=True)
    return table[list(TABLE_COLUMNS)]


def short_world(world_id: str) -> str:
    """``voila/Road-01-v0`` -> ``Road-01`` (table and axis labels)."""
    name = world_id.split("/", 1)[-1]
    return name[:-3] if name.endswith("-v0") else name


def _interval_text(mean: float, low: float, high: float) -> str:
    """``1.234 [1.000, 1.500]``; ``1.234 [n/a]`` when there is no interval (one seed)."""
    if np.isnan(low) or np.isnan(high):
        return f"{mean:.3f} [n/a]"
    return f"{mean:.3f} [{low:.3f}, {high:.3f}]"


def _wide(table: pd.DataFrame) -> pd.DataFrame:
    """Rows = worlds (then split and overall rows), columns = ``algorithm (condition)``, cells =
    ``mean [lo, hi]; IQM x``."""
    cell = table.apply(lambda r: f"{_interval_text(r.mean_m, r.ci_low_m, r.ci_high_m)}; IQM {r.iqm_m:.3f}", axis=1)
    frame = table.assign(entry=table["algorithm"] + " (" + table["condition"] + ")", cell=cell,
                         row=table["world"].map(short_world))
    order = list(dict.fromkeys(frame["row"]))
    wide = frame.pivot_table(index=["row", "split"], columns="entry", values="cell", aggfunc="first")
    wide = wide.reset_index()
    wide["row"] = pd.Categorical(wide["row"], categories=order, ordered=True)
    wide = wide.sort_values("row").rename(columns={"row": "world"}).fillna("-")
    wide.columns.name = None
    return wide.reset_index(drop=True)


def runs_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per entry: how many seeds and evaluation episodes the table rests on (from the overall rows)."""
    overall = table[table["world"] == "all"]
    return pd.DataFrame({"entry": overall["algorithm"] + " (" + overall["condition"] + ")",
                         "n_seeds": overall["n_seeds"], "n_episodes": overall["n_episodes"]}).reset_index(drop=True)


def to_markdown(frame: pd.DataFrame) -> str:
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "| " + " | ".join("---" for _ in cols) + " |"]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def write_tables(table: pd.DataFrame, root: Path) -> list[Path]:
    """Write ``tables.csv`` (tidy), ``tables.md`` and ``tables.tex`` (wide) under ``root``."""
    root = Path(root)
    paths = [root / "tables.csv", root / "tables.md", root / "tables.tex"]
    atomic_write_text(paths[0], table.to_csv(index=False))
    wide = _wide(table) if not table.empty else pd.DataFrame(columns=["world", "split"])
    header = ("Hausdorff distance to the expert trajectory [m]; lower is better. Each seed is scored by its "
              "mean over its episodes on a world; cells give the mean over seeds (and over worlds for "
              "split rows) with a 95% bootstrap interval over seeds, and the interquartile mean (IQM) of "
              "the per-seed scores. [n/a]: one seed, no interval.\n\n")
    runs = runs_table(table) if not table.empty else pd.DataFrame(columns=["entry", "n_seeds", "n_episodes"])
    atomic_write_text(paths[1], header + to_markdown(wide) + "\nSeeds and evaluation episodes per entry:\n\n"
                      + to_markdown(runs))
    atomic_write_text(paths[2], wide.to_latex(index=False, escape=True,
                                              caption="Hausdorff distance [m], mean over seeds [95\\% bootstrap "
                                                      "CI over seeds]; IQM of the per-seed scores; lower is better.",
                                              label="tab:hausdorff"))
    return paths


ENDING_COLUMNS = ("algorithm", "condition", "split", "n_episodes", "collided_share", "time_limit_share",
                  "ended_early_share", "mean_steps")
""":func:`endings_table` columns; shares are fractions of the row's evaluation episodes."""


def time_limits(summary: pd.DataFrame, eval_max_steps: int = 0) -> dict[str, int]:
    """World -> the step count at which an evaluation episode was cut: the world's registered limit, or
    ``eval.max_steps`` where that is set and smaller (the config's rule)."""
    from envs.registry import get_world

    limits = {}
    for world in dict.fromkeys(summary["world"]):
        limit = get_world(world).max_episode_steps
        limits[world] = min(limit, eval_max_steps) if eval_max_steps > 0 else limit
    return limits


def endings_table(summary: pd.DataFrame, limits: dict[str, int]) -> pd.DataFrame:
    """How the evaluation episodes ended, per (algorithm, condition, split) and overall (``split = "all"``).

    summary: one row per episode (``summary.csv``); limits: world -> time limit [steps]
    (:func:`time_limits`). An episode **collided**; else ran to the **time limit** (survived the whole
    episode: on the road, a policy that parks or crawls ends here); else **ended early** (on the road: off
    its side of the road or at the route's end, which the summary does not tell apart; a low Hausdorff
    distance says which). Pooled over seeds and worlds: a description of what the policies do, not a
    test (the Hausdorff tables carry the intervals over seeds).
    """
    if summary.empty:
        return pd.DataFrame(columns=list(ENDING_COLUMNS))
    frame = summary.assign(
        collided_share=summary["collided"].astype(bool),
        time_limit_share=~summary["collided"].astype(bool)
        & (summary["length_steps"] >= summary["world"].map(limits)))
    frame["ended_early_share"] = ~(frame["collided_share"] | frame["time_limit_share"])
    shares = ["collided_share", "time_limit_share", "ended_early_share"]

    def rows(keys: list[str]) -> pd.DataFrame:
        return frame.groupby(keys, sort=False).agg(
            n_episodes=("length_steps", "size"), **{s: (s, "mean") for s in shares},
            mean_steps=("length_steps", "mean")).reset_index()

    per_split, overall = rows(["algorithm", "condition", "split"]), rows(["algorithm", "condition"])
    overall.insert(2, "split", "all")
    table = pd.concat([per_split, overall], ignore_index=True)
    return table.sort_values(["algorithm", "condition"], kind="stable", ignore_index=True)[list(ENDING_COLUMNS)]


def write_endings(endings: pd.DataFrame, root: Path, appendix: str = "") -> list[Path]:
    """Write ``endings.csv`` (as :func:`endings_table` returns it) and ``endings.md`` (percentages) under
    ``root``; ``appendix`` (markdown) ends endings.md (the training episodes the video's match count ended:
    :func:`benchmarks.analysis.training_endings.endings_appendix`)."""
    root = Path(root)
    paths = [root / "endings.csv", root / "endings.md"]
    atomic_write_text(paths[0], endings.to_csv(index=False))
    shown = endings.assign(**{c: (100 * endings[c]).round(0).astype(int).astype(str) + "%"
                              for c in ENDING_COLUMNS if c.endswith("_share")},
                           mean_steps=endings["mean_steps"].round(1))
    header = ("How the evaluation episodes ended, pooled over seeds and worlds: collided; ran to the time "
              "limit without a collision (a policy that parks or crawls ends here); or ended early otherwise "
              "(road: off its side of the road, or the route's end; a low Hausdorff distance says which).\n\n")
    text = header + to_markdown(shown.rename(columns=lambda c: c.replace("_share", "")))
    if appendix:
        text += "\n" + appendix
    atomic_write_text(paths[1], text)
    return paths


BEHAVIOUR_METRICS = (*BEHAVIOUR_COLUMNS, normalised_column("hausdorff_m"))
"""What :func:`behaviour_table` tables, in its column order."""
BEHAVIOUR_LABELS = {"progress_m": "progress [m]", "completed": "completed", "parked": "parked",
                    "cross_track_m": "cross-track [m]", "ndtw": "nDTW",
                    "normalised_hausdorff": "normalised Hausdorff"}


def behaviour_table(summary: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Per (algorithm, condition, split) and overall (``split = "all"``): each of :data:`BEHAVIOUR_METRICS`
    as the mean over seeds of each seed's mean (stratified over the worlds, as the Hausdorff tables) with
    its 95% seed-bootstrap interval: columns ``algorithm, condition, split, n_seeds, n_episodes`` then
    ``METRIC, METRIC_ci_low, METRIC_ci_high`` per metric present in ``summary`` (shares for ``completed``
    and ``parked``). Empty when the summary has none of them (a summary written before they existed)."""
    metrics = [m for m in BEHAVIOUR_METRICS if m in summary.columns]
    keys = ["algorithm", "condition", "split"]
    if summary.empty or not metrics:
        return pd.DataFrame(columns=[*keys, "n_seeds", "n_episodes"])
    parts = []
    for split_rows in (summary, summary.assign(split="all")):
        table = None
        for metric in metrics:
            stats = summarise(split_rows, keys, value=metric, seed=seed)
            stats = stats.rename(columns={"mean_m": metric, "ci_low_m": f"{metric}_ci_low",
                                          "ci_high_m": f"{metric}_ci_high"})
            stats = stats[[*keys, "n_seeds", "n_episodes", metric, f"{metric}_ci_low", f"{metric}_ci_high"]]
            if table is None:
                table = stats
            else:  # seeds and episodes as counted for the first metric (progress: every stored path)
                table = table.merge(stats.drop(columns=["n_seeds", "n_episodes"]), on=keys, how="outer")
        parts.append(table)
    table = pd.concat(parts, ignore_index=True)
    return table.sort_values(["algorithm", "condition"], kind="stable", ignore_index=True)


def write_behaviour(behaviour: pd.DataFrame, root: Path, note: str = "") -> list[Path]:
    """Write ``behaviour.csv`` (as :func:`behaviour_table` returns it) and ``behaviour.md`` (one row per
    entry and split, ``mean [low, high]`` per metric) under ``root``; ``note`` goes under the header."""
    root = Path(root)
    paths = [root / "behaviour.csv", root / "behaviour.md"]
    atomic_write_text(paths[0], behaviour.to_csv(index=False))
    metrics = [m for m in BEHAVIOUR_METRICS if m in behaviour.columns]
    shown = pd.DataFrame({"entry": behaviour["algorithm"] + " (" + behaviour["condition"] + ")",
                          "split": behaviour["split"], "n_seeds": behaviour["n_seeds"]})
    for metric in metrics:
        shown[BEHAVIOUR_LABELS.get(metric, metric)] = [
            "-" if np.isnan(m) else _interval_text(m, lo, hi)
            for m, lo, hi in zip(behaviour[metric], behaviour[f"{metric}_ci_low"], behaviour[f"{metric}_ci_high"],
                                 strict=True)]
    header = ("What the policies did, from their stored trajectories: mean over seeds of each seed's mean over its "
              "episodes (stratified over the split's worlds), 95% bootstrap interval over seeds. progress: "
              "distance along the route or patrol loop at the episode's end [m]; completed: share that reached "
              "the route's end or got round the loop; parked: share that ran to the time limit and moved under "
              f"{PARKED_PATH_M} m in their last {PARKED_WINDOW_STEPS} steps; cross-track: mean distance of the path's points to the expert's "
              "path [m]; nDTW: normalized dynamic time warping against the expert's path (1 = the same path; "
              "Ilharco et al. 2019); normalised Hausdorff: (random - x) / (random - oracle) per world (0 = "
              "random, 1 = the SAC oracle).\n\n" + (note + "\n\n" if note else ""))
    atomic_write_text(paths[1], header + to_markdown(shown))
    return paths


def oracle_note(summary: pd.DataFrame) -> str:
    """The one-line note a folder without ``oracle`` rows gets (its normalised scores are NaN), or one naming
    the worlds where the oracle hardly beats random (NaN there); empty otherwise."""
    if not has_entry(summary):
        return "No `oracle` entry in this folder: the normalised score is NaN (it needs the oracle's distance)."
    worlds = unscored_worlds(summary)
    if not worlds:
        return ""
    return (f"The normalised score is NaN on {', '.join(w.split('/')[-1] for w in worlds)}: the oracle's distance "
            f"there is within {MIN_ORACLE_GAIN_SHARE:.0%} of random's, so there is no scale to score against.")
