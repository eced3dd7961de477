"""Redrawing a results folder never unpickles: payloads planted in the arrays the figures read
(``experts.npz``, a cell's ``trajectories.npz``) do not run (stand-in suite; payload from tests/algorithms/common)."""

import numpy as np
import pytest

from benchmarks.analysis import figures
from benchmarks.runner.driver import main
from tests.algorithms.common.payloads import Payload, live
from tests.benchmarks import harness_standin


@pytest.fixture
def standin():
    harness_standin.install()
    yield
    harness_standin.uninstall()


def test_planted_arrays_in_a_results_folder_do_not_run(standin, tmp_path):
    assert main(harness_standin.cli_args(tmp_path, "--workers", "1")) == 0
    root = tmp_path / "standin" / "smoke"
    marker = tmp_path / "PWNED"
    cell = next(p for p in (root / "runs").iterdir() if (p / "trajectories.npz").is_file())
    targets = [root / "experts.npz", cell / "trajectories.npz"]
    for path in targets:
        with np.load(path) as data:
            keys = list(data.keys())
        np.savez(path, **{k: np.array([Payload(marker)], dtype=object) for k in keys})
        live(marker, lambda path=path, keys=keys: [np.load(path, allow_pickle=True)[k] for k in keys])
    try:
        figures.main([str(root)])  # may refuse the planted arrays; it must not run them
    except ValueError as err:
        assert "allow_pickle" in str(err)
    assert not marker.exists()
