"""Profiles, suites, tables and figure functions on small hand-made frames."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from benchmarks.analysis.figures import (
    entry_bars,
    learning_curves,
    split_bars,
    track_bars,
    trajectory_overlay,
)
from benchmarks.analysis.tables import hausdorff_table, write_tables
from benchmarks.experiment.profiles import PROFILES, resolve_config
from benchmarks.experiment.spawns import eval_seeds
from benchmarks.experiment.suites import ROAD_ALL, SUITES, get_suite
from core.config import ConfigError


@pytest.mark.parametrize("name", list(PROFILES))
def test_every_profile_resolves_with_gaifo_at_ten_times_voila(name):
    config = resolve_config(name)
    assert config.gaifo.total_steps == 10 * config.voila.total_steps


@pytest.mark.parametrize("name", ["quick", "paper"])
def test_profiles_that_make_claims_run_enough_seeds(name):
    from benchmarks.analysis.claims import MIN_SEEDS

    assert resolve_config(name).seeds >= MIN_SEEDS == 5


def test_overrides_keep_the_budget_ratio_and_fail_loudly():
    config = resolve_config("smoke", {"voila.total_steps": "300"}, seeds=3)
    assert (config.voila.total_steps, config.gaifo.total_steps, config.seeds) == (300, 3000, 3)
    assert resolve_config("smoke", {"voila.total_steps": "300", "gaifo.total_steps": "640"}).gaifo.total_steps == 640
    with pytest.raises(ConfigError, match="unknown config key 'eval.episodes'"):
        resolve_config("smoke", {"eval.episodes": "3"})
    assert resolve_config("paper").content_hash() != resolve_config("quick").content_hash()
    assert resolve_config("quick", seeds=4).content_hash() == resolve_config("quick").content_hash()


def test_suites_declare_the_papers_grids():
    mismatch = get_suite("mismatch")
    assert mismatch.eval_worlds == ROAD_ALL and mismatch.train_worlds == ROAD_ALL[:2]
    ids = [c.id for c in mismatch.cells(seeds=2)]
    assert "voila__mismatched__seed1" in ids and "gaifo__matched__seed0" in ids and len(ids) == 30
    assert "gaifo-sac__matched__seed1" in ids and "gaifo-sac__mismatched__seed0" in ids
    # the oracles last: a folder made before them keeps its entries' order and adds theirs after
    assert ids[-4:] == ["oracle__none__seed0", "oracle__none__seed1", "oracle-ppo__none__seed0",
                        "oracle-ppo__none__seed1"]
    hallway = {(e.algorithm, e.condition) for e in SUITES["hallway"].entries}
    assert hallway == {("voila", "mismatched"), ("voila-lidar", "matched"), ("voila", "matched"),
                       ("suboptimal", "none"), ("random", "none"), ("oracle", "none"), ("oracle-ppo", "none")} | {
        (control, condition) for control in ("survival", "survival-blind", "voila-shuffled")
        for condition in ("matched", "mismatched")}  # the hallway adds the control that cannot see the video
    for suite in SUITES.values():  # every condition VOILA runs under has both controls
        entries = {(e.algorithm, e.condition) for e in suite.entries}
        for condition in {c for a, c in entries if a == "voila"}:
            assert {("survival", condition), ("voila-shuffled", condition)} <= entries, suite.name
            assert {"survival", "voila-shuffled"} <= set(suite.figure_algorithms), suite.name
    with pytest.raises(KeyError, match="valid suites"):
        get_suite("nope")


def test_eval_seeds_depend_on_seed_and_world_only():
    assert eval_seeds(0, "w", 3) == eval_seeds(0, "w", 3)
    assert eval_seeds(0, "w", 3) != eval_seeds(1, "w", 3) != eval_seeds(0, "v", 3)
    assert len(set(eval_seeds(0, "w", 5))) == 5


def test_common_eval_seeds_are_one_list_per_world_whatever_the_training_seed():
    common = eval_seeds(0, "w", 10, "common")
    assert all(eval_seeds(s, "w", 10, "common") == common for s in range(1, 6))
    assert common != eval_seeds(0, "v", 10, "common")
    assert len(set(common)) == 10
    assert not set(common) & {x for s in range(5) for x in eval_seeds(s, "w", 10)}  # not any seed's own list
    assert eval_seeds(3, "w", 5, "common") == common[:5]  # more episodes extend the list
    with pytest.raises(ValueError, match="unknown"):
        eval_seeds(0, "w", 3, "shared")


def _summary() -> pd.DataFrame:
    rows = []
    for algorithm, base in (("voila", 1.0), ("gaifo", 3.0)):
        for condition in ("matched", "mismatched"):
            for world, split in (("voila/Road-01-v0", "train"), ("voila/Road-03-v0", "heldout")):
                for seed, d in enumerate((base - 0.5, base + 0.5)):  # two seeds, one episode each
                    rows.append(dict(algorithm=algorithm, condition=condition, world=world, split=split, seed=seed,
                                     episode=0, hausdorff_m=d))
    return pd.DataFrame(rows)


def test_table_rows_and_values_by_hand(tmp_path):
    table = hausdorff_table(_summary())
    # 2 algorithms x 2 conditions x (2 worlds + 2 splits + 1 overall)
    assert len(table) == 20
    row = table[(table.algorithm == "gaifo") & (table.condition == "matched") & (table.world == "all")].iloc[0]
    assert (row.n_seeds, row.n_episodes, row.mean_m, row.iqm_m) == (2, 4, 3.0, 3.0)
    per_world = table[(table.algorithm == "voila") & (table.world == "voila/Road-01-v0")].iloc[0]
    assert per_world.mean_m == 1.0 and per_world.ci_low_m == pytest.approx(0.5) and per_world.ci_high_m == pytest.approx(1.5)
    paths = write_tables(table, tmp_path)
    md = paths[1].read_text()
    assert "| Road-01 | train |" in md and "voila (mismatched)" in md and "1.000 [0.500, 1.500]; IQM 1.000" in md
    assert "| voila (mismatched) | 2 | 4 |" in md  # seeds and episodes per entry


def test_figure_functions_return_figures():
    table = hausdorff_table(_summary())
    fig = track_bars(table, ("voila", "gaifo"))
    assert isinstance(fig, Figure) and len(fig.axes) == 2  # matched and mismatched panels
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels == ["Road-01*", "Road-03"]
    bars = [c for c in fig.axes[0].containers if type(c).__name__ == "BarContainer"]
    assert [len(b) for b in bars] == [2, 2]  # 2 algorithms x 2 worlds
    assert bars[1][0].get_height() == pytest.approx(3.0)  # gaifo on Road-01
    with pytest.raises(ValueError, match="no per-world rows"):
        track_bars(table, ("nope",))
    random_rows = [dict(algorithm="random", condition="none", world="voila/Road-03-v0", split="heldout", seed=0,
                        episode=e, hausdorff_m=d) for e, d in enumerate((7.0, 9.0))]
    fig = track_bars(hausdorff_table(pd.concat([_summary(), pd.DataFrame(random_rows)])), ("voila", "gaifo"))
    assert len(fig.axes) == 2  # the reference adds a dash to each panel, not a panel of its own
    dashes = [c for c in fig.axes[1].collections if c.get_label() == "random"]
    assert len(dashes) == 1 and dashes[0].get_segments()[0][0][1] == pytest.approx(8.0)  # random's mean
    assert "random" in [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    fig = entry_bars(table)  # one panel, 4 entries x 2 worlds
    bars = [c for c in fig.axes[0].containers if type(c).__name__ == "BarContainer"]
    assert len(fig.axes) == 1 and [len(b) for b in bars] == [2, 2, 2, 2]
    assert [b.get_label() for b in bars] == ["gaifo (matched)", "gaifo (mismatched)", "voila (matched)",
                                             "voila (mismatched)"]  # the table's order
    order = [("voila", "mismatched"), ("gaifo", "matched")]
    assert [b.get_label() for b in entry_bars(table, order).axes[0].containers
            if type(b).__name__ == "BarContainer"] == ["voila (mismatched)", "gaifo (matched)"]
    with pytest.raises(ValueError, match="no per-world rows"):
        entry_bars(table, [("nope", "none")])
    fig = split_bars(table)  # the headline: 4 entries x (training, held-out) from the table's split rows
    bars = [c for c in fig.axes[0].containers if type(c).__name__ == "BarContainer"]
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["training worlds", "held-out worlds"]
    assert [len(b) for b in bars] == [2, 2, 2, 2]
    for b, (alg, cond) in zip(bars, [("gaifo", "matched"), ("gaifo", "mismatched"), ("voila", "matched"),
                                     ("voila", "mismatched")], strict=True):
        want = table[(table.algorithm == alg) & (table.condition == cond) & (table.world == "all train")].mean_m
        assert b.get_label() == f"{alg} ({cond})" and b[0].get_height() == pytest.approx(float(want.iloc[0]))
    with pytest.raises(ValueError, match="no 'all train'"):
        split_bars(table, [("nope", "none")])
    deploy = table.assign(split=table["split"].replace({"heldout": "deploy"}),
                          world=table["world"].replace({"all heldout": "all deploy"}))
    labels = [t.get_text() for t in split_bars(deploy).axes[0].get_xticklabels()]
    assert labels == ["training worlds", "deployment worlds"]  # the hallway's floors
    line = np.stack([np.linspace(0, 10, 5), np.zeros(5)], axis=1)
    fig = trajectory_overlay(line, {"voila (mismatched)": [line + 0.3], "voila-lidar (matched)": [line - 0.2]})
    colors = [ln.get_color() for ln in fig.axes[0].get_lines()]
    assert colors == ["black", "tab:green", "tab:red"]
    curves = pd.DataFrame({"algorithm": "voila", "condition": "matched", "seed": [0, 0, 1, 1],
                           "step": [0, 10, 0, 10], "value": [0.0, 1.0, 0.0, 3.0]})
    fig = learning_curves(curves)
    mean_line = fig.axes[0].get_lines()[0]
    assert mean_line.get_ydata()[-1] == pytest.approx(2.0)  # mean of the two seeds' last values
    assert fig.axes[0].get_ylabel().startswith("training return (older run")  # no metric column: an old run
    fig = learning_curves(curves.assign(metric="returns/env_return"))
    assert fig.axes[0].get_ylabel().startswith("env return")  # the one curve whose meaning all learners share


def test_split_figure_names_every_registry_split_in_its_order():
    # a split the registry gains must get a label here too, or split_bars silently drops its bars
    from benchmarks.analysis.figures import SPLIT_NAMES
    from envs.registry import SPLITS

    assert tuple(SPLIT_NAMES) == SPLITS


def test_endings_table_counts_collisions_time_limits_and_early_ends_per_split():
    from benchmarks.analysis.tables import endings_table, time_limits

    summary = pd.DataFrame({
        "algorithm": "voila", "condition": "matched",
        "world": ["voila/Road-01-v0"] * 4 + ["voila/Road-03-v0"] * 2,
        "split": ["train"] * 4 + ["heldout"] * 2,
        "collided": [True, False, False, False, True, False],
        # the road's limit is 200: a collision on the last step is a collision, not a time limit
        "length_steps": [200, 200, 150, 40, 10, 200],
    })
    limits = time_limits(summary)
    assert limits == {"voila/Road-01-v0": 200, "voila/Road-03-v0": 200}
    assert time_limits(summary, eval_max_steps=150)["voila/Road-01-v0"] == 150  # eval.max_steps cuts sooner
    table = endings_table(summary, limits).set_index("split")
    assert list(table.index) == ["train", "heldout", "all"]
    train = table.loc["train"]
    assert (train.n_episodes, train.collided_share, train.time_limit_share, train.ended_early_share) == (
        4, 0.25, 0.25, 0.5)
    assert table.loc["all", "time_limit_share"] == pytest.approx(2 / 6)
    assert table.loc["all", "mean_steps"] == pytest.approx(800 / 6)
    shares = table[["collided_share", "time_limit_share", "ended_early_share"]].sum(axis=1)
    np.testing.assert_allclose(shares, 1.0)
    # with a 150-step cut the 150-step episode ran to its limit too
    assert endings_table(summary, time_limits(summary, 150)).set_index("split").loc["train", "time_limit_share"] == 0.5
