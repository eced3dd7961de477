"""A suite's report steps: what the driver draws once the cells are in, named by the suite as data.

A :class:`~benchmarks.experiment.suites.Suite` lists step names (``report_steps``); :func:`run_report_steps` runs them
in order on the results folder. Keeping the functions here, not in the suite, lets a suite stay plain data
that post-processing (figures, tables, height diagnostics) may import without importing itself back.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

ReportStep = Callable[[Path, Any, bool], list[Path]]
"""(results folder, suite, progress) -> the files it wrote."""


def _suite_figures(root: Path, suite: Any, progress: bool) -> list[Path]:
    from benchmarks.analysis.figures import draw_suite_report

    return draw_suite_report(root, suite.figure_algorithms)


def _height_diagnostics(root: Path, suite: Any, progress: bool) -> list[Path]:
    from benchmarks.diagnostics.heights import (
        draw_height_report,  # imports the VOILA reward: only when a sweep is drawn
    )

    return draw_height_report(root, diagnose=True, progress=progress)


REPORT_STEPS: dict[str, ReportStep] = {
    "figures": _suite_figures,
    "height-diagnostics": _height_diagnostics,
}
"""Step name -> function. ``figures``: summary, tables, endings, behaviour and the suite's figures;
``height-diagnostics``: the camera-height sweep's reward diagnostics per height and its figures."""


class UnknownReportStepError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def check_report_steps(names: tuple[str, ...]) -> None:
    """Every name is a known step (one line naming the unknown one and the valid ones otherwise)."""
    for name in names:
        if name not in REPORT_STEPS:
            raise UnknownReportStepError(f"unknown report step {name!r}; valid steps: {', '.join(REPORT_STEPS)}")


def run_report_steps(root: Path, suite: Any, progress: bool) -> list[Path]:
    """Run the suite's report steps in order; returns every file they wrote."""
    check_report_steps(suite.report_steps)
    written: list[Path] = []
    for name in suite.report_steps:
        written += REPORT_STEPS[name](root, suite, progress)
    return written
