"""benchmarks.claims: verdicts from synthetic summaries whose answer is known by construction."""

import numpy as np
import pandas as pd
import pytest

from benchmarks import claims
from benchmarks.claims import Group, better, collision_free, fails, imitates_on_heldout, judge_claims
from benchmarks.metrics import difference_ci

ROAD_WORLDS = {f"voila/Road-{i:02d}-v0": ("train" if i <= 2 else "heldout") for i in range(1, 13)}


def _rows(algorithm, condition, world, split, mean_m, n=12, seed=0, collided=False):
    values = np.random.default_rng(seed).normal(mean_m, 0.5, n)
    return [dict(algorithm=algorithm, condition=condition, world=world, split=split, seed=i % 3, episode=i,
                 hausdorff_m=float(v), collided=collided) for i, v in enumerate(values)]


def _summary(means: dict[tuple[str, str], float | dict[str, float]]) -> pd.DataFrame:
    """means: (algorithm, condition) -> one mean for every road world, or world -> mean."""
    rows = []
    for k, ((algorithm, condition), mean) in enumerate(means.items()):
        for j, (world, split) in enumerate(ROAD_WORLDS.items()):
            m = mean[world] if isinstance(mean, dict) else mean
            rows += _rows(algorithm, condition, world, split, m, seed=100 * k + j)
    return pd.DataFrame(rows)


def test_difference_ci_brackets_the_true_difference_and_is_seeded():
    rng = np.random.default_rng(1)
    a, b = rng.normal(2.0, 1.0, 200), rng.normal(5.0, 1.0, 150)
    diff, low, high = difference_ci(a, b, seed=3)
    assert low < diff < high and low < -3.0 < high
    assert difference_ci(a, b, seed=3) == (diff, low, high)


@pytest.mark.parametrize("mean_a, expected", [(1.0, claims.REPRODUCED), (9.0, claims.REVERSED),
                                              (5.0, claims.NOT_REPRODUCED)])
def test_better_gives_each_verdict(mean_a, expected):
    summary = _summary({("voila", "matched"): mean_a, ("random", "none"): 5.0})
    judge = better("x", "voila beats random", Group("voila", "matched", "train"), claims.random_on("train"))
    verdict = judge(summary, 0)
    assert verdict.verdict == expected
    assert "difference" in verdict.measured


def test_fails_is_reversed_when_the_algorithm_clearly_imitates():
    summary = _summary({("gaifo", "mismatched"): 1.0, ("random", "none"): 5.0})
    assert fails("x", "", Group("gaifo", "mismatched", "train"))(summary, 0).verdict == claims.REVERSED
    summary = _summary({("gaifo", "mismatched"): 5.0, ("random", "none"): 5.0})
    assert fails("x", "", Group("gaifo", "mismatched", "train"))(summary, 0).verdict == claims.REPRODUCED


def test_heldout_count_uses_only_heldout_worlds():
    good_on = {w: (1.0 if w in list(ROAD_WORLDS)[:5] else 5.0) for w in ROAD_WORLDS}  # tracks 1-5 only
    summary = _summary({("gaifo", "matched"): good_on, ("random", "none"): 5.0})
    verdict = imitates_on_heldout("x", "", "gaifo", "matched", at_least_half=False)(summary, 0)
    assert "3 of 10 heldout" in verdict.measured and verdict.verdict == claims.REPRODUCED
    generalises = imitates_on_heldout("x", "", "gaifo", "matched", at_least_half=True)(summary, 0)
    assert generalises.verdict == claims.REVERSED


def test_collision_free_counts_collisions():
    rows = pd.DataFrame(_rows("voila", "mismatched", "voila/Hallway-Perturbed-v0", "deploy", 1.0)
                        + _rows("voila", "mismatched", "voila/Hallway-OtherFloor-v0", "deploy", 1.0, collided=True))
    assert collision_free("x", "", Group("voila", "mismatched", "voila/Hallway-Perturbed-v0"))(rows, 0).verdict \
        == claims.REPRODUCED
    hit = collision_free("x", "", Group("voila", "mismatched", "voila/Hallway-OtherFloor-v0"))(rows, 0)
    assert hit.verdict == claims.NOT_REPRODUCED and "12 of 12" in hit.measured


def test_partly_fails_needs_the_policy_to_imitate_at_home():
    def hallway(home_mean):
        rows = (_rows("voila", "mismatched", "voila/Hallway-v0", "train", home_mean)
                + _rows("voila", "mismatched", "voila/Hallway-OtherFloor-v0", "deploy", 9.0, collided=True)
                + _rows("random", "none", "voila/Hallway-v0", "train", 10.0, seed=7))
        return pd.DataFrame(rows)

    judge = claims.partly_fails("x", "", Group("voila", "mismatched", "voila/Hallway-OtherFloor-v0"),
                                Group("voila", "mismatched", "voila/Hallway-v0"))
    assert judge(hallway(1.0), 0).verdict == claims.REPRODUCED  # imitates at home, fails elsewhere
    failed_at_home = judge(hallway(10.0), 0)  # lower distance on the new floor only because home failed
    assert failed_at_home.verdict == claims.NOT_REPRODUCED and "premise not met" in failed_at_home.measured


def test_every_road_claim_is_judged_and_missing_groups_say_no_data():
    full = _summary({("voila", "matched"): 1.0, ("voila", "mismatched"): 1.5, ("gaifo", "matched"): 3.0,
                     ("gaifo", "mismatched"): 5.0, ("random", "none"): 5.0})
    table = judge_claims(full, claims.claims_for(full))
    assert len(table) == len(claims.ROAD_CLAIMS)
    assert set(table["verdict"]) <= {claims.REPRODUCED, claims.NOT_REPRODUCED, claims.REVERSED}
    partial = full[full["algorithm"] != "gaifo"]
    assert claims.NO_DATA in set(judge_claims(partial, claims.ROAD_CLAIMS)["verdict"])


def test_cli_writes_md_and_csv_and_names_a_missing_summary(tmp_path, capsys):
    folder = tmp_path / "mismatch" / "quick"
    folder.mkdir(parents=True)
    assert claims.main([str(folder)]) == 2
    assert "summary.csv not found" in capsys.readouterr().err
    _summary({("voila", "matched"): 1.0, ("random", "none"): 5.0}).to_csv(folder / "summary.csv", index=False)
    assert claims.main([str(folder), "--out", str(tmp_path / "claims")]) == 0
    assert "4a-1" in (tmp_path / "claims.md").read_text()
    assert pd.read_csv(tmp_path / "claims.csv")["source"].iloc[0] == str(folder)
