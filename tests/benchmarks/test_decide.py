"""The decision rule read from a folder: interval, median and leave-one-out all keep the sign, else undecided."""

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis.decide import AGAINST_BETTER, LEARNER_BETTER, UNDECIDED, decide, decision_markdown


def _rows(algorithm, condition, per_seed, split="train"):
    return [dict(algorithm=algorithm, condition=condition, world=w, split=split, seed=s, episode=0,
                 hausdorff_m=float(v + (0.5 if w == "B" else -0.5)))
            for s, v in enumerate(per_seed) for w in ("A", "B")]


def _summary(learner, control):
    return pd.DataFrame(_rows("voila", "mismatched", learner) + _rows("survival", "mismatched", control))


def test_a_consistent_gap_is_decided_and_one_seed_carrying_it_is_not():
    control = [60.0] * 8
    clear = decide(_summary([40.0, 42, 38, 45, 41, 39, 44, 43], control), "voila:mismatched",
                   ["survival:mismatched"], ["train"]).iloc[0]
    assert clear["decision"] == LEARNER_BETTER and clear["n_seeds"] == 8 and clear["ci_high_m"] < 0
    assert clear["median_diff_m"] < 0 and clear["leave_one_out_high_m"] < 0
    np.testing.assert_allclose([float(v) for v in clear["per_seed_diff_m"].split()],
                               np.array([40.0, 42, 38, 45, 41, 39, 44, 43]) - 60.0)
    # most seeds level, one far ahead: the median says 0, so not decided whatever the mean does
    one_seed = decide(_summary([60.0, 60, 60, 60, 60, 60, 60, 0.0], control), "voila:mismatched",
                      ["survival:mismatched"], ["train"]).iloc[0]
    assert one_seed["decision"] == UNDECIDED and one_seed["median_diff_m"] == pytest.approx(0.0)
    worse = decide(_summary([70.0, 72, 68, 75, 71, 69, 74, 73], control), "voila:mismatched",
                   ["survival:mismatched"], ["train"]).iloc[0]
    assert worse["decision"] == AGAINST_BETTER
    text = decision_markdown(pd.DataFrame([clear, worse]))
    assert "**learner better**" in text and "Per-seed differences" in text


def test_missing_or_unpaired_sides_are_errors_naming_them():
    summary = _summary([40.0, 41, 42], [60.0, 60, 60])
    with pytest.raises(ValueError, match="oracle:none has no episodes on the train split"):
        decide(summary, "voila:mismatched", ["oracle:none"], ["train"])
    fewer = pd.concat([summary, pd.DataFrame(_rows("oracle", "none", [5.0, 5, 5, 5]))])
    fewer = fewer[~((fewer["algorithm"] == "oracle") & (fewer["seed"] == 0))]  # oracle seeds 1-3, VOILA 0-2
    row = decide(fewer, "voila:mismatched", ["oracle:none"], ["train"]).iloc[0]
    assert row["n_seeds"] == 2 and row["seeds"] == "1 2"  # paired over the seeds both ran
    with pytest.raises(ValueError, match="share 1 seed"):
        decide(fewer[~fewer["seed"].isin([2])], "voila:mismatched", ["oracle:none"], ["train"])
