"""Paper-style figures from computed numbers (matplotlib, Agg), and ``python -m benchmarks.analysis.figures DIR``.

Each plot function takes numbers and returns a ``Figure`` (rliable's style); :func:`draw_suite_report` reads a results
folder, rebuilds ``summary.csv`` and the tables, and saves every figure, without training anything.

Error bars are 95% bootstrap intervals over seeds (:mod:`benchmarks.analysis.metrics`), not over episodes.

- :func:`track_bars`: per-world bars of mean Hausdorff distance with 95% intervals, one panel per
  condition, training worlds marked (Karnan et al. 2022, Fig. 4a/4b: VOILA vs GAIfO with/without mismatch).
- :func:`trajectory_overlay`: top-down paths, expert black, VOILA green, VOILA-lidar red (Fig. 1).
- :func:`learning_curves`: training return against environment steps per algorithm (from the cells' CSV logs).
- :func:`budget_curves`: Hausdorff against the training budget (``python -m benchmarks.runner.budget``).
- :func:`height_sweep`: Hausdorff and reward diagnostics against the camera-height gap (``benchmarks.diagnostics.heights``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from benchmarks.analysis.borrow import BORROWED_TABLE, with_borrowed  # noqa: E402
from benchmarks.analysis.power import power_table, write_power  # noqa: E402
from benchmarks.analysis.tables import (  # noqa: E402
    BEHAVIOUR_LABELS,
    BEHAVIOUR_METRICS,
    behaviour_table,
    collect_summary,
    endings_table,
    expert_key,
    hausdorff_table,
    load_arrays,
    oracle_note,
    read_summary,
    short_world,
    time_limits,
    write_behaviour,
    write_endings,
    write_summary,
    write_tables,
)
from benchmarks.analysis.training_endings import (  # noqa: E402
    cell_training_endings,
    endings_appendix,
    grouped_training_endings,
    write_training_endings,
)
from benchmarks.experiment.encoders import cell_encoders, write_encoders  # noqa: E402
from benchmarks.experiment.store import Layout, StoreError, read_json  # noqa: E402
from benchmarks.experiment.suites import Cell  # noqa: E402
from core.atomic import atomic_path, atomic_write_text  # noqa: E402

COLORS = {"expert": "black", "voila": "tab:green", "voila-lidar": "tab:red", "gaifo": "tab:blue",
          "suboptimal": "tab:orange", "random": "tab:gray", "survival": "tab:brown", "voila-shuffled": "tab:olive",
          "oracle": "tab:cyan", "oracle-ppo": "tab:pink", "gaifo-sac": "tab:purple",
          "survival-blind": "sienna"}
CONDITION_STYLE = {"mismatched": "-", "matched": "--", "none": ":"}


def _color(algorithm: str) -> str:
    return COLORS.get(algorithm, "tab:purple")


REFERENCE_STYLES = {"random": ("black", "--"), "expert": ("tab:green", ":"), "straight": ("0.4", "-.")}
"""Reference policies drawn as a dash across each world's bars: (colour, line style)."""


def _mean_and_yerr(sel: pd.DataFrame, worlds: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Per-world means [W] and asymmetric error bars [2, W] from rows indexed by world (NaN where absent)."""
    mean = np.array([sel["mean_m"].get(w, np.nan) for w in worlds], dtype=float)
    low = np.array([sel["ci_low_m"].get(w, np.nan) for w in worlds], dtype=float)
    high = np.array([sel["ci_high_m"].get(w, np.nan) for w in worlds], dtype=float)
    # no interval (one seed): no error bar rather than a NaN one
    yerr = np.vstack([np.clip(mean - low, 0, None), np.clip(high - mean, 0, None)])
    return mean, np.nan_to_num(yerr, nan=0.0)


def _shade_and_label_worlds(ax, worlds: Sequence[str], split: Mapping[str, str], rotation: float) -> None:
    """Grey band behind training worlds, world names (training ones starred) as x tick labels."""
    for j, w in enumerate(worlds):
        if split.get(w) == "train":
            ax.axvspan(j - 0.45, j + 0.45, color="0.9", zorder=0)
    ax.set_xticks(np.arange(len(worlds)), [short_world(w) + ("*" if split.get(w) == "train" else "")
                                           for w in worlds], rotation=rotation, ha="right")


def track_bars(table: pd.DataFrame, algorithms: Sequence[str] = ("voila", "gaifo"),
               conditions: Sequence[str] | None = None,
               references: Sequence[str] = ("random", "expert")) -> Figure:
    """Grouped bars per world: one panel per condition, one bar per algorithm, 95% CI error bars.

    table: tidy rows with ``algorithm, condition, world, split, mean_m, ci_low_m, ci_high_m`` (per-world
    rows; aggregate rows whose world starts with ``all`` are ignored). Training worlds are shaded and
    their labels starred. ``references`` present in the table (and not among ``algorithms``) are drawn
    in every panel as a dash across the world's bars at their mean, so "below random" can be read off.
    """
    per_world = table[~table["world"].astype(str).str.startswith("all")]
    refs = per_world[per_world["algorithm"].isin([r for r in references if r not in algorithms])]
    rows = per_world[per_world["algorithm"].isin(algorithms)]
    if rows.empty:
        raise ValueError(f"track_bars: no per-world rows for algorithms {list(algorithms)}")
    # the paper's conditions first, then any other (the height sweep's height-2.0m ...) as they come
    present = list(dict.fromkeys(rows["condition"]))
    conditions = list(conditions or [c for c in ("matched", "mismatched", "none") if c in present]
                      + [c for c in present if c not in ("matched", "mismatched", "none")])
    worlds = list(dict.fromkeys(rows["world"]))
    split = dict(zip(rows["world"], rows["split"], strict=False))
    fig, axes = plt.subplots(1, len(conditions), figsize=(max(5.0, 0.7 * len(worlds)) * len(conditions), 3.8),
                             squeeze=False, sharey=True)
    width = 0.8 / max(1, len(algorithms))
    x = np.arange(len(worlds))
    for ax, condition in zip(axes[0], conditions, strict=True):
        for i, algorithm in enumerate(algorithms):
            sel = rows[(rows["algorithm"] == algorithm) & (rows["condition"] == condition)].set_index("world")
            if sel.empty:
                continue
            mean, yerr = _mean_and_yerr(sel, worlds)
            ax.bar(x + (i - (len(algorithms) - 1) / 2) * width, mean, width, yerr=yerr, capsize=2,
                   color=_color(algorithm), label=algorithm.upper())
        for reference, sel in refs.groupby("algorithm", sort=False):
            color, style = REFERENCE_STYLES.get(str(reference), ("0.4", "-."))
            means = sel.set_index("world")["mean_m"]
            drawn = [w for w in worlds if w in means.index]
            for w in drawn:
                j = worlds.index(w)
                ax.hlines(means[w], j - 0.45, j + 0.45, colors=color, linestyles=style, linewidth=1.2,
                          label=str(reference) if w == drawn[0] else None)
        _shade_and_label_worlds(ax, worlds, split, rotation=45)
        title = {"matched": "without viewpoint mismatch", "mismatched": "with viewpoint mismatch"}.get(condition,
                                                                                                    condition)
        ax.set_title(title)
        ax.set_ylabel("Hausdorff distance [m]")
        ax.legend(fontsize="small")
    fig.text(0.01, 0.01, "* shaded: training worlds", fontsize="small")
    fig.tight_layout()
    return fig


def _entry_bar_groups(ax, rows: pd.DataFrame, entries: Sequence[tuple[str, str]], key: str,
                      groups: Sequence[str]) -> None:
    """One bar per (algorithm, condition) entry in each group (rows' ``key`` column: a world or a split),
    95% CI error bars; matched entries hatched so one algorithm's two conditions share a colour."""
    width = 0.8 / len(entries)
    for i, (algorithm, condition) in enumerate(entries):
        sel = rows[(rows["algorithm"] == algorithm) & (rows["condition"] == condition)].set_index(key)
        mean, yerr = _mean_and_yerr(sel, groups)
        label = algorithm if condition == "none" else f"{algorithm} ({condition})"
        ax.bar(np.arange(len(groups)) + (i - (len(entries) - 1) / 2) * width, mean, width, yerr=yerr, capsize=2,
               color=_color(algorithm), hatch="//" if condition == "matched" else None, edgecolor="white",
               label=label)


def entry_bars(table: pd.DataFrame, entries: Sequence[tuple[str, str]] | None = None) -> Figure:
    """One panel, Table-I style: per world, one bar per (algorithm, condition) entry, 95% CI error bars.

    table: tidy per-world rows as for :func:`track_bars`. entries: the (algorithm, condition) pairs in
    bar order (default: as they appear). Matched entries are hatched, so the same algorithm's two
    conditions stay the same colour and still read apart.
    """
    rows = table[~table["world"].astype(str).str.startswith("all")]
    if entries is None:
        entries = list(dict.fromkeys(zip(rows["algorithm"], rows["condition"], strict=True)))
    entries = [e for e in entries if ((rows["algorithm"] == e[0]) & (rows["condition"] == e[1])).any()]
    if not entries:
        raise ValueError("entry_bars: no per-world rows for the requested entries")
    worlds = list(dict.fromkeys(rows["world"]))
    split = dict(zip(rows["world"], rows["split"], strict=False))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(worlds) * max(1, len(entries)) / 3) + 2.0, 3.8))
    _entry_bar_groups(ax, rows, entries, "world", worlds)
    _shade_and_label_worlds(ax, worlds, split, rotation=30)
    ax.set_ylabel("Hausdorff distance [m]")
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))  # outside: bars stay readable
    fig.text(0.01, 0.01, "* shaded: training worlds", fontsize="small")
    fig.tight_layout()
    return fig


def trajectory_overlay(expert_xy: np.ndarray, paths: Mapping[str, Sequence[np.ndarray]], title: str = "") -> Figure:
    """Top-down view: the expert's path (black) and each label's paths (label = ``algorithm (condition)``).

    expert_xy: float [N, 2] (x_m, y_m); paths: label -> list of float [T, 2]. Colour by algorithm (VOILA
    green, VOILA-lidar red as in the paper's Fig. 1), line style by condition.
    """
    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    expert_xy = np.asarray(expert_xy, dtype=float)
    ax.plot(expert_xy[:, 0], expert_xy[:, 1], color="black", lw=2.0, label="expert demonstration")
    for label, trajectories in paths.items():
        algorithm, _, rest = label.partition(" (")
        style = CONDITION_STYLE.get(rest.rstrip(")"), "-")
        for k, xy in enumerate(trajectories):
            xy = np.asarray(xy, dtype=float)
            ax.plot(xy[:, 0], xy[:, 1], style, color=_color(algorithm), lw=1.2, alpha=0.8,
                    label=label if k == 0 else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    return fig


CURVE_LABELS = {
    "returns/env_return": "env return: world's progress reward\n(never seen by the learner)",
    "returns/imitation_return": "imitation return\n(the reward the learner optimises)",
}


def learning_curves(curves: pd.DataFrame, ylabel: str | None = None) -> Figure:
    """Mean over seeds (line) and range (band) of ``value`` against ``step`` per (algorithm, condition).

    curves: tidy rows ``algorithm, condition, seed, step, value`` and optionally ``metric`` (the logged
    column the values came from, which labels each panel's y axis unless ``ylabel`` is given).
    """
    groups = list(curves.groupby(["algorithm", "condition"], sort=True))
    if not groups:
        raise ValueError("learning_curves: no rows")
    fig, axes = plt.subplots(1, len(groups), figsize=(4.0 * len(groups), 3.2), squeeze=False)
    for ax, ((algorithm, condition), group) in zip(axes[0], groups, strict=True):
        # seeds log at different steps: put them on one grid before averaging
        grid = np.linspace(group["step"].min(), group["step"].max(), 50)
        ys = np.array([np.interp(grid, g["step"], g["value"]) for _, g in group.sort_values("step").groupby("seed")])
        ax.plot(grid, ys.mean(axis=0), color=_color(algorithm))
        ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=_color(algorithm), alpha=0.2)
        ax.set_title(f"{algorithm} ({condition}), {len(ys)} seed(s)")
        ax.set_xlabel("environment steps")
        metric = str(group["metric"].iloc[0]) if "metric" in group.columns else "training return"
        ax.set_ylabel(ylabel or CURVE_LABELS.get(metric, f"{metric} (older run: its meaning differs by learner)"))
    fig.tight_layout()
    return fig


def budget_curves(table: pd.DataFrame, flatten_steps: int | None = None) -> Figure:
    """Hausdorff distance against the training budget (log x), one panel per domain.

    table: rows ``domain, algorithm, condition, budget_steps, mean_m, ci_low_m, ci_high_m`` (mean over seeds
    and the domain's training worlds, 95% bootstrap interval over seeds: :func:`benchmarks.analysis.curves.curve_table`).
    ``budget_steps`` is in SAC steps (GAIfO trains ten times as many PPO steps at each); rows at budget 0
    (untrained references) are drawn as horizontal dashes. flatten_steps: marked with a vertical line.
    """
    rows = table.dropna(subset=["mean_m"])
    if rows.empty:
        raise ValueError("budget_curves: no rows with a mean")
    domains = list(dict.fromkeys(rows["domain"]))
    fig, axes = plt.subplots(1, len(domains), figsize=(5.5 * len(domains), 4.0), squeeze=False)
    for ax, domain in zip(axes[0], domains, strict=True):
        sel = rows[rows["domain"] == domain]
        trained = sel[sel["budget_steps"] > 0]
        for (algorithm, condition), group in trained.groupby(["algorithm", "condition"], sort=True):
            group = group.sort_values("budget_steps")
            x = group["budget_steps"].to_numpy(float)
            label = f"{algorithm} ({condition})" + (" [x10 PPO steps]" if algorithm == "gaifo" else "")
            ax.plot(x, group["mean_m"], marker="o", color=_color(algorithm),
                    linestyle=CONDITION_STYLE.get(condition, "-"), label=label)
            ax.fill_between(x, group["ci_low_m"].to_numpy(float), group["ci_high_m"].to_numpy(float),
                            color=_color(algorithm), alpha=0.15)
        for ref in sel[sel["budget_steps"] == 0].itertuples(index=False):
            ax.axhline(ref.mean_m, color=REFERENCE_STYLES.get(ref.algorithm, ("tab:gray", "--"))[0],
                       linestyle=REFERENCE_STYLES.get(ref.algorithm, ("tab:gray", "--"))[1], lw=1.0,
                       label=f"{ref.algorithm} (untrained)")
        if flatten_steps and domain == "road":
            ax.axvline(flatten_steps, color="0.4", lw=0.8, linestyle="-.", label=f"VOILA flat at {flatten_steps}")
        if len(trained):
            ticks = sorted(set(trained["budget_steps"].astype(int)))
            ax.set_xscale("log")
            ax.set_xticks(ticks, [f"{t:,}" for t in ticks])
            ax.minorticks_off()
        ax.set(xlabel="training budget [SAC steps]", ylabel="Hausdorff to expert, training worlds [m]",
               title=f"{domain}: mean over seeds, band = 95% interval over seeds")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def height_sweep(scores: pd.DataFrame, diagnostics: pd.DataFrame) -> Figure:
    """The camera-height sweep: against the demonstrator's height gap [m] above the
    imitator's camera, (left) Hausdorff distance on the held-out tracks per learner (VOILA, GAIfO, ``gaifo-sac``,
    side by side at each height) with 95% intervals over seeds, the ``survival`` control as a band (its
    interval, per height or one for all), ``voila-shuffled`` as a dotted line, ``random`` as a dash,
    ``straight`` as a dash-dot and the oracles (the ceiling: no demonstration) as dotted lines; (right) the reward's
    tracking and retrieval accuracy and its alive margin (F on path minus F unrelated), mean over the
    training worlds.

    scores: rows ``algorithm, height_gap_m, mean_m, ci_low_m, ci_high_m`` (random, straight, oracles: one row, any gap). diagnostics: rows ``height_gap_m, tracking_accuracy, retrieval_accuracy, alive_margin``.
    """
    if scores.empty:
        raise ValueError("height_sweep: no scores")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.0, 4.0))
    gaps = np.sort(np.unique(np.concatenate([scores["height_gap_m"].dropna().to_numpy(float),
                                             diagnostics["height_gap_m"].to_numpy(float)])))
    span = (gaps.min() - 0.2, gaps.max() + 0.2) if len(gaps) else (0.0, 1.0)
    for algorithm, offset_m in (("voila", -0.05), ("gaifo", 0.0), ("gaifo-sac", 0.05)):  # side by side
        sel = scores[scores["algorithm"] == algorithm].sort_values("height_gap_m")
        if sel.empty:
            continue
        mean = sel["mean_m"].to_numpy(float)
        yerr = np.nan_to_num(np.vstack([mean - sel["ci_low_m"].to_numpy(float),
                                        sel["ci_high_m"].to_numpy(float) - mean]).clip(0), nan=0.0)
        left.errorbar(sel["height_gap_m"] + offset_m, mean, yerr=yerr, marker="o", capsize=3,
                      color=_color(algorithm), label=algorithm)
    survival = scores[scores["algorithm"] == "survival"].sort_values("height_gap_m")
    if len(survival):
        # one row (any gap): a band across the plot; one per height: a band along the heights
        x = np.asarray(span) if len(survival) == 1 else survival["height_gap_m"].to_numpy(float)
        mean = np.resize(survival["mean_m"].to_numpy(float), len(x))
        low = np.resize(survival["ci_low_m"].fillna(survival["mean_m"]).to_numpy(float), len(x))
        high = np.resize(survival["ci_high_m"].fillna(survival["mean_m"]).to_numpy(float), len(x))
        left.fill_between(x, low, high, color=_color("survival"), alpha=0.25, label="survival control (95%)")
        left.plot(x, mean, color=_color("survival"), lw=0.8)
    shuffled = scores[scores["algorithm"] == "voila-shuffled"].sort_values("height_gap_m")
    if len(shuffled):
        left.plot(shuffled["height_gap_m"], shuffled["mean_m"], "x:", color=_color("voila-shuffled"),
                  label="voila-shuffled control")
    for reference, style in (("random", "--"), ("straight", "-.")):  # untrained references: one row each
        for row in scores[scores["algorithm"] == reference].itertuples(index=False):
            left.axhline(row.mean_m, color="black", linestyle=style, lw=1.0, label=reference)
    for oracle in ("oracle", "oracle-ppo"):  # the same learners on the true progress reward: the ceiling
        for row in scores[scores["algorithm"] == oracle].itertuples(index=False):
            left.axhline(row.mean_m, color=_color(oracle), linestyle=":", lw=1.2, label=f"{oracle} (progress reward)")
    left.set(xlim=span, xlabel="demonstrator camera height above the imitator's [m]",
             ylabel="Hausdorff to expert, held-out tracks [m]", title="policies (lower is better)")
    left.set_ylim(bottom=0.0)
    left.legend(fontsize=7, ncol=2)
    reward_by_height(diagnostics, right, span)
    fig.tight_layout()
    return fig


VERDICT_COLORS = {"better": "tab:green", "worse": "tab:red", "not distinguishable": "0.45",
                  "not distinguishable (underpowered)": "0.75"}


def difference_forest(differences: pd.DataFrame) -> Figure:
    """The learner against its controls and references, one panel per ``panel`` value (e.g. one suite):
    each row a difference learner - other [m] (negative: closer to the expert path) with its 95% interval
    over seeds, coloured by verdict (green: better, red: worse, grey: not distinguishable), grouped by
    where (split or world) and condition, a line at 0.

    differences: rows of :func:`benchmarks.analysis.differences.learner_differences` plus a ``panel`` column."""
    if differences.empty:
        raise ValueError("difference_forest: no differences")
    panels = list(dict.fromkeys(differences["panel"]))
    n_rows = max(int((differences["panel"] == p).sum()) for p in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 1.4 + 0.26 * n_rows), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        rows = differences[differences["panel"] == panel].reset_index(drop=True)
        y = np.arange(len(rows))[::-1]  # first row on top
        for yi, r in zip(y, rows.itertuples(index=False), strict=True):
            color = VERDICT_COLORS.get(r.verdict, "0.45")
            low, high = (r.ci_low_m, r.ci_high_m) if np.isfinite([r.ci_low_m, r.ci_high_m]).all() else (r.diff_m,) * 2
            ax.plot([low, high], [yi, yi], color=color, lw=2.0)
            ax.plot([r.diff_m], [yi], "o", color=color, ms=5)
        groups = [f"{short_world(r.where) if '/' in r.where else r.where}, {r.condition}"
                  for r in rows.itertuples(index=False)]
        for yi, (before, after) in zip(y[1:], zip(groups[:-1], groups[1:], strict=True), strict=True):
            if before != after:  # a rule between (where, condition) groups
                ax.axhline(yi + 0.5, color="0.85", lw=0.8)
        ax.set_yticks(y, [f"{g}: {r.learner} - {r.against}" for g, r in zip(groups, rows.itertuples(index=False),
                                                                            strict=True)], fontsize=8)
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set(xlabel="learner - other: Hausdorff to the expert [m]\n(< 0: the learner is closer)", title=panel)
        ax.set_ylim(-0.7, len(rows) - 0.3)
    handles = [plt.Line2D([], [], color=c, marker="o", lw=2, label=v) for v, c in VERDICT_COLORS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


REWARD_DIAGNOSTICS_DRAWN = (("tracking_accuracy", "o-"), ("retrieval_accuracy", "s--"), ("alive_margin", "^:"),
                            ("reward_beats_offset", "d-."))
"""Diagnostics drawn against the height gap, with their line styles. ``reward_beats_offset``: the share of
expert poses where the reward on the path beats the reward 0.75 m to the side (0.5 = no lateral signal)."""


def reward_by_height(diagnostics: pd.DataFrame, ax=None, span: tuple[float, float] | None = None):
    """VOILA's reward diagnostics against the demonstrator's height gap [m] (mean over training worlds).

    diagnostics: rows ``height_gap_m`` + columns of :data:`REWARD_DIAGNOSTICS_DRAWN` (missing ones skipped).
    Draws into ``ax`` (returns it) or, without one, into a new figure (returns the figure)."""
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
    diag = diagnostics.sort_values("height_gap_m")
    for column, style in REWARD_DIAGNOSTICS_DRAWN:
        if column in diag.columns:
            ax.plot(diag["height_gap_m"], diag[column], style, label=column.replace("_", " "))
    if "reward_beats_offset" in diag.columns:
        ax.axhline(0.5, color="grey", lw=0.6, linestyle=":")
    if span is None and len(diag):
        span = (float(diag["height_gap_m"].min()) - 0.2, float(diag["height_gap_m"].max()) + 0.2)
    ax.set(xlim=span, ylim=(min(0.0, float(diag.get("alive_margin", pd.Series([0.0])).min())), 1.05),
           xlabel="demonstrator camera height above the imitator's [m]", ylabel="fraction / density",
           title="VOILA's reward (diagnostics, training tracks)")
    ax.legend(fontsize=8)
    if fig is not None:
        fig.tight_layout()
        return fig
    return ax


# -- reading saved results ---------------------------------------------------------------------------
STEP_COLUMNS = ("time/total_timesteps", "total_timesteps", "timesteps", "step")
VALUE_COLUMNS = ("returns/env_return", "rollout/ep_rew_mean", "train/ep_rew_mean", "ep_rew_mean", "eval/mean_reward",
                 "return")
"""The first present is drawn: ``returns/env_return`` (every learner logs it, same meaning for all); the
others only for runs made before it existed."""


def load_learning_curves(layout: Layout) -> pd.DataFrame:
    """Tidy ``algorithm, condition, seed, step, value`` from each cell's SB3 ``progress.csv`` under train/."""
    rows = []
    for cell in layout.finished_cells():
        meta_path = layout.cell(cell) / "meta.json"
        if not meta_path.is_file():
            continue
        meta = read_json(meta_path)
        for csv in sorted((layout.cell(cell) / "train").rglob("progress.csv")):
            try:
                log = pd.read_csv(csv)
            except (pd.errors.EmptyDataError, pd.errors.ParserError):
                continue
            step = next((c for c in STEP_COLUMNS if c in log.columns), None)
            value = next((c for c in VALUE_COLUMNS if c in log.columns), None)
            if step is None or value is None:
                continue
            log = log[[step, value]].dropna()
            rows.append(pd.DataFrame({"algorithm": meta["algorithm"], "condition": meta["condition"],
                                      "seed": meta["seed"], "step": log[step].to_numpy(float),
                                      "value": log[value].to_numpy(float), "metric": value}))
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(
        columns=["algorithm", "condition", "seed", "step", "value", "metric"])


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically (a reader never sees half a PNG), close it, return ``path``."""
    with atomic_path(path) as tmp:  # two runs may redraw at once
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def _load_experts(path: Path) -> dict[str, np.ndarray]:
    """Every array of ``experts.npz``; a truncated or corrupt file is a :class:`StoreError` naming it."""
    return load_arrays(path, "rerun python -m benchmarks.run with the same options (it rewrites it) or "
                              "delete it to draw no trajectory figures")


SPLIT_NAMES = {"train": "training worlds", "heldout": "held-out worlds", "deploy": "deployment worlds"}
"""The world splits of ``envs.registry.SPLITS`` in their order, as the split figure labels them (every split,
the hallway's ``deploy`` included)."""


def split_bars(table: pd.DataFrame, entries: Sequence[tuple[str, str]] | None = None) -> Figure:
    """The headline in one small panel: per split (training / held-out / deployment worlds), one bar per entry.

    table: the ``hausdorff_table`` rows whose world starts with ``all`` and names a split (``all train``,
    ``all heldout``, ``all deploy``): mean over seeds of each seed's mean over the split's worlds, 95% CI
    over seeds.
    entries: (algorithm, condition) pairs in bar order (default: as they appear); hatched = matched, as in
    :func:`entry_bars`.
    """
    rows = table[table["world"].astype(str).isin([f"all {s}" for s in SPLIT_NAMES])]
    if entries is None:
        entries = list(dict.fromkeys(zip(rows["algorithm"], rows["condition"], strict=True)))
    entries = [e for e in entries if ((rows["algorithm"] == e[0]) & (rows["condition"] == e[1])).any()]
    if not entries:
        raise ValueError("split_bars: no 'all train' / 'all heldout' / 'all deploy' rows for the requested entries")
    splits = [s for s in SPLIT_NAMES if (rows["split"] == s).any()]
    fig, ax = plt.subplots(figsize=(2.0 + 0.45 * len(entries) * len(splits), 3.8))
    _entry_bar_groups(ax, rows, entries, "split", splits)
    ax.set_xticks(np.arange(len(splits)), [SPLIT_NAMES[s] for s in splits])
    ax.set_ylabel("Hausdorff distance [m]")
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    return fig


def behaviour_bars(behaviour: pd.DataFrame, entries: Sequence[tuple[str, str]] | None = None) -> Figure:
    """What the policies did, one panel per metric of :data:`benchmarks.analysis.tables.BEHAVIOUR_METRICS` present:
    per split, one bar per entry with its 95% interval over seeds (hatched = matched, as :func:`entry_bars`).

    behaviour: :func:`benchmarks.analysis.tables.behaviour_table` rows (the ``split = "all"`` rows are left out)."""
    rows = behaviour[behaviour["split"].isin(list(SPLIT_NAMES))]
    metrics = [m for m in BEHAVIOUR_METRICS if m in rows.columns and rows[m].notna().any()]
    if rows.empty or not metrics:
        raise ValueError("behaviour_bars: no split rows with a behaviour metric")
    if entries is None:
        entries = list(dict.fromkeys(zip(rows["algorithm"], rows["condition"], strict=True)))
    entries = [e for e in entries if ((rows["algorithm"] == e[0]) & (rows["condition"] == e[1])).any()]
    splits = [s for s in SPLIT_NAMES if (rows["split"] == s).any()]
    n_cols = min(3, len(metrics))
    n_rows = -(-len(metrics) // n_cols)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=((1.5 + 0.35 * len(entries) * len(splits)) * n_cols,
                                                      3.2 * n_rows), squeeze=False)
    for ax, metric in zip(axes.flat, metrics, strict=False):  # spare panels hidden below
        as_mean = rows.rename(columns={metric: "mean_m", f"{metric}_ci_low": "ci_low_m",
                                       f"{metric}_ci_high": "ci_high_m"})
        _entry_bar_groups(ax, as_mean, entries, "split", splits)
        ax.set_xticks(np.arange(len(splits)), [SPLIT_NAMES[s] for s in splits], fontsize=8)
        ax.set_title(BEHAVIOUR_LABELS.get(metric, metric))
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.04 + 0.03 * (len(labels) // 5), 1, 1))
    return fig


def _behaviour(summary: pd.DataFrame, root: Path, entries: Sequence[tuple[str, str]] | None,
               seed: int) -> list[Path]:
    """``behaviour.{csv,md}`` and ``figures/behaviour_by_split.png`` of a summary with the behaviour columns
    (none for a summary written before them)."""
    behaviour = behaviour_table(summary, seed=seed)
    if not any(m in behaviour.columns for m in BEHAVIOUR_METRICS):
        return []
    written = write_behaviour(behaviour, root, oracle_note(summary))
    try:
        figure = behaviour_bars(behaviour, entries)
    except ValueError:  # every metric NaN (worlds the registry does not know, no stored paths)
        return written
    return [*written, save_figure(figure, Path(root) / "figures" / "behaviour_by_split.png")]


def _power(summary: pd.DataFrame, root: Path, seed: int) -> list[Path]:
    """``power.{md,csv}``: whether the folder can decide (the oracle's separation from random, VOILA's paired
    intervals against its controls, what would narrow them); none when it has neither an oracle nor a control."""
    table = power_table(summary, seed=seed)
    if table.empty:
        return []
    return write_power(table, Path(root) / "power")


def _endings(summary: pd.DataFrame, root: Path, record: dict, training: pd.DataFrame | None = None) -> list[Path]:
    """``endings.{csv,md}`` of a folder whose worlds are all registered (the time limits come from the
    registry and ``record``'s ``eval.max_steps``); none for worlds it does not know (the tests' stand-ins).
    ``training``: the folder's cells' training endings (:func:`cell_training_endings`); endings.md ends with
    how many training episodes the match count ended, per entry."""
    from envs.registry import UnknownWorldError

    eval_max_steps = int(record.get("config", {}).get("eval", {}).get("max_steps", 0))
    try:
        limits = time_limits(summary, eval_max_steps)
    except UnknownWorldError:
        return []
    appendix = endings_appendix(grouped_training_endings(training)) if training is not None and len(training) else ""
    return write_endings(endings_table(summary, limits), root, appendix)


def draw_suite_report(root: Path, figure_algorithms: Sequence[str] | None = None, seed: int = 0) -> list[Path]:
    """Rebuild summary.csv, tables and figures under ``root`` from its finished cells. Returns the files.

    A folder without cells but with a ``summary.csv`` (the committed ``results/``, whose ``runs/`` are not
    in git) gets its tables and bar figures redrawn from that summary; its trajectory and learning-curve
    figures need the cells and are left as they are.
    """
    layout = Layout(Path(root))
    from_summary = not layout.finished_cells() and layout.summary_csv.is_file()
    summary = read_summary(layout) if from_summary else collect_summary(layout)
    if summary.empty:
        raise StoreError(f"{root}: no finished cells under {layout.runs}; run python -m benchmarks.run first")
    written = []
    if not from_summary:
        written += write_summary(layout, summary)
    summary, borrowed = with_borrowed(layout, summary)  # summary.csv keeps the folder's own cells
    if borrowed is not None:
        atomic_write_text(layout.root / BORROWED_TABLE, borrowed.table().to_csv(index=False))
        written.append(layout.root / BORROWED_TABLE)
    table = hausdorff_table(summary, seed=seed)
    written += write_tables(table, layout.root)
    record = read_json(layout.experiment_json) if layout.experiment_json.is_file() else {}
    training = cell_training_endings(layout) if not from_summary else pd.DataFrame()
    written += _endings(summary, layout.root, record, training) + write_training_endings(training, layout.root)
    if not from_summary:
        written += write_encoders(cell_encoders(layout), layout.root)  # which RAE weights each cell used

    if figure_algorithms is None:
        figure_algorithms = record.get("figure_algorithms")
    present = list(dict.fromkeys(summary["algorithm"]))
    algorithms = [a for a in (figure_algorithms or present) if a in present] or present
    written.append(save_figure(track_bars(table, algorithms), layout.figures / "hausdorff_per_world.png"))
    suite_entries = record.get("entries")
    entries = [tuple(e) for e in suite_entries] if suite_entries else None  # the suite's own order
    written += _behaviour(summary, layout.root, entries, seed)
    written += _power(summary, layout.root, seed)
    written.append(save_figure(entry_bars(table, entries), layout.figures / "hausdorff_by_entry.png"))
    if table["world"].astype(str).isin(["all train", "all heldout"]).any():
        written.append(save_figure(split_bars(table, entries), layout.figures / "hausdorff_by_split.png"))

    experts_npz = layout.root / "experts.npz"
    if experts_npz.is_file() and not from_summary:
        experts = _load_experts(experts_npz)
        first = summary[(summary["seed"] == summary["seed"].min()) & (summary["episode"] == 0)]
        trajectories = {c: load_arrays(layout.cell(c) / "trajectories.npz", f"rerun cell {c} (move its folder "
                                        "out of runs/)") for c in layout.finished_cells()}
        for world, group in first.groupby("world", sort=False):
            if expert_key(world) not in experts:
                continue
            paths: dict[str, list[np.ndarray]] = {}
            for row in group.itertuples(index=False):
                cell = Cell(row.algorithm, row.condition, int(row.seed)).id  # the one place cell ids are made
                if cell in trajectories and row.trajectory_key in trajectories[cell]:
                    label = f"{row.algorithm} ({row.condition})"
                    paths.setdefault(label, []).append(trajectories[cell][row.trajectory_key])
            fig = trajectory_overlay(experts[expert_key(world)], paths, title=short_world(world))
            written.append(save_figure(fig, layout.figures / f"trajectories_{short_world(world)}.png"))

    curves = load_learning_curves(layout)
    if not curves.empty:
        written.append(save_figure(learning_curves(curves), layout.figures / "learning_curves.png"))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.figures",
                                     description="Redraw summary, tables and figures of a results folder "
                                                 "(RESULTS/<suite>/<profile>) without training.")
    parser.add_argument("dir", type=Path, help="a results folder, e.g. results/mismatch/quick")
    args = parser.parse_args(argv)
    if not args.dir.is_dir():
        print(f"error: {args.dir} is not a results folder; pass RESULTS/<suite>/<profile>", file=sys.stderr)
        return 2
    try:
        written = draw_suite_report(args.dir)
    except StoreError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
