"""Floating-point work of one SB3 SAC gradient step, counted from the network shapes, and the rate a
plain torch matrix multiply reaches on the same shapes: how far the measured gradient is from the core.

Counted: the matrix products of every ``Linear`` layer, 2 FLOP per multiply-add (biases, activations,
the tanh-squashed Gaussian, losses, Adam and the Polyak update are elementwise, O(parameters) or
O(batch x width), and left out; they are what a plain multiply does not do). One gradient step of
``stable_baselines3.SAC.train`` runs, for a batch of B:

- forward: the actor on the batch (with gradients) and on the next observations (no gradients); both
  target critics on (next obs, next action); both critics on (obs, stored action) and again on
  (obs, the actor's action): 2 actor + 6 critic forwards;
- critic loss backward: weight gradients of every critic layer, input gradients of all but the first
  (the stored batch needs none);
- actor loss backward: through both critics (weight gradients too: their parameters require gradients,
  SB3 zeroes them before the next critic step) and their first layer's input (the action), then the
  actor's weight gradients and input gradients of all but its first layer.

A layer n -> m at batch B costs 2 B n m per product: the forward [B, n] @ [n, m], the weight gradient
[m, B] @ [B, n], the input gradient [B, m] @ [m, n].
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Sequence


@dataclasses.dataclass(frozen=True)
class Gemm:
    """One matrix product [M, K] @ [K, N] (2 M K N FLOP)."""

    m: int
    k: int
    n: int

    @property
    def flop(self) -> int:
        return 2 * self.m * self.k * self.n


def actor_layers(obs_dim: int, action_dim: int, net_arch: Sequence[int]) -> list[tuple[int, int]]:
    """(in, out) of SB3's SAC actor: the hidden MLP, then the mean and log-std heads."""
    widths = [obs_dim, *net_arch]
    hidden = list(zip(widths[:-1], widths[1:], strict=True))
    return [*hidden, (net_arch[-1], action_dim), (net_arch[-1], action_dim)]


def critic_layers(obs_dim: int, action_dim: int, net_arch: Sequence[int]) -> list[tuple[int, int]]:
    """(in, out) of one SAC Q network on [obs, action]."""
    widths = [obs_dim + action_dim, *net_arch, 1]
    return list(zip(widths[:-1], widths[1:], strict=True))


def _forward(layers, batch: int) -> list[Gemm]:
    return [Gemm(batch, n, m) for n, m in layers]


def _backward(layers, batch: int, first_input_grad: bool) -> list[Gemm]:
    """Weight gradients of every layer; input gradients of every layer but the first unless asked."""
    weights = [Gemm(m, batch, n) for n, m in layers]
    inputs = [Gemm(batch, m, n) for i, (n, m) in enumerate(layers) if i > 0 or first_input_grad]
    return weights + inputs


def sac_gradient_gemms(obs_dim: int, action_dim: int, net_arch: Sequence[int], batch: int) -> Counter:
    """The matrix products of one SAC gradient step (module docstring) -> Counter {Gemm: times}."""
    actor, critic = actor_layers(obs_dim, action_dim, net_arch), critic_layers(obs_dim, action_dim, net_arch)
    gemms: Counter = Counter()
    for _ in range(2):  # actor on the batch and on the next observations
        gemms.update(_forward(actor, batch))
    for _ in range(6):  # 2 target critics, 2 critics on the stored action, 2 on the actor's action
        gemms.update(_forward(critic, batch))
    for _ in range(2):  # critic loss backward, both critics
        gemms.update(_backward(critic, batch, first_input_grad=False))
    for _ in range(2):  # actor loss backward through both critics, down to the action input
        gemms.update(_backward(critic, batch, first_input_grad=True))
    gemms.update(_backward(actor, batch, first_input_grad=False))
    return gemms


def total_flop(gemms: Counter) -> int:
    return sum(g.flop * times for g, times in gemms.items())


def matmul_seconds(gemms: Counter, repeats: int = 50) -> float:
    """CPU seconds this process spends running every product of ``gemms`` once as a plain ``torch.mm``
    (float32, preallocated output, the thread count torch is set to): the floor those shapes allow."""
    import torch

    seconds = 0.0
    for gemm, times in gemms.items():
        a, b = torch.randn(gemm.m, gemm.k), torch.randn(gemm.k, gemm.n)
        out = torch.empty(gemm.m, gemm.n)
        for _ in range(5):
            torch.mm(a, b, out=out)
        start = time.process_time()
        for _ in range(repeats):
            torch.mm(a, b, out=out)
        seconds += times * (time.process_time() - start) / repeats
    return seconds


def gradient_limit(obs_dim: int, action_dim: int, net_arch: Sequence[int], batch: int, gradient_ms: float,
                   repeats: int = 50) -> dict:
    """The measured gradient step against the same products as plain matrix multiplies.

    ``gradient_ms``: CPU ms of one measured SAC gradient step. Returns FLOP per step, both rates
    [FLOP/s] and their ratio (1 = the gradient runs at the plain multiplies' rate).
    """
    gemms = sac_gradient_gemms(obs_dim, action_dim, net_arch, batch)
    flop = total_flop(gemms)
    matmul_s = matmul_seconds(gemms, repeats)
    achieved = flop / (gradient_ms / 1e3)
    matmul_rate = flop / matmul_s
    return {
        "flop_per_step": flop,
        "products_per_step": sum(gemms.values()),
        "achieved_flop_per_s": achieved,
        "matmul_flop_per_s_same_shapes": matmul_rate,
        "matmul_ms_same_shapes": matmul_s * 1e3,
        "gradient_ms": gradient_ms,
        "fraction_of_matmul_rate": achieved / matmul_rate,
        "batch": batch, "net_arch": list(net_arch), "obs_dim": obs_dim, "action_dim": action_dim,
        "counted": "Linear products only, 2 FLOP per multiply-add: 2 actor + 6 critic forwards, critic-loss "
                   "and actor-loss backward (weight + input gradients); elementwise work, Adam and Polyak "
                   "not counted",
    }
