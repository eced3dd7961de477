"""Keypoint detectors for VOILA's reward: ``make_detector(name, **params)``; add one in a single file.

Every module in this package is imported here so its ``@register_detector`` decorator runs.
"""

import importlib
import pkgutil

from algorithms.voila.detectors.base import (
    DETECTORS,
    Detector,
    DetectorError,
    Features,
    make_detector,
    register_detector,
)

for _module in pkgutil.iter_modules(__path__):
    if _module.name != "base":
        importlib.import_module(f"{__name__}.{_module.name}")

__all__ = ["DETECTORS", "Detector", "DetectorError", "Features", "make_detector", "register_detector"]
