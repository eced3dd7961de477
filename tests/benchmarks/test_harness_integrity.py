"""Finished cells are verified (manifest of sha256s), damaged ones named, moved aside and rerun; truncated
JSON files and bad demos are one-line errors; --demo WORLD=PATH enters the experiment's identity."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import figures
from benchmarks.experiment.store import MANIFEST, Layout, verify_cell
from benchmarks.runner.driver import main
from tests.benchmarks import harness_standin

CELL = "line__matched__seed0"


@pytest.fixture
def standin():
    harness_standin.install()
    yield
    harness_standin.uninstall()


def _cli(results: Path, *extra: str) -> list[str]:
    return harness_standin.cli_args(results, "--workers", "1", *extra)


@pytest.fixture(scope="module")
def finished_template(tmp_path_factory):
    """One finished stand-in run (3 cells x 2 worlds x 1 episode) per module; each test damages a copy."""
    results = tmp_path_factory.mktemp("finished-standin")
    harness_standin.install()
    try:
        assert main(_cli(results)) == 0
    finally:
        harness_standin.uninstall()
    return results


@pytest.fixture
def finished(standin, finished_template, tmp_path, capsys):
    """A copy of the finished stand-in run in this test's folder, and its summary text (a results folder
    moves like a committed one: its cells verify by their manifests, wherever the folder is)."""
    import shutil

    shutil.copytree(finished_template / "standin", tmp_path / "standin")
    capsys.readouterr()
    root = tmp_path / "standin" / "smoke"
    return root, (root / "summary.csv").read_text()


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])


def _edit_number(path: Path) -> None:
    data = json.loads(path.read_text())
    data["hausdorff_m_mean"] += 1.0
    path.write_text(json.dumps(data))


DAMAGE = {
    "deleted episodes.csv": ("episodes.csv", lambda p: p.unlink(), "episodes.csv is missing"),
    "truncated episodes.csv": ("episodes.csv", _truncate, "episodes.csv has"),
    "truncated meta.json": ("meta.json", _truncate, "meta.json has"),
    "edited metrics.json": ("metrics.json", _edit_number, "metrics.json"),
    "truncated manifest": (MANIFEST, _truncate, "manifest.json is truncated"),
}


def test_every_cell_has_a_manifest_that_verifies(finished):
    root, _ = finished
    layout = Layout(root)
    assert len(layout.finished_cells()) == 3
    for cell in layout.finished_cells():
        manifest = json.loads((layout.cell(cell) / MANIFEST).read_text())
        assert {"config.json", "meta.json", "metrics.json", "episodes.csv", "trajectories.npz",
                "log.txt"} <= set(manifest["files"])
        assert all(len(f["sha256"]) == 64 for f in manifest["files"].values())
        assert verify_cell(layout.cell(cell)).ok and layout.is_finished(cell)


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_damaged_cell_is_named_moved_aside_and_rerun(finished, capsys, damage):
    root, summary_before = finished
    name, spoil, problem = DAMAGE[damage]
    spoil(root / "runs" / CELL / name)
    assert not Layout(root).is_finished(CELL)
    assert main(_cli(root.parents[1])) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("[corrupt]")]
    assert len(lines) == 1 and CELL in lines[0] and problem in lines[0] and "runs/.corrupt/" in lines[0]
    assert out.count("[ok]") == 1 and out.count("[skip]") == 2
    moved = list((root / "runs" / ".corrupt").iterdir())
    assert len(moved) == 1 and moved[0].name.startswith(CELL)  # kept, not deleted
    assert verify_cell(root / "runs" / CELL).ok
    assert (root / "summary.csv").read_text() == summary_before  # nothing lost, nothing mangled


def test_summary_of_a_damaged_folder_is_a_one_line_error(finished, capsys):
    root, summary_before = finished
    _truncate(root / "runs" / CELL / "episodes.csv")
    assert figures.main([str(root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and CELL in err and "rerun python -m benchmarks.run" in err
    assert (root / "summary.csv").read_text() == summary_before  # not overwritten with fewer rows


SUMMARY_DAMAGE = {
    "truncated mid-row": lambda text: text[: len(text) * 2 // 3],
    "garbage": lambda text: "\x00\x13 not a table \xff\n",
    "empty": lambda text: "",
    "columns cut": lambda text: "\n".join(",".join(line.split(",")[:4]) for line in text.splitlines()) + "\n",
    "a number edited": lambda text: text.replace(text.splitlines()[1], text.splitlines()[1].replace(",", ",9", 1)),
}


@pytest.mark.parametrize("damage", list(SUMMARY_DAMAGE))
def test_a_damaged_summary_is_rebuilt_from_the_cells_or_refused(finished, capsys, tmp_path, damage):
    """claims and figures never draw from a damaged summary.csv: with runs/ it is rebuilt from the verified
    cells (one line); without (a published folder), refused in one line, and nothing is overwritten."""
    import shutil

    from benchmarks.analysis.claims import main as claims_main

    root, summary_before = finished
    spoiled = SUMMARY_DAMAGE[damage](summary_before)
    (root / "summary.csv").write_text(spoiled)
    assert claims_main([str(root)]) == 0
    out = capsys.readouterr().out
    assert "rebuilt it from the 3 verified cells" in out and "does not match the sha256" in out
    assert (root / "summary.csv").read_text() == summary_before

    published = tmp_path / "published" / "standin" / "smoke"  # summary, its record and experiment, no runs/
    published.mkdir(parents=True)
    for name in ("summary.csv", "summary.json", "experiment.json"):
        shutil.copy(root / name, published / name)
    (published / "summary.csv").write_text(spoiled)
    for cli in (lambda: claims_main([str(published)]), lambda: figures.main([str(published)])):
        assert cli() == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "does not match the sha256 in summary.json" in err and "restore it" in err
    assert (published / "summary.csv").read_text() == spoiled  # refused, not rewritten
    # a published summary from before records is still read when it is a whole table, and refused when not
    (published / "summary.json").unlink()
    (published / "summary.csv").write_text(summary_before)
    assert claims_main([str(published)]) == 0
    capsys.readouterr()
    if damage != "a number edited":  # an edit that keeps the table whole cannot be seen without the record
        (published / "summary.csv").write_text(spoiled)
        assert claims_main([str(published)]) == 2
        assert "\n" not in capsys.readouterr().err.strip()


def test_truncated_experiment_json_names_the_file(finished, capsys):
    root, _ = finished
    _truncate(root / "experiment.json")
    assert main(_cli(root.parents[1])) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "experiment.json is truncated or corrupt" in err and "delete it" in err


def test_a_deleted_manifest_does_not_let_an_edited_number_through(finished, capsys):
    """Deleting a cell's manifest and editing its episodes: the cell cannot be verified, so it is moved
    aside and rerun, and the edited number never reaches the summary."""
    root, summary_before = finished
    (root / "runs" / CELL / MANIFEST).unlink()
    episodes = root / "runs" / CELL / "episodes.csv"
    table = pd.read_csv(episodes)
    table.loc[0, "hausdorff_m"] = 0.5
    episodes.write_text(table.to_csv(index=False))
    assert main(_cli(root.parents[1])) == 0
    out = capsys.readouterr().out
    assert f"[corrupt] {CELL}: {MANIFEST} is missing" in out and "moved to runs/.corrupt/" in out
    assert out.count("[skip]") == 2 and "predate manifests" not in out
    assert (root / "summary.csv").read_text() == summary_before
    (moved,) = (root / "runs" / ".corrupt").iterdir()
    assert pd.read_csv(moved / "episodes.csv").loc[0, "hausdorff_m"] == 0.5  # kept aside, never deleted


def test_cells_carried_without_their_weights_are_finished(finished, capsys):
    """What a git clone of a committed results folder holds (no train/ weights) resumes: nothing is redone."""
    root, summary_before = finished
    for cell in Layout(root).finished_cells():
        (root / "runs" / cell / "train" / "model.zip").unlink()
        check = verify_cell(root / "runs" / cell)
        assert check.ok and check.local_only_absent == 1
    assert main(_cli(root.parents[1])) == 0
    out = capsys.readouterr().out
    assert out.count("[skip]") == 3 and "[corrupt]" not in out
    assert (root / "summary.csv").read_text() == summary_before
    # what is carried is still guarded: a deleted training curve or a weight file of the wrong size is not
    (root / "runs" / CELL / "train" / "progress.csv").unlink()
    assert verify_cell(root / "runs" / CELL).problem == "train/progress.csv is missing"
    other = sorted(Layout(root).finished_cells())[-1]
    (root / "runs" / other / "train" / "model.zip").write_bytes(b"x")
    assert "model.zip has 1 bytes" in verify_cell(root / "runs" / other).problem


def test_committed_results_without_runs_redraw_from_their_summary(tmp_path):
    """The results/ folders in git have summary.csv but no runs/: tables and bars come from the summary."""
    src = Path(__file__).resolve().parents[2] / "results" / "archive" / "mismatch-quick-3-seeds"
    for name in ("summary.csv", "experiment.json"):
        (tmp_path / name).write_bytes((src / name).read_bytes())
    assert figures.main([str(tmp_path)]) == 0
    assert (tmp_path / "tables.csv").read_text() == (src / "tables.csv").read_text()
    assert (tmp_path / "figures" / "hausdorff_per_world.png").stat().st_size > 1000
    assert (tmp_path / "summary.csv").read_bytes() == (src / "summary.csv").read_bytes()


# -- --demo WORLD=PATH ---------------------------------------------------------------------------------
def test_user_demo_replaces_the_training_worlds_demo_and_is_recorded(standin, tmp_path, capsys):
    video = harness_standin.write_noise_video(tmp_path / "my clip.mp4", seed=7)
    from core.cache import file_sha256

    sha = file_sha256(video)
    assert main(_cli(tmp_path / "r", "--demo", f"standin/Line-A-v0={video}")) == 0
    root = tmp_path / "r" / "standin" / "smoke"
    assert json.loads((root / "experiment.json").read_text())["user_demos"] == {
        "standin/Line-A-v0": {"path": str(video.resolve()), "sha256": sha}}
    for cell in ("line__matched__seed0", "line__mismatched__seed0"):  # every demo-using cell
        meta = json.loads((root / "runs" / cell / "meta.json").read_text())
        assert meta["demo_paths"] == {"standin/Line-A-v0": str(video.resolve())}
        assert meta["demo_sha256"] == {"standin/Line-A-v0": sha}
        assert (root / "runs" / cell / "train" / "demos.txt").read_text().strip() == str(video.resolve())
    assert json.loads((root / "runs" / "line-ref__none__seed0" / "meta.json").read_text())["demo_paths"] == {}
    capsys.readouterr()

    # the same folder with another video (or none) is another experiment
    other = harness_standin.write_noise_video(tmp_path / "other.mp4", seed=8)
    for extra in (["--demo", f"standin/Line-A-v0={other}"], []):
        assert main(_cli(tmp_path / "r", *extra)) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "other demonstrations" in err


def _black_video(path: Path) -> Path:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (32, 32))
    for _ in range(6):
        writer.write(np.zeros((32, 32, 3), np.uint8))
    writer.release()
    return path


@pytest.mark.parametrize("demo, message", [
    ("standin/Line-A-v0", "expected WORLD=PATH"),
    ("standin/Line-B-v0={ok}", "not a training world of suite standin (its training worlds: standin/Line-A-v0)"),
    ("standin/Line-A-v0={missing}", "does not exist"),
    ("standin/Line-A-v0={empty}", "is empty (0 bytes)"),
    ("standin/Line-A-v0={garbage}", "could not be decoded"),
    ("standin/Line-A-v0={black}", "is blank"),
])
def test_bad_user_demo_is_one_line_exit_2_nothing_written(standin, tmp_path, capsys, demo, message):
    files = {"ok": harness_standin.write_noise_video(tmp_path / "ok.mp4"), "missing": tmp_path / "missing.mp4",
             "empty": tmp_path / "empty.mp4", "garbage": tmp_path / "garbage.mp4",
             "black": _black_video(tmp_path / "black.mp4")}
    files["empty"].write_bytes(b"")
    files["garbage"].write_bytes(np.random.default_rng(0).bytes(5000))
    results = tmp_path / "results"
    assert main(_cli(results, "--demo", demo.format(**files))) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and err.startswith("error: ")
    assert not results.exists()


@pytest.mark.parametrize("sidecar, message", [
    ("[1, 2, 3]", "holds a JSON list, not an object"),
    ('{"poses": "abc"}', '"poses" must be a list of [x_m, y_m, yaw_rad] number triples'),
    ('{"poses": [[1, 2]]}', '"poses" must be a list of [x_m, y_m, yaw_rad] number triples'),
])
def test_a_bad_pose_sidecar_beside_a_users_video_is_one_line_naming_it(standin, tmp_path, capsys, sidecar,
                                                                      message):
    from algorithms.voila.diagnose import main as diagnose_main

    video = harness_standin.write_noise_video(tmp_path / "clip.mp4")
    (tmp_path / "clip.poses.json").write_text(sidecar)
    results = tmp_path / "results"
    assert main(_cli(results, "--demo", f"standin/Line-A-v0={video}")) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "clip.poses.json" in err and "\n" not in err and err.startswith("error: ")
    assert not results.exists()
    assert diagnose_main(["voila/Road-01-v0", "--demo", str(video), "--rig", "car"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "clip.poses.json" in err and "\n" not in err


def test_recorded_demo_that_fails_the_check_stops_the_run_before_training(standin, tmp_path, capsys,
                                                                         monkeypatch):
    black = _black_video(tmp_path / "black.mp4")
    monkeypatch.setattr(harness_standin.StandInProvider, "demo_path", lambda self, *a, **kw: black)
    assert main(_cli(tmp_path / "r")) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "black.mp4 is blank" in err
    assert not list((tmp_path / "r" / "standin" / "smoke" / "runs").glob("*/meta.json"))


def test_cell_refuses_a_demo_that_changed_after_the_driver_checked_it(standin, tmp_path):
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.runner.context import CellContext, SharedArtifactError
    from core.cache import file_sha256

    video = harness_standin.write_noise_video(tmp_path / "d.mp4", seed=1)
    ctx = CellContext("s", "smoke", "line", "matched", 0, resolve_config("smoke"), ("standin/Line-A-v0",),
                      ("standin/Line-A-v0",), {}, {}, {"standin/Line-A-v0": str(video)}, {},
                      demo_sha256={"standin/Line-A-v0": file_sha256(video)})
    assert ctx.demo_path_list() == [video]
    harness_standin.write_noise_video(video, seed=2)
    with pytest.raises(SharedArtifactError, match="changed since the run started"):
        ctx.demo_path_list()



def test_damaged_experts_npz_is_named_by_figures_and_rewritten_by_a_run(finished, capsys):
    root, summary_before = finished
    _truncate(root / "experts.npz")
    assert figures.main([str(root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "experts.npz is truncated or corrupt" in err
    assert main(_cli(root.parents[1])) == 0  # every cell finished: the run rewrites experts.npz itself
    assert "experts.npz is missing or damaged: rewriting it" in capsys.readouterr().out
    assert figures.main([str(root)]) == 0
    assert (root / "summary.csv").read_text() == summary_before


def test_a_later_only_run_adds_to_the_recorded_entries(standin, tmp_path, capsys):
    # the figures draw experiment.json's entries: running part of the suite must not drop the rest
    assert main(_cli(tmp_path, "--only", "line-ref")) == 0
    record = json.loads((tmp_path / "standin" / "smoke" / "experiment.json").read_text())
    assert record["entries"] == [["line-ref", "none"]]
    assert main(_cli(tmp_path)) == 0  # the whole suite: the rest added after what was there
    record = json.loads((tmp_path / "standin" / "smoke" / "experiment.json").read_text())
    assert record["entries"] == [["line-ref", "none"], ["line", "matched"], ["line", "mismatched"]]
    assert main(_cli(tmp_path, "--only", "line:matched")) == 0  # nothing left to run; nothing dropped
    record = json.loads((tmp_path / "standin" / "smoke" / "experiment.json").read_text())
    assert len(record["entries"]) == 3 and record["figure_algorithms"] == ["line", "line-ref"]


def test_a_demo_video_without_poses_is_refused_at_the_door_where_a_survival_control_runs(tmp_path, capsys):
    video = harness_standin.write_noise_video(tmp_path / "clip.mp4", seed=3)
    results = tmp_path / "r"
    argv = ["--suite", "matched", "--profile", "smoke", "--results-dir", str(results), "--quiet",
            "--demo", f"voila/Road-01-v0={video}"]
    assert main([*argv, "--only", "voila,survival"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "survival need the demonstrator's poses" in err and "clip.poses.json" in err
    assert not results.exists()  # nothing written
    # without the entries that read poses, the same video is taken (checked and recorded; not run here)
    from benchmarks.experiment.suites import get_suite
    from benchmarks.runner.driver import only_entries, parse_user_demos

    demos = parse_user_demos([f"voila/Road-01-v0={video}"], only_entries(get_suite("matched"), "voila"))
    assert demos["voila/Road-01-v0"]["path"] == str(video.resolve())
