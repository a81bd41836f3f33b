"""The single error type a bad message raises, so every caller can count and log it the same way."""


class ProtocolError(ValueError):
    """A message that cannot be decoded or does not validate.

    ``reason`` is a short machine-readable tag ("msgpack", "version", "schema", "size", "key") used as
    the counter name in the center's metrics; ``key`` is the key expression it arrived on, if known.
    """

    def __init__(self, reason: str, detail: str, key: str | None = None) -> None:
        self.reason = reason
        self.detail = detail
        self.key = key
        where = f" on {key}" if key else ""
        super().__init__(f"bad message{where} ({reason}): {detail}")
