"""Summary and tables: ``summary.csv`` from the finished cells, ``tables.{csv,md,tex}`` from the summary.

The tidy table has one row per (algorithm, condition, world) plus, per (algorithm, condition), one row per
split (``world = "all <split>"``) and one aggregate row (``world = split = "all"``): mean Hausdorff
distance [m] and its interquartile mean (IQM), each with a 95% bootstrap interval over seeds: every seed
is first scored by its mean over its episodes on a world (:mod:`benchmarks.metrics`), and split rows are
stratified over their worlds. ``n_seeds`` and ``n_episodes`` say how much data each row rests on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.metrics import SUMMARY_COLUMNS, summarise
from benchmarks.store import EPISODE_COLUMNS, Layout, StoreError, verify_cell
from core.atomic import atomic_write_text

TABLE_COLUMNS = ("algorithm", "condition", "world", "split", *SUMMARY_COLUMNS)


def collect_summary(layout: Layout) -> pd.DataFrame:
    """Concatenate ``runs/*/episodes.csv`` of every finished cell (one row per cell x world x episode).

    Every cell is verified first (:func:`benchmarks.store.verify_cell`): a damaged one raises
    :class:`StoreError` naming it, so a summary never silently loses or mangles rows.
    """
    cells = layout.finished_cells()
    bad = [(c, check.problem) for c in cells if not (check := verify_cell(layout.cell(c))).ok]
    if bad:
        more = f" (and {len(bad) - 1} more cell(s))" if len(bad) > 1 else ""
        raise StoreError(f"cell {bad[0][0]} is damaged: {bad[0][1]}{more}; rerun python -m benchmarks.run with "
                         "the same options: it moves damaged cells to runs/.corrupt/ and redoes them")
    frames = [pd.read_csv(layout.cell(c) / "episodes.csv") for c in cells]
    if not frames:
        return pd.DataFrame(columns=list(EPISODE_COLUMNS))
    summary = pd.concat(frames, ignore_index=True)
    return summary.sort_values(["algorithm", "condition", "seed", "world", "episode"], kind="stable",
                               ignore_index=True)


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


def write_endings(endings: pd.DataFrame, root: Path) -> list[Path]:
    """Write ``endings.csv`` (as :func:`endings_table` returns it) and ``endings.md`` (percentages) under
    ``root``."""
    root = Path(root)
    paths = [root / "endings.csv", root / "endings.md"]
    atomic_write_text(paths[0], endings.to_csv(index=False))
    shown = endings.assign(**{c: (100 * endings[c]).round(0).astype(int).astype(str) + "%"
                              for c in ENDING_COLUMNS if c.endswith("_share")},
                           mean_steps=endings["mean_steps"].round(1))
    header = ("How the evaluation episodes ended, pooled over seeds and worlds: collided; ran to the time "
              "limit without a collision (a policy that parks or crawls ends here); or ended early otherwise "
              "(road: off its side of the road, or the route's end; a low Hausdorff distance says which).\n\n")
    atomic_write_text(paths[1], header + to_markdown(shown.rename(columns=lambda c: c.replace("_share", ""))))
    return paths
