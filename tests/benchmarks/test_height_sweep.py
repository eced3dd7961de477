"""The height-sweep suite: registry-driven cells, a valid rig and demonstration at every height, the
condition -> rig hook, the scores and the sweep figure from synthetic numbers, and its --list."""

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from benchmarks.analysis.figures import height_sweep
from benchmarks.diagnostics import heights
from benchmarks.experiment.suites import (
    HEIGHT_SWEEP_M,
    Entry,
    HeightSweepProvider,
    condition_height_m,
    get_suite,
    height_condition,
)
from benchmarks.experiment.worlds import demo_rig
from envs.registry import get_rig
from envs.road import ROAD_RIGS, sweep_rig

SUITE = get_suite("height-sweep")


def test_the_suite_lists_its_cells_from_the_height_table():
    conditions = [height_condition(h) for h in HEIGHT_SWEEP_M]
    assert conditions == ["height-1.2m", "height-2.0m", "height-2.8m", "height-3.6m", "height-4.4m"]
    entries = {(e.algorithm, e.condition) for e in SUITE.entries}
    for c in conditions:
        assert ("voila", c) in entries and ("gaifo", c) in entries
    for control in ("survival", "voila-shuffled"):  # both controls at every height
        assert [e.condition for e in SUITE.entries if e.algorithm == control] == conditions
    assert [e.algorithm for e in SUITE.entries if e.condition == "none"] == ["expert", "random", "straight",
                                                                              "oracle", "oracle-ppo"]
    assert len(SUITE.cells(3)) == 3 * (5 * len(HEIGHT_SWEEP_M) + 5)
    assert SUITE.train_worlds == ("voila/Road-01-v0", "voila/Road-02-v0")
    assert SUITE.eval_worlds == tuple(f"voila/Road-{i:02d}-v0" for i in range(3, 13))  # held-out only
    assert {SUITE.provider.split(w) for w in SUITE.eval_worlds} == {"heldout"}
    assert [condition_height_m(c) for c in conditions] == list(HEIGHT_SWEEP_M)
    assert condition_height_m("mismatched") is None
    with pytest.raises(ValueError, match="height-2.0m"):
        Entry("voila", "height-2m")  # a typo is still an error


@pytest.mark.parametrize("height_m", HEIGHT_SWEEP_M)
def test_every_height_yields_a_valid_rig(height_m):
    rig = sweep_rig(height_m)
    car, truck = ROAD_RIGS["car"], ROAD_RIGS["truck"]
    assert rig.name == height_condition(height_m) and rig.height_m == height_m and rig.fov_deg == car.fov_deg
    # pitch linear in height through the car and the truck: -4.375 deg per metre above 1.2 m
    assert rig.pitch_deg == pytest.approx(-5.0 - 4.375 * (height_m - 1.2))
    assert rig.pitch_deg == pytest.approx(car.pitch_deg + (truck.pitch_deg - car.pitch_deg)
                                          * (height_m - car.height_m) / (truck.height_m - car.height_m))
    # the optical axis meets the road 12.5-14 m ahead at every height, as the car's and the truck's do
    assert 12.5 < height_m / math.tan(math.radians(-rig.pitch_deg)) < 14.0
    assert get_rig("voila/Road-01-v0", rig) is rig  # a camera the road worlds accept
    provider = HeightSweepProvider()
    assert demo_rig(provider, "voila/Road-01-v0", height_condition(height_m)) == rig
    assert demo_rig(provider, "voila/Road-01-v0", "mismatched") == "truck"


def test_the_ends_of_the_sweep_are_the_registered_rigs():
    for height, name in ((1.2, "car"), (2.8, "truck")):
        rig, registered = sweep_rig(height), ROAD_RIGS[name]
        assert (rig.height_m, rig.pitch_deg, rig.fov_deg) == (registered.height_m, registered.pitch_deg,
                                                              registered.fov_deg)
    with pytest.raises(ValueError, match="unknown condition"):
        demo_rig(HeightSweepProvider(), "voila/Road-01-v0", "height-sideways")


def test_every_height_renders_a_real_view_and_higher_sees_more_road():
    """One road env, the expert's spawn pose, every sweep camera: non-blank frames that differ from one
    height to the next, and (pybullet's segmentation) more of the road surface the higher the camera."""
    import gymnasium

    import envs  # noqa: F401
    from envs.scene import camera

    env = gymnasium.make("voila/Road-01-v0", rig="car", resolution=48)
    try:
        env.reset(seed=0)
        base = env.unwrapped
        pose = (30.0, base.track.ego_lane_y_m, 0.0)
        road_ids = [b for b, prim in zip(base.bodies, base._scene()[0], strict=True) if prim.tag == "road"]
        frames, road = [], []
        for height in HEIGHT_SWEEP_M:
            rig = sweep_rig(height)
            frames.append(base.render_pose(pose, 48, rig).astype(np.int16))
            seg = camera.segmentation(base.client_id, camera.view_matrix(*pose, rig), rig, 48)
            road.append(float(np.isin(seg, road_ids).mean()))
    finally:
        env.close()
    assert all(f.std() > 10.0 for f in frames)
    assert all(np.abs(a - b).mean() > 2.0 for a, b in zip(frames, frames[1:], strict=False))
    assert road == sorted(road) and road[-1] > road[0]


def _check_demo_at(height_m: float) -> None:
    """Recorded through the harness's own path (provider.demo_path), passed by the shared demo check,
    and its sidecar records the sweep rig."""
    import json

    from envs.demos import check_demo_file, sidecar_path

    provider = HeightSweepProvider()
    rig = demo_rig(provider, "voila/Road-01-v0", height_condition(height_m))
    path = provider.demo_path("voila/Road-01-v0", rig, resolution_px=64, seed=0)
    assert len(check_demo_file(path)) == 64  # sha256 of a demo that passed check_demo
    meta = json.loads(sidecar_path(path).read_text())
    assert meta["rig_config"]["height_m"] == height_m and meta["rig_config"]["pitch_deg"] == rig.pitch_deg


def test_the_highest_camera_yields_a_valid_demonstration():
    _check_demo_at(max(HEIGHT_SWEEP_M))  # the far end of the sweep, the one likeliest to fail the check


@pytest.mark.slow
@pytest.mark.parametrize("height_m", HEIGHT_SWEEP_M)
def test_every_height_yields_a_valid_demonstration(height_m):
    _check_demo_at(height_m)


def _summary():
    """Two seeds per learner and height on two held-out worlds (values hand-picked), references, a train row."""
    rows = []
    for algorithm, base in (("voila", 30.0), ("gaifo", 60.0)):
        for height in (1.2, 2.8):
            for seed, delta in ((0, -2.0), (1, 2.0)):
                for world in ("voila/Road-03-v0", "voila/Road-04-v0"):
                    rows.append((algorithm, height_condition(height), world, "heldout", seed,
                                 base + 10 * (height - 1.2) + delta))
    for seed in (0, 1):
        for height in (1.2, 2.8):
            rows.append(("survival", height_condition(height), "voila/Road-03-v0", "heldout", seed, 40.0 + seed))
        rows.append(("voila-shuffled", "height-1.2m", "voila/Road-03-v0", "heldout", seed, 50.0))
        rows.append(("random", "none", "voila/Road-03-v0", "heldout", seed, 80.0))
        rows.append(("straight", "none", "voila/Road-03-v0", "heldout", seed, 70.0))
    rows.append(("voila", "height-1.2m", "voila/Road-01-v0", "train", 0, 999.0))  # not held out: ignored
    return pd.DataFrame(rows, columns=["algorithm", "condition", "world", "split", "seed", "hausdorff_m"])


def test_height_scores_hand_computed():
    scores = heights.height_scores(_summary()).set_index(["algorithm", "condition"])
    assert scores.loc[("voila", "height-1.2m"), "mean_m"] == pytest.approx(30.0)
    assert scores.loc[("voila", "height-2.8m"), "mean_m"] == pytest.approx(46.0)
    assert scores.loc[("gaifo", "height-2.8m"), "height_gap_m"] == pytest.approx(1.6)
    assert scores.loc[("survival", "height-1.2m"), "mean_m"] == pytest.approx(40.5)
    assert math.isnan(scores.loc[("random", "none"), "height_m"])
    # two seeds at -2 / +2 m: the seed bootstrap's interval spans them
    assert scores.loc[("voila", "height-1.2m"), ["ci_low_m", "ci_high_m"]].tolist() == pytest.approx([28.0, 32.0])
    with pytest.raises(ValueError, match="no rows on split"):
        heights.height_scores(_summary(), split="deploy")


def test_height_differences_judge_each_learner_against_controls_and_references_per_height():
    table = heights.height_differences(_summary()).set_index(["height_m", "learner", "against"])
    # Road-03 is the only world survival has: voila 28 / 32 there against survival 40 / 41
    row = table.loc[(1.2, "voila", "survival")]
    # paired by seed (seed 0: 28 - 40 = -12, seed 1: 32 - 41 = -9): the verdict's interval is the envelope of
    # the paired bootstrap [-12, -9] and the paired t interval, -10.5 +- 12.706 * 1.5 (df 1): two seeds
    # decide nothing, and the table says so; the unpaired bootstrap is kept beside it
    assert row["diff_m"] == pytest.approx(-10.5) and row["verdict"] == "not distinguishable (underpowered)"
    assert [row["ci_low_m"], row["ci_high_m"]] == pytest.approx([-10.5 - 12.7062 * 1.5, -10.5 + 12.7062 * 1.5],
                                                                abs=1e-3)
    # unpaired: the two-group bootstrap's [-13, -8] widened to Welch's t on the same per-seed scores
    from scipy.stats import ttest_ind

    welch = ttest_ind([28.0, 32.0], [40.0, 41.0], equal_var=False).confidence_interval(0.95)
    assert [row["unpaired_ci_low_m"], row["unpaired_ci_high_m"]] == pytest.approx([welch.low, welch.high])
    assert welch.low < -13.0 and welch.high > -8.0 and row["unpaired_verdict"] == "not distinguishable"
    assert table.loc[(2.8, "voila", "survival"), "diff_m"] == pytest.approx(5.5)  # 46 m against 40.5 m
    assert table.loc[(1.2, "voila", "random"), "diff_m"] == pytest.approx(-50.0)  # references: condition none
    assert table.loc[(2.8, "gaifo", "straight"), "diff_m"] == pytest.approx(76.0 - 70.0)
    assert (2.8, "voila", "voila-shuffled") not in table.index  # no shuffled cells at 2.8 m: left out
    text = heights.differences_markdown(table.reset_index())
    # voila's first column is gaifo (the paper's comparison), then the controls
    assert "| 1.2 | voila | **-30.0 [-30.0, -30.0]** | -10.5 [-29.6, +8.6] |" in text
    # a decided difference is bold either way: gaifo further from the path than survival at 1.2 m
    assert "| 1.2 | gaifo |  | **+19.5 [+0.4, +38.6]** |" in text
    assert text.index("| 1.2 | voila |") < text.index("| 1.2 | gaifo |")  # SWEEP_LEARNERS' order, not a-z
    assert "- voila-shuffled [m]" in text and "- gaifo-sac [m]" not in text  # no gaifo-sac cells: no column


def test_height_gap_effects_pair_each_entry_with_its_own_1_2_m_cells():
    summary = _summary()
    effects = heights.height_gap_effects(summary).set_index(["learner", "height_m"])
    # voila: 44 / 48 m at 2.8 m against 28 / 32 m at 1.2 m, seed by seed +16 and +16
    row = effects.loc[("voila", 2.8)]
    assert row["diff_m"] == pytest.approx(16.0) and row["paired"] and row["n_seeds"] == 2
    assert [row["ci_low_m"], row["ci_high_m"]] == pytest.approx([16.0, 16.0]) and row["verdict"] == "worse"
    assert effects.loc[("gaifo", 2.8), "height_gap_m"] == pytest.approx(1.6)
    assert effects.loc[("survival", 2.8), "diff_m"] == pytest.approx(0.0)  # 40 / 41 m at both heights
    assert effects.loc[("survival", 2.8), "verdict"] != "worse"
    assert "voila-shuffled" not in effects.index.get_level_values("learner")  # no cell above 1.2 m
    assert (("voila", 1.2)) not in effects.index  # nothing is compared with itself
    # one seed at 2.8 m against two at 1.2 m: the unpaired interval decides, and the table says so
    unequal = heights.height_gap_effects(summary[~((summary["algorithm"] == "voila") & (summary["seed"] == 1)
                                                   & (summary["condition"] == "height-2.8m"))])
    assert not unequal.set_index(["learner", "height_m"]).loc[("voila", 2.8), "paired"]
    text = heights.gap_effects_markdown(heights.height_gap_effects(summary))
    assert "| voila | " in text and "**+16.0 [+16.0, +16.0]** (2)" in text and "2.8 m - 1.2 m" in text


def test_height_differences_compare_voila_with_both_gaifo_entries_never_itself():
    summary = _summary()
    sac = summary[summary["algorithm"] == "gaifo"].assign(algorithm="gaifo-sac", hausdorff_m=lambda f: f["hausdorff_m"] - 5)
    table = heights.height_differences(pd.concat([summary, sac], ignore_index=True))
    assert not (table["learner"] == table["against"]).any()
    pick = table.set_index(["height_m", "learner", "against"])
    assert pick.loc[(1.2, "voila", "gaifo"), "diff_m"] == pytest.approx(30.0 - 60.0)
    assert pick.loc[(1.2, "voila", "gaifo-sac"), "diff_m"] == pytest.approx(30.0 - 55.0)
    assert pick.loc[(2.8, "gaifo-sac", "survival"), "diff_m"] == pytest.approx(71.0 - 40.5)


def test_height_sweep_figure_from_a_synthetic_summary():
    scores = heights.height_scores(_summary())
    diagnostics = heights.diagnostics_by_height(pd.DataFrame({
        "height_m": [1.2, 1.2, 2.8, 2.8], "height_gap_m": [0.0, 0.0, 1.6, 1.6], "world": ["a", "b", "a", "b"],
        "tracking_accuracy": [1.0, 0.9, 0.5, 0.3], "retrieval_accuracy": [1.0, 1.0, 0.9, 0.8],
        "alive_margin": [0.6, 0.5, 0.2, 0.1]}))
    assert diagnostics["tracking_accuracy"].tolist() == pytest.approx([0.95, 0.4])
    fig = height_sweep(scores, diagnostics)
    assert isinstance(fig, Figure)
    left, right = fig.axes
    labels = [t.get_text() for t in left.get_legend().get_texts()]
    assert {"voila", "gaifo", "survival control (95%)", "voila-shuffled control", "random", "straight"} <= set(labels)
    assert sorted(line.get_ydata()[0] for line in left.get_lines() if line.get_linestyle() in ("--", "-.")) == [70.0, 80.0]
    # the oracles, one row each (condition none): a dotted line at their distance, the ceiling
    with_oracle = pd.concat([scores, pd.DataFrame([{"algorithm": "oracle", "condition": "none", "mean_m": 9.0,
                                                    "ci_low_m": 7.0, "ci_high_m": 12.0}])], ignore_index=True)
    left = height_sweep(with_oracle, diagnostics).axes[0]
    dotted = [line for line in left.get_lines() if line.get_linestyle() == ":" and line.get_marker() == "None"]
    assert [line.get_ydata()[0] for line in dotted] == [9.0] and left.get_ylim()[0] == 0.0
    assert "oracle (progress reward)" in [t.get_text() for t in left.get_legend().get_texts()]
    one_band = scores[~((scores["algorithm"] == "survival") & (scores["height_m"] > 2.0))]
    assert isinstance(height_sweep(one_band, diagnostics), Figure)  # survival at one height: a band for all
    assert "tracking accuracy" in [t.get_text() for t in right.get_legend().get_texts()]
    with pytest.raises(ValueError, match="no scores"):
        height_sweep(scores.iloc[0:0], diagnostics)


def test_sweep_rig_text_round_trips_through_diagnose():
    from algorithms.voila.diagnose import parse_rig

    for height in HEIGHT_SWEEP_M:
        rig = parse_rig(heights.sweep_rig_text(height), "voila/Road-01-v0")
        want = sweep_rig(height)
        assert (rig.height_m, rig.pitch_deg, rig.fov_deg) == (want.height_m, want.pitch_deg, want.fov_deg)


def test_list_and_redraw_of_a_height_sweep_folder(tmp_path, capsys):
    from benchmarks.analysis import figures
    from benchmarks.runner.driver import main

    assert main(["--suite", "height-sweep", "--list", "--profile", "standard", "--seeds", "3"]) == 0
    out = capsys.readouterr().out
    assert "grid of height-sweep on standard: 90 cells" in out and "gaifo__height-4.4m__seed2" in out
    assert "gaifo-sac__height-4.4m__seed2" in out
    # the harness's own redraw copes with the sweep's conditions (a published folder: summary.csv only)
    summary = _summary()
    for column, value in (("suite", "height-sweep"), ("profile", "smoke"), ("episode", 0), ("collided", False),
                          ("length_steps", 100), ("return", 0.0), ("eval_seed", 1), ("trajectory_key", "w00_e00")):
        summary[column] = value
    summary.to_csv(tmp_path / "summary.csv", index=False)
    assert figures.main([str(tmp_path)]) == 0
    assert (tmp_path / "figures" / "hausdorff_by_entry.png").is_file()
    # ... also with the suite's figure algorithms, which leave no matched / mismatched / none row
    assert figures.draw_suite_report(tmp_path, SUITE.figure_algorithms)
    assert (tmp_path / "figures" / "hausdorff_per_world.png").stat().st_size > 5000


def test_diagnostics_before_the_sweep_runs_reuse_saved_ones_and_draw_the_reward_figure(tmp_path, capsys):
    """``--profile`` on a folder with no run: diagnose (here: every height already saved, so nothing is
    computed) and draw figures/reward_by_height.png; without ``--profile`` a missing folder is one line."""
    from benchmarks.experiment.suites import HEIGHT_SWEEP_M, ROAD_TRAIN, height_condition
    from core.atomic import write_json

    root = tmp_path / "height-sweep" / "standard"
    for k, height in enumerate(HEIGHT_SWEEP_M):
        for world in ROAD_TRAIN:
            write_json(root / "diagnostics" / f"{height_condition(height)}__{world.replace('/', '_')}.json", {
                "world": world, "height_m": height, "height_gap_m": round(height - 1.2, 6),
                "tracking_accuracy": 1.0 - 0.2 * k, "retrieval_accuracy": 1.0 - 0.15 * k,
                "alive_margin": 0.6 - 0.1 * k, "reward_beats_offset": max(0.5, 1.0 - 0.25 * k),
                "world_version": 0})
    assert heights.main([str(root), "--profile", "standard", "--quiet"]) == 0
    assert (root / "figures" / "reward_by_height.png").stat().st_size > 5000
    table = pd.read_csv(root / "diagnostics.csv")
    assert len(table) == len(HEIGHT_SWEEP_M) * len(ROAD_TRAIN)
    assert not (root / "experiment.json").exists()  # the sweep itself has not run
    capsys.readouterr()
    assert heights.main([str(tmp_path / "nowhere")]) == 2
    assert "--profile" in capsys.readouterr().err


def test_saved_diagnostics_from_another_world_version_are_diagnosed_again(tmp_path, monkeypatch):
    """A diagnosis saved on another declared version of the world (the road before its spawns changed) is
    redone; one saved on the same version is reused, whatever the envs code's hash is now, and one saved
    before versions were declared counts as the version its recorded hash maps to."""
    from benchmarks.experiment.profiles import resolve_config
    from core.atomic import write_json

    calls = []

    def fake(world, height, config, progress=False):
        calls.append((world, height))
        return {"world": world, "height_m": height, "height_gap_m": height - 1.2, "tracking_accuracy": 0.5}

    monkeypatch.setattr(heights, "diagnose_height", fake)
    folder = tmp_path / "diagnostics"
    current = {"world": "x/W-v0", "height_m": 1.2, "height_gap_m": 0.0, "tracking_accuracy": 1.0,
               "world_version": 0, "worlds_code": "an-older-hash"}
    write_json(folder / "height-1.2m__x_W-v0.json", current)
    write_json(folder / "height-2.0m__x_W-v0.json", {**current, "height_m": 2.0, "world_version": 1})
    unversioned = {k: v for k, v in current.items() if k != "world_version"}
    write_json(folder / "height-2.8m__x_W-v0.json", {**unversioned, "height_m": 2.8})
    write_json(folder / "height-3.6m__x_W-v0.json", {**unversioned, "height_m": 3.6, "worlds_code": "486593092bcb"})
    said = []
    table = heights.run_diagnostics(tmp_path, resolve_config("smoke"), heights=(1.2, 2.0, 2.8, 3.6),
                                    worlds=("x/W-v0",), progress=False, say=said.append)
    assert calls == [("x/W-v0", 2.0), ("x/W-v0", 2.8)]  # same version and the legacy hash reused
    assert said[0].endswith("again (saved on world version 1)") and said[1].endswith("(saved on world version None)")
    assert table["tracking_accuracy"].tolist() == [1.0, 0.5, 0.5, 1.0]
    assert table["world_version"].tolist()[:3] == [0, 0, 0] and pd.isna(table["world_version"].iloc[3])
