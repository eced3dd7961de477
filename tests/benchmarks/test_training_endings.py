"""How many training episodes ended on the video's match count, per cell, from the cells' training logs."""

import numpy as np
import pandas as pd

from benchmarks.analysis.tables import write_endings
from benchmarks.analysis.training_endings import (
    cell_training_endings,
    endings_appendix,
    episodes_ended_on_match_count,
    grouped_training_endings,
    write_training_endings,
)
from benchmarks.experiment.store import Layout


def _cell(root, cell_id, columns):
    logs = root / "runs" / cell_id / "train" / "logs"
    logs.mkdir(parents=True)
    pd.DataFrame(columns).to_csv(logs / "episodes.csv", index=False)


def test_an_episode_ends_on_the_match_count_by_its_own_term_else_by_voilas_lost_flag():
    # rewards that log the term say it; a blind control logs 0 although its tracker-free episodes run on
    logged = pd.DataFrame({"ended_on_match_count_last": [0.0, 1.0, 0.0], "lost_last": [1.0, 1.0, 0.0]})
    assert episodes_ended_on_match_count(logged).tolist() == [False, True, False]
    # older logs (VOILA, survival before the term): lost on the last step is the step that ended it
    older = pd.DataFrame({"lost_last": [0.0, 1.0, 0.0, 1.0], "lost_mean": [0.0, 0.1, 0.0, 0.2]})
    assert episodes_ended_on_match_count(older).tolist() == [False, True, False, True]
    assert episodes_ended_on_match_count(pd.DataFrame({"return": [1.0]})) is None  # oracle: no such rule


def test_per_cell_and_per_entry_counts_and_cells_without_the_rule_are_left_out(tmp_path):
    _cell(tmp_path, "survival__mismatched__seed0", {"lost_last": [0, 1, 1, 0], "matches_last": [40, 3, 5, 22]})
    _cell(tmp_path, "survival__mismatched__seed1", {"lost_last": [0, 0], "matches_last": [31, 20]})
    _cell(tmp_path, "survival-blind__mismatched__seed0", {"ended_on_match_count_last": [0, 0, 0]})
    _cell(tmp_path, "oracle__none__seed0", {"return": [3.0]})
    cells = cell_training_endings(Layout(tmp_path))
    assert cells[["algorithm", "seed", "train_episodes", "ended_on_match_count"]].values.tolist() == [
        ["survival", 0, 4, 2], ["survival", 1, 2, 0], ["survival-blind", 0, 3, 0]]
    assert cells["fewest_matches_at_end"].iloc[0] == 3 and np.isnan(cells["fewest_matches_at_end"].iloc[2])
    grouped = grouped_training_endings(cells).set_index("algorithm")
    assert grouped.loc["survival", "train_episodes"] == 6 and grouped.loc["survival", "ended_on_match_count"] == 2
    assert grouped.loc["survival", "cells_with_any"] == 1 and grouped.loc["survival", "ended_share"] == 2 / 6
    assert grouped.loc["survival-blind", "ended_on_match_count"] == 0
    paths = write_training_endings(cells, tmp_path)
    assert [p.name for p in paths] == ["training_endings.csv", "training_endings.md"]
    assert pd.read_csv(paths[0]).equals(cells)
    # the endings table carries the per-entry counts
    endings = pd.DataFrame({"algorithm": ["survival"], "condition": ["mismatched"], "split": ["all"],
                            "n_episodes": [10], "collided_share": [0.1], "time_limit_share": [0.5],
                            "ended_early_share": [0.4], "mean_steps": [80.0]})
    text = write_endings(endings, tmp_path, endings_appendix(grouped_training_endings(cells)))[1].read_text()
    assert "ended on the match count" in text and "| survival | mismatched | 2 | 6 | 2 | 33.3% | 1 |" in text
    assert write_training_endings(cells.iloc[0:0], tmp_path / "none") == []
