"""A suite resumed on a machine whose shared RAE has other weights (same config, another CPU kind) says so
in one line, records each cell's encoder in ``encoders.csv``, and ``--rerun-other-encoder`` redoes exactly
the cells of the other encoder, keeping their old folders under ``runs/.superseded/``."""

from pathlib import Path

import pandas as pd
import pytest

from benchmarks.experiment.encoders import encoder_mix, mix_message
from benchmarks.experiment.store import Layout
from benchmarks.runner import driver as run
from tests.benchmarks import harness_standin

SHA_A, SHA_B = "a" * 64, "b" * 64
LEARNER, REFERENCE = "line-enc__none__seed0", "line-ref__none__seed0"


@pytest.fixture
def standin(monkeypatch):
    harness_standin.install()
    machine = {"sha256": SHA_A}

    def fake_spec(suite, config, progress, say, rae_seed=None, layout=None):  # this machine's draw (no weights)
        rae_seed = config.rae_seed if rae_seed is None else rae_seed
        key = "standin-key" if rae_seed == 0 else f"standin-key-{rae_seed}"
        return {"world_ids": list(suite.train_worlds), "rig": "low", "seed": rae_seed, "key": key,
                "sha256": machine["sha256"] if rae_seed == 0 else f"{rae_seed:x}" * 64, "cache_root": "/nowhere"}

    monkeypatch.setattr(run, "shared_encoder_spec", fake_spec)
    yield machine
    harness_standin.uninstall()


def _run(results: Path, *extra: str, suite: str = "standin-enc", one_draw: bool = True) -> int:
    """The stand-in suite on the smoke profile; ``one_draw``: every seed reads RAE draw 0 (the protocol
    where a draw resumed on another machine is shared by old and new cells)."""
    draws = ["--set", "encoder_per_seed=false"] if one_draw else []
    return run.main(["--suite", suite, "--profile", "smoke", "--results-dir", str(results), "--quiet",
                     "--workers", "1", *draws, *extra])


def _encoders_lines(out: str) -> list[str]:
    return [line for line in out.splitlines() if line.startswith("[encoders]")]


def test_a_consistent_folder_says_nothing_and_records_its_encoder(standin, tmp_path, capsys):
    assert _run(tmp_path) == 0
    assert _encoders_lines(capsys.readouterr().out) == []
    encoders = pd.read_csv(tmp_path / "standin-enc" / "smoke" / "encoders.csv")
    assert encoders[["cell", "rae_key", "rae_sha256"]].values.tolist() == [[LEARNER, "standin-key", SHA_A]]


def test_resuming_on_other_weights_names_the_mix_and_rerun_redoes_only_those_cells(standin, tmp_path, capsys):
    assert _run(tmp_path) == 0  # seed 0 on encoder A
    capsys.readouterr()
    layout = Layout(tmp_path / "standin-enc" / "smoke")
    old_episodes = (layout.cell(LEARNER) / "episodes.csv").read_text()

    standin["sha256"] = SHA_B  # resumed with one more seed on a machine whose RAE came out different
    assert _run(tmp_path, "--seeds", "2") == 0
    before, after = _encoders_lines(capsys.readouterr().out)
    assert "aaaaaaaa... (1 cell(s), e.g. line-enc__none__seed0)" in before and "this machine's is bbbbbbbb" in before
    assert "2 shared RAE(s)" in after and "--rerun-other-encoder" in after
    encoders = pd.read_csv(layout.root / "encoders.csv")
    assert dict(zip(encoders["cell"], encoders["rae_sha256"], strict=True)) == {
        LEARNER: SHA_A, "line-enc__none__seed1": SHA_B}

    assert _run(tmp_path, "--seeds", "2", "--rerun-other-encoder") == 0
    out = capsys.readouterr().out
    (moved,) = _encoders_lines(out)  # consistent again afterwards: no mix line
    assert LEARNER in moved and "moved to runs/.superseded/" in moved
    assert out.count("[ok]") == 1 and out.count("[skip]") == 3  # the references load no encoder: kept
    assert set(pd.read_csv(layout.root / "encoders.csv")["rae_sha256"]) == {SHA_B}
    (kept,) = layout.superseded.iterdir()
    assert kept.name.startswith(f"{LEARNER}-rae-aaaaaaaa-")
    assert (kept / "episodes.csv").read_text() == old_episodes  # the old result is kept, byte for byte


def test_mix_message_names_each_encoder_most_used_first():
    encoders = pd.DataFrame({"cell": ["c1", "c2", "c3"], "rae_key": "k", "rae_sha256": [SHA_A, SHA_B, SHA_B],
                             "rae_cpu": None})
    mix = encoder_mix(encoders)
    assert list(mix) == [SHA_B, SHA_A] and mix[SHA_B] == ["c2", "c3"]
    line = mix_message(mix)
    assert line.index("bbbbbbbb... (2 cell(s)") < line.index("aaaaaaaa... (1 cell(s), e.g. c1)")
    assert mix_message({SHA_A: ["c1"]}) == mix_message({SHA_A: ["c1"]}, SHA_A) == ""
    assert mix_message({}, SHA_A) == ""


def test_an_encoder_per_seed_is_shared_by_the_entries_of_a_seed_and_not_across_seeds(standin, tmp_path, capsys):
    assert _run(tmp_path, "--seeds", "2", "--set", "eval.spawns=common", suite="standin-enc2", one_draw=False) == 0
    assert _encoders_lines(capsys.readouterr().out) == []  # several draws by design, each with one weight
    root = tmp_path / "standin-enc2" / "smoke"
    encoders = pd.read_csv(root / "encoders.csv").set_index("cell")
    key = {c: encoders.loc[c, "rae_key"] for c in encoders.index}
    assert key["line-enc__matched__seed0"] == key["line-enc__mismatched__seed0"] == "standin-key"
    assert key["line-enc__matched__seed1"] == key["line-enc__mismatched__seed1"] == "standin-key-1"
    assert encoders.loc["line-enc__matched__seed1", "rae_seed"] == 1
    # common spawns: every cell, of any entry and seed, met the same episodes on each world
    summary = pd.read_csv(root / "summary.csv")
    spawns = summary.groupby(["algorithm", "condition", "seed", "world"])["eval_seed"].apply(tuple)
    assert spawns.groupby("world").nunique().tolist() == [1, 1] and spawns.size == 12  # 6 cells x 2 worlds


def test_without_an_encoder_per_seed_every_seed_reads_the_one_draw(standin, tmp_path):
    assert _run(tmp_path, "--seeds", "2", suite="standin-enc2") == 0
    encoders = pd.read_csv(tmp_path / "standin-enc2" / "smoke" / "encoders.csv")
    assert set(encoders["rae_key"]) == {"standin-key"} and set(encoders["rae_seed"]) == {0}
