"""The real smoke suite end to end (real worlds, VOILA, GAIfO, references), outputs checked; figures CLI."""

import json
import shutil

import pandas as pd
import pytest

from benchmarks.analysis import figures
from benchmarks.experiment.suites import get_suite
from benchmarks.runner.driver import main

DESIGN_COLUMNS = ["suite", "profile", "algorithm", "condition", "world", "split", "seed", "episode", "hausdorff_m"]

pytestmark = pytest.mark.long  # the real smoke grid, trained and resumed


@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory):
    results = tmp_path_factory.mktemp("smoke-results")
    rc = main(["--suite", "smoke", "--profile", "smoke", "--results-dir", str(results), "--workers", "2", "--quiet"])
    assert rc == 0
    return results / "smoke" / "smoke"


def test_smoke_suite_outputs(smoke_root):
    suite = get_suite("smoke")
    summary = pd.read_csv(smoke_root / "summary.csv")
    assert list(summary.columns[: len(DESIGN_COLUMNS)]) == DESIGN_COLUMNS
    cells = suite.cells(seeds=1)
    assert len(summary) == len(cells) * len(suite.eval_worlds) * 1  # smoke: 1 seed, 1 episode per world
    assert set(summary["algorithm"]) == {"voila", "gaifo", "gaifo-sac", "survival", "voila-shuffled", "expert",
                                         "random", "oracle", "oracle-ppo"}
    # the paired protocol: every entry met the same episode on each world, and the oracles saw no video
    assert summary.groupby("world")["eval_seed"].nunique().tolist() == [1, 1]
    for oracle in ("oracle__none__seed0", "oracle-ppo__none__seed0"):
        meta = json.loads((smoke_root / "runs" / oracle / "meta.json").read_text())
        assert meta["demo_paths"] == {} and meta["trained_meta"]["demos"] == []
        assert meta["rae"]["seed"] == 0 and meta["rae"]["quality"]["train"]["n_frames"] == 20
    assert json.loads((smoke_root / "runs" / "oracle__none__seed0" / "meta.json").read_text()
                      )["trained_meta"]["reward"] == "progress_m"
    for cell in ("voila__mismatched__seed0", "gaifo__mismatched__seed0", "oracle__none__seed0"):
        config = json.loads((smoke_root / "runs" / cell / "config.json").read_text())
        assert config["voila"]["policy_action"] == config["gaifo"]["policy_action"] == "controls", cell
    encoders = pd.read_csv(smoke_root / "encoders.csv")
    assert encoders["recon_mse_train"].notna().all() and set(encoders["rae_seed"]) == {0}
    assert set(summary["world"]) == set(suite.eval_worlds)
    assert dict(zip(summary["world"], summary["split"], strict=False)) == {"voila/Road-01-v0": "train",
                                                                          "voila/Road-03-v0": "heldout"}
    assert (summary["hausdorff_m"] >= 0).all() and summary["hausdorff_m"].notna().all()
    for cell in cells:
        folder = smoke_root / "runs" / cell.id
        for name in ("config.json", "meta.json", "metrics.json", "episodes.csv", "trajectories.npz", "log.txt"):
            assert (folder / name).stat().st_size > 0, f"{cell.id}/{name}"
    control = json.loads((smoke_root / "runs" / "survival__mismatched__seed0" / "meta.json").read_text())
    calibration = control["trained_meta"]["control"]
    assert 0.0 < calibration["alive_bonus"] < 1.0 and calibration["calibration"][0]["n_steps"] > 10  # mean F
    shuffled = json.loads((smoke_root / "runs" / "voila-shuffled__mismatched__seed0" / "meta.json").read_text())
    (shuffle,) = shuffled["trained_meta"]["control"]["shuffles"]
    assert sorted(shuffle["permutation"]) == list(range(len(shuffle["permutation"])))
    for name in ("tables.md", "tables.csv", "tables.tex", "endings.md", "endings.csv", "power.md", "power.csv"):
        assert (smoke_root / name).stat().st_size > 0
    endings = pd.read_csv(smoke_root / "endings.csv")  # one row per entry and split + its "all" row
    assert len(endings) == len(summary.groupby(["algorithm", "condition"])) * 3
    assert endings[endings.split == "all"].n_episodes.sum() == len(summary)
    pngs = sorted(p.name for p in (smoke_root / "figures").glob("*.png"))
    assert {"hausdorff_per_world.png", "learning_curves.png", "trajectories_Road-01.png",
            "trajectories_Road-03.png"} <= set(pngs)
    assert all((smoke_root / "figures" / p).stat().st_size > 5000 for p in pngs)


def test_figures_cli_redraws_without_training(smoke_root, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(smoke_root, copy)
    shutil.rmtree(copy / "figures")
    (copy / "summary.csv").unlink()
    assert figures.main([str(copy)]) == 0
    assert len(pd.read_csv(copy / "summary.csv")) == len(pd.read_csv(smoke_root / "summary.csv"))
    assert (copy / "figures" / "hausdorff_per_world.png").stat().st_size > 5000
    published = tmp_path / "published"  # a committed results folder: summary.csv, no runs/
    published.mkdir()
    shutil.copy(smoke_root / "summary.csv", published / "summary.csv")
    assert figures.main([str(published)]) == 0
    assert (published / "tables.md").is_file() and (published / "figures" / "hausdorff_by_entry.png").is_file()
    assert figures.main([str(tmp_path / "missing")]) == 2
    assert "not a results folder" in capsys.readouterr().err


def test_smoke_cells_record_the_drivers_rae_and_demo_hashes(smoke_root):
    """Both learners loaded the one RAE the driver trained (key and weights sha256 in meta.json) and
    trained on the demos the driver checked; every cell verifies against its manifest."""
    import json
    from pathlib import Path

    from benchmarks.experiment.store import file_sha256, verify_cell

    metas = {c.id: json.loads((smoke_root / "runs" / c.id / "meta.json").read_text())
             for c in get_suite("smoke").cells(seeds=1)}
    learners = {"voila", "gaifo", "gaifo-sac", "survival", "voila-shuffled"}
    learned = {k: m for k, m in metas.items() if m["algorithm"] in learners}
    assert {m["algorithm"] for m in learned.values()} == learners
    used = {(m["rae"]["key"], m["rae"]["sha256"]) for m in learned.values()}
    assert len(used) == 1
    (key, sha), = used
    folder = Path(next(iter(learned.values()))["rae"]["folder"])
    assert folder.name == key and file_sha256(folder / "model.pt") == sha
    for meta in learned.values():
        assert set(meta["demo_sha256"]) == set(meta["train_worlds"])
        for world, path in meta["demo_paths"].items():
            assert file_sha256(Path(path)) == meta["demo_sha256"][world]
    oracles = {k for k, m in metas.items() if m["algorithm"] in ("oracle", "oracle-ppo")}
    assert {(metas[k]["rae"]["key"], metas[k]["rae"]["sha256"]) for k in oracles} == used  # the same latent
    assert all(metas[k]["rae"] is None for k in metas if k not in learned and k not in oracles)
    for cell in metas:
        assert verify_cell(smoke_root / "runs" / cell).ok


def test_killed_and_resumed_with_one_worker_gives_the_same_rows(smoke_root, tmp_path):
    """Resuming and the worker count change nothing, on the real smoke grid (eval on Road-01 only, to keep
    it short): a run with ``--workers 1``, SIGKILLed right after the VOILA cell's first checkpoint and rerun, gives byte-identical
    summary rows to the uninterrupted ``--workers 2`` run of ``smoke_root``. Checkpoints every 20 steps
    here (50 there): where a run checkpoints must not change what it computes either."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    args = ["--suite", "smoke", "--profile", "smoke", "--results-dir", str(tmp_path), "--workers", "1", "--quiet",
            "--worlds", "voila/Road-01-v0", "--set", "voila.checkpoint_every_steps=20"]
    root = tmp_path / "smoke" / "smoke"
    ckpts = root / "runs" / ".partial" / "voila__mismatched__seed0" / "train" / "checkpoints"
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.runner.driver", *args], cwd=Path(__file__).resolve().parents[2],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    ledger = ckpts.parent / "written.json"  # a checkpoint counts once the run has recorded writing it

    def recorded() -> bool:
        return bool(list(ckpts.glob("voila_*_steps.zip"))) and ledger.is_file() and "checkpoints/voila_" in ledger.read_text()

    deadline = time.time() + 240
    while not recorded() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    _, err = proc.communicate()
    assert list(ckpts.glob("voila_*_steps.zip")), f"no VOILA checkpoint before the kill: {err[-500:]}"
    assert not (root / "runs" / "voila__mismatched__seed0").exists()  # killed before the cell finished

    assert main(args) == 0
    meta = pd.read_json(root / "runs" / "voila__mismatched__seed0" / "meta.json", typ="series")
    assert meta["trained_meta"]["resumed_from_step"] >= 20 and meta["torch_threads"] == 1
    resumed = pd.read_csv(root / "summary.csv")
    full = pd.read_csv(smoke_root / "summary.csv")
    full = full[full["world"] == "voila/Road-01-v0"].reset_index(drop=True)
    assert len(resumed) == len(get_suite("smoke").cells(seeds=1))  # one eval world, one episode per cell
    assert resumed.to_csv(index=False) == full.to_csv(index=False)


def test_a_carried_encoder_resumes_on_a_fresh_cache_without_training_and_repeats_a_finished_policy(
        smoke_root, tmp_path, monkeypatch, capsys):
    """A clone of a results folder on a machine with an empty cache (another CPU kind would train other
    weights) installs the encoder the folder carries instead of training one, and a finished policy
    re-evaluated on it gives the same episodes, byte for byte."""
    import shutil

    from algorithms.common import rae

    clone = tmp_path / "clone" / "smoke" / "smoke"
    shutil.copytree(smoke_root, clone)
    (carried,) = (clone / "encoders").iterdir()  # one draw: smoke has one seed
    assert {"model.pt", "config.json", "meta.json", "manifest.json"} <= {p.name for p in carried.iterdir()}
    cell = "oracle__none__seed0"
    committed = (clone / "runs" / cell / "episodes.csv").read_bytes()
    staging = clone / "runs" / ".partial" / cell  # the cell redone from its finished training run
    staging.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(clone / "runs" / cell, staging)
    monkeypatch.setenv("VOILA_CACHE", str(tmp_path / "fresh-cache"))

    def no_training(*args, **kwargs):
        raise AssertionError("an RAE was trained although the results folder carries it")

    monkeypatch.setattr(rae, "train_rae", no_training)
    assert main(["--suite", "smoke", "--profile", "smoke", "--results-dir", str(tmp_path / "clone"), "--workers", "1",
                 "--quiet", "--only", "oracle"]) == 0
    out = capsys.readouterr().out
    assert f"RAE {carried.name}" in out and "taken from" in out and "not retrained" in out
    assert f"[ok]     {cell}" in out
    assert (clone / "runs" / cell / "episodes.csv").read_bytes() == committed
