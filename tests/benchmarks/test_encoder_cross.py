"""The encoder x learner cross: cells read as (RAE draw, SAC seed) by each folder's rule, and the spread's shares."""

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import encoder_cross
from benchmarks.experiment.store import StoreError


def _folder(root, per_seed, rae_seed, scores):
    """scores: seed -> (train score, heldout score); one episode per world, two worlds per split."""
    root.mkdir(parents=True)
    (root / "experiment.json").write_text(json.dumps({"config": {"encoder_per_seed": per_seed, "rae_seed": rae_seed,
                                                                 "seeds": 6}}))
    rows = []
    for seed, (train, heldout) in scores.items():
        for split, value, worlds in (("train", train, ("A", "B")), ("heldout", heldout, ("C", "D"))):
            for k, world in enumerate(worlds):
                rows.append({"algorithm": "voila", "condition": "mismatched", "seed": seed, "split": split,
                             "world": world, "episode": 0, "hausdorff_m": value + (1.0 if k else -1.0)})
    pd.DataFrame(rows).to_csv(root / "summary.csv", index=False)
    return root


def test_a_pure_draw_effect_is_all_draw_and_the_diagonal_comes_from_the_suite(tmp_path, monkeypatch):
    monkeypatch.setattr(encoder_cross, "read_summary", lambda layout: pd.read_csv(layout.root / "summary.csv"))
    # the suite: seed s on draw s; the cross folders: one draw for every seed
    suite = _folder(tmp_path / "suite", True, 0, {0: (10.0, 20.0), 5: (40.0, 60.0)})
    draw5 = _folder(tmp_path / "d5", False, 5, {0: (40.0, 60.0)})
    draw0 = _folder(tmp_path / "d0", False, 0, {5: (10.0, 20.0), 0: (10.0, 20.0)})  # (0, 0) again: the same
    scores = encoder_cross.crossed_scores([suite, draw5, draw0], "voila", "mismatched")
    assert len(scores) == 8  # 4 pairs x 2 splits, the duplicate read once
    shares = encoder_cross.variance_shares(scores, [0, 5], [0, 5]).set_index("split")
    assert shares.loc["train", "share_draw"] == pytest.approx(1.0)
    assert shares.loc["train", "share_sac_seed"] == pytest.approx(0.0)
    assert shares.loc["heldout", "draw_5_mean_m"] == pytest.approx(60.0)
    # a seed effect instead
    seed_only = _folder(tmp_path / "s", False, 5, {0: (10.0, 20.0)})
    scores = encoder_cross.crossed_scores([_folder(tmp_path / "s2", True, 0, {0: (10.0, 20.0), 5: (30.0, 50.0)}),
                                           seed_only, _folder(tmp_path / "s3", False, 0, {5: (30.0, 50.0)})],
                                          "voila", "mismatched")
    shares = encoder_cross.variance_shares(scores, [0, 5], [0, 5]).set_index("split")
    assert shares.loc["heldout", "share_sac_seed"] == pytest.approx(1.0)
    np.testing.assert_allclose(shares[["share_draw", "share_sac_seed", "share_interaction"]].sum(axis=1), 1.0)


def test_disagreeing_copies_and_a_missing_pair_are_one_line_errors(tmp_path, monkeypatch):
    monkeypatch.setattr(encoder_cross, "read_summary", lambda layout: pd.read_csv(layout.root / "summary.csv"))
    suite = _folder(tmp_path / "suite", True, 0, {0: (10.0, 20.0), 5: (40.0, 60.0)})
    other = _folder(tmp_path / "d0", False, 0, {0: (11.0, 20.0)})
    with pytest.raises(StoreError, match="folders disagree"):
        encoder_cross.crossed_scores([suite, other], "voila", "mismatched")
    scores = encoder_cross.crossed_scores([suite], "voila", "mismatched")
    with pytest.raises(StoreError, match=r"lacks \(draw, SAC seed\)"):
        encoder_cross.variance_shares(scores, [0, 5], [0, 5])
