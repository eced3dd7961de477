"""benchmarks.analysis.check: the prediction interval for one new seed, fixed from a folder's seeds, and where a
new seed landed against it."""

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import check
from benchmarks.analysis.metrics import paired_t_interval

# VOILA matched on tracks 1-2 at standard-v2, per seed [m]; that report fixed [9.5, 95.2] for a sixth seed
SEEDS_M = [56.9, 35.2, 73.4, 47.9, 48.3]


def test_the_prediction_interval_is_the_t_interval_for_one_new_draw():
    low, high = check.prediction_interval(SEEDS_M)
    assert (round(low, 1), round(high, 1)) == (9.5, 95.2)
    # wider than the interval of the mean by sqrt(n + 1)
    m_low, m_high = paired_t_interval(np.array(SEEDS_M))
    assert (high - low) / (m_high - m_low) == pytest.approx(np.sqrt(len(SEEDS_M) + 1))
    assert all(np.isnan(check.prediction_interval([3.0])))


def test_a_distances_prediction_is_cut_at_zero():
    spread = {0: 15.3, 1: 1.5, 2: 8.5, 3: 15.8, 4: 18.2}  # the t model alone reaches below 0 m
    assert check.prediction_interval(list(spread.values()))[0] < 0
    assert check.predict(_summary(spread), ["voila"])["predict_low"].iloc[0] == 0.0
    assert check.predict(_summary(spread), ["voila"], floor=None)["predict_low"].iloc[0] < 0


def _summary(per_seed_m: dict[int, float]) -> pd.DataFrame:
    """Episode rows of VOILA matched on two training worlds: world 1 at the seed's value - 1, world 2 at + 1."""
    return pd.DataFrame([{"algorithm": "voila", "condition": "matched", "split": "train", "world": w, "seed": s,
                          "episode": e, "hausdorff_m": v + (-1.0 if w.endswith("1") else 1.0)}
                         for s, v in per_seed_m.items() for w in ("Road-01", "Road-02") for e in range(2)])


def test_a_new_seed_is_scored_against_what_was_fixed_before_it_ran():
    five = dict(enumerate(SEEDS_M))
    prediction = check.predict(_summary(five), ["voila"])
    assert list(prediction["seeds"]) == ["0 1 2 3 4"] and prediction["mean"].iloc[0] == pytest.approx(np.mean(SEEDS_M))
    inside = check.score(prediction, _summary({**five, 5: 80.0}), new_seed=5).iloc[0]
    assert inside["new_value"] == pytest.approx(80.0)
    assert inside["inside_prediction"] and not inside["inside_range"] and not inside["inside_mean_interval"]
    assert inside["mean_with_new"] == pytest.approx(np.mean([*SEEDS_M, 80.0]))
    outside = check.score(prediction, _summary({**five, 5: 100.0}), new_seed=5).iloc[0]
    assert not outside["inside_prediction"]
    with pytest.raises(ValueError, match=r"no seed-6 episode .* \(--seeds 7\)"):
        check.score(prediction, _summary(five), new_seed=6)


def test_the_command_predicts_scores_and_names_a_missing_prediction(tmp_path, capsys):
    folder = tmp_path / "mismatch" / "standard"
    folder.mkdir(parents=True)
    (folder / "experiment.json").write_text(json.dumps({"suite": "mismatch"}))
    _summary({**dict(enumerate(SEEDS_M)), 5: 100.0}).to_csv(folder / "summary.csv", index=False)
    out = tmp_path / "prediction"
    # the committed five seeds: predict from a folder without the new one
    five = tmp_path / "five"
    five.mkdir()
    _summary(dict(enumerate(SEEDS_M))).to_csv(five / "summary.csv", index=False)
    assert check.main(["predict", str(five), "--only", "voila", "--out", str(out)]) == 0
    assert "[9.5, 95.2]" in out.with_suffix(".md").read_text()
    assert check.main(["score", str(out.with_suffix(".csv")), str(folder), "--seed", "5",
                       "--out", str(tmp_path / "result")]) == 0
    assert "| **no** |" in (tmp_path / "result.md").read_text()
    assert check.main(["score", str(tmp_path / "nowhere.csv"), str(folder), "--seed", "5",
                       "--out", str(tmp_path / "r2")]) == 2
    assert "write it with `predict` first" in capsys.readouterr().err
