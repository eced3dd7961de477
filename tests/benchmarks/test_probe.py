"""A probe folder read against its baseline: paired by seed, on the probe's worlds, progress read upwards."""

import pandas as pd
import pytest

from benchmarks.analysis import probe


def _rows(algorithm, condition, world, per_seed, progress=None):
    """One episode per seed s with Hausdorff per_seed[s] (and progress, parked 0)."""
    return pd.DataFrame([dict(algorithm=algorithm, condition=condition, world=world, split="train", seed=s, episode=0,
                              hausdorff_m=float(h), progress_m=float(progress[s] if progress else 0.0), parked=0.0)
                         for s, h in enumerate(per_seed)])


def test_the_change_is_paired_by_seed_on_the_probes_worlds():
    changed = _rows("voila", "matched", "voila/Road-01-v0", [10, 12, 14], progress=[80, 82, 84])
    baseline = pd.concat([
        _rows("voila", "matched", "voila/Road-01-v0", [50, 52, 54, 90], progress=[40, 41, 42, 0]),  # seed 3: not in the probe
        _rows("voila", "matched", "voila/Road-02-v0", [99, 99, 99]),  # a world the probe did not evaluate
        _rows("survival", "matched", "voila/Road-01-v0", [70, 70, 70]),  # an entry the probe did not rerun
    ], ignore_index=True)
    table = probe.probe_differences(changed, baseline).set_index("value")
    assert list(table["learner"]) == ["voila"] * 3  # survival: not in the probe
    h = table.loc["hausdorff_m"]
    assert h["n_seeds"] == 3 and h["paired"]
    assert h["baseline_mean"] == pytest.approx(52.0) and h["changed_mean"] == pytest.approx(12.0)
    assert h["diff_m"] == pytest.approx(-40.0) and h["verdict"] == "better"
    progress = table.loc["progress_m"]
    assert progress["diff_m"] == pytest.approx(41.0) and progress["verdict"] == "better"  # further along is better
    assert table.loc["parked", "diff_m"] == pytest.approx(0.0)  # parked in neither


def test_a_change_that_hurts_reads_worse_for_progress_too():
    changed = _rows("voila", "matched", "voila/Road-01-v0", [50, 52, 54], progress=[40, 41, 42])
    baseline = _rows("voila", "matched", "voila/Road-01-v0", [10, 12, 14], progress=[80, 82, 84])
    table = probe.probe_differences(changed, baseline).set_index("value")
    assert table.loc["hausdorff_m", "verdict"] == "worse" and table.loc["progress_m", "verdict"] == "worse"


def test_folders_that_share_no_entry_get_a_one_line_error(tmp_path, capsys):
    assert probe.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 2
    assert "error:" in capsys.readouterr().err
