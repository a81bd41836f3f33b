"""Zenoh key expressions of the wire contract (see DESIGN.md, "Messages").

Robot and mission ids become key chunks, so they are restricted to a safe alphabet: no ``/``, ``*``,
``$``, ``?`` or ``#`` can sneak a wildcard into a subscription or a publication.
"""

from __future__ import annotations

import re

from .errors import ProtocolError

ID_PATTERN = r"[A-Za-z0-9_\-]{1,64}"
_ID_RE = re.compile(rf"^{ID_PATTERN}$")
ROOT = "asyncscan"


def check_id(value: str, what: str = "id") -> str:
    """Return ``value`` if it is a valid mission/robot id, else raise ``ProtocolError``."""
    if not isinstance(value, str) or not _ID_RE.match(value):
        raise ProtocolError("key", f"invalid {what} {value!r}: use 1-64 of [A-Za-z0-9_-]")
    return value


def robot_status(mission: str, robot: str) -> str:
    return f"{ROOT}/{check_id(mission, 'mission id')}/robot/{check_id(robot, 'robot id')}/status"


def robot_scan(mission: str, robot: str) -> str:
    return f"{ROOT}/{check_id(mission, 'mission id')}/robot/{check_id(robot, 'robot id')}/scan"


def robot_path(mission: str, robot: str) -> str:
    return f"{ROOT}/{check_id(mission, 'mission id')}/robot/{check_id(robot, 'robot id')}/path"


def robot_alive(mission: str, robot: str) -> str:
    return f"{ROOT}/{check_id(mission, 'mission id')}/robot/{check_id(robot, 'robot id')}/alive"


def center_state(mission: str) -> str:
    return f"{ROOT}/{check_id(mission, 'mission id')}/center/state"


def center_alive(mission: str) -> str:
    """The center's liveliness token: agents buffer their scans while it is gone."""
    return f"{ROOT}/{check_id(mission, 'mission id')}/center/alive"


def all_robots(mission: str, leaf: str) -> str:
    """Subscription expression for one leaf (status, scan, alive, ...) of every robot."""
    return f"{ROOT}/{check_id(mission, 'mission id')}/robot/*/{leaf}"


_ROBOT_KEY = re.compile(rf"^{ROOT}/(?P<m>[^/]+)/robot/(?P<r>[^/]+)/(?P<leaf>[^/]+)$")


def parse_robot_key(key: str) -> tuple[str, str, str]:
    """Split ``asyncscan/{m}/robot/{r}/{leaf}`` into (mission, robot, leaf); raise on anything else."""
    match = _ROBOT_KEY.match(str(key))
    if not match:
        raise ProtocolError("key", f"not a robot key: {key!r}")
    mission, robot, leaf = match.group("m"), match.group("r"), match.group("leaf")
    check_id(mission, "mission id")
    check_id(robot, "robot id")
    return mission, robot, leaf
