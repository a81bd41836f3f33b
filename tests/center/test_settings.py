"""Center settings refuse unsafe values: the API binds a non-loopback address only with a bearer token."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from center.settings import CenterSettings

LOOPBACK = ["127.0.0.1", "127.3.2.1", "localhost", "::1"]
PUBLIC = ["0.0.0.0", "::", "192.168.1.10", "10.0.0.7", "2001:db8::1"]


def test_defaults_are_loopback_without_a_token() -> None:
    s = CenterSettings()
    assert (s.api_host, s.api_port, s.api_token) == ("127.0.0.1", 8000, None)
    assert s.listen == ["tcp/127.0.0.1:7447"]


def test_a_client_listens_only_where_told() -> None:
    """The default port is the router's: a client center bound to it would take it from the router."""
    assert CenterSettings(zenoh_mode="client").listen == []
    assert CenterSettings(zenoh_mode="client", listen=["tcp/127.0.0.1:7500"]).listen == ["tcp/127.0.0.1:7500"]
    assert CenterSettings(zenoh_mode="router").listen == ["tcp/127.0.0.1:7447"]


@pytest.mark.parametrize("host", LOOPBACK)
def test_loopback_needs_no_token(host: str) -> None:
    assert CenterSettings(api_host=host).api_host == host


@pytest.mark.parametrize("host", PUBLIC)
def test_public_bind_needs_a_token(host: str) -> None:
    with pytest.raises(ValidationError, match="refusing to bind"):
        CenterSettings(api_host=host)
    with pytest.raises(ValidationError, match="refusing to bind"):
        CenterSettings(api_host=host, api_token="")  # an empty token is no token
    assert CenterSettings(api_host=host, api_token="s3cret").api_token == "s3cret"


def test_public_bind_is_fine_with_the_api_off() -> None:
    assert not CenterSettings(api_host="0.0.0.0", api_enabled=False).api_enabled


@pytest.mark.parametrize("host", ["example.com", "0.0.0.0:8000", "", "127.0.0.1 "])
def test_host_must_be_an_address(host: str) -> None:
    """A host name could resolve to anything: only IP addresses (and localhost) can be checked."""
    with pytest.raises(ValidationError, match="api_host"):
        CenterSettings(api_host=host, api_token="s3cret")


def test_environment_is_checked_too(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ASYNCSCAN_API_HOST", "0.0.0.0")
    with pytest.raises(ValidationError, match="refusing to bind"):
        CenterSettings()
    monkeypatch.setenv("ASYNCSCAN_API_TOKEN", "from-env")
    assert CenterSettings().api_token == "from-env"


def test_config_file_is_checked_too(tmp_path: Path) -> None:
    cfg = tmp_path / "center.json"
    cfg.write_text(json.dumps({"api_host": "0.0.0.0"}))
    with pytest.raises(ValidationError, match="refusing to bind"):
        CenterSettings.from_file(cfg)
    assert CenterSettings.from_file(cfg, api_token="t").api_host == "0.0.0.0"


def test_a_run_config_with_mission_and_reconstruction_tables_loads_for_the_center(tmp_path) -> None:
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    s = CenterSettings.from_file(repo / "configs" / "thorough-reconstruction.toml")
    assert s.mission_params["recon_give_up_after"] == 3
    assert s.mission_params["recon_min_points_final"] == 30  # the end check looks at objects only glimpsed
    assert s.reconstruction_params["completeness_test"] == "coverage"
    both = tmp_path / "both.toml"
    both.write_text("mission_params = {}\n[mission]\nrecon_min_gain = 0.1\n")
    with pytest.raises(ValueError, match="not both"):
        CenterSettings.from_file(both)


def test_one_config_file_serves_center_and_agents(tmp_path) -> None:
    shared = tmp_path / "mission.toml"
    shared.write_text("[mission]\nrecon_min_gain = 0.1\n[agent]\nstatus_hz = 2.0\n[sim]\nmode_switch_s = 4.0\n")
    s = CenterSettings.from_file(shared)
    assert s.mission_params["recon_min_gain"] == 0.1
    typo = tmp_path / "typo.toml"
    typo.write_text("[missoin]\nrecon_min_gain = 0.1\n")
    with pytest.raises(ValueError, match="missoin"):
        CenterSettings.from_file(typo)
