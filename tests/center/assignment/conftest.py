from __future__ import annotations

from pathlib import Path

import pytest

BENCH = Path("/work/shared/benchdata")


@pytest.fixture(scope="session")
def benchdata() -> Path:
    if not (BENCH / "tsplib").is_dir() or not (BENCH / "mdmtsp").is_dir():
        pytest.skip(f"benchmark data folder {BENCH} is missing (shared TSPLIB/Barreto files)")
    return BENCH


def best_known(bench: Path, name: str) -> int:
    tour = next((bench / "mdmtsp/TOURS/Barreto").glob(f"{name}.*.tour"))
    return int(tour.name.split(".")[1])
