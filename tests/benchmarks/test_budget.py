"""benchmarks.runner.budget: budget parsing, the flattening rule, the wall-time model, the figure, and one tiny
end-to-end curve run (smoke profile: real worlds, RAE, VOILA and the random reference) with resume."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from benchmarks.analysis import curves
from benchmarks.analysis.figures import budget_curves
from benchmarks.experiment.profiles import get_profile, resolve_config
from benchmarks.experiment.suites import Entry, Suite, get_suite
from benchmarks.runner import budget, sizing

REPO = Path(__file__).resolve().parents[2]


def test_parse_steps_and_select_curves():
    assert budget.parse_steps("2000,4000, 8000") == (2000, 4000, 8000)
    for bad in ("", "4000,2000", "0,10", "1k"):
        with pytest.raises(ValueError, match="--steps"):
            budget.parse_steps(bad)
    assert {(e.algorithm, e.condition) for e in budget.select_curves("voila", "road")} == {
        ("voila", "matched"), ("voila", "mismatched")}
    assert budget.select_curves("voila", "hallway") == (budget.CurveEntry("hallway", "voila", "mismatched"),)
    with pytest.raises(ValueError, match="not a curve entry"):
        budget.select_curves("voila-lidar", None)
    with pytest.raises(ValueError, match="--domains"):
        budget.select_curves(None, "moon")


def test_curves_cover_the_issue_and_gaifo_gets_ten_times():
    names = {(e.domain, e.algorithm, e.condition) for e in budget.CURVES}
    for wanted in [("road", "voila", "matched"), ("road", "voila", "mismatched"), ("road", "survival", "mismatched"),
                   ("road", "gaifo", "matched"), ("road", "gaifo", "mismatched"), ("hallway", "voila", "mismatched")]:
        assert wanted in names
    assert budget.CurveEntry("road", "gaifo", "matched").steps_per_budget_step == 10
    assert budget.CurveEntry("road", "voila", "matched").steps_per_budget_step == 1
    assert budget.CurveEntry("road", "random", "none").steps_per_budget_step == 0
    suite = budget.curve_suite("road", budget.CURVES)
    assert suite.eval_worlds == suite.train_worlds == ("voila/Road-01-v0", "voila/Road-02-v0")  # never held out
    config = budget.stage_config(resolve_config("quick"), 8000, 500)
    assert (config.voila.total_steps, config.gaifo.total_steps) == (8000, 80_000)
    assert config.voila.checkpoint_every_steps == 500
    assert config.gaifo.checkpoint_every_steps == config.gaifo.n_envs * config.gaifo.n_steps
    assert budget.checkpoint_every([2000, 4000]) == 500 and budget.checkpoint_every([20, 40]) == 5


@pytest.mark.parametrize(("means", "expected"), [
    ([60.0, 40.0, 30.0, 29.5, 29.0], 8000),   # 30 -> best later 29.0: 1.0 m <= max(1, 1.5) -> flat at 8000
    ([60.0, 59.5, 59.4, 59.0, 58.9], 2000),   # never moves by more than 1 m
    ([60.0, 50.0, 40.0, 30.0, 20.0], None),   # still improving by 10 m at the second-to-last budget
    ([60.0, 40.0, 45.0, 30.0, 44.0], 16000),  # 40 at 4000 is beaten by 30 later: not flat until 16000
])
def test_flattening_budget_hand_computed(means, expected):
    assert curves.flattening_budget([2000, 4000, 8000, 16000, 32000], means) == expected


def test_flattening_budget_relative_tolerance_and_bad_input():
    # at 100 m the 5% tolerance (5 m) is wider than 1 m: a 4 m gain later is "flat"
    assert curves.flattening_budget([1, 2, 3], [100.0, 96.0, 96.0]) == 1
    assert curves.flattening_budget([1, 2, 3], [100.0, 94.0, 94.0]) == 2
    assert curves.flattening_budget([1], [5.0]) is None
    with pytest.raises(ValueError, match="equal 1-d"):
        curves.flattening_budget([1, 2], [1.0])


def test_suite_wall_time_hand_computed():
    suite = Suite("t", "", ("w",), ("w", "v"), (Entry("voila", "matched"), Entry("gaifo", "matched"),
                                                 Entry("random", "none")))
    config = resolve_config("smoke", {"eval.episodes_per_world": 2}, seeds=2)
    costs = sizing.StepCosts(sac_s=0.1, ppo_s=0.01, eval_s=0.5, episode_steps=10.0, prepare_s=100.0)
    # eval per cell: 2 worlds x 2 episodes x 10 steps x 0.5 s = 20 s; voila 1000 x 0.1 + 20 = 120 s,
    # gaifo 10000 x 0.01 + 20 = 120 s, random 20 s; 2 seeds each = 2 x 260 s over 2 workers -> 260 s + 100 s
    assert sizing.suite_wall_s(suite, config, 1000, workers=2, costs=costs) == pytest.approx(360.0)
    assert sizing.suite_wall_s(suite, config, 1000, workers=1, costs=costs) == pytest.approx(620.0)
    # largest multiple of 500 within 0.1 h = 360 s: 1000 fits exactly, 1500 does not
    assert sizing.largest_budget_within(0.1, suite, config, 2, costs) == 1000


def _table(voila_means, domain="road"):
    rows = []
    for condition in ("matched", "mismatched"):
        for b, m in zip([2000, 4000, 8000], voila_means, strict=True):
            rows.append({"domain": domain, "algorithm": "voila", "condition": condition, "budget_steps": b,
                         "mean_m": m, "ci_low_m": m - 2, "ci_high_m": m + 2, "n_seeds": 2, "env_steps": b})
    rows.append({"domain": domain, "algorithm": "random", "condition": "none", "budget_steps": 0, "mean_m": 80.0,
                 "ci_low_m": 79.0, "ci_high_m": 81.0, "n_seeds": 2, "env_steps": 0})
    return pd.DataFrame(rows)


def test_suggestion_takes_the_smaller_bound_and_says_which():
    cheap = sizing.StepCosts(sac_s=1e-4, ppo_s=1e-5, eval_s=1e-5, prepare_s=0.0)
    flat = sizing.suggestion(_table([60.0, 30.0, 29.8]), cheap)
    assert flat["flatten_steps"] == 4000 and flat["standard_voila_steps"] == 4000
    assert flat["bound_applied"] == "where VOILA flattens" and flat["bound_steps"] > 4000
    dear = sizing.suggestion(_table([60.0, 30.0, 29.8]), sizing.StepCosts(sac_s=1.0))
    assert dear["standard_voila_steps"] == dear["bound_steps"] < 4000
    assert dear["bound_applied"] == "the wall-time bound"
    rising = sizing.suggestion(_table([60.0, 40.0, 20.0]), cheap)
    assert rising["flatten_by_condition"] == {"matched": None, "mismatched": None}
    assert "has not flattened" in rising["flatten_note"] and rising["flatten_steps"] is None
    assert rising["standard_voila_steps"] == 8000 and "try larger budgets" in rising["bound_applied"]
    dear_rising = sizing.suggestion(_table([60.0, 40.0, 20.0]), sizing.StepCosts(sac_s=1.0))
    assert dear_rising["standard_voila_steps"] == dear_rising["bound_steps"] < 8000
    assert "suggested standard budget: 8000 SAC" in sizing.suggestion_text(rising)
    # evaluation alone over the bound: no budget fits, and the text says what the untrained suite costs
    over = sizing.suggestion(_table([60.0, 30.0, 29.8]), sizing.StepCosts(sac_s=1e-4, ppo_s=1e-5, eval_s=1.0))
    assert over["bound_steps"] == 0 and over["untrained_mismatch_h"] > sizing.WALL_BOUND_H
    assert f"evaluation alone take {over['untrained_mismatch_h']:.1f} h" in sizing.suggestion_text(over)


def test_budget_curves_figure_from_a_synthetic_table():
    fig = budget_curves(_table([60.0, 30.0, 29.8]), flatten_steps=4000)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.get_xscale() == "log"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "voila (matched)" in labels and "random (untrained)" in labels and "VOILA flat at 4000" in labels
    with pytest.raises(ValueError, match="no rows"):
        budget_curves(_table([np.nan, np.nan, np.nan]).query("algorithm == 'voila'"))


def test_standard_v1_profile_is_the_smaller_of_flattening_and_wall_time_bound_and_keeps_the_gaifo_ratio():
    import dataclasses

    from benchmarks.experiment.profiles import STANDARD_FLATTENS_AT_STEPS

    config = resolve_config(get_profile("standard-v1"))
    assert config.seeds == 5 and config.gaifo.total_steps == 10 * config.voila.total_steps
    # the 2-hour bound at the measured step costs (StepCosts' defaults) on the mismatch suite as it was then
    # (before the oracles and gaifo-sac were entries of it)
    suite = get_suite("mismatch")
    then = dataclasses.replace(suite, entries=tuple(e for e in suite.entries
                                                    if not e.algorithm.startswith("oracle") and e.algorithm != "gaifo-sac"))
    bound = sizing.largest_budget_within(2.0, then, config, 2, sizing.StepCosts())
    assert bound == 6000  # the curves' suggestion.json; a changed suite or cost model changes it
    assert config.voila.total_steps == min(STANDARD_FLATTENS_AT_STEPS, bound)
    # everything but the budget is quick's: profiles scale budgets, never the method
    quick = resolve_config("quick").to_dict()
    for section in ("rae", "eval", "demo"):
        assert config.to_dict()[section] == quick[section]
    # and its config hash is the one its committed folders were made with (they resume)
    assert config.content_hash() == resolve_config("quick").content_hash()


def test_standard_profile_is_the_paired_protocol_with_a_budget_per_domain():
    from benchmarks.experiment.profiles import STANDARD_VOILA_STEPS

    for domain, steps in STANDARD_VOILA_STEPS.items():
        config = resolve_config("standard", domain=domain)
        assert (config.voila.total_steps, config.gaifo.total_steps) == (steps, 10 * steps)
        assert config.eval.episodes_per_world == 10 and config.eval.spawns == "common" and config.encoder_per_seed
        # every learner reads the controls in its input: equal representations
        assert config.voila.policy_action == config.gaifo.policy_action == "controls"
    assert resolve_config("standard-v1").voila.policy_action == "action"  # its folders were made with a_{t-1}
    quick = resolve_config("quick").to_dict()
    assert resolve_config("standard").to_dict()["rae"] == quick["rae"]  # the same encoder recipe, drawn per seed


def test_every_sac_learner_starts_its_entropy_coefficient_low_and_standard_v2_keeps_the_roads_old_start():
    # at SB3's 1.0 the entropy term a living step earns outweighs the hallway's 0.3 m of progress a step, and
    # made the road's VOILA park (its reward pays ~0.7 a step)
    hallway, road = resolve_config("standard", domain="hallway"), resolve_config("standard", domain="road")
    assert hallway.voila.ent_coef == road.voila.ent_coef == "auto_0.05"
    # the road's config is the domain-free one: a tool that names no domain resolves the road's
    assert road.content_hash() == resolve_config("standard").content_hash()
    # standard-v2 is standard but for the road's entropy start: the hallway's config (and hash) is shared
    v2_road, v2_hallway = resolve_config("standard-v2", domain="road"), resolve_config("standard-v2", domain="hallway")
    assert v2_road.voila.ent_coef == "auto" and v2_hallway.content_hash() == hallway.content_hash()
    differing = {k for k, v in road.to_dict()["voila"].items() if v2_road.to_dict()["voila"][k] != v}
    assert differing == {"ent_coef"} and road.to_dict()["gaifo"] == v2_road.to_dict()["gaifo"]
    # the committed folders made at each protocol hold its hash, so they resume and redraw under it
    for folder, profile, domain in (("results/mismatch/standard-v2", "standard-v2", "road"),
                                    ("results/height-sweep/standard-v2", "standard-v2", "road"),
                                    ("results/mismatch/standard", "standard", "road"),
                                    ("results/height-sweep/standard", "standard", "road"),
                                    ("results/hallway/standard", "standard", "hallway")):
        record = json.loads((REPO / folder / "experiment.json").read_text())
        assert record["config_hash"] == resolve_config(profile, domain=domain).content_hash(), folder


def test_each_domains_curves_train_with_that_domains_profile_settings():
    entries = budget.select_curves("oracle", None)
    configs = budget.curve_configs(get_profile("standard"), {}, 2, entries)
    assert set(configs) == {"road", "hallway"} and all(c.seeds == 2 for c in configs.values())
    assert configs["hallway"].voila.ent_coef == configs["road"].voila.ent_coef == "auto_0.05"
    # a --set still wins over a domain's settings
    assert budget.curve_configs(get_profile("standard"), {"voila.ent_coef": "auto_0.2"}, 2,
                                entries)["hallway"].voila.ent_coef == "auto_0.2"


def test_oracle_budget_is_where_the_oracle_reaches_90_percent_of_its_best_gain_over_random():
    # gains over random (80 m): 20, 50, 58, 60 m -> 90% of the best (54 m) first reached at 8000
    assert curves.oracle_budget([2000, 4000, 8000, 16000], [60.0, 30.0, 22.0, 20.0], 80.0) == 8000
    assert curves.oracle_budget([2000, 4000], [60.0, 20.0], 80.0, share=0.3) == 2000
    assert curves.oracle_budget([2000, 4000], [81.0, 85.0], 80.0) is None  # never beats random
    assert curves.oracle_budget([2000, 4000], [np.nan, 20.0], 80.0) is None
    with pytest.raises(ValueError, match="equal"):
        curves.oracle_budget([2000], [1.0, 2.0], 80.0)


def test_oracle_suggestion_per_domain_takes_the_smaller_of_the_oracle_budget_and_the_bound():
    table = _table([60.0, 30.0, 29.8])
    oracle = pd.DataFrame([{"domain": "road", "algorithm": "oracle", "condition": "none", "budget_steps": b,
                            "mean_m": m, "ci_low_m": m, "ci_high_m": m, "n_seeds": 2, "env_steps": b}
                           for b, m in ((2000, 50.0), (4000, 12.0), (8000, 10.0))])
    table = pd.concat([table, oracle], ignore_index=True)
    cheap = sizing.StepCosts(sac_s=1e-4, ppo_s=1e-5, eval_s=1e-5, prepare_s=0.0)
    road = sizing.suggestion(table, cheap)["by_oracle"]["road"]
    assert road["oracle_90_steps"] == 4000 and road["standard_voila_steps"] == 4000
    assert "90%" in road["rule"] and "hallway" not in sizing.suggestion(table, cheap)["by_oracle"]
    dear = sizing.suggestion(table, sizing.StepCosts(sac_s=1.0))["by_oracle"]["road"]
    assert dear["standard_voila_steps"] == dear["bound_steps"] < 4000 and "wall-time bound" in dear["rule"]
    assert "road: oracle 2000: 50.0 m" in sizing.suggestion_text(sizing.suggestion(table, cheap))


def test_cli_bad_input_is_one_line(tmp_path, capsys):
    assert budget.main(["--steps", "4000,2000", "--results-dir", str(tmp_path)]) == 2
    assert "strictly increasing" in capsys.readouterr().err
    assert budget.main(["--set", "voila.total_steps=5", "--results-dir", str(tmp_path)]) == 2
    assert "use --steps" in capsys.readouterr().err
    assert budget.main(["--profile", "nope", "--results-dir", str(tmp_path)]) == 2
    assert not (tmp_path / "budget-curves").exists()
    assert budget.main(["--list", "--profile", "quick"]) == 0
    assert "gaifo:mismatched" in capsys.readouterr().out


# 6-step training episodes: an off-policy checkpoint waits for an episode end, so every stage has one
ARGS = ["--profile", "smoke", "--seeds", "1", "--only", "voila:mismatched,random", "--domains", "road",
        "--workers", "1", "--quiet", "--set", "eval.max_steps=10", "--set", "voila.max_episode_steps=6"]


@pytest.fixture(scope="module")
def curve_root(tmp_path_factory):
    """One training world (Road-01: the smoke suite's, so demos and RAE come from the session cache)."""
    results = tmp_path_factory.mktemp("budget-results")
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(budget.DOMAIN_WORLDS, "road", ("voila/Road-01-v0",))
        assert budget.main([*ARGS, "--steps", "12,24", "--results-dir", str(results)]) == 0
        yield results


@pytest.mark.long  # trains a curve
def test_tiny_curve_run_end_to_end(curve_root):
    root = curve_root / "budget-curves" / "smoke"
    runs = root / "road" / "runs"
    committed = sorted(p.name for p in runs.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert committed == ["random__none__seed0__steps0", "voila__mismatched__seed0__steps12",
                         "voila__mismatched__seed0__steps24"]
    # one training run, observed at both budgets: one train folder, stage configs with each budget
    assert sorted(p.name for p in (runs / ".train").iterdir()) == ["random__none__seed0", "voila__mismatched__seed0"]
    for b in (12, 24):
        cell = runs / f"voila__mismatched__seed0__steps{b}"
        assert json.loads((cell / "config.json").read_text())["voila"]["total_steps"] == b
        meta = json.loads((cell / "meta.json").read_text())
        assert meta["env_steps"] == b and meta["trained_meta"]["total_steps"] == b
        assert meta["git"]["commit"] and meta["packages"]["stable-baselines3"]
        assert 0 < meta["train_cpu_s"] and 0 < meta["eval_cpu_s"]  # contention-free costs for the bound
        assert (cell / "manifest.json").is_file()
    second = json.loads((runs / "voila__mismatched__seed0__steps24" / "meta.json").read_text())
    # resumed from its own checkpoint (taken at an episode end before step 12), not from the final model
    assert 0 < second["resumed_from_step"] == second["trained_meta"]["resumed_from_step"] < 12
    assert second["redone_steps"] == 12 - second["resumed_from_step"]
    summary = pd.read_csv(root / "summary.csv")
    assert set(summary["budget_steps"]) == {0, 12, 24} and set(summary["world"]) == {"voila/Road-01-v0"}
    assert len(summary) == 3 and (summary["hausdorff_m"] > 0).all()
    # the behaviour columns of a suite's summary, from the cells' trajectories (no normalised score over budgets)
    behaviour = summary[["progress_m", "completed", "parked", "cross_track_m", "ndtw"]]
    assert behaviour.notna().all().all() and (summary["progress_m"] < 120).all()
    assert "normalised_hausdorff" not in summary.columns
    curves = pd.read_csv(root / "curves.csv")
    assert {"mean_m", "ci_low_m", "ci_high_m", "env_steps"} <= set(curves.columns)
    assert (root / "figures" / "budget_curves.png").stat().st_size > 5000
    s = json.loads((root / "suggestion.json").read_text())
    assert s["budgets_tried"] == [12, 24] and s["costs"]["source"].startswith("measured by this curve run (CPU seconds")
    plan = json.loads((root / "budget.json").read_text())
    assert plan["budgets_steps"] == [12, 24] and plan["checkpoint_every_steps"] == 3


@pytest.mark.long  # trains a curve
def test_rerun_skips_and_a_larger_budget_extends_the_same_run(curve_root, capsys):
    root = curve_root / "budget-curves" / "smoke"
    runs = root / "road" / "runs"
    before = (runs / "voila__mismatched__seed0__steps12" / "manifest.json").read_text()
    assert budget.main([*ARGS, "--steps", "12,24,36", "--results-dir", str(curve_root)]) == 0
    assert "[skip]" in capsys.readouterr().out  # the reference: evaluated once
    assert (runs / "voila__mismatched__seed0__steps12" / "manifest.json").read_text() == before
    third = json.loads((runs / "voila__mismatched__seed0__steps36" / "meta.json").read_text())
    assert 12 <= third["resumed_from_step"] < 24 and third["env_steps"] == 36  # from a checkpoint, not scratch
    assert (runs / ".train" / "voila__mismatched__seed0" / "finals" / "model_24.zip").is_file()
    assert json.loads((root / "budget.json").read_text())["budgets_steps"] == [12, 24, 36]
    # a budget below what the run has trained cannot be added (the run is past it)
    assert budget.main([*ARGS, "--steps", "30", "--results-dir", str(curve_root)]) == 1
    assert "can only extend a run" in capsys.readouterr().err


def test_a_resume_from_anything_but_the_newest_checkpoint_fails_loudly():
    budget._check_resume({"resumed_from_step": 35}, 35, "voila__matched__seed0__steps80")
    budget._check_resume({"resumed_from": "/r/.train/g/checkpoints/gaifo_2048_steps.zip"}, 2048, "g")
    budget._check_resume({"resumed_from": None}, 0, "g")
    budget._check_resume({}, 12, "a trainer that does not say")
    with pytest.raises(RuntimeError, match="resumed from step 40, its newest checkpoint is at step 35"):
        budget._check_resume({"resumed_from_step": 40}, 35, "voila__matched__seed0__steps80")  # the final model
    with pytest.raises(RuntimeError, match="FINAL_MODELS"):
        budget._check_resume({"resumed_from": None}, 2048, "g")  # restarted from scratch past a checkpoint


def test_measured_costs_prefer_cpu_seconds_and_fall_back_to_wall():
    """A curve run beside other work reads slow in wall seconds; CPU seconds are what one idle core spends."""
    def meta(algorithm, steps, resumed, wall, cpu=None, eval_wall=10.0, eval_cpu=None, eval_steps=100):
        m = {"algorithm": algorithm, "budget_steps": steps, "env_steps": steps, "resumed_from_step": resumed,
             "train_s": wall, "eval_s": eval_wall, "eval_steps": eval_steps}
        if cpu is not None:
            m.update(train_cpu_s=cpu, eval_cpu_s=eval_cpu)
        return m

    summary = pd.DataFrame({"domain": ["road"] * 2, "budget_steps": [2000, 2000], "length_steps": [100, 140]})
    wall_only = [meta("voila", 2000, 1000, wall=150.0), meta("gaifo", 20000, 10000, wall=220.0),
                 meta("random", 0, 0, wall=0.0)]
    costs = sizing.measured_costs(summary, wall_only)
    assert costs.sac_s == pytest.approx(0.15) and costs.ppo_s == pytest.approx(0.022)
    assert costs.eval_s == pytest.approx(20.0 / 200) and costs.episode_steps == pytest.approx(120)
    assert "wall seconds of 2" in costs.source
    # the same cells with CPU seconds (load from other work: wall 2.4x CPU) plus an older wall-only one
    with_cpu = [meta("voila", 2000, 1000, wall=150.0, cpu=62.0, eval_cpu=5.0),
                meta("gaifo", 20000, 10000, wall=220.0, cpu=90.0, eval_cpu=5.0),
                meta("survival", 1000, 0, wall=999.0)]
    costs = sizing.measured_costs(summary, with_cpu)
    assert costs.sac_s == pytest.approx(0.062) and costs.ppo_s == pytest.approx(0.009)
    assert costs.eval_s == pytest.approx(10.0 / 200) and "CPU seconds of 2" in costs.source
    assert sizing.measured_costs(summary.iloc[:0], []).sac_s == sizing.StepCosts().sac_s


def test_curves_markdown_has_a_row_per_entry_and_a_column_per_budget():
    table = _table([60.0, 30.0, 29.8])
    table.loc[len(table)] = {"domain": "road", "algorithm": "gaifo", "condition": "matched", "budget_steps": 2000,
                             "mean_m": 40.0, "ci_low_m": np.nan, "ci_high_m": np.nan, "n_seeds": 1, "env_steps": 20000}
    lines = curves.curves_markdown(table).splitlines()
    assert lines[0] == "| domain | entry | 2000 steps | 4000 steps | 8000 steps |"
    rows = {line.split(" | ")[1]: line for line in lines[2:]}
    assert set(rows) == {"gaifo (matched)", "random (none)", "voila (matched)", "voila (mismatched)"}
    assert "| 30.0 [28.0, 32.0] (2) |" in rows["voila (matched)"]
    assert rows["gaifo (matched)"].endswith("| 40.0 (1) |  |  |")  # one seed: no interval; later budgets empty
    assert rows["random (none)"].count("80.0 (2)") == 3  # the untrained reference in every column
