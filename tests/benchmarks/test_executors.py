"""The local process pool: workers do not outlive a killed driver."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DRIVER = ("import time\n"
          "from benchmarks.runner.executors import run_in_processes\n"
          "run_in_processes(time.sleep, [300, 300], 2, lambda r: None, lambda t, e: None)\n")


def _children(pid: int) -> set[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except FileNotFoundError:
        return set()
    return {int(p) for p in text.split()}


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has exited and only waits to be reaped


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
@pytest.mark.long  # spawns and kills a driver
def test_workers_end_when_the_driver_is_killed():
    """Killing a suite driver ends its workers too, instead of leaving them running their cells to the end."""
    driver = subprocess.Popen([sys.executable, "-c", DRIVER], cwd=ROOT,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120  # two spawned interpreters importing the harness on a busy machine
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = _children(driver.pid)
        assert len(workers) >= 2, "the pool's workers never started"
        time.sleep(3.0)  # let each worker's initializer start its watch
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=30)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.5)
        assert not any(_alive(p) for p in workers), "workers outlived their driver"
    finally:
        for pid in workers | {driver.pid}:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
