"""Slow learning test: gaifo-sac (GAIfO's discriminator on VOILA's SAC learner) ends clearly closer to the
expert than a random policy on the stand-in latent line world (tests/algorithms/gaifo/gaifo_standin.py).

The stand-in exercises the whole off-policy loop (D rounds on replay-buffer windows, rewards relabelled from
the current D at every sample, fixed-length absorbing tails, SB3 SAC, the shared evaluation loop) with the
latent given exactly. Margin, as the PPO test's: every seed's mean Hausdorff distance to the expert path is
below half the random policy's on the same spawns. Measured at 4000 SAC steps: seed 0 0.42 m, seed 1 0.38 m vs random
2.64 / 2.85 m (about a minute per seed).
"""

import numpy as np
import pandas as pd
import pytest
import torch

from algorithms.common.policy import sb3_policy_fn
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.sac import GaifoSacConfig, GaifoSacTrainer
from algorithms.gaifo.train import expert_transitions
from algorithms.voila.config import VoilaConfig
from tests.algorithms.gaifo.gaifo_standin import LatentLineEnv, expert_latents, mean_hausdorff_m

EPISODE_STEPS = 30


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_gaifo_sac_imitates_better_than_random(tmp_path, seed):
    torch.set_num_threads(1)
    cfg = GaifoSacConfig(sac=VoilaConfig(total_steps=4000, learning_starts=200, batch_size=128, net_arch=(64, 64)),
                         disc=GaifoConfig(disc_net_arch=(64, 64), sac_disc_every_steps=100))
    expert = expert_transitions([expert_latents(EPISODE_STEPS + 1)])
    trainer = GaifoSacTrainer(cfg, [], expert, None, tmp_path, seed, env_fns=[lambda: LatentLineEnv(EPISODE_STEPS)],
                              time_limit=EPISODE_STEPS, progress=False)
    model, meta = trainer.run()
    assert meta["disc_rounds"] == (4000 - 200) // 100 + 1
    # D scores the replay buffer's samples, so the episode log keeps the env's return only
    episodes = pd.read_csv(tmp_path / "logs" / "episodes.csv", keep_default_na=False)
    assert trainer.rewards_relabelled and (episodes["return"] == "").all() and len(episodes) > 0
    sac_m = mean_hausdorff_m(sb3_policy_fn(model), EPISODE_STEPS)
    rng = np.random.default_rng(seed)
    random_m = mean_hausdorff_m(lambda obs: rng.uniform(-1, 1, 2).astype(np.float32), EPISODE_STEPS)
    print(f"seed {seed}: gaifo-sac {sac_m:.3f} m, random {random_m:.3f} m")
    assert sac_m < 0.5 * random_m, (sac_m, random_m)
