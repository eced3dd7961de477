"""The height sweep reads the road suite's matched / mismatched (and none) cells as its 1.2 m / 2.8 m (and none)
cells only when they are the same runs, names where each row came from, and compares the cells both folders have;
a suite's folder reads another protocol's cells of learners the difference does not reach (PPO across SAC's
entropy start) on the same terms."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import borrow
from benchmarks.analysis.borrow import (
    BORROW_RECORD,
    BORROWED_TABLE,
    borrow_rows,
    config_differences,
    record_borrow,
    same_camera,
    with_borrowed,
)
from benchmarks.diagnostics import heights
from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.store import Layout, StoreError

HELDOUT = ("voila/Road-03-v0", "voila/Road-04-v0")
ENCODERS = {0: "a" * 64, 1: "b" * 64}


def _episodes(suite, algorithm, condition, seed, worlds, base_m):
    return [{"suite": suite, "profile": "standard", "algorithm": algorithm, "condition": condition, "world": w,
             "split": "train" if w.endswith(("01-v0", "02-v0")) else "heldout", "seed": seed, "episode": e,
             "hausdorff_m": base_m + int(w[-5:-3]) + e + seed} for w in worlds for e in range(2)]


def _folder(root, suite, eval_worlds, cells, config=None, encoders=ENCODERS):
    """A results folder with experiment.json, summary.csv (no runs/, so it is read as it is) and encoders.csv.
    cells: (algorithm, condition, seed, base_m)."""
    root.mkdir(parents=True)
    (root / "experiment.json").write_text(json.dumps({
        "config": (config or ExperimentConfig()).to_dict(), "suite": suite, "profile": "standard",
        "eval_worlds": list(eval_worlds), "world_versions": {w: 0 for w in eval_worlds}}))
    rows = [r for a, c, s, base in cells for r in _episodes(suite, a, c, s, eval_worlds, base)]
    pd.DataFrame(rows).to_csv(root / "summary.csv", index=False)
    pd.DataFrame([{"cell": f"{a}__{c}__seed{s}", "rae_seed": s, "rae_sha256": encoders[s]} for a, c, s, _ in cells
                  if a != "random"]).to_csv(root / "encoders.csv", index=False)
    return pd.DataFrame(rows)


@pytest.fixture()
def folders(tmp_path):
    road = tmp_path / "mismatch" / "standard"
    _folder(road, "mismatch", ("voila/Road-01-v0", "voila/Road-02-v0", *HELDOUT),
            [(a, c, s, base) for s in (0, 1) for a, c, base in
             (("voila", "matched", 30.0), ("voila", "mismatched", 40.0), ("survival", "matched", 70.0),
              ("survival", "mismatched", 75.0), ("random", "none", 80.0), ("oracle", "none", 10.0))])
    sweep = tmp_path / "height-sweep" / "standard"
    own = _folder(sweep, "height-sweep", HELDOUT,
                  [("voila", "height-1.2m", s, 30.0) for s in (0, 1)]
                  + [("voila", "height-2.0m", s, 50.0) for s in (0, 1)] + [("oracle", "none", 0, 10.0)])
    return road, sweep, own


def test_the_sweep_borrows_only_its_own_seeds_when_the_road_folder_holds_more(tmp_path):
    road = tmp_path / "mismatch" / "standard"
    encoders = {**ENCODERS, 2: "c" * 64}
    _folder(road, "mismatch", HELDOUT, [(a, c, s, 40.0) for s in (0, 1, 2) for a, c in
                                        (("voila", "mismatched"), ("survival", "mismatched"))], encoders=encoders)
    sweep = tmp_path / "height-sweep" / "standard"
    two_seeds = ExperimentConfig()
    two_seeds.seeds = 2
    own = _folder(sweep, "height-sweep", HELDOUT, [("voila", "height-1.2m", s, 30.0) for s in (0, 1)],
                  config=two_seeds)
    rows = borrow_rows(sweep, road, own).rows  # seed 2 has no draw in the sweep: not read, not refused
    assert sorted(set(rows["seed"])) == [0, 1] and set(rows["algorithm"]) == {"voila", "survival"}


def test_the_cells_the_sweep_lacks_are_borrowed_relabelled_on_its_worlds_only(folders):
    road, sweep, own = folders
    borrowed = borrow_rows(sweep, road, own)
    rows = borrowed.rows
    # survival at both heights (the sweep has none) and the reference, never VOILA at 1.2 m (it has its own)
    assert set(zip(rows["algorithm"], rows["condition"], strict=True)) == {
        ("voila", "height-2.8m"), ("survival", "height-1.2m"), ("survival", "height-2.8m"), ("random", "none"),
        ("oracle", "none")}
    assert sorted(set(rows.loc[rows["algorithm"] == "oracle", "seed"])) == [1]  # the sweep has its own seed 0
    assert set(rows["world"]) == set(HELDOUT) and set(rows["split"]) == {"heldout"}  # not the training tracks
    assert set(rows.loc[rows["condition"] == "height-2.8m", "borrowed_from"]) >= {
        "mismatch/standard/survival__mismatched__seed0", "mismatch/standard/voila__mismatched__seed1"}
    survival = rows[(rows["algorithm"] == "survival") & (rows["condition"] == "height-1.2m") & (rows["seed"] == 1)]
    # seed 1 of survival matched on Road-03: 70 + 3 + episode + 1
    assert sorted(survival.loc[survival["world"] == "voila/Road-03-v0", "hausdorff_m"]) == [74.0, 75.0]
    # VOILA at 1.2 m and the oracle's seed 0 are in both: compared episode by episode, equal
    checks = borrowed.checks.set_index(["algorithm", "condition", "seed"])
    assert list(checks.index) == [("oracle", "none", 0), ("voila", "height-1.2m", 0), ("voila", "height-1.2m", 1)]
    assert (checks["n_episodes"] == 4).all() and (checks["max_abs_diff_m"] == 0).all()
    table = borrowed.table()
    assert list(table["kind"].value_counts().sort_index()) == [9, 3]  # 9 borrowed cells, 3 compared


def test_a_difference_in_the_cells_both_have_is_measured_not_hidden(folders):
    road, sweep, own = folders
    shifted = own.assign(hausdorff_m=own["hausdorff_m"] + np.where(own["seed"] == 1, 0.5, 0.0))
    checks = borrow_rows(sweep, road, shifted).checks.set_index(["algorithm", "seed"])
    assert checks.loc[("voila", 0), "max_abs_diff_m"] == 0
    assert checks.loc[("voila", 1), "max_abs_diff_m"] == pytest.approx(0.5)


def test_another_config_or_encoder_is_refused_in_one_line(tmp_path, folders):
    road, sweep, own = folders
    other = tmp_path / "other" / "standard"
    config = ExperimentConfig.from_dict({**ExperimentConfig().to_dict(),
                                         "voila": {**ExperimentConfig().to_dict()["voila"], "total_steps": 123}})
    _folder(other, "mismatch", HELDOUT, [("survival", "matched", 0, 70.0)], config=config)
    with pytest.raises(StoreError, match=r"config differs .* in voila\.total_steps"):
        borrow_rows(sweep, other, own)
    drawn = tmp_path / "drawn" / "standard"
    _folder(drawn, "mismatch", HELDOUT, [("survival", "matched", 0, 70.0)], encoders={0: "c" * 64})
    with pytest.raises(StoreError, match="survival__matched__seed0: its encoder .* seed-0"):
        borrow_rows(sweep, drawn, own)


def test_the_config_check_ignores_defaults_and_names_real_differences():
    base = ExperimentConfig().to_dict()
    assert config_differences(base, ExperimentConfig.from_dict(base).to_dict()) == []
    more_seeds = {**base, "seeds": base["seeds"] + 9}  # a folder extended to more seeds is the same run
    assert config_differences(base, more_seeds) == []
    changed = {**more_seeds, "rae_seed": base["rae_seed"] + 1}
    assert config_differences(base, changed) == ["rae_seed"]


def test_the_road_cameras_are_the_sweeps_at_1_2_and_2_8_m_only():
    assert same_camera("matched", 1.2) and same_camera("mismatched", 2.8)
    assert not same_camera("matched", 2.0) and not same_camera("mismatched", 1.2)


def test_borrowed_markdown_says_what_was_read_and_how_the_shared_cells_compare(folders):
    road, sweep, own = folders
    text = heights.borrowed_markdown(borrow_rows(sweep, road, own), road)
    assert "| survival | height-1.2m | 0, 1 | 2 | mismatch/standard (2) |" in text
    assert "| voila | height-2.8m | 0, 1 | 2 | mismatch/standard (2) |" in text
    assert "| random | none | 0, 1 | 2 | mismatch/standard (2) |" in text and "| oracle | none | 1 | 1 |" in text
    assert "3 cells, 12 episodes, largest |Hausdorff difference| 0.0e+00 m" in text


def test_the_command_names_a_missing_borrow_folder(folders, tmp_path, capsys):
    _road, sweep, _own = folders
    assert heights.main([str(sweep), "--no-diagnostics", "--borrow", str(tmp_path / "nowhere")]) == 2
    assert "--borrow" in capsys.readouterr().err and (sweep / "height_sweep.csv").exists() is False


def test_a_cell_whose_encoder_is_not_recorded_is_refused(tmp_path, folders):
    _road, sweep, own = folders
    partial = tmp_path / "partial" / "standard"
    _folder(partial, "mismatch", HELDOUT, [("survival", "matched", s, 70.0) for s in (0, 1)])
    table = pd.read_csv(partial / "encoders.csv")
    table[table["rae_seed"] == 0].to_csv(partial / "encoders.csv", index=False)  # seed 1's row lost
    with pytest.raises(StoreError, match=r"survival__matched__seed1: its encoder \(unrecorded\)"):
        borrow_rows(sweep, partial, own)


# -- one suite's cells across a config difference their learner does not read ------------------------------
def _entropy_config(start: str) -> ExperimentConfig:
    config = ExperimentConfig()
    config.override("voila.ent_coef", start)
    return config


@pytest.fixture()
def protocols(tmp_path):
    """A road folder at SAC's entropy start 0.05 (VOILA, the references, one own PPO cell) and its predecessor
    at 1.0 (every entry, PPO's seed 0 identical)."""
    worlds = ("voila/Road-01-v0", "voila/Road-02-v0", *HELDOUT)
    new, old = tmp_path / "mismatch" / "standard", tmp_path / "mismatch" / "standard-v2"
    own = _folder(new, "mismatch", worlds,
                  [(a, c, s, base) for s in (0, 1) for a, c, base in
                   (("voila", "matched", 12.0), ("random", "none", 80.0), ("oracle", "none", 4.0))]
                  + [("gaifo", "matched", 0, 50.0)], config=_entropy_config("auto_0.05"))
    _folder(old, "mismatch", worlds,
            [(a, c, s, base) for s in (0, 1) for a, c, base in
             (("voila", "matched", 52.0), ("gaifo", "matched", 50.0), ("oracle-ppo", "none", 6.0),
              ("random", "none", 80.0), ("oracle", "none", 4.0))], config=_entropy_config("auto"))
    return new, old, own


def test_ppo_cells_are_read_across_sacs_entropy_start_and_a_shared_cell_is_compared(protocols):
    new, old, own = protocols
    record_borrow(new, old, ("gaifo", "oracle-ppo"))
    record = json.loads((new / BORROW_RECORD).read_text())
    assert record["source"] == "../standard-v2" and record["differing_keys"] == ["voila.ent_coef"]
    merged, borrowed = with_borrowed(Layout(new), own)
    rows = borrowed.rows
    # the PPO cells the folder lacks, never its own gaifo seed 0, never a SAC entry (VOILA at 1.0 stays out)
    assert set(zip(rows["algorithm"], rows["seed"], strict=True)) == {("gaifo", 1), ("oracle-ppo", 0), ("oracle-ppo", 1)}
    assert set(rows["borrowed_from"]) == {"mismatch/standard-v2/gaifo__matched__seed1",
                                          "mismatch/standard-v2/oracle-ppo__none__seed0",
                                          "mismatch/standard-v2/oracle-ppo__none__seed1"}
    assert len(merged) == len(own) + len(rows) and merged["borrowed_from"].isna().sum() == len(own)
    assert merged.loc[merged["algorithm"] == "voila", "hausdorff_m"].min() == 12.0 + 1  # the folder's own VOILA
    checks = borrowed.checks
    assert list(checks["algorithm"]) == ["gaifo"] and checks["max_abs_diff_m"].iloc[0] == 0
    # a folder without borrowed.json reads as it is
    assert with_borrowed(Layout(old), own) == (own, None)


def test_the_normalised_score_of_borrowed_rows_is_this_folders(protocols):
    new, old, own = protocols
    own = own.assign(normalised_hausdorff=np.nan)
    record_borrow(new, old, ("oracle-ppo",))
    merged, _ = with_borrowed(Layout(new), own)
    ppo = merged[(merged["algorithm"] == "oracle-ppo") & (merged["world"] == "voila/Road-03-v0")
                 & (merged["seed"] == 0) & (merged["episode"] == 0)]
    # (random - x) / (random - oracle) with this folder's means on Road-03: random 80+3+0.5+0.5, oracle 4+3+1
    random_m, oracle_m, x = 84.0, 8.0, 6.0 + 3
    assert ppo["normalised_hausdorff"].iloc[0] == pytest.approx((random_m - x) / (random_m - oracle_m))


def test_a_learner_that_reads_a_differing_key_is_refused_in_one_line(protocols):
    new, old, _own = protocols
    with pytest.raises(StoreError, match=r"cannot borrow voila .* read voila\.ent_coef"):
        record_borrow(new, old, ("voila",))
    assert not (new / BORROW_RECORD).exists()
    other = new.parent / "gaifo-changed"
    config = _entropy_config("auto")
    config.override("gaifo.n_epochs", 3)
    _folder(other, "mismatch", ("voila/Road-01-v0", "voila/Road-02-v0", *HELDOUT), [("gaifo", "matched", 1, 50.0)],
            config=config)
    with pytest.raises(StoreError, match=r"cannot borrow gaifo .* read gaifo\.n_epochs"):
        record_borrow(new, other, ("gaifo",))


def test_a_shared_cell_that_differs_or_another_draw_is_a_refusal_not_a_row(protocols):
    new, old, own = protocols
    record_borrow(new, old, ("gaifo",))
    shifted = own.assign(hausdorff_m=own["hausdorff_m"] + np.where(own["algorithm"] == "gaifo", 0.25, 0.0))
    with pytest.raises(StoreError, match=r"gaifo__matched__seed0 differs .* 0\.25 m"):
        with_borrowed(Layout(new), shifted)
    table = pd.read_csv(old / "encoders.csv")
    table.loc[table["cell"] == "gaifo__matched__seed1", "rae_sha256"] = "c" * 64
    table.to_csv(old / "encoders.csv", index=False)
    with pytest.raises(StoreError, match=r"gaifo__matched__seed1: its encoder \(cccccccccccc\) .* seed-1"):
        with_borrowed(Layout(new), own)


def test_the_borrow_command_writes_the_record_and_table_and_refuses_bad_input(protocols, capsys):
    new, old, _own = protocols
    assert borrow.main([str(new), "--from", str(old), "--only", "gaifo,oracle-ppo"]) == 0
    table = pd.read_csv(new / BORROWED_TABLE)
    assert sorted(table["kind"]) == ["borrowed", "borrowed", "borrowed", "compared"]
    assert "3 cells borrowed, 1 compared" in capsys.readouterr().out
    assert borrow.main([str(new), "--from", str(new.parent / "nowhere"), "--only", "gaifo"]) == 2
    assert "no experiment.json" in capsys.readouterr().err
    assert borrow.main([str(new), "--from", str(old), "--only", "no-such-algo"]) == 2


def test_the_sweep_reads_the_cells_its_road_folder_borrows_under_the_name_of_the_cell_that_ran(protocols):
    new, old, _own = protocols
    record_borrow(new, old, ("gaifo", "oracle-ppo"))
    sweep = new.parent.parent / "height-sweep" / "standard"
    own = _folder(sweep, "height-sweep", HELDOUT, [("voila", "height-2.0m", s, 30.0) for s in (0, 1)],
                  config=_entropy_config("auto_0.05"))
    rows = borrow_rows(sweep, new, own).rows
    ppo = rows[rows["algorithm"].isin(["gaifo", "oracle-ppo"])]
    # gaifo seed 0 ran in the road folder; its seed 1 and oracle-ppo were read there from standard-v2
    cells = zip(ppo["algorithm"], ppo["condition"], ppo["seed"], strict=True)
    assert dict(zip(cells, ppo["borrowed_from"], strict=True)) == {
        ("gaifo", "height-1.2m", 0): "mismatch/standard/gaifo__matched__seed0",
        ("gaifo", "height-1.2m", 1): "mismatch/standard-v2/gaifo__matched__seed1",
        ("oracle-ppo", "none", 0): "mismatch/standard-v2/oracle-ppo__none__seed0",
        ("oracle-ppo", "none", 1): "mismatch/standard-v2/oracle-ppo__none__seed1"}
    assert set(ppo["world"]) == set(HELDOUT)
    # a relayed cell is still held to the sweep's draw of its seed
    table = pd.read_csv(sweep / "encoders.csv")
    table.loc[table["rae_seed"] == 1, "rae_sha256"] = "d" * 64
    table.to_csv(sweep / "encoders.csv", index=False)
    with pytest.raises(StoreError, match=r"gaifo__matched__seed1: its encoder \(bbbbbbbbbbbb\) .* seed-1"):
        borrow_rows(sweep, new, own)


def test_the_sweep_report_reads_both_borrows_and_writes_the_road_ones_table_apart(protocols):
    new, old, _own = protocols
    sweep_old = new.parent.parent / "height-sweep" / "standard-v2"
    _folder(sweep_old, "height-sweep", HELDOUT, [("gaifo", "height-2.0m", s, 60.0) for s in (0, 1)],
            config=_entropy_config("auto"))
    sweep = new.parent.parent / "height-sweep" / "standard"
    _folder(sweep, "height-sweep", HELDOUT, [("voila", "height-2.0m", s, 30.0) for s in (0, 1)],
            config=_entropy_config("auto_0.05"))
    committed = Path(__file__).resolve().parents[2] / "results" / "height-sweep" / "standard-v2" / "diagnostics"
    shutil.copytree(committed, sweep / "diagnostics")  # the reward measured per height, not what is tested here
    record_borrow(sweep, sweep_old, ("gaifo",))
    record_borrow(new, old, ("gaifo", "oracle-ppo"))
    heights.draw_height_report(sweep, diagnose=False, progress=False, say=lambda _line: None, borrow=new)
    scores = pd.read_csv(sweep / "height_sweep.csv").set_index(["algorithm", "condition"])
    # own VOILA; PPO GAIfO at 2.0 m from the other protocol's sweep, at 1.2 m from (and through) the road folder
    assert scores.loc[("voila", "height-2.0m"), "borrowed_cells"] == 0
    assert scores.loc[("gaifo", "height-2.0m"), "borrowed_cells"] == 2
    assert scores.loc[("gaifo", "height-1.2m"), "borrowed_cells"] == 2
    assert scores.loc[("oracle-ppo", "none"), "borrowed_cells"] == 2
    road = pd.read_csv(sweep / heights.ROAD_BORROWED_TABLE)
    assert "mismatch/standard-v2/gaifo__matched__seed1" in set(road["source_cell"])
    assert not (road["source_cell"].str.startswith("height-sweep/")).any()  # the road table lists the road's only
    assert not (sweep / BORROWED_TABLE).exists()
    note = (sweep / heights.ROAD_BORROWED_NOTE).read_text()
    assert "| gaifo | height-1.2m | 0, 1 | 2 | mismatch/standard (1), mismatch/standard-v2 (1) |" in note


def test_the_ppo_learners_are_the_registrys_entries_on_gaifos_budget():
    from benchmarks.experiment.suites import PPO_LEARNERS
    from benchmarks.runner.entries import ALGORITHMS

    assert set(PPO_LEARNERS) == {name for name, entry in ALGORITHMS.items() if entry.budget == "gaifo"}


def test_the_claims_read_the_borrowed_cells_beside_the_folders_own(protocols, tmp_path):
    from benchmarks.analysis import claims

    new, old, _own = protocols
    out = tmp_path / "claims"
    assert claims.main([str(new), "--out", str(out)]) == 0
    before = pd.read_csv(out.with_name("claims_differences.csv"))
    record_borrow(new, old, ("gaifo", "oracle-ppo"))
    assert claims.main([str(new), "--out", str(out)]) == 0
    after = pd.read_csv(out.with_name("claims_differences.csv"))
    # VOILA minus GAIfO: on the folder's one own GAIfO seed before, paired over both seeds with the borrowed one
    assert set(before.loc[before["against"] == "gaifo", "n_seeds"]) <= {1}
    versus = after[after["against"] == "gaifo"]
    assert len(versus) == 2 and set(versus["n_seeds"]) == {2} and set(versus["diff_m"]) == {12.0 - 50.0}
