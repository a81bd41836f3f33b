"""TOML configuration files of the CLI commands, with one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import UsageError


def load_toml(path: str | None, sections: tuple[str, ...]) -> dict[str, Any]:
    """The tables of a TOML file; unknown top-level tables are an error (typos must not pass)."""
    if not path:
        return {}
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"config file not found: {path}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"bad TOML in {path}: {exc}") from None
    unknown = set(data) - set(sections)
    if unknown:
        raise UsageError(f"unknown sections in {path}: {sorted(unknown)} (use {', '.join(sections)})")
    return data
