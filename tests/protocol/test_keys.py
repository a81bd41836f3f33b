"""Key expressions of DESIGN.md, and ids that could smuggle wildcards refused."""

import pytest

from protocol import ProtocolError, keys


def test_key_layout() -> None:
    assert keys.robot_status("m1", "r0") == "asyncscan/m1/robot/r0/status"
    assert keys.robot_scan("m1", "r0") == "asyncscan/m1/robot/r0/scan"
    assert keys.robot_path("m1", "r0") == "asyncscan/m1/robot/r0/path"
    assert keys.robot_alive("m1", "r0") == "asyncscan/m1/robot/r0/alive"
    assert keys.center_state("m1") == "asyncscan/m1/center/state"
    assert keys.all_robots("m1", "scan") == "asyncscan/m1/robot/*/scan"


def test_parse_robot_key() -> None:
    assert keys.parse_robot_key("asyncscan/m1/robot/r-7/scan") == ("m1", "r-7", "scan")


@pytest.mark.parametrize("bad", ["", "a/b", "*", "**", "a$b", "x" * 65, "r?", "r#"])
def test_bad_ids_are_refused(bad: str) -> None:
    with pytest.raises(ProtocolError):
        keys.robot_status("m1", bad)


@pytest.mark.parametrize("key", ["asyncscan/m1/robot/r0", "other/m1/robot/r0/scan", "asyncscan/m1/robot/r*/x"])
def test_parse_refuses_other_keys(key: str) -> None:
    with pytest.raises(ProtocolError):
        keys.parse_robot_key(key)
