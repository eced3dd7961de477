"""Worlds for the VOILA vs GAIfO benchmark: road tracks and hallways with egocentric cameras.

Importing ``envs`` registers every world as a gymnasium id (``voila/Road-01-v0`` ...); see
:mod:`envs.registry` for the registry and ``python -m envs list`` for the table.
"""

import importlib
import importlib.util

import envs.road  # noqa: F401  (registers road rigs and tracks)

# the hallway package registers itself when imported; guarded so a tree without it still imports
if importlib.util.find_spec("envs.hallway") is not None:
    importlib.import_module("envs.hallway")
