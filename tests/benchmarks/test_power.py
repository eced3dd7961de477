"""benchmarks.analysis.power: the suite's discriminative power against hand-computed cases."""

import numpy as np
import pandas as pd
import pytest
from scipy.stats import t

from benchmarks.analysis import power
from benchmarks.analysis.metrics import compare, seed_scores


def _episodes(algorithm, condition, values, world="voila/Road-01-v0", split="train"):
    """values float [S, E]: seed s's episode e on ``world``."""
    return pd.DataFrame([dict(algorithm=algorithm, condition=condition, world=world, split=split, seed=s, episode=e,
                              hausdorff_m=float(v))
                         for s, row in enumerate(np.asarray(values, float)) for e, v in enumerate(row)])


def test_t_half_width_is_the_closed_form():
    assert power.t_half_width(4.0, 5) == pytest.approx(t.ppf(0.975, 4) * np.sqrt(4.0 / 5))
    assert np.isnan(power.t_half_width(4.0, 1))


def test_seeds_for_half_width_is_the_fewest_that_meet_the_target():
    n = power.seeds_for_half_width(100.0, 5.0)
    assert power.t_half_width(100.0, int(n)) <= 5.0 < power.t_half_width(100.0, int(n) - 1)
    assert np.isnan(power.seeds_for_half_width(1e9, 0.01, max_seeds=50))


def test_variance_parts_split_a_hand_made_matrix():
    # seed 0: gaps 2, 4 (mean 3, var 2); seed 1: gaps 5, 7 (mean 6, var 2); one world, two episodes
    a = _episodes("voila", "matched", [[3, 5], [7, 9]])
    b = _episodes("survival", "matched", [[1, 1], [2, 2]])
    parts = power.variance_parts(a, b)
    np.testing.assert_allclose(parts["differences"], [3.0, 6.0])
    assert parts["var_total"] == pytest.approx(4.5)
    assert parts["var_episode"] == pytest.approx(1.0)  # var 2 over 2 episodes, both seeds
    assert parts["var_seed"] == pytest.approx(3.5)
    assert parts["n_seeds"] == 2 and parts["n_episodes"] == 2


def test_episodes_pair_by_index_not_by_order_of_rows():
    a = _episodes("voila", "matched", [[3, 5], [7, 9]])
    b = _episodes("survival", "matched", [[1, 1], [2, 2]]).iloc[::-1]
    np.testing.assert_allclose(power.variance_parts(a, b)["differences"], [3.0, 6.0])


def _suite(oracle_means, random_mean=80.0, voila_means=None, survival_means=None, episodes=4, seed=0):
    rng = np.random.default_rng(seed)
    frames = []
    for algorithm, condition, means in (("oracle", "none", oracle_means), ("random", "none", [random_mean] * 5),
                                        ("voila", "matched", voila_means), ("survival", "matched", survival_means)):
        if means is None:
            continue
        values = np.asarray(means, float)[:, None] + rng.normal(0, 0.5, (len(means), episodes))
        frames.append(_episodes(algorithm, condition, values))
    return pd.concat(frames, ignore_index=True)


def test_oracle_separation_in_half_widths():
    summary = _suite([3.0, 4.0, 2.0, 5.0, 3.5])
    row = power.oracle_separation(summary, "train")
    per_seed = summary[summary["algorithm"] == "oracle"].groupby("seed")["hausdorff_m"].mean().to_numpy()
    assert row["half_width_m"] >= power.t_half_width(np.var(per_seed, ddof=1), 5) - 1e-12
    assert row["ratio"] == pytest.approx(row["gap_m"] / row["half_width_m"])
    assert row["gap_m"] == pytest.approx(summary[summary["algorithm"] == "random"]["hausdorff_m"].mean()
                                         - per_seed.mean())
    assert row["meets"]
    spread = power.oracle_separation(_suite([3.0, 60.0, 2.0, 70.0, 3.5]), "train")
    assert not spread["meets"] and spread["seeds_needed"] > 5


def test_control_resolution_reports_the_verdicts_interval_and_its_projection():
    summary = _suite([3.0] * 5, voila_means=[30, 50, 20, 60, 40], survival_means=[35, 40, 30, 45, 50])
    row = power.control_resolution(summary, "voila", "matched", "survival", "train")
    d = compare(seed_scores(summary[summary["algorithm"] == "voila"]),
                seed_scores(summary[summary["algorithm"] == "survival"]))
    assert row["half_width_m"] == pytest.approx((d.high - d.low) / 2)
    assert row["value_m"] == pytest.approx(d.diff)
    assert row["meets"] == (row["half_width_m"] <= power.MAX_CONTROL_HALF_WIDTH_M)
    # the seeds' spread dominates (per-seed differences -5..+15 m, episode sd 0.5 m): more episodes barely help
    assert row["half_width_no_episode_noise_m"] <= row["half_width_4x_episodes_m"]
    assert row["half_width_4x_episodes_m"] > 0.9 * power.t_half_width(row["sd_seed_m"] ** 2
                                                                        + row["sd_episode_m"] ** 2, 5)
    assert row["sd_episode_m"] < 1.0 < row["sd_seed_m"]


def test_power_table_has_a_row_per_split_check_and_control_present():
    summary = _suite([3.0] * 5, voila_means=[30] * 5, survival_means=[35] * 5)
    table = power.power_table(summary)
    assert list(table["check"]) == ["oracle separation", "voila (matched) - control"]
    assert list(table["against"]) == ["random", "survival"]  # no voila-shuffled rows: none in the summary
    assert "Can this suite decide?" in power.power_markdown(table)


def test_the_ppo_oracle_gets_its_own_separation_row():
    summary = _suite([3.0] * 5)
    ppo = summary[summary["algorithm"] == "oracle"].assign(algorithm="oracle-ppo",
                                                             hausdorff_m=lambda d: d["hausdorff_m"] + 20.0)
    table = power.power_table(pd.concat([summary, ppo], ignore_index=True))
    rows = table.set_index("check").loc[["oracle separation", "oracle-ppo separation"]]
    assert rows["gap_m"].iloc[0] == pytest.approx(rows["gap_m"].iloc[1] + 20.0)


def test_one_seed_gives_no_half_width_and_does_not_meet_the_bar():
    row = power.oracle_separation(_suite([3.0]), "train")
    assert np.isnan(row["half_width_m"]) and np.isnan(row["ratio"]) and not row["meets"]


def test_the_control_bar_is_the_domains():
    road = _suite([3.0] * 5, voila_means=[30, 34, 27, 33, 29], survival_means=[31] * 5)
    hallway = road.assign(world="voila/Hallway-v0")
    unknown = road.assign(world="voila/Nowhere-v0")
    assert power.control_bar_m(road) == power.CONTROL_HALF_WIDTH_BAR_M["road"]
    assert power.control_bar_m(hallway) == power.CONTROL_HALF_WIDTH_BAR_M["hallway"]
    assert power.control_bar_m(unknown) == power.MAX_CONTROL_HALF_WIDTH_M
    # the same paired interval (per-seed differences -1, 3, -4, 2, -2 m) meets the road's bar, not the hallway's
    rows = {name: power.power_table(s).set_index("check").loc["voila (matched) - control"]
            for name, s in (("road", road), ("hallway", hallway))}
    assert rows["road"]["half_width_m"] == pytest.approx(rows["hallway"]["half_width_m"])
    assert 1.3 < rows["road"]["half_width_m"] < 8.0
    assert rows["road"]["bar"] == "half-width <= 8 m" and rows["hallway"]["bar"] == "half-width <= 1.3 m"
    assert rows["road"]["meets"] and not rows["hallway"]["meets"]
