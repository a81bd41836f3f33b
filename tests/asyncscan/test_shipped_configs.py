"""Every TOML under configs/ is a valid ``--config`` for ``asyncscan run``."""

from __future__ import annotations

from pathlib import Path

import pytest

from agent.params import AgentParams
from asyncscan.config import load_toml
from center.core.objects import reconstruction_params
from center.core.params import MissionParams
from sim_agents.params import SimParams

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_shipped_config_loads_into_the_parameters(path: Path) -> None:
    data = load_toml(str(path), ("mission", "exploration", "reconstruction", "agent", "sim"))
    mission = MissionParams.from_dict({"mission_id": "m", **data.get("mission", {})})
    reconstruction_params(mission, data.get("reconstruction"))
    AgentParams.from_dict(data.get("agent", {}))
    SimParams.from_dict(data.get("sim", {}))


def test_the_thorough_profile_switches_both_tests() -> None:
    data = load_toml(str(CONFIGS[[p.name for p in CONFIGS].index("thorough-reconstruction.toml")]),
                     ("mission", "reconstruction"))
    assert data["reconstruction"]["completeness_test"] == "coverage"
    assert data["mission"]["recon_history_gain"] == "surface"
    mission = MissionParams.from_dict({"mission_id": "m", **data["mission"]})
    assert mission.unseen_obstacle_targets and not MissionParams().unseen_obstacle_targets  # on here, off by default
