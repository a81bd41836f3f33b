"""The protocol version every message carries; a peer with another major version is refused."""

PROTOCOL_VERSION: int = 4
