"""How a cell's training episodes ended on the video's match count: whether a control saw the video in practice.

VOILA and its controls (``survival``, ``voila-shuffled``) end an episode when fewer than ``min_matches``
keypoints match the demonstration (VOILA's done event, paid -10). ``survival`` carries the video only through
that rule, so a ``survival`` cell whose training episodes never ended on it was blind to the video in practice,
whatever its definition says; ``survival-blind`` never ends on it by construction.

Read from each cell's training log (``train/logs/episodes.csv``, one row per training episode, the reward's
terms per episode as ``<term>_mean`` / ``<term>_last``):

- the term ``ended_on_match_count`` where the reward logs it (its value on the episode's last step);
- else ``lost`` (VOILA's lost flag): the rewards that logged only it ended the episode at the step they
  reported lost, so a last step with ``lost`` is an episode that the match count ended;
- neither (the oracles, GAIfO, references): no match count, not counted.

    python -m benchmarks.analysis.figures RESULTS_DIR   # writes training_endings.{csv,md} beside endings.md
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.tables import to_markdown
from benchmarks.experiment.store import Layout
from core.atomic import atomic_write_text

CELL_COLUMNS = ("algorithm", "condition", "seed", "train_episodes", "ended_on_match_count",
                "fewest_matches_at_end")
"""One row per cell with a match-count rule: its training episodes, how many the rule ended, and the fewest
matches any episode had on its last step (how close the rest came to the rule)."""
GROUP_COLUMNS = ("algorithm", "condition", "cells", "train_episodes", "ended_on_match_count",
                 "ended_share", "cells_with_any")


def episodes_ended_on_match_count(episodes: pd.DataFrame) -> np.ndarray | None:
    """bool [E] per training episode (a cell's ``episodes.csv``): ended on the match count; None where the
    reward has no match-count rule in its log."""
    for column in ("ended_on_match_count_last", "lost_last"):
        if column in episodes.columns:
            return episodes[column].to_numpy(np.float64) > 0
    return None


def cell_training_endings(layout: Layout) -> pd.DataFrame:
    """:data:`CELL_COLUMNS`, one row per finished cell whose training log has a match-count rule."""
    rows = []
    for cell_id in layout.finished_cells():
        log = layout.cell(cell_id) / "train" / "logs" / "episodes.csv"
        if not log.is_file():
            continue
        episodes = pd.read_csv(log)
        ended = episodes_ended_on_match_count(episodes)
        if ended is None:
            continue
        algorithm, condition, seed = cell_id.split("__")
        fewest = (float(episodes["matches_last"].min()) if "matches_last" in episodes.columns and len(episodes)
                  else np.nan)
        rows.append({"algorithm": algorithm, "condition": condition, "seed": int(seed.removeprefix("seed")),
                     "train_episodes": int(len(episodes)), "ended_on_match_count": int(ended.sum()),
                     "fewest_matches_at_end": fewest})
    table = pd.DataFrame(rows, columns=list(CELL_COLUMNS))
    return table.sort_values(["algorithm", "condition", "seed"], ignore_index=True)


def grouped_training_endings(cells: pd.DataFrame) -> pd.DataFrame:
    """:data:`GROUP_COLUMNS` per (algorithm, condition), pooled over seeds (cells as
    :func:`cell_training_endings` returns them)."""
    if cells.empty:
        return pd.DataFrame(columns=list(GROUP_COLUMNS))
    grouped = cells.groupby(["algorithm", "condition"], sort=True).agg(
        cells=("seed", "size"), train_episodes=("train_episodes", "sum"),
        ended_on_match_count=("ended_on_match_count", "sum"),
        cells_with_any=("ended_on_match_count", lambda n: int((n > 0).sum()))).reset_index()
    grouped["ended_share"] = grouped["ended_on_match_count"] / grouped["train_episodes"].where(
        grouped["train_episodes"] > 0)
    return grouped[list(GROUP_COLUMNS)]


INTRO = ("Training episodes that ended on the video's match count (fewer than `min_matches` keypoint matches "
         "with the demonstration: VOILA's done event, which `survival` shares and `survival-blind` does not), from "
         "each cell's `train/logs/episodes.csv`. A `survival` entry with none ended was blind to the video in "
         "practice: what it learned came from the alive bonus and the world's own ends.")


def grouped_markdown(grouped: pd.DataFrame) -> str:
    """:func:`grouped_training_endings` as a markdown table, the share in percent."""
    return to_markdown(grouped.assign(ended_share=(100 * grouped["ended_share"]).round(1).astype(str) + "%"))


def endings_appendix(grouped: pd.DataFrame) -> str:
    """The section ``endings.md`` ends with: :func:`grouped_training_endings` per entry, linking the per-cell
    table."""
    return ("## Training episodes ended on the match count (per cell: [training_endings.md](training_endings.md))"
            "\n\n" + INTRO + "\n\n" + grouped_markdown(grouped))


def write_training_endings(cells: pd.DataFrame, root: Path) -> list[Path]:
    """``training_endings.csv`` (``cells``, per cell as :func:`cell_training_endings` returns them) and
    ``training_endings.md`` (per entry, then per cell) under ``root``; none when ``cells`` is empty."""
    if cells.empty:
        return []
    paths = [Path(root) / "training_endings.csv", Path(root) / "training_endings.md"]
    atomic_write_text(paths[0], cells.to_csv(index=False))
    text = (INTRO + "\n\n" + grouped_markdown(grouped_training_endings(cells)) + "\nPer cell "
            "(`fewest_matches_at_end`: the fewest matches on any episode's last step):\n\n" + to_markdown(cells))
    atomic_write_text(paths[1], text)
    return paths
