"""Profiles scale budgets and the evaluation protocol, never the method: ``smoke``, ``quick``, ``standard``
(the paired protocol), ``standard-v2`` (the paired protocol with the road's SAC entropy start at 1.0),
``standard-v1`` (the protocol of the first reruns) and ``paper``.

Profiles that make claims (``quick``, ``paper``) run at least 5 seeds (:data:`benchmarks.analysis.claims.MIN_SEEDS`);
``smoke`` runs 1 and its claims say "too few seeds". The controls (``survival``, ``voila-shuffled``) use
the ``voila.*`` budget: same trainer, same steps.

A profile is a dict of dotted ``ExperimentConfig`` keys; :func:`resolve_config` applies code defaults <
profile < ``--set key=value`` through ``Config.override``, so a misspelled key or a bad value fails with
one line. GAIfO gets ten times VOILA's environment steps in every profile (paper Sec. V: 1M PPO vs 100k
SAC steps); a ``--set voila.total_steps=N`` without a ``gaifo.total_steps`` keeps that ratio.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from benchmarks.experiment.config import ExperimentConfig
from core.config import parse_overrides

GAIFO_STEPS_PER_VOILA_STEP = 10


class UnknownProfileError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    settings: dict[str, Any]
    domain_settings: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per domain (a suite's ``domain``: ``road``, ``hallway``), keys applied over ``settings``: budgets sized
    on each domain's own learning curves."""

    def settings_for(self, domain: str | None) -> dict[str, Any]:
        """``settings`` with ``domain``'s keys applied over them (None: the domain-free settings)."""
        return {**self.settings, **self.domain_settings.get(domain or "", {})}


SMOKE = Profile("smoke", "seconds per cell: proves the pipeline, learns nothing", {
    "seeds": 1,
    "rae.arch": "small_conv", "rae.resolution_px": 64, "rae.latent_dim": 16, "rae.n_frames": 64,
    "rae.rollout_max_steps": 32, "rae.train_steps": 10, "rae.batch_size": 32,
    # the reward runs as in the real profiles (XFeat at 128 px): at 64 px SIFT finds so few matches that
    # every episode ends at once (< 10 matches), so both conditions would see the same constant reward
    "demo.resolution_px": 128,
    "voila.total_steps": 60, "voila.learning_starts": 20, "voila.batch_size": 32, "voila.buffer_size": 1000,
    "voila.net_arch": (64, 64), "voila.checkpoint_every_steps": 50,
    "voila.reward.detector": "xfeat", "voila.reward.resolution_px": 128,
    # gaifo.batch_size first: every key is validated as it is set, and it must divide n_envs * n_steps
    "gaifo.batch_size": 32, "gaifo.total_steps": 600, "gaifo.n_envs": 1, "gaifo.n_steps": 64,
    "gaifo.n_epochs": 2, "gaifo.net_arch": (64, 64), "gaifo.disc_net_arch": (64, 64),
    "gaifo.disc_updates_per_round": 2, "gaifo.disc_batch_size": 32, "gaifo.checkpoint_every_steps": 320,
    # whole episodes (about 100 steps on a road): a truncated rollout's Hausdorff distance mostly
    # measures the part of the track it never reached
    "eval.episodes_per_world": 1, "eval.max_steps": 0,
    # the paired protocol's machinery, as in `standard` (one seed: one encoder draw; a few probe frames; the
    # controls in the policy input)
    "eval.spawns": "common", "encoder_per_seed": True, "encoder_probe_frames": 20,
    "voila.policy_action": "controls", "gaifo.policy_action": "controls",
})

# Sized from measured costs on this 2-core machine: VOILA trains at ~10-12 SAC steps/s on one
# core (two renders, XFeat against 3 demo frames, one SAC gradient step per env step), so 4000 steps is
# ~6-7 min per cell; on Road-01 returns were still rising at 4000 steps (episodes.csv: mean return -3.8 in
# the first 500 steps, 9.4 at 2500-3000; expert ~31). GAIfO keeps 10x the steps (40k PPO steps, ~6 min).
# Evaluation: 3 episodes per world. Seeds: 5, the fewest benchmarks.analysis.claims gives a verdict on (claims are
# judged over seeds; at 3 seeds they print "too few seeds"). With the controls (run
# like VOILA at VOILA's budget) `mismatch` is 40 learned cells + references, about 2.5-3 h with --workers 2
# (at 3 seeds and without controls it was 12 cells in ~50 min: results/REPORT.md); `hallway` 35 cells.
QUICK = Profile("quick", "the paper's qualitative claims on a 2-core machine in a few hours per suite", {
    "seeds": 5,
    "rae.arch": "small_conv", "rae.resolution_px": 64, "rae.latent_dim": 50, "rae.n_frames": 1500,
    "rae.train_steps": 1000, "rae.batch_size": 64,
    "demo.resolution_px": 128,
    "voila.total_steps": 4000, "voila.learning_starts": 500, "voila.batch_size": 128,
    "voila.buffer_size": 50_000, "voila.net_arch": (256, 256, 256), "voila.checkpoint_every_steps": 2000,
    "voila.reward.detector": "xfeat", "voila.reward.resolution_px": 128,
    "gaifo.total_steps": 40_000, "gaifo.n_envs": 4, "gaifo.n_steps": 512, "gaifo.batch_size": 256,
    "gaifo.net_arch": (256, 256, 256), "gaifo.checkpoint_every_steps": 8192,
    "eval.episodes_per_world": 3, "eval.max_steps": 0,
})

PAPER = Profile("paper", "the paper's budgets: 100k SAC / 1M PPO steps, 5 seeds, 256 px RAE, 512 latent", {
    "seeds": 5,
    "rae.arch": "resnet18", "rae.resolution_px": 256, "rae.latent_dim": 512,
    "demo.resolution_px": 256,
    "voila.total_steps": 100_000, "voila.net_arch": (256, 256, 256),
    "voila.reward.detector": "xfeat", "voila.reward.resolution_px": 256,
    "gaifo.total_steps": 1_000_000, "gaifo.net_arch": (256, 256, 256),
    "eval.episodes_per_world": 5, "eval.max_steps": 0,
})

# `standard-v1`: the protocol of the results made before the oracle and the paired protocol existed (kept
# so their folders, results/<suite>/standard-v1/, still resume and redraw). Its budget was chosen from
# VOILA's road learning curves (`python -m benchmarks.runner.budget --profile quick --seeds 2 --steps
# 1000,2000,4000,8000 --domains road`, results/budget-curves/quick/) as the smaller of where VOILA's curve
# flattens (4000: matched 56.0 / 62.4 / 21.2 / 26.6 m at 1000-8000 steps, 2 seeds) and the largest budget whose
# `mismatch` suite runs in <= 2 hours on 2 cores (6000): 4000 SAC / 40,000 PPO steps, the quick profile's.
# Evaluation: 3 episodes per world from spawns drawn per training seed; one RAE draw for every cell.
STANDARD_FLATTENS_AT_STEPS = 4000
"""Where VOILA's road curve flattened (the budget of ``standard-v1``)."""
STANDARD_V1 = Profile("standard-v1", "the first rerun protocol: VOILA's road curve budget (4000 SAC steps), 3 "
                      "episodes per world, one encoder draw", {
    **{k: v for k, v in QUICK.settings.items() if not k.endswith("total_steps")},
    "voila.total_steps": STANDARD_FLATTENS_AT_STEPS,
    "gaifo.total_steps": GAIFO_STEPS_PER_VOILA_STEP * STANDARD_FLATTENS_AT_STEPS,
})

# `standard`: the paired protocol. Every entry of a suite meets the same evaluation episodes (10 per world
# from one spawn list per world, whatever the training seed) and seed s of every encoder-using entry reads
# the RAE draw s, so differences between entries pair by seed and seed intervals include the encoder's
# variance. Budgets per domain: see STANDARD_BUDGET_RULE.
STANDARD_VOILA_STEPS = {"road": STANDARD_FLATTENS_AT_STEPS, "hallway": 8000}
"""VOILA's (SAC) budget per domain in ``standard``; GAIfO's is ten times."""
STANDARD_BUDGET_RULE = (
    "the SAC oracle's curves with the controls in its input (`python -m benchmarks.runner.budget --profile standard "
    "--only oracle,random --steps 1000,2000,4000,8000 --seeds 2`, results/budget-curves/standard/): road, the oracle's "
    "90% budget, 4000 (46.8 / 35.1 / 3.2 / 2.9 m from the expert on tracks 1-2 at 1000-8000 steps, random 81.2 m); "
    "the road's wall bound could not apply: at the measured step costs the `mismatch` suite's evaluation alone (75 "
    "cells x 12 worlds x 10 episodes) is over its 2-hour bound at any budget. Hallway (with its entropy start, "
    "STANDARD_SAC_ENT_COEF), the oracle's 90% budget, 8000 (15.5 / 11.5 / 4.4 m at 2000 / 4000 / 8000 steps, random "
    "16.7 m; one seed of two patrols the whole loop at 8000), over the wall bound, which no suite of this size meets "
    "on 2 cores: the hallway is sized to decide its task, not to fit a session")
"""Which rule set :data:`STANDARD_VOILA_STEPS` (the oracle's 90% budget, or the suite's wall bound)."""
# SAC's entropy coefficient starts at 1.0 under SB3's "auto" whatever the reward's scale. The hallway's task
# reward is 0.3 m a step (1.2 m/s x 0.25 s; the road's 1.05), so at alpha ~1 the entropy term a living step earns
# (-alpha log pi, about 0.8 nats for the first policy) outweighs its progress, and a policy that stops before the
# first corner and lives to the time limit is worth more than one that drives on into it; alpha falls by about
# the learning rate per gradient step, so the progress takes over only after ~10^4 steps. Measured on the SAC
# oracle (2 seeds, results/budget-curves/standard/): from 1.0, 15.5 / 12.1 m from the loop at 8000 / 16,000
# steps, parked at the first corner, no lap (results/archive/budget-curves-hallway-alpha1/); from 0.05, 11.5 /
# 4.4 m at 4000 / 8000 and one seed patrols the loop. The road's VOILA reward pays about 0.7 a step (the
# expert's return over its steps, results/reward-bank/), so the same bonus weighs on it: from 1.0 VOILA from the
# car's video parked in 94% of its tracks 1-2 episodes (52.4 m from the expert path), from 0.05 in 25% (11.9 m),
# the oracle unchanged (3.8 / 3.9 m; results/entropy-probe-road/). Every SAC learner of both domains starts
# there (VOILA, its controls, the oracle, VOILA-lidar, `gaifo-sac`): the same learner everywhere.
STANDARD_SAC_ENT_COEF = "auto_0.05"
"""``voila.ent_coef`` of every SAC learner in ``standard``, both domains (SB3's ``auto`` starts at 1.0)."""
STANDARD_V2_SAC_ENT_COEF = {"hallway": STANDARD_SAC_ENT_COEF}
"""``standard-v2``'s ``voila.ent_coef`` per domain: the hallway's as in ``standard``, the road's SB3's ``auto``."""
# The policy input's last slot is the controls c_t (steering, throttle) the last action left, not that action
# a_{t-1}: actions are changes of the controls, so with a_{t-1} the policy cannot see where its wheel and
# throttle stand (the latent holds no speed: R^2 ~0 in the encoder probes). Measured on the SAC oracle
# (standard-v1, 2 seeds, 5 common episodes on Road-01/02/03/07, results/oracle-sac-probe/): a_{t-1} 32.6 / 20.8 m
# from the expert on the training tracks, parking up to 40%; no slot 32.1 / 56.2 m; c_t 3.2 / 1.8 m (held out 2.6 /
# 1.7), 95% of episodes complete the route, none park. Every learner gets it (VOILA, its controls, the
# oracles, both GAIfO entries): equal representations.
STANDARD_POLICY_ACTION = "controls"
PAIRED_PROTOCOL_SETTINGS = {
    **{k: v for k, v in QUICK.settings.items() if not k.endswith("total_steps")},
    "eval.episodes_per_world": 10, "eval.spawns": "common", "encoder_per_seed": True, "encoder_probe_frames": 300,
    "voila.policy_action": STANDARD_POLICY_ACTION, "gaifo.policy_action": STANDARD_POLICY_ACTION,
    "voila.total_steps": STANDARD_VOILA_STEPS["road"],
    "gaifo.total_steps": GAIFO_STEPS_PER_VOILA_STEP * STANDARD_VOILA_STEPS["road"],
}
"""The paired protocol's settings shared by ``standard`` and ``standard-v2`` (they differ in the entropy start)."""


def paired_protocol_domains(sac_ent_coef: dict[str, str] | None = None) -> dict[str, dict[str, Any]]:
    """Per-domain keys of the paired protocol: each domain's budget and, where given, SAC's entropy start."""
    sac_ent_coef = sac_ent_coef or {}
    return {d: {"voila.total_steps": steps, "gaifo.total_steps": GAIFO_STEPS_PER_VOILA_STEP * steps,
                **({"voila.ent_coef": sac_ent_coef[d]} if d in sac_ent_coef else {})}
            for d, steps in STANDARD_VOILA_STEPS.items()}


STANDARD = Profile("standard", "the paired protocol: 10 common evaluation episodes per world, an encoder draw per "
                   "seed, the controls in the policy input, budgets per domain (road/hallway "
                   + "/".join(str(v) for v in STANDARD_VOILA_STEPS.values()) + " SAC steps), every SAC learner's "
                   "entropy coefficient from 0.05",
                   # the same start in both domains, so it is a domain-free setting: the road's config is the
                   # domain-free one (what a curve or a tool that names no domain resolves)
                   {**PAIRED_PROTOCOL_SETTINGS, "voila.ent_coef": STANDARD_SAC_ENT_COEF},
                   domain_settings=paired_protocol_domains())

# `standard-v2`: the paired protocol as first run, the road's SAC learners from SB3's entropy start of 1.0 (kept so
# the folders made at it, results/mismatch/standard-v2/ and results/height-sweep/standard-v2/, resume and redraw).
STANDARD_V2 = Profile("standard-v2", "the paired protocol as first run: as `standard`, but the road's SAC learners "
                      "start their entropy coefficient at SB3's 1.0", PAIRED_PROTOCOL_SETTINGS,
                      domain_settings=paired_protocol_domains(STANDARD_V2_SAC_ENT_COEF))

PROFILES: dict[str, Profile] = {p.name: p for p in (SMOKE, QUICK, STANDARD_V1, STANDARD_V2, STANDARD, PAPER)}


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise UnknownProfileError(f"unknown profile {name!r}; valid profiles: {', '.join(PROFILES)}") from None


def parse_set(items: list[str] | None) -> dict[str, str]:
    """``--set`` items of ``benchmarks.runner.driver`` (dotted keys into ExperimentConfig) -> {key: value}."""
    return parse_overrides(items, example="voila.total_steps=20000")


def resolve_config(profile: Profile | str, overrides: dict[str, Any] | None = None,
                   seeds: int | None = None, domain: str | None = None) -> ExperimentConfig:
    """Code defaults < ``profile`` (with ``domain``'s keys, e.g. its budget) < ``overrides`` (dotted keys) <
    ``seeds``; validated at every step."""
    profile = get_profile(profile) if isinstance(profile, str) else profile
    config = ExperimentConfig()
    config.apply(profile.settings_for(domain))
    overrides = dict(overrides or {})
    config.apply(overrides)
    if "voila.total_steps" in overrides and "gaifo.total_steps" not in overrides:
        config.override("gaifo.total_steps", GAIFO_STEPS_PER_VOILA_STEP * config.voila.total_steps)
    if seeds is not None:
        config.override("seeds", seeds)
    return config
