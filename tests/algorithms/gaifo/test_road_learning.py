"""Slow: GAIfO with matched cameras on the shared RAE latent beats random on road tracks 1-2.

The quick profile exactly as the benchmark runs it (40k PPO steps, small-conv RAE at 64 px, lossless
policy-resolution demonstrations, 3 evaluation episodes per world), one seed, through the harness
(``benchmarks.runner.driver``) so the test measures what ``results/`` reports. Margin, fixed before running:
GAIfO's mean Hausdorff distance over tracks 1-2 is at most half of the random reference's on the same
spawns (random: about 80.7 m), and GAIfO does not win by standing still: at most a third of its
evaluation episodes run to the time limit without a collision and with under 20 m of progress. About 10 min on 2 idle cores.
Status when written: FAILS. The same harness run (results/gaifo-matched-quick) gave seed 0 70.6 m against
random's 81.8 m on these spawns: no parking any more, but early crashes (see that README).
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks.experiment.profiles import resolve_config
from benchmarks.experiment.suites import ROAD_TRAIN, get_suite
from benchmarks.runner.driver import only_entries, run_suite

PARKED_PROGRESS_M = 20.0


def progress_m(xy: np.ndarray, expert_xy: np.ndarray) -> float:
    """Progress along the expert's path [m]: its arc length at the point nearest the episode's last
    position, minus that at the point nearest its first. xy, expert_xy: float [T, 2], [N, 2]."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(expert_xy, axis=0), axis=1))])
    nearest = [int(np.argmin(np.linalg.norm(expert_xy - p, axis=1))) for p in (xy[0], xy[-1])]
    return float(arc[nearest[1]] - arc[nearest[0]])


def parked_share(root: Path, rows: pd.DataFrame, max_steps: int) -> float:
    """Share of ``rows`` (summary.csv episodes) that ran to the time limit without a collision and made
    under ``PARKED_PROGRESS_M`` of progress: winning by standing (or creeping) still."""
    from benchmarks.analysis.figures import expert_key

    experts = np.load(root / "experts.npz")
    parked = []
    for row in rows.itertuples():
        xy = np.load(root / "runs" / f"{row.algorithm}__{row.condition}__seed{row.seed}" / "trajectories.npz")[
            row.trajectory_key]
        timed_out = row.length_steps >= max_steps and not bool(row.collided)
        parked.append(timed_out and progress_m(xy, experts[expert_key(row.world)]) < PARKED_PROGRESS_M)
    return float(np.mean(parked))


@pytest.mark.slow
@pytest.mark.timeout(3600)  # 40k rendered PPO steps: ~10 min idle, far more when shared
def test_gaifo_matched_on_latent_beats_random_by_half(tmp_path):
    suite = only_entries(get_suite("mismatch").with_eval_worlds(ROAD_TRAIN), "gaifo:matched,random")
    config = resolve_config("quick", seeds=1)
    report = run_suite(suite, "quick", config, tmp_path, workers=1, progress=False)
    assert not report.failed, [r.error for r in report.failed]
    summary = pd.read_csv(report.root / "summary.csv")
    gaifo = summary[summary.algorithm == "gaifo"]
    random = summary[summary.algorithm == "random"]
    gaifo_m, random_m = float(gaifo.hausdorff_m.mean()), float(random.hausdorff_m.mean())
    from envs.registry import get_world

    share = parked_share(report.root, gaifo, get_world(ROAD_TRAIN[0]).max_episode_steps)
    print(f"GAIfO {gaifo_m:.1f} m, random {random_m:.1f} m, episodes at the time limit {share:.2f}")
    assert gaifo_m <= 0.5 * random_m, (gaifo_m, random_m)
    assert share <= 1 / 3, share
    assert np.isfinite(gaifo_m)
