"""Slow learning test: GAIfO ends clearly closer to the expert than a random policy.

World: the stand-in latent line world (tests/algorithms/gaifo/gaifo_standin.py), not road track 1. Why: on this
2-core CPU the road track needs an RAE plus ~1e5 rendered PPO steps (64 px render + encode ~150 steps/s
=> many minutes per seed), too slow for a test over several seeds; the stand-in exercises the whole GAIfO
loop (discriminator rounds, relabelling, PPO, best-return selection, shared evaluation loop) with the
latent given exactly. Margin: every seed's mean Hausdorff distance to the expert path is below half the
random policy's on the same spawns (measured: GAIfO 0.20/0.25/0.57 m vs random 2.64/2.85/2.79 m).
"""

import numpy as np
import pytest
import torch

from algorithms.common.policy import sb3_policy_fn
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.train import expert_transitions, train_gaifo_on_envs
from tests.algorithms.gaifo.gaifo_standin import LATENT, LatentLineEnv, expert_latents, mean_hausdorff_m

EPISODE_STEPS = 30



@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gaifo_imitates_better_than_random(tmp_path, seed):
    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents(EPISODE_STEPS + 1)])
    cfg = GaifoConfig(total_steps=30_000, n_envs=4, n_steps=256, batch_size=256, net_arch=(64, 64),
                      disc_net_arch=(64, 64), checkpoint_every_steps=10_000)
    model, meta = train_gaifo_on_envs(cfg, [lambda: LatentLineEnv(EPISODE_STEPS)] * 4, expert,
                                      LATENT, tmp_path, seed=seed, progress=False)
    assert meta["selected"] == "best"
    gaifo_m = mean_hausdorff_m(sb3_policy_fn(model), EPISODE_STEPS)
    rng = np.random.default_rng(seed)
    random_m = mean_hausdorff_m(lambda obs: rng.uniform(-1, 1, 2).astype(np.float32), EPISODE_STEPS)
    print(f"seed {seed}: GAIfO {gaifo_m:.3f} m, random {random_m:.3f} m, best step {meta['best_step']}")
    assert gaifo_m < 0.5 * random_m, (gaifo_m, random_m)
