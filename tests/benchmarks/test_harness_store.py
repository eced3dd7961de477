"""Results store: claims with stale detection, atomic commit, results-dir checks."""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.experiment.store import CellLock, StoreError, check_results_dir, commit_cell, lock_is_stale


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_lock_is_exclusive_until_released(tmp_path):
    path = tmp_path / "cell.lock"
    first = CellLock.acquire(path)
    assert first is not None and first.held()
    info = json.loads(path.read_text())
    assert info["pid"] == os.getpid() and info["host"] == socket.gethostname()
    assert CellLock.acquire(path) is None  # a live claim (this very process) blocks
    first.release()
    assert not path.exists()
    second = CellLock.acquire(path)
    assert second is not None
    second.release()


def test_lock_of_a_dead_process_is_taken_over(tmp_path):
    path = tmp_path / "cell.lock"
    path.write_text(json.dumps({"pid": _dead_pid(), "host": socket.gethostname(), "nonce": "old"}))
    lock = CellLock.acquire(path)
    assert lock is not None
    assert json.loads(path.read_text())["nonce"] == lock.nonce
    lock.release()
    assert list(tmp_path.iterdir()) == []  # no tombstones left behind


def test_other_host_lock_is_stale_only_after_its_heartbeat_stops(tmp_path):
    info = {"pid": 1, "host": "some-other-node", "nonce": "x"}
    assert not lock_is_stale(info, time.time(), stale_after_s=60)
    assert lock_is_stale(info, time.time() - 120, stale_after_s=60)
    path = tmp_path / "cell.lock"
    path.write_text(json.dumps(info))
    assert CellLock.acquire(path, stale_after_s=60) is None
    old = time.time() - 120
    os.utime(path, (old, old))
    lock = CellLock.acquire(path, stale_after_s=60)
    assert lock is not None
    lock.release()


def test_taken_over_lock_is_no_longer_held(tmp_path):
    path = tmp_path / "cell.lock"
    lock = CellLock.acquire(path)
    path.write_text(json.dumps({"pid": os.getpid(), "host": "h", "nonce": "thief"}))
    assert not lock.held()
    lock.release()  # must not delete the thief's claim
    assert json.loads(path.read_text())["nonce"] == "thief"


def test_commit_is_first_wins(tmp_path):
    final = tmp_path / "runs" / "cell"
    final.parent.mkdir()
    a, b = tmp_path / "a", tmp_path / "b"
    for d, text in ((a, "A"), (b, "B")):
        d.mkdir()
        (d / "metrics.json").write_text(text)
    assert commit_cell(a, final)
    assert not commit_cell(b, final)
    assert (final / "metrics.json").read_text() == "A"
    assert not a.exists() and not b.exists()


def test_results_dir_checks(tmp_path):
    check_results_dir(tmp_path / "new" / "nested")  # may not exist yet
    assert not (tmp_path / "new").exists()  # and the check creates nothing
    afile = tmp_path / "file"
    afile.write_text("x")
    with pytest.raises(StoreError, match="is a file"):
        check_results_dir(afile)
    with pytest.raises(StoreError, match="is a file"):
        check_results_dir(afile / "sub")


def _unwritable_dir(tmp_path):
    """A directory this process cannot create files in (root ignores permissions: use /proc)."""
    if os.geteuid() == 0:
        return Path("/proc/1")
    locked = tmp_path / "ro"
    locked.mkdir()
    locked.chmod(0o500)
    return locked


def test_unwritable_results_dir(tmp_path):
    locked = _unwritable_dir(tmp_path)
    try:
        with pytest.raises(StoreError, match="not writable"):
            check_results_dir(locked / "results")
    finally:
        if locked.is_relative_to(tmp_path):
            locked.chmod(0o700)
