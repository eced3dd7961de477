"""The bank check: Kendall's tau of D's per-episode returns on a bank of rollouts, for a hand-made D whose
ranking is known (right: tau 1, the expert first; reversed: tau -1, the expert last)."""

import numpy as np
import pytest

from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.transitions import Transitions

L = 6


class ProgressDisc:
    """A hand-made D whose reward is the window's last step along latent axis 0 (times ``sign``)."""

    def __init__(self, sign: float):
        self.sign = sign
        self.config = GaifoConfig(absorbing=False)

    def reward(self, t: Transitions) -> np.ndarray:
        return (self.sign * (t.z[:, -1, 0] - t.z[:, -2, 0])).astype(np.float32)


def _hand_bank(progress_per_step: list[float], steps: int = 10):
    from benchmarks.diagnostics.reward_bank import Bank, BankRecipe, BankRollout

    rollouts, latents = [], {}
    for k, speed in enumerate(progress_per_step):
        progress = speed * np.arange(steps + 1)
        name = "expert" if k == 0 else f"r{k}"
        rollouts.append(BankRollout(name, "expert" if k == 0 else "noise", np.zeros((steps + 1, 3)),
                                    np.zeros((steps, 2), np.float32), progress, False,
                                    np.zeros((steps + 1, 2, 2, 3), np.uint8), np.zeros((steps + 1, 2, 2, 3), np.uint8)))
        z = np.zeros((steps + 1, L), np.float32)
        z[:, 0] = progress
        latents[name] = z
    return Bank(BankRecipe(), rollouts, steps), latents


def test_bank_tau_of_a_discriminator_with_a_known_ranking():
    from benchmarks.diagnostics.gaifo_checks import bank_scores

    bank, latents = _hand_bank([1.0, 0.5, 0.0, 0.8, -0.3])
    banks = [("voila/Road-01-v0", bank, latents)]
    right = bank_scores(ProgressDisc(1.0), banks)
    assert right["bank_tau"] == pytest.approx(1.0) and right["bank_tau_road01"] == pytest.approx(1.0)
    assert right["bank_expert_rank_road01"] == 1.0
    wrong = bank_scores(ProgressDisc(-1.0), banks)
    assert wrong["bank_tau"] == pytest.approx(-1.0) and wrong["bank_expert_rank_road01"] == 5.0
