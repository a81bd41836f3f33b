"""The center's settings: one pydantic-settings object, from defaults, a TOML/JSON file, env or CLI.

Environment variables use the prefix ``ASYNCSCAN_`` (e.g. ``ASYNCSCAN_API_TOKEN``). Unsafe values are
refused: the API may only bind a non-loopback address when a bearer token is set.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import tomllib
from pathlib import Path
from typing import Any

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from protocol.keys import ID_PATTERN

log = logging.getLogger(__name__)
OTHER_PROCESS_TABLES = ("agent", "sim", "ros2")
"""Tables of a shared config file that belong to agents and the simulator, skipped by the center."""


class CenterSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ASYNCSCAN_", extra="forbid")

    mission_id: str = Field(default="mission", pattern=f"^{ID_PATTERN}$")
    """The mission id: a key chunk of every Zenoh key, the same on the center and every robot."""
    method: str = "ours"
    """Method: ours or a baseline / ablation run as one mission (center/core/methods.py: dong, nbo1, nosw-3e1r,
    nosw-2e2r, nosw-1e3r, nore, noex, noflow); nbo4 needs the experiment harness (`asyncscan bench`)."""
    zenoh_mode: str = "peer"
    """Zenoh session mode: peer, client (of a router) or router."""
    listen: list[str] = Field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    """Zenoh endpoints to listen on. A client of a router listens on none unless given some: the default
    port is the router's, and a client bound to it took it from a router (or a peer center) on the host."""
    connect: list[str] = Field(default_factory=list)
    """Zenoh endpoints to connect to (a router, or peers)."""
    zenoh_config: Path | None = None
    """A Zenoh JSON5 file (TLS, access control); explicit endpoints override its own."""
    api_host: str = "127.0.0.1"
    """REST API bind address; a non-loopback one needs ``api_token``."""
    api_port: int = Field(default=8000, ge=0, le=65535)
    """REST API port."""
    api_token: str | None = None
    """Bearer token of the calls that change the mission (pause, resume, abort)."""
    api_enabled: bool = True
    """Serve the REST API and the web monitor."""
    data_dir: Path = Path("out")
    """Missions are written to ``data_dir/<mission id>/``."""
    persist: bool = True
    """Keep the mission store (every accepted scan, task paths, robots, events) for ``--resume``."""
    durable_store: bool = False
    """fsync the store at every commit (survives a power cut; the default survives a crashed process)."""
    expected_robots: int = Field(default=0, ge=0)
    """The mission may not end before this many robots joined (0: no minimum)."""
    robot_ids: list[str] = Field(default_factory=list)
    """The roster: when given, messages from any other robot id are rejected (and counted)."""
    time_scale: float = Field(default=1.0, gt=0.0, le=1000.0)
    """Simulated seconds per wall second (1 with real robots)."""
    epoch: float | None = None
    """Wall-clock time (unix seconds) that is simulated time 0, shared by every process of a run."""
    ground_truth: Path | None = None
    """An ``.npz`` of the reachable free area, for the explored-fraction figure (simulation only)."""
    max_mission_s: float = Field(default=7200.0, gt=0.0)
    """The mission is stopped after this much simulated time."""
    mission_params: dict[str, Any] = Field(default_factory=dict)
    """The ``[mission]`` table (``center/core/params.py``)."""
    exploration_params: dict[str, Any] = Field(default_factory=dict)
    """The ``[exploration]`` table (``center/generation/exploration_params.py``)."""
    reconstruction_params: dict[str, Any] = Field(default_factory=dict)
    """The ``[reconstruction]`` table (``center/generation/reconstruction_params.py``)."""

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
    def _client_listens_on_nothing_by_default(self) -> CenterSettings:
        if self.zenoh_mode == "client" and "listen" not in self.model_fields_set:
            self.listen = []
        return self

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
        # the tables of an `asyncscan run` config (configs/*.toml) mean the same here
        for table in ("mission", "exploration", "reconstruction"):
            if table in data:
                if f"{table}_params" in data:
                    raise ValueError(f"{path}: give [{table}] or {table}_params, not both")
                data[f"{table}_params"] = data.pop(table)
        # one config file may serve every process of a mission: the agents' and simulator's tables are
        # theirs (`asyncscan agent` / `asyncscan run` read them); anything else unknown is still refused
        skipped = [t for t in OTHER_PROCESS_TABLES if isinstance(data.get(t), dict)]
        for table in skipped:
            data.pop(table)
        if skipped:
            log.info("%s: tables %s are for agents and the simulator; the center skips them", path, skipped)
        data.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**data)
