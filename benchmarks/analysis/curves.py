"""Budget curves read back: every committed budget cell's episodes, the seed-level curve per entry and
budget, its markdown, and the two budget rules (where a curve flattens, where the oracle reaches 90% of
its best normalised score). Functions of stored cells and arrays; :mod:`benchmarks.runner.budget` runs
the curves and :mod:`benchmarks.runner.sizing` turns these into a suggested budget."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.behaviour import normalised_column
from benchmarks.analysis.metrics import summarise
from benchmarks.analysis.tables import with_behaviour
from benchmarks.experiment.store import BUDGET_COLUMNS, EPISODE_COLUMNS, Layout, StoreError, verify_cell
from benchmarks.experiment.suites import DOMAIN_WORLDS


def collect_curves(root: Path) -> pd.DataFrame:
    """Every committed budget cell's episodes under ``root/<domain>/runs/`` (verified), one frame, with the
    behaviour columns of a suite's summary (progress, completed, parked, cross-track, nDTW; from the cells'
    trajectories, :func:`benchmarks.analysis.tables.with_behaviour`) after the episode and budget columns; the
    oracle-normalised score is left out (the curves' own is :func:`oracle_budget`'s, per budget)."""
    per_domain = []
    for domain in DOMAIN_WORLDS:
        layout = Layout(Path(root) / domain)
        frames = []
        for cell in layout.finished_cells():
            check = verify_cell(layout.cell(cell))
            if not check.ok:
                raise StoreError(f"budget cell {domain}/{cell} is damaged: {check.problem}; rerun python -m "
                                 "benchmarks.runner.budget with the same options (it redoes it)")
            frames.append(pd.read_csv(layout.cell(cell) / "episodes.csv").assign(_cell=cell))
        if frames:
            episodes = pd.concat(frames, ignore_index=True)[[*EPISODE_COLUMNS, *BUDGET_COLUMNS, "_cell"]]
            # a suite's normalised score pools the oracle's rows; over budgets that mean is no reference
            per_domain.append(with_behaviour(episodes, layout).drop(columns=["_cell", normalised_column("hausdorff_m")]))
    if not per_domain:
        return pd.DataFrame(columns=[*EPISODE_COLUMNS, *BUDGET_COLUMNS])
    summary = pd.concat(per_domain, ignore_index=True)
    return summary.sort_values(["domain", "algorithm", "condition", "budget_steps", "seed", "world", "episode"],
                               kind="stable", ignore_index=True)


def curve_table(summary: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Per (domain, algorithm, condition, budget): seed-level mean Hausdorff [m] over the training worlds
    with a 95% bootstrap interval over seeds (:func:`benchmarks.analysis.metrics.summarise`), plus ``env_steps``."""
    table = summarise(summary, ["domain", "algorithm", "condition", "budget_steps"], seed=seed)
    steps = summary.groupby(["domain", "algorithm", "condition", "budget_steps"])["env_steps"].max()
    return table.join(steps, on=["domain", "algorithm", "condition", "budget_steps"])


def curves_markdown(table: pd.DataFrame) -> str:
    """:func:`curve_table` as one markdown table: a row per (domain, algorithm, condition), a column per
    budget [SAC steps; GAIfO 10x], cells ``mean [95% CI] (n seeds)`` in metres."""
    budgets = sorted(int(b) for b in set(table["budget_steps"]) if b > 0)
    lines = ["| domain | entry | " + " | ".join(f"{b} steps" for b in budgets) + " |",
             "| --- | --- | " + " | ".join("---" for _ in budgets) + " |"]
    for (domain, algorithm, condition), group in table.groupby(["domain", "algorithm", "condition"], sort=True):
        by_budget = {int(r.budget_steps): r for r in group.itertuples(index=False)}
        if set(by_budget) == {0}:  # an untrained reference: one number for every budget
            r = by_budget[0]
            cells = [f"{r.mean_m:.1f} ({r.n_seeds})"] * len(budgets)
        else:
            cells = []
            for b in budgets:
                r = by_budget.get(b)
                if r is None:
                    cells.append("")
                elif r.n_seeds > 1 and np.isfinite(r.ci_low_m):
                    cells.append(f"{r.mean_m:.1f} [{r.ci_low_m:.1f}, {r.ci_high_m:.1f}] ({r.n_seeds})")
                else:
                    cells.append(f"{r.mean_m:.1f} ({r.n_seeds})")
        lines.append(f"| {domain} | {algorithm} ({condition}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def flattening_budget(budgets: Sequence[int], means_m: Sequence[float], abs_tol_m: float = 1.0,
                      rel_tol: float = 0.05) -> int | None:
    """The smallest budget after which the curve stops improving, or None if it never does.

    budgets [K] increasing, means_m [K] (lower is better). Budget k has flattened when no later budget is
    better by more than ``max(abs_tol_m, rel_tol * means_m[k])``; the last budget has no later one to
    judge it by, so a curve still improving at its second-to-last budget gives None ("not yet flat").
    """
    b = np.asarray(budgets, dtype=float)
    m = np.asarray(means_m, dtype=float)
    if b.shape != m.shape or b.ndim != 1:
        raise ValueError(f"flattening_budget: budgets {b.shape} and means {m.shape} must be equal 1-d arrays")
    if len(b) < 2 or not np.all(np.isfinite(m)):
        return None
    for k in range(len(b) - 1):
        tol = max(abs_tol_m, rel_tol * abs(m[k]))
        if m[k] - m[k + 1:].min() <= tol:
            return int(b[k])
    return None


ORACLE_SHARE = 0.9
"""A domain's budget is where its oracle's training-world curve first reaches this share of its best
normalised score (its best improvement over random among the budgets tried)."""


def oracle_budget(budgets: Sequence[int], oracle_m: Sequence[float], random_m: float,
                  share: float = ORACLE_SHARE) -> int | None:
    """The smallest budget whose normalised score reaches ``share`` of the best one, or None.

    budgets [K] increasing, oracle_m [K] the oracle's mean distance to the expert path there (lower is
    better), random_m the random reference's. Normalised score at k: (random_m - oracle_m[k]) /
    (random_m - min(oracle_m)); None when the oracle never beats random (nothing learned to size on) or a
    mean is missing.
    """
    b = np.asarray(budgets, dtype=float)
    m = np.asarray(oracle_m, dtype=float)
    if b.shape != m.shape or b.ndim != 1 or len(b) == 0:
        raise ValueError(f"oracle_budget: budgets {b.shape} and means {m.shape} must be equal non-empty 1-d arrays")
    if not (np.all(np.isfinite(m)) and np.isfinite(random_m)):
        return None
    best_gain = random_m - m.min()
    if best_gain <= 0:
        return None
    reached = (random_m - m) >= share * best_gain
    return int(b[int(np.argmax(reached))])


