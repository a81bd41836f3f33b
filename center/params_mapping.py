"""Building the center's frozen parameter dataclasses from configuration mappings (TOML, JSON, env)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

T = TypeVar("T")


def params_from_mapping(cls: type[T], data: dict[str, Any] | None, what: str) -> T:
    """``cls(**data)``, refusing unknown keys so that a typo in a config file never passes silently."""
    data = dict(data or {})
    unknown = set(data) - {f.name for f in fields(cls)}  # type: ignore[arg-type]
    if unknown:
        raise ValueError(f"unknown {what} parameters: {sorted(unknown)}")
    return cls(**data)
