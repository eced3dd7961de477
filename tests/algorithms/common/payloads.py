"""A live payload (a pickle that creates a marker file when loaded) and ways to plant it (tests only)."""

import base64
import io
import json
import os
import shlex
import zipfile
from pathlib import Path

import cloudpickle
import pytest
import torch


class Payload:
    """Unpickling this runs a shell command that creates ``marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {shlex.quote(str(self.marker))}",)


def assert_refused(err: pytest.ExceptionInfo, path: Path) -> None:
    message = str(err.value)
    assert "\n" not in message and str(path) in message, message


def live(marker: Path, load) -> None:
    """Positive control: the unsafe loader does run the payload (then the marker is removed again)."""
    assert not marker.exists()
    try:
        load()
    except Exception:
        pass
    assert marker.exists(), "the planted payload is not live: this test would prove nothing"
    marker.unlink()


def rewrite_zip(path: Path, replace: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    entries.update(replace)
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)


def torch_bytes(obj) -> bytes:
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getvalue()


def plant_zip(path: Path, marker: Path) -> None:
    """The payload in both parts of an SB3 zip: its cloudpickled ``data`` items and a ``.pth`` tensor file."""
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data").decode())
    blob = base64.b64encode(cloudpickle.dumps(Payload(marker))).decode()
    data["observation_space"] = {":type:": "<class 'object'>", ":serialized:": blob}
    rewrite_zip(path, {"data": json.dumps(data).encode(), "policy.pth": torch_bytes({"w": Payload(marker)})})
