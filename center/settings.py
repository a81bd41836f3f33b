"""The center's settings: one pydantic-settings object, from defaults, a TOML/JSON file, env or CLI.

Environment variables use the prefix ``ASYNCSCAN_`` (e.g. ``ASYNCSCAN_API_TOKEN``). Unsafe values are
refused: the API may only bind a non-loopback address when a bearer token is set.
"""

from __future__ import annotations

import ipaddress
import json
import tomllib
from pathlib import Path
from typing import Any

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from protocol.keys import ID_PATTERN


class CenterSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ASYNCSCAN_", extra="forbid")

    mission_id: str = Field(default="mission", pattern=f"^{ID_PATTERN}$")
    method: str = "ours"
    zenoh_mode: str = "peer"
    listen: list[str] = Field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    connect: list[str] = Field(default_factory=list)
    zenoh_config: Path | None = None
    api_host: str = "127.0.0.1"
    api_port: int = Field(default=8000, ge=0, le=65535)
    api_token: str | None = None
    api_enabled: bool = True
    data_dir: Path = Path("out")
    expected_robots: int = Field(default=0, ge=0)
    robot_ids: list[str] = Field(default_factory=list)
    """The roster: when given, messages from any other robot id are rejected (and counted)."""
    time_scale: float = Field(default=1.0, gt=0.0, le=1000.0)
    epoch: float | None = None
    """Wall-clock time (unix seconds) that is simulated time 0, shared by every process of a run."""
    ground_truth: Path | None = None
    """An ``.npz`` of the reachable free area, for the explored-fraction figure (simulation only)."""
    max_mission_s: float = Field(default=7200.0, gt=0.0)
    mission_params: dict[str, Any] = Field(default_factory=dict)
    exploration_params: dict[str, Any] = Field(default_factory=dict)
    reconstruction_params: dict[str, Any] = Field(default_factory=dict)

    @field_validator("api_host")
    @classmethod
    def _host(cls, value: str) -> str:
        if value != "localhost":
            try:
                ipaddress.ip_address(value)
            except ValueError:
                raise ValueError(f"api_host must be an IP address or localhost, not {value!r}") from None
        return value

    @model_validator(mode="after")
    def _safe_bind(self) -> CenterSettings:
        loopback = self.api_host == "localhost" or ipaddress.ip_address(self.api_host).is_loopback
        if self.api_enabled and not loopback and not self.api_token:
            raise ValueError(f"refusing to bind the API on {self.api_host} without an api_token")
        return self

    @classmethod
    def from_file(cls, path: Path, **overrides: Any) -> CenterSettings:
        """Load from TOML or JSON; explicit ``overrides`` (e.g. CLI flags) win."""
        text = Path(path).read_text()
        data = tomllib.loads(text) if str(path).endswith(".toml") else json.loads(text)
        data.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**data)
