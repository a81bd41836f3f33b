"""Fixtures every test package may use."""

from __future__ import annotations

from pathlib import Path

import pytest

_CANDIDATES = (
    Path(__file__).resolve().parents[1].parent / "shared" / "benchdata",  # shared/ beside the checkout (CI)
    Path("/work/shared/benchdata"),  # the development machine's layout
)


@pytest.fixture(scope="session")
def benchdata() -> Path:
    """The public TSPLIB / Barreto instances of ``shared/benchdata`` (skip when absent)."""
    for path in _CANDIDATES:
        if (path / "tsplib").is_dir() and (path / "mdmtsp").is_dir():
            return path
    pytest.skip(f"benchmark data not found in {', '.join(map(str, _CANDIDATES))}")
