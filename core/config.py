"""Typed, validated configuration dataclasses (CleanRL's one readable ``Args``, made strict).

Every config in the project is a frozen-free ``@dataclass`` that inherits :class:`Config`. Each field
carries a docstring (the string literal right after it) and a type; :meth:`Config.override` parses a
``"section.field=value"`` string against that type, so a misspelled key or a wrong type fails loudly with
one line naming the key and the valid choices (highway-env's silent dict merge is what we avoid).

Precedence, everywhere: code defaults < suite/profile file < command line (``--set key=value``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import typing
from typing import Any


class ConfigError(ValueError):
    """A configuration key or value that cannot be used; the message names the key and the fix."""


ADDED_LATER = "added_later"
"""Field metadata key of :func:`added_later`."""


def added_later(default: Any) -> Any:
    """A field added after results were made, whose ``default`` does what the code did before it existed.

    :meth:`Config.hash_dict` leaves such a field out while it holds that default, so adding an option does
    not change the content hash of every existing config (which would make every committed results folder
    refuse to resume, though nothing it measured changed). Set to anything else, it is hashed as usual.
    Only for immutable defaults (numbers, strings, booleans, tuples).
    """
    return dataclasses.field(default=default, metadata={ADDED_LATER: True})


def _parse_value(text: str, annotation: Any, key: str) -> Any:
    """Parse ``text`` (from the command line) into ``annotation``'s type."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Union or (origin is not None and str(origin) == "<class 'types.UnionType'>"):
        non_none = [a for a in args if a is not type(None)]
        if text.lower() in ("none", "null") and len(non_none) < len(args):
            return None
        return _parse_value(text, non_none[0], key)
    if annotation is bool:
        lowered = text.lower()
        if lowered in ("1", "true", "yes", "on"):
            return True
        if lowered in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"{key}: expected true/false, got {text!r}")
    if annotation in (int, float, str):
        try:
            value = annotation(text)
        except ValueError:
            raise ConfigError(f"{key}: expected {annotation.__name__}, got {text!r}") from None
        if annotation is float and not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {text!r}")
        return value
    if origin in (tuple, list):
        try:
            raw = json.loads(text) if text.strip().startswith("[") else [t for t in text.split(",") if t]
        except json.JSONDecodeError:
            raise ConfigError(f"{key}: expected a list like [1,2] or 1,2, got {text!r}") from None
        inner = args[0] if args else str
        values = [_parse_value(str(v), inner, key) for v in raw]
        return tuple(values) if origin is tuple else values
    raise ConfigError(f"{key}: cannot parse values of type {annotation} from the command line")


@dataclasses.dataclass
class Config:
    """Base class: validation on construction, dotted overrides, plain-dict round trip."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ConfigError` for values out of range. Subclasses extend this."""

    # -- introspection -------------------------------------------------------------------------
    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    def _field_types(self) -> dict[str, Any]:
        return typing.get_type_hints(type(self))

    # -- overrides -----------------------------------------------------------------------------
    def override(self, dotted_key: str, value: Any, _prefix: str = "") -> None:
        """Set ``a.b.c`` to ``value`` (a string is parsed against the field's type), then re-validate."""
        head, _, rest = dotted_key.partition(".")
        full = f"{_prefix}{head}"
        if head not in self.field_names():
            valid = ", ".join(sorted(self.field_names()))
            raise ConfigError(f"unknown config key {full!r}; valid keys here: {valid}")
        current = getattr(self, head)
        if rest:
            if not isinstance(current, Config):
                raise ConfigError(f"{full!r} is a value, not a section; use --set {full}=VALUE")
            current.override(rest, value, _prefix=f"{full}.")
        else:
            if isinstance(current, Config):
                sub = ", ".join(f"{full}.{n}" for n in current.field_names())
                raise ConfigError(f"{full!r} is a section; set one of its fields: {sub}")
            if isinstance(value, str):
                value = _parse_value(value, self._field_types()[head], full)
            setattr(self, head, value)
        try:
            self.validate()
        except ConfigError as err:
            # name the key once: most validate() messages already start with it
            message = str(err)
            raise ConfigError(message if full in message else f"{full}: {message}") from None

    def apply(self, overrides: dict[str, Any] | None) -> Config:
        """Apply ``{"a.b": value}`` overrides in order; returns self for chaining."""
        for key, value in (overrides or {}).items():
            self.override(key, value)
        return self

    # -- serialisation -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def hash_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without the :func:`added_later` fields that hold their default (what a content hash
        is taken of: a config from before such a field existed hashes the same)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.metadata.get(ADDED_LATER) and value == f.default:
                continue
            if isinstance(value, Config):
                out[f.name] = value.hash_dict()
            else:
                out[f.name] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """Build from a plain dict (as saved with a run); unknown keys are an error."""
        hints = typing.get_type_hints(cls)
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key not in cls.field_names():
                raise ConfigError(f"unknown config key {key!r} for {cls.__name__}; valid: {cls.field_names()}")
            hint = hints[key]
            if isinstance(hint, type) and issubclass(hint, Config) and isinstance(value, dict):
                value = hint.from_dict(value)
            elif typing.get_origin(hint) is tuple and isinstance(value, list):
                value = tuple(value)
            kwargs[key] = value
        return cls(**kwargs)


MAX_TOTAL_STEPS = 100_000_000
"""Largest training budget a learner accepts [env steps]: 100x the paper's largest (GAIfO's 1M PPO steps), about
50 core-days of VOILA's SAC on this kind of machine; a budget above it is a typo (an extra zero or two)."""


def require_steps(key: str, value: int) -> None:
    """A training budget: at least 1 and at most :data:`MAX_TOTAL_STEPS`."""
    require(1 <= value <= MAX_TOTAL_STEPS, f"{key}: must be in [1, {MAX_TOTAL_STEPS:_}] env steps (the paper's "
            f"largest budget is 1_000_000), got {value}")


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` holds (for ``validate``)."""
    if not condition:
        raise ConfigError(message)


def require_device(key: str, value: str) -> None:
    """``value`` names a torch device a trainer accepts: ``cpu``, ``cuda``, ``cuda:N`` or ``auto`` (CUDA when
    present). Whether the machine has it is checked when training starts (algorithms.common.trainer)."""
    named = value in ("cpu", "cuda", "auto") or re.fullmatch(r"cuda:\d+", value) is not None
    require(named, f"{key}: {value!r} is not a torch device; use cpu, cuda, cuda:N or auto")


SET_HELP = "KEY=VALUE"


def parse_overrides(items: list[str] | None, example: str = "voila.total_steps=20000") -> dict[str, str]:
    """The one ``--set KEY=VALUE`` syntax of every CLI (repeatable): ``["a.b=1", ...]`` -> ``{"a.b": "1"}``.

    Values stay strings (:meth:`Config.override` parses them against the field's type). ``example`` is a
    valid item for the calling command, shown when an item has no ``=``.
    """
    parsed: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. --set {example}")
        parsed[key.strip()] = value.strip()
    return parsed


def split_prefixed(overrides: dict[str, str], prefix: str) -> tuple[dict[str, str], dict[str, str]]:
    """(overrides without ``prefix.``, those with it, prefix removed): ``rae.arch=x`` addresses the RAE."""
    mine = {k: v for k, v in overrides.items() if not k.startswith(prefix + ".")}
    theirs = {k[len(prefix) + 1:]: v for k, v in overrides.items() if k.startswith(prefix + ".")}
    return mine, theirs
