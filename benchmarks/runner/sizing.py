"""What a suite costs and which budget to choose: step costs measured by a curve run, a suite's wall time
at a budget, the largest budget within a wall-time bound, and the suggestion that combines these with the
curves' budget rules (:mod:`benchmarks.analysis.curves`); :func:`draw_curve_report` writes a curve
folder's summary, curves, figure and suggestion."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from benchmarks.analysis.curves import (
    ORACLE_SHARE,
    collect_curves,
    curve_table,
    curves_markdown,
    flattening_budget,
    oracle_budget,
)
from benchmarks.experiment.config import ExperimentConfig
from benchmarks.experiment.profiles import GAIFO_STEPS_PER_VOILA_STEP, resolve_config
from benchmarks.experiment.store import Layout, StoreError, read_json
from benchmarks.experiment.suites import DOMAIN_WORLDS, Suite, get_suite
from benchmarks.runner.entries import get_algorithm
from core.atomic import atomic_write_text, write_json

FLATTEN_ALGORITHM = "voila"
"""Whose curve sizes the budget (both its road conditions must have flattened)."""


DOMAIN_SUITES = {"road": "mismatch", "hallway": "hallway"}
"""The suite whose wall time bounds each domain's budget."""


def oracle_suggestion(table: pd.DataFrame, costs: StepCosts, bound_config: ExperimentConfig | None = None
                      ) -> dict[str, dict[str, Any]]:
    """Per domain with an ``oracle`` curve and a ``random`` reference: the oracle's 90% budget, the wall
    bound of the domain's suite, the smaller of the two and which applied.

    table: :func:`curve_table` rows. bound_config: the config the bound is computed for (default: the
    ``standard`` profile of that domain, 5 seeds)."""
    out: dict[str, dict[str, Any]] = {}
    for domain, suite_name in DOMAIN_SUITES.items():
        rows = table[table["domain"] == domain]
        oracle = rows[rows["algorithm"] == "oracle"].sort_values("budget_steps")
        random = rows[rows["algorithm"] == "random"]
        if oracle.empty or random.empty:
            continue
        random_m = float(random["mean_m"].iloc[0])
        budgets, means = oracle["budget_steps"].astype(int).tolist(), oracle["mean_m"].tolist()
        at_90 = oracle_budget(budgets, means, random_m)
        config = (copy.deepcopy(bound_config) if bound_config is not None
                  else resolve_config("standard", domain=domain))
        config.override("seeds", BOUND_SEEDS)
        suite = get_suite(suite_name)
        bound = largest_budget_within(WALL_BOUND_H, suite, config, BOUND_WORKERS, costs)
        if at_90 is None:
            chosen, rule = None, "the oracle does not beat random at any budget tried: nothing to size on"
        elif at_90 <= bound:
            chosen, rule = at_90, f"where the oracle reaches {ORACLE_SHARE:.0%} of its best normalised score"
        else:
            chosen, rule = bound, (f"the wall-time bound ({suite_name}, {BOUND_SEEDS} seeds, {BOUND_WORKERS} "
                                   f"workers, <= {WALL_BOUND_H:g} h) is below the oracle's {ORACLE_SHARE:.0%} budget")
        out[domain] = {"oracle_budgets": budgets, "oracle_mean_m": means, "random_mean_m": random_m,
                       "best_oracle_m": float(min(means)), "oracle_90_steps": at_90, "bound_steps": bound,
                       "standard_voila_steps": chosen, "rule": rule,
                       "estimated_suite_h": (suite_wall_s(suite, config, chosen, BOUND_WORKERS, costs) / 3600
                                             if chosen else None)}
    return out


def oracle_suggestion_text(per_domain: dict[str, dict[str, Any]]) -> list[str]:
    """One line per domain of :func:`oracle_suggestion`."""
    lines = []
    for domain, d in per_domain.items():
        curve = ", ".join(f"{b}: {m:.1f} m" for b, m in zip(d["oracle_budgets"], d["oracle_mean_m"], strict=True))
        chosen = (f"{d['standard_voila_steps']} SAC steps (suite ~{d['estimated_suite_h']:.1f} h)"
                  if d["standard_voila_steps"] else "none")
        lines.append(f"{domain}: oracle {curve} (random {d['random_mean_m']:.1f} m); {ORACLE_SHARE:.0%} budget "
                     f"{d['oracle_90_steps']}, wall bound {d['bound_steps']}: standard {chosen}, {d['rule']}")
    return lines


# -- what a suite costs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class StepCosts:
    """Costs on one core [s per env step]; defaults: what the quick curve run measured in CPU seconds
    (``results/budget-curves/quick/suggestion.json``, road only, 54 budget cells; one torch thread per
    cell, 2-core machine).

    ``sac_s``: VOILA trainer step (two renders, XFeat, one SAC gradient step, its checkpoints): 45 ms.
    ``ppo_s``: GAIfO step (render, encode, PPO + D): 4.9 ms. ``eval_s``: evaluation step (one 64 px render,
    encode, policy, episode resets): 7.8 ms. ``prepare_s``: the driver's serial set-up (demos, RAE,
    calibration) before any cell. (The curves on the former spawns,
    ``results/archive/budget-curves-old-spawns/``, read 117 / 15.4 / 24 ms and 173-step episodes.)
    """

    sac_s: float = 0.0449
    ppo_s: float = 0.00486
    eval_s: float = 0.00784
    episode_steps: float = 137.6
    """Mean evaluation episode length [steps] of the learners at the curves' largest budget (road time
    limit 200)."""
    prepare_s: float = 600.0
    source: str = "defaults: the quick budget curves of results/budget-curves/quick/ (CPU seconds)"


DEFAULT_STEP_COSTS = StepCosts()
"""The quick curves' costs, for estimates made before any curve run measured its own."""


def measured_costs(summary: pd.DataFrame, metas: Sequence[dict[str, Any]], default: StepCosts = DEFAULT_STEP_COSTS) -> StepCosts:
    """Step costs measured by a curve run (its budget cells' meta.json): seconds per new env step of each
    stage, and seconds per evaluation step; what a run did not measure keeps ``default``.

    CPU seconds (``train_cpu_s`` / ``eval_cpu_s``, one torch thread per cell) where the cells recorded them:
    they are what one core of an idle machine spends, whatever else was running; wall seconds (cells from
    before CPU time was recorded) include the machine's load, so a curve run beside other work reads slow."""
    learned = [m for m in metas if m["budget_steps"]]
    cpu = [m for m in learned if "train_cpu_s" in m]
    chosen, train_key, eval_key = (cpu, "train_cpu_s", "eval_cpu_s") if cpu else (learned, "train_s", "eval_s")

    def rate(algorithms: tuple[str, ...]) -> float | None:
        secs = steps = 0.0
        for m in chosen:
            if m["algorithm"] in algorithms and m[train_key] > 0:
                new = m["env_steps"] - m["resumed_from_step"]
                if new > 0:
                    secs, steps = secs + m[train_key], steps + new
        return secs / steps if steps else None

    sac, ppo = rate(("voila", "survival", "voila-shuffled")), rate(("gaifo",))
    eval_steps = sum(m.get("eval_steps", 0) for m in chosen)
    eval_s = sum(m[eval_key] for m in chosen) / eval_steps if eval_steps else None
    # episode length of the policies a suite would evaluate: road learners at their largest budget
    road = summary[(summary["domain"] == "road") & (summary["budget_steps"] > 0)] if len(summary) else summary
    lengths = road[road["budget_steps"] == road["budget_steps"].max()]["length_steps"] if len(road) else road
    return dataclasses.replace(
        default, sac_s=sac or default.sac_s, ppo_s=ppo or default.ppo_s, eval_s=eval_s or default.eval_s,
        episode_steps=float(lengths.mean()) if len(lengths) else default.episode_steps,
        source=(f"measured by this curve run ({'CPU' if cpu else 'wall'} seconds of {len(chosen)} budget cells)"
                if (sac or ppo or eval_s) else default.source))


def evaluation_s(suite: Suite, config: ExperimentConfig, costs: StepCosts = DEFAULT_STEP_COSTS) -> float:
    """Seconds one cell spends evaluating: every world's episodes at the costs' episode length."""
    return len(suite.eval_worlds) * config.eval.episodes_per_world * costs.episode_steps * costs.eval_s


def packed_wall_s(cell_s: Sequence[float], workers: int) -> float:
    """Wall seconds of independent cells (``cell_s`` each) on ``workers``, packed longest first."""
    loads = [0.0] * max(1, workers)
    for seconds in sorted(cell_s, reverse=True):
        loads[loads.index(min(loads))] += seconds
    return max(loads)


def suite_wall_s(suite: Suite, config: ExperimentConfig, voila_steps: int, workers: int = 2,
                 costs: StepCosts = DEFAULT_STEP_COSTS) -> float:
    """Estimated wall time [s] of ``suite`` at ``voila_steps`` (GAIfO ten times) with ``config``'s seeds and
    evaluation: the driver's set-up, then the cells' core-seconds spread over ``workers`` (longest-first
    packing, the cells are independent)."""
    eval_s = evaluation_s(suite, config, costs)
    train_s = {"voila": voila_steps * costs.sac_s, "gaifo": GAIFO_STEPS_PER_VOILA_STEP * voila_steps * costs.ppo_s,
               None: 0.0}
    cells = [train_s[get_algorithm(cell.algorithm).budget] + eval_s for cell in suite.cells(config.seeds)]
    return costs.prepare_s + packed_wall_s(cells, workers)


def largest_budget_within(hours: float, suite: Suite, config: ExperimentConfig, workers: int = 2,
                          costs: StepCosts = DEFAULT_STEP_COSTS, step: int = 500) -> int:
    """The largest VOILA budget (a multiple of ``step``) whose ``suite`` fits in ``hours`` (0 if none)."""
    budget = 0
    while suite_wall_s(suite, config, budget + step, workers, costs) <= hours * 3600.0:
        budget += step
    return budget


WALL_BOUND_H = 2.0
BOUND_SEEDS = 5
BOUND_WORKERS = 2


def suggestion(table: pd.DataFrame, costs: StepCosts, bound_config: ExperimentConfig | None = None) -> dict[str, Any]:
    """Where VOILA's road curves flatten, the 2-hour ``mismatch`` bound, and the smaller (the budget).

    table: :func:`curve_table` rows. bound_config: the config the bound is computed for (default: the
    ``standard`` profile: its evaluation episodes, 5 seeds).
    """
    flat: dict[str, int | None] = {}
    road = table[(table["domain"] == "road") & (table["algorithm"] == FLATTEN_ALGORITHM)]
    for condition, group in road.groupby("condition"):
        group = group.sort_values("budget_steps")
        flat[str(condition)] = flattening_budget(group["budget_steps"].tolist(), group["mean_m"].tolist())
    tried = sorted(int(b) for b in set(road["budget_steps"])) if len(road) else []
    config = copy.deepcopy(bound_config) if bound_config is not None else resolve_config("standard")
    config.override("seeds", BOUND_SEEDS)
    bound = largest_budget_within(WALL_BOUND_H, get_suite("mismatch"), config, BOUND_WORKERS, costs)
    flattened = bool(flat) and all(v is not None for v in flat.values())
    flatten = max(v for v in flat.values() if v is not None) if flattened else None
    if flattened:
        flat_note = "flattens"
        chosen, which = min(flatten, bound), "where VOILA flattens" if flatten <= bound else "the wall-time bound"
    else:
        flat_note = "has not flattened by the largest budget tried"
        largest = tried[-1] if tried else bound
        if bound <= largest:
            chosen, which = bound, "the wall-time bound (VOILA still improving)"
        else:
            chosen, which = largest, "the largest budget tried: VOILA had not flattened, try larger budgets"
    return {"by_oracle": oracle_suggestion(table, costs, bound_config),
            "flatten_by_condition": flat, "flatten_steps": flatten, "flatten_note": flat_note,
            "budgets_tried": tried, "bound_steps": bound, "bound": f"mismatch with controls, {BOUND_SEEDS} seeds, "
            f"{BOUND_WORKERS} workers, <= {WALL_BOUND_H:g} h", "costs": dataclasses.asdict(costs),
            "standard_voila_steps": chosen, "standard_gaifo_steps": GAIFO_STEPS_PER_VOILA_STEP * chosen,
            "bound_applied": which,
            "estimated_mismatch_h": suite_wall_s(get_suite("mismatch"), config, chosen, BOUND_WORKERS, costs) / 3600,
            # what no budget can shrink: set-up and every cell's evaluation (a bound of 0 steps says it is over)
            "untrained_mismatch_h": suite_wall_s(get_suite("mismatch"), config, 0, BOUND_WORKERS, costs) / 3600}


def suggestion_text(s: dict[str, Any]) -> str:
    flat = ", ".join(f"{c}: {v if v is not None else 'not flat'}" for c, v in s["flatten_by_condition"].items())
    return "\n".join([
        f"VOILA's road curve {s['flatten_note']}"
        + (f": {s['flatten_steps']} SAC steps" if s["flatten_steps"] is not None else f" ({s['budgets_tried'][-1:]})")
        + f" ({flat or 'no VOILA road curve'}; flat = no later budget better by more than max(1 m, 5%))",
        f"wall-time bound ({s['bound']}): {s['bound_steps']} SAC steps, from step costs {s['costs']['source']} "
        f"(SAC {s['costs']['sac_s'] * 1000:.0f} ms, PPO {s['costs']['ppo_s'] * 1000:.1f} ms, eval "
        f"{s['costs']['eval_s'] * 1000:.0f} ms per step on one core)",
        (f"suggested standard budget: {s['standard_voila_steps']} SAC / {s['standard_gaifo_steps']} PPO steps "
         f"({s['bound_applied']} applied; mismatch estimated at {s['estimated_mismatch_h']:.1f} h)")
        if s["standard_voila_steps"] else
        "suggested standard budget: none: not even 500 SAC steps fit the bound at these step costs: the suite's "
        f"set-up and evaluation alone take {s.get('untrained_mismatch_h', float('nan')):.1f} h (fewer evaluation "
        "episodes or worlds, or a larger bound; or the costs were measured on a loaded machine: rerun the curves on "
        "an idle one)",
        *(["per domain, by the oracle (the rule of the paired protocol):",
           *("  " + line for line in oracle_suggestion_text(s.get("by_oracle", {})))] if s.get("by_oracle") else []),
    ])


def draw_curve_report(root: Path, seed: int = 0) -> list[Path]:
    """summary.csv, curves.csv, figures/budget_curves.png and suggestion.{json,md} from the committed cells."""
    from benchmarks.analysis.figures import budget_curves, save_figure

    root = Path(root)
    summary = collect_curves(root)
    if summary.empty:
        raise StoreError(f"{root}: no evaluated budgets yet; run python -m benchmarks.runner.budget first")
    table = curve_table(summary, seed=seed)
    metas = [read_json(Layout(root / d).cell(c) / "meta.json") for d in DOMAIN_WORLDS
             for c in Layout(root / d).finished_cells()]
    s = suggestion(table, measured_costs(summary, metas))
    written = [root / "summary.csv", root / "curves.csv", root / "suggestion.json", root / "suggestion.md",
               root / "curves.md"]
    atomic_write_text(written[0], summary.to_csv(index=False))
    atomic_write_text(written[1], table.to_csv(index=False))
    atomic_write_text(written[4], curves_markdown(table))
    write_json(written[2], s)
    atomic_write_text(written[3], suggestion_text(s) + "\n")
    written.append(save_figure(budget_curves(table, flatten_steps=s["flatten_steps"]), root / "figures" / "budget_curves.png"))
    return written


