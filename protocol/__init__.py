"""The wire contract of asyncscan: messages, codec and key expressions. Imports no other package."""

from pydantic import TypeAdapter

from . import keys
from .codec import MAX_MESSAGE_BYTES, decode, decode_as, encode
from .errors import ProtocolError
from .messages import (
    ROUTE_START_TOLERANCE_M,
    AnyMessage,
    DepthFrame,
    Intrinsics,
    LidarScan,
    Message,
    MissionSummary,
    Mode,
    Pose2D,
    RobotState,
    RobotStatus,
    RobotSummary,
    Scan,
    Task,
    TaskKind,
    TaskPath,
)
from .version import PROTOCOL_VERSION

SCAN_ADAPTER: TypeAdapter[LidarScan | DepthFrame] = TypeAdapter(Scan)


def decode_scan(data: bytes, key: str | None = None) -> LidarScan | DepthFrame:
    """Decode a message from a ``.../scan`` key: a lidar scan or a depth frame."""
    return decode_as(data, SCAN_ADAPTER, key)


__all__ = [
    "AnyMessage", "DepthFrame", "Intrinsics", "LidarScan", "MAX_MESSAGE_BYTES", "Message",
    "MissionSummary", "Mode", "PROTOCOL_VERSION", "Pose2D", "ProtocolError", "ROUTE_START_TOLERANCE_M", "RobotState", "RobotStatus",
    "RobotSummary", "SCAN_ADAPTER", "Scan", "Task", "TaskKind", "TaskPath", "decode", "decode_as",
    "decode_scan", "encode", "keys",
]
