"""Slow learning test: a short VOILA run on road track 1 with a matched demonstration ends
clearly closer to the expert than a random policy.

Metric: symmetric Hausdorff distance [m] (scipy directed_hausdorff both ways, max) between each
evaluation trajectory and the expert's path. Margin stated here: the mean over seeds x episodes of
VOILA's distance must be below MARGIN (0.75) times the random policy's mean on the same spawns.
Budget knobs (env vars, for slower/faster machines): VOILA_SLOW_STEPS (default 4000 SAC steps, the
``quick`` profile's budget), VOILA_SLOW_SEEDS (default 2). Settings: the ``quick`` profile's RAE and SAC
settings, so this tests what the harness ships. History, all with the margin unchanged:
1500 steps with a smaller test-only RAE failed (65.4 m vs random 80.8 m, ratio 0.81: training returns
were still at their start); 4000 steps with that RAE failed narrowly (62.5 vs 80.8, 0.77); then the
test was switched to the quick profile's settings (decided before running) and run once: 54.8 vs 80.8,
ratio 0.68, passed (693 s on an idle 2-core machine).
"""

import os
import time

import numpy as np
import pytest
import torch

from algorithms.common.evaluation import evaluate_policy_on_world
from algorithms.common.rae import load_or_train_rae
from algorithms.voila.train import train_voila
from benchmarks.analysis.metrics import hausdorff_m
from benchmarks.experiment.profiles import resolve_config
from benchmarks.experiment.suites import ROAD_TRAIN

WORLD = "voila/Road-01-v0"
MARGIN = 0.75
EVAL_EPISODES = 3
EVAL_SEED = 1000  # held-out spawns, not the training seeds


class RandomPolicy:
    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs):
        return self.rng.uniform(-1, 1, 2).astype(np.float32)


@pytest.mark.slow
@pytest.mark.timeout(3600)  # two 4000-step trainings: ~10 min on an idle 2-core machine, more when shared
def test_voila_beats_random_on_track_1(tmp_path):
    from envs.demos import cached_demo, expert_trajectory

    torch.set_num_threads(1)
    steps = int(os.environ.get("VOILA_SLOW_STEPS", 4000))
    seeds = range(int(os.environ.get("VOILA_SLOW_SEEDS", 2)))
    started = time.perf_counter()
    expert = expert_trajectory(WORLD)
    # the shipped `quick` settings: its shared RAE (trained on tracks 1-2, a cache hit after a quick run)
    # and its SAC/reward settings, so this tests what the harness runs (decided before the run that
    # produced the numbers in the docstring)
    quick = resolve_config("quick")
    encoder = load_or_train_rae(list(ROAD_TRAIN), "car", quick.rae, seed=0, progress=False)
    config = quick.voila
    config.override("total_steps", steps)
    config.override("checkpoint_every_steps", steps)
    demo = cached_demo(WORLD, "car", resolution=config.reward.resolution_px)

    voila, random_ = [], []
    for seed in seeds:
        trained = train_voila(config, [WORLD], [demo], encoder, tmp_path / f"s{seed}", seed=seed, progress=False)
        trajs = evaluate_policy_on_world(trained.policy_fn, WORLD, "car", EVAL_EPISODES, seed=EVAL_SEED,
                                         make_env=trained.make_eval_env, max_steps=150)
        voila += [hausdorff_m(t.xy, expert) for t in trajs]
        trajs = evaluate_policy_on_world(RandomPolicy(seed), WORLD, "car", EVAL_EPISODES, seed=EVAL_SEED, max_steps=150)
        random_ += [hausdorff_m(t.xy, expert) for t in trajs]
    wall_s = time.perf_counter() - started
    print(f"\nVOILA hausdorff_m {np.round(voila, 2)} mean {np.mean(voila):.2f}; random {np.round(random_, 2)} "
          f"mean {np.mean(random_):.2f}; {steps} steps x {len(seeds)} seeds; wall {wall_s:.0f} s")
    assert np.mean(voila) < MARGIN * np.mean(random_)
