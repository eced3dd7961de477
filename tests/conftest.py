"""Shared pytest set-up: a per-session cache so tests never touch the user's ~/.cache."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Point VOILA_CACHE at a session temp dir unless the caller chose one (CI may pre-warm it)."""
    if "VOILA_CACHE" not in os.environ:
        os.environ["VOILA_CACHE"] = str(tmp_path_factory.mktemp("voila-cache"))
    yield
