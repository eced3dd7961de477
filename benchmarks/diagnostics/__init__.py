"""Measurements before reinforcement learning: rewards scored on a bank of whole rollouts, GAIfO's
discriminator against that bank, and the reward tracker across camera heights."""
