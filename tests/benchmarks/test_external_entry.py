"""An algorithm declared outside the harness (examples/density_only.py) runs in a real smoke suite through
``--entry``, beside a built-in entry, into the summary, figures and VOILA's differences."""

import json

import pandas as pd
import pytest

from benchmarks.analysis import claims
from benchmarks.runner import entries
from benchmarks.runner.driver import main

pytestmark = pytest.mark.long  # a real smoke run (demos, the smoke RAE, two trained cells)


def test_the_example_entry_runs_in_the_smoke_suite_with_the_built_in_ones(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(entries, "ALGORITHMS", dict(entries.ALGORITHMS))  # the registration ends with the test
    rc = main(["--suite", "smoke", "--profile", "smoke", "--results-dir", str(tmp_path), "--workers", "1", "--quiet",
               "--entry", "examples.density_only:ENTRY", "--only", "voila,density-only,random"])
    assert rc == 0, capsys.readouterr().err
    root = tmp_path / "smoke" / "smoke"
    summary = pd.read_csv(root / "summary.csv")
    assert set(summary["algorithm"]) == {"voila", "density-only", "random"}
    assert set(summary.loc[summary["algorithm"] == "density-only", "condition"]) == {"mismatched"}  # VOILA's
    meta = json.loads((root / "runs" / "density-only__mismatched__seed0" / "meta.json").read_text())
    assert meta["algorithm"] == "density-only" and meta["trained_meta"]["algorithm"] == "density-only"
    log = pd.read_csv(root / "runs" / "density-only__mismatched__seed0" / "train" / "logs" / "episodes.csv")
    assert "F_mean" in log.columns and len(log)  # trained on VOILA's reward terms
    record = json.loads((root / "experiment.json").read_text())
    assert ["density-only", "mismatched"] in record["entries"] and "density-only" in record["figure_algorithms"]
    assert "density-only (mismatched)" in (root / "tables.md").read_text()
    capsys.readouterr()
    assert claims.main([str(root), "--compare", "density-only", "--out", str(tmp_path / "claims")]) == 0
    differences = pd.read_csv(tmp_path / "claims_differences.csv")
    assert "density-only" in set(differences["against"])
    # a name the harness already has is refused, and so is an object that is not an entry
    assert main(["--suite", "smoke", "--profile", "smoke", "--list", "--entry", "benchmarks.runner.entries:ENTRY"]) == 2
    assert "is not an AlgorithmEntry" in capsys.readouterr().err
