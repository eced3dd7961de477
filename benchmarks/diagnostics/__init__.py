"""Measurements before reinforcement learning: rewards scored on a bank of whole rollouts, GAIfO's
discriminator against that bank, the reward tracker across camera heights, and how good an encoder draw
is (reconstruction and pose probes, and the gate that redraws a poor one)."""
