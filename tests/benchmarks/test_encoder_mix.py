"""A suite resumed on a machine whose shared RAE has other weights (same config, another CPU kind) says so
in one line, records each cell's encoder in ``encoders.csv``, and ``--rerun-other-encoder`` redoes exactly
the cells of the other encoder, keeping their old folders under ``runs/.superseded/``."""

from pathlib import Path

import harness_standin
import pandas as pd
import pytest

from benchmarks import run
from benchmarks.encoders import encoder_mix, mix_message
from benchmarks.store import Layout

SHA_A, SHA_B = "a" * 64, "b" * 64
LEARNER, REFERENCE = "line-enc__none__seed0", "line-ref__none__seed0"


@pytest.fixture
def standin(monkeypatch):
    harness_standin.install()
    machine = {"sha256": SHA_A}

    def fake_spec(suite, config, progress, say):  # the driver's RAE on "this machine" (no weights trained)
        return {"world_ids": list(suite.train_worlds), "rig": "low", "seed": 0, "key": "standin-key",
                "sha256": machine["sha256"], "cache_root": "/nowhere"}

    monkeypatch.setattr(run, "shared_encoder_spec", fake_spec)
    yield machine
    harness_standin.uninstall()


def _run(results: Path, *extra: str) -> int:
    return run.main(["--suite", "standin-enc", "--profile", "smoke", "--results-dir", str(results), "--quiet",
                     "--workers", "1", *extra])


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
