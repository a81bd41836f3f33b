"""msgpack codec for protocol messages; NumPy arrays travel as ext type 1 (dtype, shape, bytes).

Large arrays are zlib-compressed (depth images shrink 3-10x). ``decode`` validates everything — size,
msgpack syntax, protocol version, schema — and raises only ``ProtocolError``.
"""

from __future__ import annotations

import math
import zlib
from typing import Any, TypeVar, overload

import msgpack
import numpy as np
from pydantic import BaseModel, TypeAdapter, ValidationError

from .arrays import MAX_ARRAY_ELEMENTS
from .errors import ProtocolError
from .messages import AnyMessage, Message
from .version import PROTOCOL_VERSION

MAX_MESSAGE_BYTES = 16 * 1024 * 1024
NDARRAY_EXT = 1
_COMPRESS_MIN_BYTES = 4096
_ALLOWED_DTYPES = {"|u1", "|i1", "<u2", "<i2", "<u4", "<i4", "<u8", "<i8", "<f4", "<f8", "|b1"}

M = TypeVar("M", bound=BaseModel)
_any_adapter: TypeAdapter[Any] = TypeAdapter(AnyMessage)


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        arr = np.ascontiguousarray(obj)
        if arr.dtype.byteorder == ">":
            arr = arr.astype(arr.dtype.newbyteorder("<"))
        raw = arr.tobytes()
        compressed = len(raw) >= _COMPRESS_MIN_BYTES
        body = zlib.compress(raw, 1) if compressed else raw
        header = [arr.dtype.str, list(arr.shape), compressed]
        return msgpack.ExtType(NDARRAY_EXT, msgpack.packb(header, use_bin_type=True) + body)
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _ext_hook(code: int, data: bytes) -> Any:
    if code != NDARRAY_EXT:
        raise ProtocolError("msgpack", f"unknown ext type {code}")
    unpacker = msgpack.Unpacker(raw=False, max_buffer_size=len(data) + 16)
    unpacker.feed(data)
    try:
        dtype_str, shape, compressed = next(unpacker)
    except (StopIteration, ValueError, TypeError) as exc:
        raise ProtocolError("msgpack", f"bad array header: {exc}") from exc
    offset = unpacker.tell()
    if dtype_str not in _ALLOWED_DTYPES:
        raise ProtocolError("msgpack", f"array dtype {dtype_str!r} not allowed")
    if not isinstance(shape, list) or len(shape) > 4 or not all(isinstance(s, int) and s >= 0 for s in shape):
        raise ProtocolError("msgpack", f"bad array shape {shape!r}")
    count = math.prod(shape)  # exact: np.prod wraps around in int64 ([2**32, 2**32] -> 0)
    if count > MAX_ARRAY_ELEMENTS:
        raise ProtocolError("size", f"array of {count} elements exceeds {MAX_ARRAY_ELEMENTS}")
    dtype = np.dtype(dtype_str)
    body = data[offset:]
    if compressed:
        try:
            d = zlib.decompressobj()
            body = d.decompress(body, count * dtype.itemsize + 1)
        except zlib.error as exc:
            raise ProtocolError("msgpack", f"bad compressed array: {exc}") from exc
    if len(body) != count * dtype.itemsize:
        raise ProtocolError("msgpack", f"array byte length {len(body)} != {count}x{dtype.itemsize}")
    return np.frombuffer(body, dtype=dtype).reshape(shape).copy()


def encode(message: Message) -> bytes:
    """Serialise a message; arrays become compact ext types."""
    data = message.model_dump(mode="python")
    payload = msgpack.packb(data, default=_default, use_bin_type=True)
    if len(payload) > MAX_MESSAGE_BYTES:
        raise ProtocolError("size", f"message of {len(payload)} bytes exceeds {MAX_MESSAGE_BYTES}")
    return payload


def _unpack(data: bytes, key: str | None) -> dict[str, Any]:
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ProtocolError("msgpack", f"payload is {type(data).__name__}, not bytes", key)
    if len(data) > MAX_MESSAGE_BYTES:
        raise ProtocolError("size", f"{len(data)} bytes exceeds {MAX_MESSAGE_BYTES}", key)
    try:
        obj = msgpack.unpackb(
            bytes(data), raw=False, ext_hook=_ext_hook, strict_map_key=False, max_bin_len=MAX_MESSAGE_BYTES
        )
    except ProtocolError as exc:
        exc.key = key
        raise
    except Exception as exc:  # msgpack raises many unrelated types on garbage
        raise ProtocolError("msgpack", f"{type(exc).__name__}: {exc}", key) from exc
    if not isinstance(obj, dict):
        raise ProtocolError("schema", f"top level is {type(obj).__name__}, not a map", key)
    version = obj.get("v")
    if version != PROTOCOL_VERSION:
        raise ProtocolError("version", f"protocol version {version!r}, expected {PROTOCOL_VERSION}", key)
    return obj


@overload
def decode(data: bytes, expected: type[M], key: str | None = None) -> M: ...
@overload
def decode(data: bytes, expected: None = None, key: str | None = None) -> Message: ...
def decode(data: bytes, expected: type[M] | None = None, key: str | None = None) -> Any:
    """Parse and validate ``data``; ``expected`` restricts the message type (or a union via Scan)."""
    obj = _unpack(data, key)
    try:
        if expected is None:
            return _any_adapter.validate_python(obj)
        return expected.model_validate(obj)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first.get("loc", ()))
        raise ProtocolError("schema", f"{loc}: {first.get('msg')}", key) from exc


def decode_as(data: bytes, adapter: TypeAdapter[Any], key: str | None = None) -> Any:
    """Like ``decode`` for a discriminated union such as ``protocol.Scan``."""
    obj = _unpack(data, key)
    try:
        return adapter.validate_python(obj)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first.get("loc", ()))
        raise ProtocolError("schema", f"{loc}: {first.get('msg')}", key) from exc
