"""Imports whose C code prints on the process's stderr, made silent for the command lines.

pybullet prints its "build time" banner from C on import; a CLI that then refuses bad input in one line
would show two. :func:`import_quietly` imports such a module with file descriptor 2 pointed at /dev/null.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
from types import ModuleType


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers, so nothing printed while silenced comes out after the descriptor is back."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def _stderr_fd_to_devnull():
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 2)
        os.close(saved)


def import_quietly(name: str) -> ModuleType | None:
    """Import module ``name`` with the C-level stderr silenced; None if it is not installed."""
    if name in sys.modules:
        return sys.modules[name]
    try:
        with _stderr_fd_to_devnull():
            return importlib.import_module(name)
    except ImportError:
        return None
