"""The real smoke suite end to end (real worlds, VOILA, GAIfO, references), outputs checked; figures CLI."""

import shutil

import pandas as pd
import pytest

from benchmarks import figures
from benchmarks.run import main
from benchmarks.suites import get_suite

DESIGN_COLUMNS = ["suite", "profile", "algorithm", "condition", "world", "split", "seed", "episode", "hausdorff_m"]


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
    assert set(summary["algorithm"]) == {"voila", "gaifo", "expert", "random"}
    assert set(summary["world"]) == set(suite.eval_worlds)
    assert dict(zip(summary["world"], summary["split"], strict=False)) == {"voila/Road-01-v0": "train",
                                                                          "voila/Road-03-v0": "heldout"}
    assert (summary["hausdorff_m"] >= 0).all() and summary["hausdorff_m"].notna().all()
    for cell in cells:
        folder = smoke_root / "runs" / cell.id
        for name in ("config.json", "meta.json", "metrics.json", "episodes.csv", "trajectories.npz", "log.txt"):
            assert (folder / name).stat().st_size > 0, f"{cell.id}/{name}"
    for name in ("tables.md", "tables.csv", "tables.tex"):
        assert (smoke_root / name).stat().st_size > 0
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
    assert figures.main([str(tmp_path / "missing")]) == 2
    assert "not a results folder" in capsys.readouterr().err


def test_killed_and_resumed_with_one_worker_gives_the_same_rows(smoke_root, tmp_path):
    """Issue 13, points 2 and 3 on the real smoke grid (eval on Road-01 only, to keep it short): a run with
    ``--workers 1``, SIGKILLed right after the VOILA cell's first checkpoint and rerun, gives byte-identical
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
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.run", *args], cwd=Path(__file__).resolve().parents[2],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 240
    while not list(ckpts.glob("voila_*_steps.zip")) and proc.poll() is None and time.time() < deadline:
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
