"""The run CLI on stand-in worlds: outputs, rerun skipping, failures, bad input, SIGKILL resume, two writers."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from benchmarks.runner.driver import main
from tests.benchmarks import harness_standin

STANDIN = Path(harness_standin.__file__)
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def standin():
    harness_standin.install()
    yield
    harness_standin.uninstall()


def _spawn(results: Path, *extra: str, sleep_s: float = 0.0) -> subprocess.Popen:
    env = {**os.environ, "STANDIN_SLEEP_S": str(sleep_s), "PYTHONPATH": str(ROOT)}  # this checkout (and its tests package), not the install
    return subprocess.Popen([sys.executable, str(STANDIN), *harness_standin.cli_args(results, *extra)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _check_complete(root: Path, cells: int, worlds: int = 2, episodes: int = 1) -> pd.DataFrame:
    runs = root / "runs"
    finished = sorted(p.name for p in runs.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert len(finished) == cells
    assert not list(runs.glob("*.lock")), "a claim was left behind"
    assert not list((runs / ".partial").glob("*")) if (runs / ".partial").exists() else True
    summary = pd.read_csv(root / "summary.csv")
    assert len(summary) == cells * worlds * episodes
    assert not summary.duplicated(["algorithm", "condition", "seed", "world", "episode"]).any()
    return summary


def test_list_shows_grid_and_writes_nothing(tmp_path, capsys):
    assert main(["--list", "--suite", "mismatch", "--profile", "smoke", "--results-dir", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "voila__mismatched__seed0" in out and "gaifo__matched__seed0" in out and "paper" in out
    assert "12 worlds" in out
    # the controls train on VOILA's budget; only the references have none
    rows = {line.split()[0]: line.split(None, 1)[1] for line in out.splitlines() if "__seed0" in line}
    assert rows["survival__mismatched__seed0"] == "60 env steps"
    assert rows["voila-shuffled__mismatched__seed0"] == "60 env steps"
    assert rows["gaifo__matched__seed0"] == "600 env steps"
    assert rows["random__none__seed0"] == "no training"
    assert not (tmp_path / "r").exists()
    # with --only and --worlds it is the grid that command would run
    assert main(["--list", "--suite", "mismatch", "--profile", "smoke", "--only", "gaifo:matched,random",
                 "--worlds", "voila/Road-01-v0"]) == 0
    out = capsys.readouterr().out
    cells = [line.split()[0] for line in out.splitlines() if "__seed" in line]
    assert cells == ["gaifo__matched__seed0", "random__none__seed0"] and "1 worlds" in out


def test_run_writes_cells_summary_tables_figures_and_rerun_skips(standin, tmp_path, capsys):
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1", "--seeds", "2", "--set", "eval.episodes_per_world=3")) == 0
    root = tmp_path / "standin" / "smoke"
    summary = _check_complete(root, cells=6, episodes=3)
    for column in ("suite", "profile", "algorithm", "condition", "world", "split", "seed", "episode", "hausdorff_m"):
        assert column in summary.columns
    # the stand-in is the expert path plus 5 cm noise, and 1 m further off on the held-out world
    by_split = summary.groupby("split")["hausdorff_m"].mean()
    assert 0.05 < by_split["train"] < 0.3 and 1.0 < by_split["heldout"] < 1.3
    cell = root / "runs" / "line__mismatched__seed1"
    meta = json.loads((cell / "meta.json").read_text())
    assert meta["seed"] == 1 and meta["git"]["commit"] and meta["packages"]["numpy"]
    assert json.loads((cell / "config.json").read_text())["eval"]["episodes_per_world"] == 3
    tables = pd.read_csv(root / "tables.csv")
    assert {"all", "all train", "all heldout"} <= set(tables["world"])
    assert "line (mismatched)" in (root / "tables.md").read_text()
    assert "tabular" in (root / "tables.tex").read_text()
    for name in ("hausdorff_per_world", "trajectories_Line-A", "trajectories_Line-B", "learning_curves"):
        assert (root / "figures" / f"{name}.png").stat().st_size > 1000
    out = capsys.readouterr().out.splitlines()
    # in a log (no terminal): the plan before the first cell, then a progress line after each
    plan = next(i for i, line in enumerate(out) if line.startswith("plan: 6 cell(s) to train, 0 already finished"))
    assert plan < next(i for i, line in enumerate(out) if line.startswith("[ok]"))
    assert [line.split(",")[0] for line in out if line.startswith("progress: ")] == [
        f"progress: {n}/6 cells" for n in range(1, 7)]

    stamp = (cell / "meta.json").stat().st_mtime_ns
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1", "--seeds", "2", "--set", "eval.episodes_per_world=3")) == 0
    assert capsys.readouterr().out.count("[skip]") == 6
    assert (cell / "meta.json").stat().st_mtime_ns == stamp

    # another config in the same folder is refused rather than mixed in
    assert main(harness_standin.cli_args(tmp_path, "--set", "eval.episodes_per_world=2")) == 2
    assert "different config hash" in capsys.readouterr().err

    # so are other world versions (a world that shows or does something else), and a record from before
    # versions whose envs source hash is not a known one; the refusal writes nothing
    record = json.loads((root / "experiment.json").read_text())
    assert record["world_versions"] == {"standin/Line-A-v0": 0, "standin/Line-B-v0": 0}
    without_versions = {k: v for k, v in record.items() if k != "world_versions"}
    for stale, message in (({**record, "world_versions": {"standin/Line-A-v0": 1}}, "other world versions "
                            "(standin/Line-A-v0 v1, now v0)"),
                           ({**without_versions, "worlds_code": "0123456789ab"}, "before results recorded their "
                            "worlds' versions (its envs source 0123456789ab")):
        (root / "experiment.json").write_text(json.dumps(stale))
        assert main(harness_standin.cli_args(tmp_path, "--workers", "1", "--seeds", "2", "--set", "eval.episodes_per_world=3")) == 2
        err = capsys.readouterr().err
        assert message in err and "\n" not in err.strip(), err
        assert json.loads((root / "experiment.json").read_text()) == stale
        assert (cell / "meta.json").stat().st_mtime_ns == stamp
    # a folder from before versions, made on the envs source every world was v0 on, resumes
    (root / "experiment.json").write_text(json.dumps({**without_versions, "worlds_code": "486593092bcb"}))
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1", "--seeds", "2", "--set", "eval.episodes_per_world=3")) == 0
    assert capsys.readouterr().out.count("[skip]") == 6


def test_failing_cell_is_recorded_others_kept(standin, tmp_path, capsys):
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1", suite="standin-fail")) == 1
    err = capsys.readouterr().err
    assert "broken__none__seed0" in err and "stand-in failure on purpose" in err
    root = tmp_path / "standin-fail" / "smoke"
    assert (root / "runs" / "line__matched__seed0" / "metrics.json").is_file()
    assert not (root / "runs" / "broken__none__seed0").exists()
    assert "RuntimeError" in (root / "failures" / "broken__none__seed0.txt").read_text()
    assert len(pd.read_csv(root / "summary.csv")) == 2


@pytest.mark.parametrize("args, message", [
    (["--suite", "nope"], "unknown suite 'nope'"),
    (["--profile", "huge"], "unknown profile 'huge'"),
    (["--worlds", "voila/Road-99-v0"], "unknown world"),
    (["--set", "voila.total_stepz=5"], "unknown config key"),
    (["--set", "voila.total_steps=many"], "expected int"),
    (["--set", "noequals"], "expected KEY=VALUE"),
    (["--backend", "slurm"], "unknown backend"),
    (["--worlds", "standin/Line-A-v0,standin/Line-B-v0,standin/Line-A-v0"], "names standin/Line-A-v0 more than once"),
    pytest.param(["--set", "voila.device=cuda"], "torch sees 0 CUDA device(s) here",
                 marks=pytest.mark.skipif(__import__("torch").cuda.is_available(), reason="this machine has CUDA")),
    pytest.param(["--set", "gaifo.device=cuda:0"], "use --set gaifo.device=cpu",
                 marks=pytest.mark.skipif(__import__("torch").cuda.is_available(), reason="this machine has CUDA")),
])
def test_bad_input_is_one_line_exit_2_nothing_written(standin, tmp_path, capsys, args, message):
    results = tmp_path / "results"
    base = ["--suite", "standin", "--profile", "smoke", "--results-dir", str(results), "--quiet"]
    assert main(base + args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and err.startswith("error: ")
    assert not results.exists()


def test_a_world_of_another_domain_is_refused_before_anything_is_written(tmp_path, capsys):
    results = tmp_path / "results"
    assert main(["--suite", "mismatch", "--profile", "smoke", "--results-dir", str(results), "--quiet",
                 "--worlds", "voila/Road-01-v0,voila/Hallway-v0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "voila/Hallway-v0: not a road world" in err
    assert not results.exists()


def test_a_run_stopped_by_an_error_still_records_its_end(standin, tmp_path, monkeypatch):
    from benchmarks.experiment.store import StoreError
    from benchmarks.runner import driver as run

    def broken(*args, **kwargs):
        raise StoreError("stand-in damage in the shared artefacts")

    monkeypatch.setattr(run, "prepare_tasks", broken)
    assert main(harness_standin.cli_args(tmp_path)) == 2
    (record,) = [json.loads(line) for line in (tmp_path / "standin" / "smoke" / "invocations.jsonl").open()]
    assert record["ended"] is not None and "stand-in damage" in record["error"]


def test_results_dir_that_is_a_file_or_unwritable(standin, tmp_path, capsys):
    afile = tmp_path / "file"
    afile.write_text("keep me")
    assert main(harness_standin.cli_args(afile)) == 2
    assert "is a file" in capsys.readouterr().err
    assert afile.read_text() == "keep me"
    unwritable = Path("/proc/1") if os.geteuid() == 0 else tmp_path / "ro"
    if os.geteuid() != 0:
        unwritable.mkdir()
        unwritable.chmod(0o500)
    assert main(harness_standin.cli_args(unwritable / "results")) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and err.count("\n") == 1


def _wait_for_finished_and_claimed_cells(root: Path, proc: subprocess.Popen, timeout_s: float) -> list[Path]:
    """Wait until the run under ``root`` has one finished cell and one claimed mid-way; its finished cells."""
    deadline = time.time() + timeout_s
    runs = root / "runs"
    while time.time() < deadline:
        done = [p for p in runs.iterdir() if p.is_dir() and not p.name.startswith(".")] if runs.exists() else []
        if done and list(runs.glob("*.lock")):
            return done
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"the run never reached a second cell: {proc.communicate()}")


@pytest.mark.long  # whole runs in subprocesses
def test_sigkill_mid_cell_resumes_every_cell_exactly_once(tmp_path):
    root = tmp_path / "standin" / "smoke"
    proc = _spawn(tmp_path, "--workers", "1", "--seeds", "2", sleep_s=1.5)
    done = _wait_for_finished_and_claimed_cells(root, proc, timeout_s=60)
    time.sleep(0.3)  # well inside the 1.5 s train step of the claimed cell
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished_before = {p.name: (p / "meta.json").stat().st_mtime_ns for p in done}
    assert list((root / "runs").glob("*.lock")), "the killed cell's claim should still be there (stale)"

    again = _spawn(tmp_path, "--workers", "1", "--seeds", "2", sleep_s=0.0)
    out, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert out.count("[skip]") == len(finished_before)
    assert out.count("[ok]") == 6 - len(finished_before)
    _check_complete(root, cells=6)
    for name, stamp in finished_before.items():  # finished cells were not redone
        assert (root / "runs" / name / "meta.json").stat().st_mtime_ns == stamp


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.long  # whole runs in subprocesses
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_the_run_in_seconds_with_one_line_and_the_rerun_resumes_it_exactly(tmp_path, signum):
    root = tmp_path / "stopped" / "standin" / "smoke"
    proc = _spawn(tmp_path / "stopped", "--workers", "2", "--seeds", "2", sleep_s=1.5)
    _wait_for_finished_and_claimed_cells(root, proc, timeout_s=90)
    # a terminal's Ctrl-C reaches the whole process group; SIGTERM (kill, a scheduler) the driver alone
    os.killpg(proc.pid, signum) if signum == signal.SIGINT else proc.send_signal(signum)
    sent = time.time()
    out, err = proc.communicate(timeout=30)
    assert time.time() - sent < 10, "the run did not stop within 10 s"
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines[-1].startswith("interrupted: ") and lines[-1].endswith("rerun the same command to resume")
    assert "Traceback" not in err
    gone_by = time.time() + 5  # multiprocessing's resource tracker exits once the driver's pipe to it closes
    while _group_alive(proc.pid) and time.time() < gone_by:
        time.sleep(0.1)
    left = subprocess.run(["ps", "-o", "pid,args", "-g", str(proc.pid)], capture_output=True, text=True).stdout
    assert not _group_alive(proc.pid), f"a process outlived the interrupted run:\n{left}"
    finished = sorted(p.name for p in (root / "runs").iterdir() if p.is_dir() and not p.name.startswith("."))
    assert 0 < len(finished) < 6 and f"{len(finished)} of 6 cells finished" in lines[-1]

    again = _spawn(tmp_path / "stopped", "--workers", "2", "--seeds", "2", sleep_s=0.0)
    out, err = again.communicate(timeout=180)
    assert again.returncode == 0, err
    assert out.count("[skip]") == len(finished) and out.count("[ok]") == 6 - len(finished)
    whole = _spawn(tmp_path / "whole", "--workers", "2", "--seeds", "2", sleep_s=0.0)
    assert whole.communicate(timeout=180) and whole.returncode == 0
    _check_complete(root, cells=6)
    assert (root / "summary.csv").read_bytes() == (tmp_path / "whole" / "standin" / "smoke" / "summary.csv").read_bytes()


@pytest.mark.long  # whole runs in subprocesses
def test_two_concurrent_runs_share_the_grid_without_corruption(tmp_path):
    procs = [_spawn(tmp_path, "--workers", "1", "--seeds", "2", sleep_s=0.5) for _ in range(2)]
    outputs = [p.communicate(timeout=180) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1] for o in outputs]
    ok = sum(out.count("[ok]") for out, _ in outputs)
    assert ok == 6, outputs  # every cell done by exactly one of the two runs
    assert all(out.count("[ok]") < 6 for out, _ in outputs), "one run did everything: not concurrent"
    summary = _check_complete(tmp_path / "standin" / "smoke", cells=6)
    assert sorted(summary["seed"].unique()) == [0, 1]


@pytest.mark.ray
def test_ray_address_auto_without_a_cluster_is_one_line_and_writes_nothing(standin, tmp_path, capsys,
                                                                           monkeypatch):
    """Runs before the local-Ray test below: a raylet still shutting down would make address auto join it."""
    pytest.importorskip("ray")
    from ray._private import services

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    if services.find_gcs_addresses():
        pytest.skip("a Ray instance is running on this machine; address auto would join it")
    results = tmp_path / "results"
    assert main(harness_standin.cli_args(results, "--backend", "ray", "--address", "auto")) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: cannot start Ray at --address auto") and "ray start --head" in err
    assert "\n" not in err
    assert not results.exists()


@pytest.mark.ray
@pytest.mark.long  # whole runs in subprocesses
def test_ray_backend_on_a_local_ray_instance(standin, tmp_path, monkeypatch):
    """Cells run in Ray workers and get the driver's cache root through runtime_env, even when the workers
    were started (like a cluster's, from another shell) with another VOILA_CACHE."""
    ray = pytest.importorskip("ray")
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.runner.driver import run_suite

    # Ray workers are fresh processes started by the local raylet: they find the stand-ins on PYTHONPATH
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("VOILA_CACHE", str(tmp_path / "not-the-drivers-cache"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)  # the raylet keeps this environment
    try:
        drivers_cache = tmp_path / "drivers-cache"
        monkeypatch.setenv("VOILA_CACHE", str(drivers_cache))
        lines = []
        report = run_suite(harness_standin.suite(), "smoke", resolve_config("smoke"), tmp_path / "results",
                           workers=2, backend="ray", progress=False, say=lines.append)
    finally:
        ray.shutdown()
    assert [r.status for r in report.results] == ["ok"] * 3, [r.error for r in report.results]
    metas = [json.loads((report.root / "runs" / r.cell_id / "meta.json").read_text()) for r in report.results]
    assert os.getpid() not in {m["pid"] for m in metas}  # the cells really ran in Ray workers
    assert {m["cache_root"] for m in metas} == {str(drivers_cache.resolve())}
    _check_complete(report.root, cells=3)


def test_a_suites_report_steps_run_in_order_after_its_cells(standin, tmp_path, monkeypatch):
    """A suite's report steps (the height sweep's diagnostics and figure) run after the summary, in order."""
    import dataclasses

    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.experiment.suites import SUITES, get_suite
    from benchmarks.runner.driver import run_suite
    from benchmarks.runner.reports import REPORT_STEPS

    seen = []

    def extra(root: Path, suite, progress: bool) -> list[Path]:
        seen.append((root, (root / "summary.csv").is_file(), (root / "figures").is_dir(), progress))
        (root / "extra.txt").write_text("drawn")
        return [root / "extra.txt"]

    monkeypatch.setitem(REPORT_STEPS, "extra", extra)
    suite = SUITES["standin"] = dataclasses.replace(get_suite("standin"), report_steps=("figures", "extra"))
    report = run_suite(suite, "smoke", resolve_config("smoke"), tmp_path, workers=1, progress=False,
                       say=lambda _: None)
    root = tmp_path / "standin" / "smoke"
    assert seen == [(root, True, True, False)]
    assert root / "extra.txt" in report.outputs and root / "summary.csv" in report.outputs
    assert get_suite("height-sweep").report_steps == ("figures", "height-diagnostics")


def test_an_unknown_report_step_is_refused_before_anything_is_written(standin, tmp_path):
    import dataclasses

    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.experiment.suites import get_suite
    from benchmarks.runner.driver import validate_suite

    suite = dataclasses.replace(get_suite("standin"), report_steps=("figures", "heatmap"))
    with pytest.raises(KeyError, match="unknown report step 'heatmap'; valid steps: figures"):
        validate_suite(suite, resolve_config("smoke"))
    assert not any(tmp_path.iterdir())


def test_every_run_on_a_folder_records_its_cost(standin, tmp_path):
    """invocations.jsonl: one line per run (a resumed suite says what it cost in total); a killed run keeps
    its start line."""
    from benchmarks.experiment.store import Invocation, invocation_totals

    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 0
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 0  # everything skipped
    root = tmp_path / "standin" / "smoke"
    lines = [json.loads(line) for line in (root / "invocations.jsonl").read_text().splitlines()]
    assert [(r["ok"], r["skipped"], r["failed"]) for r in lines] == [(3, 0, 0), (0, 3, 0)]
    assert all(r["workers"] == 1 and r["cores"] == os.cpu_count() and r["wall_s"] > 0 for r in lines)
    assert lines[0]["git"]["commit"] and lines[0]["suite"] == "standin" and lines[0]["profile"] == "smoke"
    Invocation(root, workers=2)  # started, never finished (killed)
    totals = invocation_totals(root)
    assert totals["runs"] == 3 and totals["finished"] == 2 and totals["workers"] == [1, 2]
    assert totals["wall_s"] == pytest.approx(lines[0]["wall_s"] + lines[1]["wall_s"])
    Invocation(root, workers=1)  # two runs started by one process within the same second keep two lines
    Invocation(root, workers=1)
    assert invocation_totals(root)["runs"] == 5


def test_a_damaged_or_conflicted_invocation_log_is_read_line_by_line_and_its_bad_lines_kept_aside(tmp_path):
    from benchmarks.experiment.store import INVOCATIONS_SET_ASIDE, Invocation, invocation_totals

    ours = {"id": "1-1", "wall_s": 10.0, "workers": 2, "cores": 2}
    theirs = {"id": "2-2", "wall_s": 30.0, "workers": 1, "cores": 2}
    log = tmp_path / "invocations.jsonl"
    # a git merge of two machines' logs, a half line from a killed write, bytes that are not UTF-8
    log.write_bytes(("<<<<<<< HEAD\n" + json.dumps(ours) + "\n=======\n" + json.dumps(theirs) + "\n>>>>>>> other\n"
                     + '{"id": "3-3", "wall_s"').encode() + b"\n\xff\xfe{}\n")
    totals = invocation_totals(tmp_path)
    assert totals["runs"] == 2 and totals["wall_s"] == 40.0 and totals["workers"] == [1, 2]  # the union
    Invocation(tmp_path, workers=1)  # the next run rewrites the log: readable records kept, the rest set aside
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["id"] for r in records[:2]] == ["1-1", "2-2"] and len(records) == 3
    aside = (tmp_path / INVOCATIONS_SET_ASIDE).read_text().splitlines()
    assert aside[0] == "<<<<<<< HEAD" and '{"id": "3-3", "wall_s"' in aside and len(aside) == 5


def test_a_file_or_a_symbolic_link_at_a_cell_path_is_refused_in_one_line(standin, tmp_path, capsys):
    import shutil

    from benchmarks.analysis import figures

    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 0
    root = tmp_path / "standin" / "smoke"
    summary = (root / "summary.csv").read_bytes()
    cell = root / "runs" / "line__matched__seed0"
    shutil.move(cell, tmp_path / "kept")
    cell.write_text("not a cell")  # e.g. a file saved under the cell's name
    capsys.readouterr()
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "line__matched__seed0 is a file, not a cell folder" in err
    cell.unlink()
    cell.symlink_to(root / "runs" / "line__mismatched__seed0", target_is_directory=True)  # seed 0 twice
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 2
    assert "is a symbolic link" in capsys.readouterr().err
    assert figures.main([str(root)]) == 2  # the redraw refuses it too: no rows counted twice
    assert "symbolic link" in capsys.readouterr().err
    assert (root / "summary.csv").read_bytes() == summary  # nothing already written changed
    cell.unlink()
    shutil.move(tmp_path / "kept", cell)
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 0


def test_only_seeds_runs_those_seeds_and_grows_the_seed_count_to_cover_them(capsys):
    assert main(["--list", "--suite", "mismatch", "--profile", "smoke", "--only", "voila:mismatched",
                 "--only-seeds", "5,2"]) == 0
    rows = [line.split()[0] for line in capsys.readouterr().out.splitlines() if "__seed" in line]
    assert rows == ["voila__mismatched__seed2", "voila__mismatched__seed5"]
    for bad in ("x", "-1", ","):
        assert main(["--list", "--suite", "mismatch", "--profile", "smoke", "--only-seeds", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--only-seeds" in err
