"""``.gitignore`` and :func:`benchmarks.experiment.store.is_local_only` agree on what git carries of a finished cell."""

import shutil
import subprocess

import pytest

from benchmarks.experiment.store import REPO_ROOT, is_local_only

CELL_FILES = (
    "config.json", "meta.json", "metrics.json", "episodes.csv", "trajectories.npz", "log.txt", "manifest.json",
    "train/config.json", "train/meta.json", "train/selection.json", "train/logs/progress.csv",
    "train/logs/episodes.csv", "train/logs/tb/events.out.tfevents.1797446871.vm.17686.0",
    "train/final/model.zip", "train/final/model.disc.pt", "train/best/model.zip",
    "train/checkpoints/voila_518_steps.zip", "train/checkpoints/voila_518_steps.replay_buffer.npz",
    "train/checkpoints/voila_518_steps.extra.pt", "train/checkpoints/state.json",
)


def _ignored(paths: list[str]) -> set[str]:
    """The subset of ``paths`` (relative to the repository) that git ignores."""
    done = subprocess.run(["git", "-C", str(REPO_ROOT), "check-ignore", "--no-index", "--stdin"],
                          input="\n".join(paths) + "\n", capture_output=True, text=True, check=False)
    if done.returncode not in (0, 1):  # 1: none ignored
        pytest.skip(f"git check-ignore failed: {done.stderr.strip()}")
    return set(done.stdout.split())


@pytest.mark.skipif(shutil.which("git") is None or not (REPO_ROOT / ".git").exists(),
                    reason="needs the git checkout")
def test_gitignore_drops_exactly_the_weights_of_a_committed_cell():
    root = "results/mismatch/standard/runs/voila__matched__seed0/"
    ignored = _ignored([root + rel for rel in CELL_FILES])
    for rel in CELL_FILES:
        assert (root + rel in ignored) == is_local_only(rel), rel
    assert {"train/final/model.zip", "train/checkpoints/state.json", "trajectories.npz"} & {
        r for r in CELL_FILES if is_local_only(r)} == {"train/final/model.zip", "train/checkpoints/state.json"}
    work = ["results/mismatch/standard/runs/.partial/c/config.json", "results/mismatch/standard/runs/c.lock",
            "results/mismatch/standard/runs/.corrupt/c-1/episodes.csv", "results/mismatch/smoke/summary.csv",
            "results/mismatch/standard/runs/.superseded/c-rae-12345678-1/episodes.csv"]
    assert _ignored(work) == set(work)  # work in progress, claims, quarantined or superseded cells and smoke runs stay local
