"""benchmarks.analysis.claims: verdicts from synthetic summaries whose answer is known by construction."""

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import claims
from benchmarks.analysis.claims import (
    Group,
    better,
    collision_free,
    controlled,
    fails,
    imitates_on_heldout,
    judge_claims,
)

ROAD_WORLDS = {f"voila/Road-{i:02d}-v0": ("train" if i <= 2 else "heldout") for i in range(1, 13)}


def _rows(algorithm, condition, world, split, mean_m, n_seeds=5, episodes=3, seed=0, collided=False):
    """n_seeds runs whose means scatter (sd 0.5 m) around mean_m, each with a few episodes around its mean."""
    rng = np.random.default_rng(seed)
    rows = []
    for s, run_mean in enumerate(rng.normal(mean_m, 0.5, n_seeds)):
        for e, v in enumerate(rng.normal(run_mean, 0.1, episodes)):
            rows.append(dict(algorithm=algorithm, condition=condition, world=world, split=split, seed=s, episode=e,
                             hausdorff_m=float(v), collided=collided))
    return rows


def _summary(means: dict[tuple[str, str], float | dict[str, float]], n_seeds=5) -> pd.DataFrame:
    """means: (algorithm, condition) -> one mean for every road world, or world -> mean."""
    rows = []
    for k, ((algorithm, condition), mean) in enumerate(means.items()):
        for j, (world, split) in enumerate(ROAD_WORLDS.items()):
            m = mean[world] if isinstance(mean, dict) else mean
            rows += _rows(algorithm, condition, world, split, m, n_seeds=n_seeds, seed=100 * k + j)
    return pd.DataFrame(rows)


VOILA_BEATS_RANDOM = better("x", "voila beats random", Group("voila", "matched", "train"), claims.random_on("train"))


@pytest.mark.parametrize("mean_a, expected", [(1.0, claims.REPRODUCED), (9.0, claims.REVERSED),
                                              (5.0, claims.NOT_REPRODUCED + claims.UNDERPOWERED)])
def test_better_gives_each_verdict(mean_a, expected):
    summary = _summary({("voila", "matched"): mean_a, ("random", "none"): 5.0})
    verdict = VOILA_BEATS_RANDOM(summary, 0)
    assert verdict.verdict == expected
    assert "difference" in verdict.measured and "P(a better)" in verdict.measured
    assert "(n=5 seeds, 30 episodes)" in verdict.measured  # 5 seeds x 2 training worlds x 3 episodes


def test_fewer_than_five_seeds_give_no_verdict():
    summary = _summary({("voila", "matched"): 1.0, ("random", "none"): 5.0}, n_seeds=3)
    verdict = VOILA_BEATS_RANDOM(summary, 0)
    assert verdict.verdict == "too few seeds (n=3 < 5)"
    assert "difference -" in verdict.measured  # the numbers are still printed
    held = imitates_on_heldout("x", "", "voila", "matched", at_least_half=True)(summary, 0)
    assert held.verdict == "too few seeds (n=3 < 5)"


def test_seeds_not_episodes_set_the_interval():
    # 5 seeds whose means straddle random's, each with 40 near-identical episodes: pooled episodes would
    # look like 200 independent samples; over seeds the interval straddles 0.
    rows = []
    for s, m in enumerate((3.0, 4.0, 5.0, 6.0, 7.5)):
        rows += [dict(algorithm="voila", condition="matched", world="voila/Road-01-v0", split="train", seed=s,
                      episode=e, hausdorff_m=m + 0.001 * e, collided=False) for e in range(40)]
        rows += [dict(algorithm="random", condition="none", world="voila/Road-01-v0", split="train", seed=s,
                      episode=e, hausdorff_m=5.5 + 0.001 * e, collided=False) for e in range(40)]
    # per-seed differences -2.5 .. +2 m (sd 1.85 m): 5 seeds detect 3.1 m at 80% power, not the -0.4 m seen
    assert VOILA_BEATS_RANDOM(pd.DataFrame(rows), 0).verdict == claims.NOT_REPRODUCED + claims.UNDERPOWERED


def test_fails_is_reversed_when_the_algorithm_clearly_imitates():
    summary = _summary({("gaifo", "mismatched"): 1.0, ("random", "none"): 5.0})
    assert fails("x", "", Group("gaifo", "mismatched", "train"))(summary, 0).verdict == claims.REVERSED
    summary = _summary({("gaifo", "mismatched"): 5.0, ("random", "none"): 5.0})
    # equal means: "not better than random" holds, but the suite could not have seen a small gain
    assert fails("x", "", Group("gaifo", "mismatched", "train"))(summary, 0).verdict \
        == claims.REPRODUCED + claims.UNDERPOWERED


def test_heldout_count_uses_only_heldout_worlds():
    good_on = {w: (1.0 if w in list(ROAD_WORLDS)[:5] else 7.0) for w in ROAD_WORLDS}  # tracks 1-5 only
    summary = _summary({("gaifo", "matched"): good_on, ("random", "none"): 5.0})
    verdict = imitates_on_heldout("x", "", "gaifo", "matched", at_least_half=False)(summary, 0)
    assert "3 of 10 heldout" in verdict.measured and verdict.verdict == claims.REPRODUCED
    generalises = imitates_on_heldout("x", "", "gaifo", "matched", at_least_half=True)(summary, 0)
    assert generalises.verdict == claims.REVERSED


def test_generalises_short_only_by_underpowered_worlds_is_not_reversed():
    # tracks 3-4 clearly better than random, the other held-out tracks straddle random over seeds: the
    # count (2 of 10) misses half only by worlds the suite could not have decided
    rows = []
    for world in ROAD_WORLDS:
        for s, delta in enumerate((-3.0, -1.0, 0.5, 2.0, 1.0)):
            mean = 1.0 if world in list(ROAD_WORLDS)[2:4] else 5.0 + delta
            rows += [dict(algorithm="voila", condition="matched", world=world, split=ROAD_WORLDS[world], seed=s,
                          episode=e, hausdorff_m=mean + 0.01 * e, collided=False) for e in range(3)]
            rows += [dict(algorithm="random", condition="none", world=world, split=ROAD_WORLDS[world], seed=s,
                          episode=e, hausdorff_m=5.0 + 0.01 * e, collided=False) for e in range(3)]
    verdict = imitates_on_heldout("x", "", "voila", "matched", at_least_half=True)(pd.DataFrame(rows), 0)
    assert "2 of 10 heldout" in verdict.measured and "8 of the others underpowered" in verdict.measured
    assert verdict.verdict == claims.NOT_REPRODUCED + claims.UNDERPOWERED


def test_collision_free_counts_collisions():
    rows = pd.DataFrame(_rows("voila", "mismatched", "voila/Hallway-Perturbed-v0", "deploy", 1.0)
                        + _rows("voila", "mismatched", "voila/Hallway-OtherFloor-v0", "deploy", 1.0, collided=True))
    assert collision_free("x", "", Group("voila", "mismatched", "voila/Hallway-Perturbed-v0"))(rows, 0).verdict \
        == claims.REPRODUCED
    hit = collision_free("x", "", Group("voila", "mismatched", "voila/Hallway-OtherFloor-v0"))(rows, 0)
    assert hit.verdict == claims.NOT_REPRODUCED and "15 of 15" in hit.measured


def test_partly_fails_needs_the_policy_to_imitate_at_home():
    def hallway(home_mean):
        rows = (_rows("voila", "mismatched", "voila/Hallway-v0", "train", home_mean)
                + _rows("voila", "mismatched", "voila/Hallway-OtherFloor-v0", "deploy", 9.0, seed=3)
                + _rows("random", "none", "voila/Hallway-v0", "train", 10.0, seed=7))
        return pd.DataFrame(rows)

    judge = claims.partly_fails("x", "", Group("voila", "mismatched", "voila/Hallway-OtherFloor-v0"),
                                Group("voila", "mismatched", "voila/Hallway-v0"))
    home_good = judge(hallway(1.0), 0)  # imitates at home, 8 m worse on the other floor: across worlds
    assert home_good.verdict == claims.REPRODUCED and "difference +7.884 m [+" in home_good.measured
    assert "paired" in home_good.measured and "unpaired" in home_good.measured
    failed_at_home = judge(hallway(10.0), 0)  # lower distance on the new floor only because home failed
    assert failed_at_home.verdict == claims.NOT_REPRODUCED and "premise not met" in failed_at_home.measured


# -- controls ----------------------------------------------------------------------------------------
GATED = controlled(VOILA_BEATS_RANDOM, Group("voila", "matched", "train"))


@pytest.mark.parametrize("survival, shuffled, expected", [
    (5.0, 5.0, claims.REPRODUCED),                                      # VOILA beats both controls
    (1.0, 5.0, "not distinguishable from survival"),                    # survival drives as well
    (5.0, 1.2, "not distinguishable from the shuffled demonstration"),  # order of frames does not matter
    (1.0, 1.0, "not distinguishable from survival and from the shuffled demonstration"),
])
def test_a_voila_claim_needs_to_beat_its_controls(survival, shuffled, expected):
    summary = _summary({("voila", "matched"): 1.0, ("random", "none"): 9.0, ("survival", "matched"): survival,
                        ("voila-shuffled", "matched"): shuffled})
    assert VOILA_BEATS_RANDOM(summary, 0).verdict == claims.REPRODUCED  # against random alone
    assert GATED(summary, 0).verdict == expected


def test_control_gate_leaves_other_verdicts_and_names_missing_controls():
    worse = _summary({("voila", "matched"): 11.0, ("random", "none"): 9.0, ("survival", "matched"): 20.0,
                      ("voila-shuffled", "matched"): 20.0})
    assert GATED(worse, 0).verdict == claims.REVERSED  # beating the controls does not make it reproduced
    no_controls = _summary({("voila", "matched"): 1.0, ("random", "none"): 9.0})
    verdict = GATED(no_controls, 0)
    assert verdict.verdict == "reproduced (controls not run)" and "survival, voila-shuffled" in verdict.measured
    other_condition = _summary({("voila", "matched"): 1.0, ("random", "none"): 9.0,
                                ("survival", "mismatched"): 1.0, ("voila-shuffled", "mismatched"): 1.0})
    assert GATED(other_condition, 0).verdict == "reproduced (controls not run)"  # controls are per condition


def test_the_hallway_gates_on_the_blind_survival_control_the_road_does_not_need():
    hall_gated = controlled(VOILA_BEATS_RANDOM, Group("voila", "matched", "train"), claims.HALLWAY_CONTROLS)
    both = {("voila", "matched"): 1.0, ("random", "none"): 9.0, ("survival", "matched"): 5.0,
            ("voila-shuffled", "matched"): 5.0}
    blind_drives = _summary({**both, ("survival-blind", "matched"): 1.0})
    assert GATED(blind_drives, 0).verdict == claims.REPRODUCED  # the road's gate: survival and shuffled
    assert hall_gated(blind_drives, 0).verdict == "not distinguishable from blind survival"
    assert hall_gated(_summary({**both, ("survival-blind", "matched"): 5.0}), 0).verdict == claims.REPRODUCED
    not_run = hall_gated(_summary(both), 0)
    assert not_run.verdict == "reproduced (controls not run)" and "survival-blind" in not_run.measured


def test_claims_report_the_median_and_leave_one_out_range_and_robust_needs_both():
    summary = _summary({("voila", "matched"): 1.0, ("random", "none"): 5.0}, n_seeds=6)
    row = judge_claims(summary, (VOILA_BEATS_RANDOM,)).iloc[0]
    assert row["n_seeds"] == 6 and bool(row["robust"])
    assert row["leave_one_out_low_m"] <= row["diff_m"] <= row["leave_one_out_high_m"] < 0
    assert row["median_diff_m"] < 0
    # one seed far the other way: the mean's interval may still exclude 0, the leave-one-out range does not hold
    from benchmarks.analysis.metrics import Difference, leave_one_out_means

    gaps = np.array([-10.0, -9.0, -11.0, -10.0, 30.0])
    np.testing.assert_allclose(leave_one_out_means(gaps), [(gaps.sum() - g) / 4 for g in gaps])
    assert leave_one_out_means(gaps[:2]).size == 0
    base = dict(paired=True, paired_low=-5.0, paired_high=-1.0, unpaired_low=-5.0, unpaired_high=-1.0, n_seeds=5,
                mdd=1.0, seeds_needed=3.0)
    assert Difference(-3.0, -5.0, -1.0, median_gap=-2.0, leave_one_out_low=-4.0, leave_one_out_high=-0.5,
                      **base).robust
    assert not Difference(-3.0, -5.0, -1.0, median_gap=-2.0, leave_one_out_low=-4.0, leave_one_out_high=0.5,
                          **base).robust  # one seed out flips the sign
    assert not Difference(-3.0, -5.0, -1.0, median_gap=0.5, leave_one_out_low=-4.0, leave_one_out_high=-0.5,
                          **base).robust  # most seeds go the other way
    assert not Difference(-3.0, -5.0, 1.0, median_gap=-2.0, leave_one_out_low=-4.0, leave_one_out_high=-0.5,
                          **base).robust  # the interval holds 0: undecided, however robust the sign
    assert Difference(3.0, 1.0, 5.0, median_gap=2.0, leave_one_out_low=0.5, leave_one_out_high=4.0, **base).robust


def test_every_road_claim_is_judged_with_control_rows_and_missing_groups_say_no_data():
    full = _summary({("voila", "matched"): 1.0, ("voila", "mismatched"): 1.5, ("gaifo", "matched"): 3.0,
                     ("gaifo", "mismatched"): 5.0, ("random", "none"): 5.0,
                     ("survival", "matched"): 4.0, ("voila-shuffled", "matched"): 4.0,
                     ("survival", "mismatched"): 1.5, ("voila-shuffled", "mismatched"): 4.0})
    table = judge_claims(full, claims.claims_for(full)).set_index("claim")
    assert len(table) == len(claims.ROAD_CLAIMS)
    assert table.loc["4a-1", "verdict"] == claims.REPRODUCED
    assert table.loc["4b-2", "verdict"] == "not distinguishable from survival"
    assert table.loc["ctl-mismatched-train-survival", "verdict"] == claims.NOT_REPRODUCED + claims.UNDERPOWERED
    assert table.loc["ctl-matched-heldout-voila-shuffled", "verdict"] == claims.REPRODUCED
    partial = full[full["algorithm"] != "gaifo"]
    assert claims.NO_DATA in set(judge_claims(partial, claims.ROAD_CLAIMS)["verdict"])


def test_learners_are_judged_against_the_straight_reference_without_gating_the_paper_claims():
    means = {("voila", "matched"): 1.0, ("voila", "mismatched"): 6.0, ("gaifo", "matched"): 3.0,
             ("gaifo", "mismatched"): 3.0, ("random", "none"): 8.0, ("straight", "none"): 3.0,
             ("survival", "matched"): 4.0, ("voila-shuffled", "matched"): 4.0}
    table = judge_claims(_summary(means), claims.ROAD_CLAIMS).set_index("claim")
    refs = table[table.index.str.startswith("ref-")]
    assert len(refs) == 12 and set(refs.index) == {f"ref-{a}-{c}-{w}-straight" for a in ("voila", "gaifo", "gaifo-sac")
                                                   for c in ("matched", "mismatched") for w in ("train", "heldout")}
    assert (refs.loc[refs.index.str.startswith("ref-gaifo-sac-"), "verdict"] == claims.NO_DATA).all()  # not run
    assert refs.loc["ref-voila-matched-train-straight", "verdict"] == claims.REPRODUCED
    assert refs.loc["ref-voila-mismatched-heldout-straight", "verdict"] == claims.REVERSED
    assert refs.loc["ref-gaifo-matched-train-straight", "verdict"] == claims.NOT_REPRODUCED + claims.UNDERPOWERED
    assert table.loc["4a-1", "verdict"] == claims.REPRODUCED  # reported beside the paper's claims, not gating
    without = judge_claims(_summary({k: v for k, v in means.items() if k[0] != "straight"}),
                           claims.ROAD_CLAIMS).set_index("claim")
    assert (without.loc[refs.index, "verdict"] == claims.NO_DATA).all()


def test_gaifo_claims_are_read_again_for_gaifo_on_sac():
    means = {("voila", "matched"): 1.0, ("voila", "mismatched"): 2.0, ("gaifo-sac", "matched"): 4.0,
             ("gaifo-sac", "mismatched"): 9.0, ("random", "none"): 8.0,
             ("survival", "matched"): 6.0, ("voila-shuffled", "matched"): 6.0,
             ("survival", "mismatched"): 6.0, ("voila-shuffled", "mismatched"): 6.0}
    table = judge_claims(_summary(means), claims.ROAD_CLAIMS).set_index("claim")
    assert table.loc["4a-2s", "verdict"] == claims.REPRODUCED  # gaifo-sac beats random matched
    assert table.loc["4a-3s", "verdict"] == claims.REPRODUCED  # VOILA beats it
    assert table.loc["4b-1s", "verdict"].startswith(claims.REPRODUCED)  # it fails under mismatch (worse than random)
    assert "GAIfO (gaifo-sac)" in table.loc["4b-5s", "paper"]
    assert table.loc["4a-2", "verdict"] == claims.NO_DATA  # the PPO entry was not run


def test_cli_writes_md_and_csv_and_names_a_missing_summary(tmp_path, capsys):
    folder = tmp_path / "mismatch" / "quick"
    folder.mkdir(parents=True)
    assert claims.main([str(folder)]) == 2
    assert "summary.csv not found" in capsys.readouterr().err
    _summary({("voila", "matched"): 1.0, ("random", "none"): 5.0}).to_csv(folder / "summary.csv", index=False)
    assert claims.main([str(folder), "--out", str(tmp_path / "claims")]) == 0
    assert "4a-1" in (tmp_path / "claims.md").read_text()
    assert pd.read_csv(tmp_path / "claims.csv")["source"].iloc[0] == str(folder)
    differences = pd.read_csv(tmp_path / "claims_differences.csv")  # VOILA against what the folder has
    assert set(differences["against"]) == {"random"} and set(differences["where"]) == {"train", "heldout"}
    assert (differences["verdict"] == "better").all() and (differences["panel"] == "mismatch/quick").all()
    assert (tmp_path / "claims_differences.png").stat().st_size > 0
    # no oracle and no control in the folder: the power table has nothing to check, and says how to read it
    assert pd.read_csv(tmp_path / "claims_power.csv").empty
    assert "Can this suite decide?" in (tmp_path / "claims_power.md").read_text()


def test_voila_differences_pair_controls_by_condition_and_references_by_none():
    """VOILA 20 m matched / 40 m mismatched on every world; survival 30 m (both conditions), shuffled 20 m
    (matched only), straight 25 m: each difference is the construction's, to the bootstrap's scatter."""
    summary = _summary({("voila", "matched"): 20.0, ("voila", "mismatched"): 40.0, ("survival", "matched"): 30.0,
                        ("survival", "mismatched"): 30.0, ("voila-shuffled", "matched"): 20.0,
                        ("straight", "none"): 25.0})
    table = claims.voila_differences(summary).set_index(["where", "condition", "against"])
    assert list(table.index.get_level_values("where").unique()) == ["train", "heldout"]
    for where in ("train", "heldout"):
        assert table.loc[(where, "matched", "survival"), "diff_m"] == pytest.approx(-10.0, abs=1.0)
        assert table.loc[(where, "matched", "survival"), "verdict"] == "better"
        assert table.loc[(where, "mismatched", "survival"), "verdict"] == "worse"  # 40 against 30
        assert table.loc[(where, "matched", "voila-shuffled"), "diff_m"] == pytest.approx(0.0, abs=0.3)
        assert table.loc[(where, "matched", "voila-shuffled"), "unpaired_verdict"] == "not distinguishable"
        assert table.loc[(where, "mismatched", "straight"), "diff_m"] == pytest.approx(15.0, abs=1.0)
        assert (where, "mismatched", "voila-shuffled") not in table.index  # no shuffled run mismatched
        assert (where, "matched", "gaifo") not in table.index  # not run at all
    # equal by construction; on the held-out split this draw's paired percentile interval misses 0 by 8 mm
    # (five seeds' bootstrap intervals are narrow), on the training split it is wide and the gap tiny
    assert table.loc[("train", "matched", "voila-shuffled"), "verdict"] == "not distinguishable (underpowered)"
    assert table["paired"].all() and (table["n_seeds"] == 5).all()
