"""The plan a run prints before its first cell and the progress line after each: costs from the folder's own
finished cells where it has them, else the step-cost table."""

import json

import pytest

from benchmarks.experiment.profiles import resolve_config
from benchmarks.experiment.store import Layout
from benchmarks.experiment.suites import Cell, get_suite
from benchmarks.runner.plan import (
    Progress,
    RunPlan,
    default_cell_s,
    format_duration,
    measured_cell_s,
    plan_run,
)
from benchmarks.runner.sizing import DEFAULT_STEP_COSTS


def _finished(root, cell_id, train_s, eval_s):
    folder = root / "runs" / cell_id
    folder.mkdir(parents=True)
    algorithm = cell_id.split("__")[0]
    (folder / "meta.json").write_text(json.dumps({"algorithm": algorithm, "train_s": train_s, "eval_s": eval_s}))


def test_a_folders_finished_cells_calibrate_the_estimate_of_their_algorithm(tmp_path):
    _finished(tmp_path, "voila__mismatched__seed0", 200.0, 100.0)
    _finished(tmp_path, "voila__mismatched__seed1", 300.0, 0.0)
    (tmp_path / "runs" / "oracle__none__seed0").mkdir()  # no meta: not counted, not fatal
    assert measured_cell_s(Layout(tmp_path)) == {"voila": 300.0}
    suite, config = get_suite("mismatch"), resolve_config("standard", domain="road")
    cells = [Cell("voila", "mismatched", 2), Cell("gaifo", "matched", 0)]
    plan = plan_run(cells, 2, suite, config, Layout(tmp_path), workers=2)
    assert plan.to_run["voila__mismatched__seed2"] == 300.0 and plan.calibrated == ("voila",)
    gaifo_s = (config.gaifo.total_steps * DEFAULT_STEP_COSTS.ppo_s + len(suite.eval_worlds)
               * config.eval.episodes_per_world * DEFAULT_STEP_COSTS.episode_steps * DEFAULT_STEP_COSTS.eval_s)
    assert plan.to_run["gaifo__matched__seed0"] == pytest.approx(gaifo_s)
    assert default_cell_s("random", suite, config) < default_cell_s("voila", suite, config)  # no training
    text = plan.text()
    assert text.startswith("plan: 2 cell(s) to train, 2 already finished; about ")
    assert "core-hours" in text and "on 2 worker(s)" in text and "finished voila cells" in text


def test_the_wall_time_packs_cells_onto_the_workers_and_durations_read_plainly():
    plan = RunPlan({"a": 3600.0, "b": 1800.0, "c": 1800.0}, skipped=0, workers=2)
    assert plan.core_hours == 2.0 and plan.wall_s == 3600.0
    assert RunPlan({"a": 60.0}, 0, workers=4).wall_s == 60.0
    assert [format_duration(s) for s in (10, 125, 3725)] == ["< 1 min", "2 min", "1 h 02 min"]


def test_progress_says_cells_done_elapsed_and_time_left_scaled_by_how_the_cells_ran():
    now = [0.0]
    plan = RunPlan({"a": 600.0, "b": 600.0, "c": 1200.0}, skipped=0, workers=1)
    progress = Progress(plan, clock=lambda: now[0])
    now[0] = 1200.0  # the first cell took twice its estimate: the rest will too
    assert progress.update("a") == "progress: 1/3 cells, 20 min elapsed, about 1 h 00 min left"
    now[0] = 1800.0
    assert progress.update("b") == "progress: 2/3 cells, 30 min elapsed, about 30 min left"
    now[0] = 3000.0
    assert progress.update("c") == "progress: 3/3 cells, 50 min elapsed"
