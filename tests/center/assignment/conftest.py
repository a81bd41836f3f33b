from __future__ import annotations

from pathlib import Path


def best_known(bench: Path, name: str) -> int:
    tour = next((bench / "mdmtsp/TOURS/Barreto").glob(f"{name}.*.tour"))
    return int(tour.name.split(".")[1])
