"""The one registry of worlds and camera rigs; registers every world as a gymnasium id.

Each domain package registers itself when imported (``envs/__init__.py`` imports them all):

    from envs.registry import WorldInfo, register_rigs, register_world
    register_rigs("hallway", {"robot": Rig(...), "human": Rig(...)})
    register_world(WorldInfo(id="voila/Hallway-v0", domain="hallway", split="train", rigs=("robot", "human"),
                             imitator_rig="robot", demonstrator_rig="human",
                             entry_point="envs.hallway.env:HallwayEnv", kwargs={"variant": "train"}))

``register_world`` adds ``world_id`` to the env's kwargs, so the env class can look its own rigs up.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import gymnasium

from core.config import ConfigError
from envs.scene.camera import Rig

DOMAINS = ("road", "hallway")
SPLITS = ("train", "heldout", "deploy")


class UnknownWorldError(KeyError):
    """An id that is not registered; the message lists the valid ids."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it one readable line
        return str(self.args[0]) if self.args else ""


class UnknownRigError(KeyError):
    """A rig name a world does not have; the message lists the valid rigs."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclasses.dataclass(frozen=True)
class WorldInfo:
    """One registered world (a gymnasium id)."""

    id: str
    domain: str
    """``road`` or ``hallway``."""
    split: str
    """``train``, ``heldout`` (road tracks 3-12) or ``deploy`` (hallway variants)."""
    rigs: tuple[str, ...]
    imitator_rig: str
    demonstrator_rig: str
    entry_point: str
    """``module:Class`` of the env (imported only on ``gymnasium.make``)."""
    kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    max_episode_steps: int = 300
    """Time limit applied by ``gymnasium.make`` (``truncated`` when reached)."""

    def __post_init__(self) -> None:
        if self.domain not in DOMAINS:
            raise ValueError(f"world {self.id}: domain {self.domain!r} is not one of {DOMAINS}")
        if self.split not in SPLITS:
            raise ValueError(f"world {self.id}: split {self.split!r} is not one of {SPLITS}")
        for rig in (self.imitator_rig, self.demonstrator_rig):
            if rig not in self.rigs:
                raise ValueError(f"world {self.id}: rig {rig!r} is not in its rigs {self.rigs}")


WORLDS: dict[str, WorldInfo] = {}
"""Every registered world by id, in registration order."""

RIGS: dict[str, dict[str, Rig]] = {}
"""Named camera rigs per domain: ``RIGS["road"]["car"]``."""


def register_rigs(domain: str, rigs: Mapping[str, Rig]) -> None:
    """Add named rigs for ``domain`` (re-registering a name replaces it)."""
    if domain not in DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; use one of {DOMAINS}")
    RIGS.setdefault(domain, {}).update(rigs)


def register_world(info: WorldInfo) -> None:
    """Add ``info`` to :data:`WORLDS` and register its gymnasium id (idempotent on re-import)."""
    missing = [r for r in info.rigs if r not in RIGS.get(info.domain, {})]
    if missing:
        raise ValueError(f"world {info.id}: rigs {missing} are not registered for domain {info.domain!r}; "
                         f"call register_rigs({info.domain!r}, ...) first")
    WORLDS[info.id] = info
    if info.id not in gymnasium.registry:
        gymnasium.register(id=info.id, entry_point=info.entry_point,
                           kwargs={**dict(info.kwargs), "world_id": info.id},
                           max_episode_steps=info.max_episode_steps)


def world_ids(domain: str | None = None, split: str | None = None) -> list[str]:
    """Registered ids, optionally filtered by domain and split (registration order)."""
    if domain is not None and domain not in DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; use one of {DOMAINS}")
    if split is not None and split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; use one of {SPLITS}")
    return [w.id for w in WORLDS.values()
            if (domain is None or w.domain == domain) and (split is None or w.split == split)]


def get_world(world_id: str) -> WorldInfo:
    """The :class:`WorldInfo` of ``world_id``; :class:`UnknownWorldError` lists the valid ids."""
    try:
        return WORLDS[world_id]
    except KeyError:
        valid = ", ".join(WORLDS) or "(none registered: import envs)"
        raise UnknownWorldError(f"unknown world {world_id!r}; valid ids: {valid}") from None


def get_rig(world_id: str, rig: str | Rig | Mapping[str, Any]) -> Rig:
    """Resolve ``rig`` for ``world_id``: a registered name, a :class:`Rig`, or a dict of Rig fields.

    Names return a copy (callers may change it without touching the registry).
    """
    info = get_world(world_id)
    if isinstance(rig, Rig):
        return rig
    if isinstance(rig, Mapping):
        try:
            return Rig.from_dict(dict(rig))
        except (ConfigError, TypeError) as err:
            raise ConfigError(f"explicit rig for {world_id}: {err}; fields: {', '.join(Rig.field_names())}") from None
    if isinstance(rig, str):
        named = RIGS.get(info.domain, {})
        if rig not in info.rigs or rig not in named:
            raise UnknownRigError(f"unknown rig {rig!r} for {world_id}; valid rigs: {', '.join(info.rigs)} "
                                  f"(or pass a Rig / dict with height_m, pitch_deg, fov_deg)")
        return dataclasses.replace(named[rig])
    raise TypeError(f"rig must be a name, a Rig or a dict, got {type(rig).__name__}")
