"""NumPy arrays as pydantic fields: validated dtype and shape, carried by the codec as msgpack ext types."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator, PlainSerializer

MAX_ARRAY_ELEMENTS = 4_000_000
"""No array in any message may be larger (a 2048x1536 depth image is 3.1 M elements)."""


def _array_validator(dtype: str, ndim: int | None) -> Any:
    want = np.dtype(dtype)

    def check(value: Any) -> np.ndarray:
        if isinstance(value, np.ndarray):
            arr = value
        elif isinstance(value, list | tuple):
            arr = np.asarray(value)
        else:
            raise ValueError(f"expected an array of {want}, got {type(value).__name__}")
        if arr.size > MAX_ARRAY_ELEMENTS:
            raise ValueError(f"array of {arr.size} elements exceeds {MAX_ARRAY_ELEMENTS}")
        if ndim is not None and arr.ndim != ndim:
            raise ValueError(f"expected a {ndim}-D array, got shape {arr.shape}")
        if arr.dtype != want:
            if arr.size and not np.can_cast(arr.dtype, want, casting="same_kind"):
                raise ValueError(f"expected dtype {want}, got {arr.dtype}")
            arr = arr.astype(want)
        if arr.dtype.kind == "f" and arr.size and np.isnan(arr).any():
            raise ValueError("array contains NaN")
        return arr

    return check


def ArrayField(dtype: str, ndim: int | None = None) -> Any:  # noqa: N802 - reads like a type
    """An ``np.ndarray`` field of ``dtype`` and ``ndim`` dimensions (NaN refused; inf allowed)."""
    return Annotated[
        np.ndarray,
        BeforeValidator(_array_validator(dtype, ndim)),
        PlainSerializer(lambda a: a, return_type=Any, when_used="always"),
    ]
