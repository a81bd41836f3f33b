"""Readers for the public benchmark formats the solvers are checked against.

TSPLIB ``EUC_2D`` ``.tsp`` files (edge = nint(euclidean)) and the Barreto multi-depot ``.dat`` files
(edge = round(100 · euclidean)). Both readers raise :class:`InstanceFormatError` (a ``ValueError``) with
a message naming the file and the problem, so the CLI can print one clear line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "InstanceFormatError",
    "MDMTSPInstance",
    "TSPInstance",
    "dat_cost_matrix",
    "mdmtsp_tours_cost",
    "read_barreto_dat",
    "read_tsplib",
    "tsp_tour_cost",
    "tsplib_cost_matrix",
]


class InstanceFormatError(ValueError):
    """A benchmark file that cannot be read as the expected format."""


@dataclass(frozen=True)
class TSPInstance:
    name: str
    xy: np.ndarray  # (n, 2) node coordinates in file order
    cost: np.ndarray  # (n, n) int64 TSPLIB EUC_2D distances


@dataclass(frozen=True)
class MDMTSPInstance:
    name: str
    depots: np.ndarray  # (D, 2)
    customers: np.ndarray  # (n, 2)
    cost: np.ndarray  # (D+n, D+n) int64 round(100 · euclidean), depots first

    @property
    def n_depots(self) -> int:
        return int(self.depots.shape[0])


def _euclid(xy: np.ndarray) -> np.ndarray:
    diff = xy[:, None, :] - xy[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))


def tsplib_cost_matrix(xy: np.ndarray) -> np.ndarray:
    """TSPLIB EUC_2D: nint of the Euclidean distance (nint = floor(x + 0.5))."""
    return np.floor(_euclid(np.asarray(xy, dtype=np.float64)) + 0.5).astype(np.int64)


def dat_cost_matrix(xy: np.ndarray) -> np.ndarray:
    """The LKH-3 MDMTSP units: round(100 · euclidean) per edge (half away from zero, as C's ``lround``)."""
    return np.floor(100.0 * _euclid(np.asarray(xy, dtype=np.float64)) + 0.5).astype(np.int64)


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InstanceFormatError(f"{path}: cannot read file ({exc.strerror or exc})") from None


def read_tsplib(path: str | Path) -> TSPInstance:
    """Read a TSPLIB ``TYPE: TSP`` / ``EDGE_WEIGHT_TYPE: EUC_2D`` file."""
    path = Path(path)
    lines = _read_text(path).splitlines()
    header: dict[str, str] = {}
    coords: list[tuple[float, float]] = []
    ids: list[int] = []
    in_coords = False
    for raw in lines:
        line = raw.strip()
        if not line:
            continue
        if line.upper() == "EOF":
            break
        if in_coords:
            parts = line.split()
            if len(parts) < 3:
                if ":" in line or parts[0].isalpha():
                    in_coords = False  # another section starts
                    continue
                raise InstanceFormatError(f"{path}: bad coordinate line {line!r}")
            try:
                ids.append(int(parts[0]))
                coords.append((float(parts[1]), float(parts[2])))
            except ValueError:
                raise InstanceFormatError(f"{path}: bad coordinate line {line!r}") from None
            continue
        if line.upper().startswith("NODE_COORD_SECTION"):
            in_coords = True
            continue
        if ":" in line:
            key, value = line.split(":", 1)
            header[key.strip().upper()] = value.strip()
    ewt = header.get("EDGE_WEIGHT_TYPE", "").upper()
    if ewt != "EUC_2D":
        raise InstanceFormatError(f"{path}: EDGE_WEIGHT_TYPE {ewt or '(missing)'!r} unsupported (need EUC_2D)")
    if "TYPE" in header and header["TYPE"].upper() != "TSP":
        raise InstanceFormatError(f"{path}: TYPE {header['TYPE']!r} unsupported (need TSP)")
    if not coords:
        raise InstanceFormatError(f"{path}: no NODE_COORD_SECTION entries")
    if "DIMENSION" in header:
        try:
            dim = int(header["DIMENSION"])
        except ValueError:
            raise InstanceFormatError(f"{path}: bad DIMENSION {header['DIMENSION']!r}") from None
        if dim != len(coords):
            raise InstanceFormatError(f"{path}: DIMENSION {dim} but {len(coords)} coordinates")
    if sorted(ids) != list(range(1, len(ids) + 1)):
        raise InstanceFormatError(f"{path}: node ids are not 1..{len(ids)}")
    xy = np.asarray(coords, dtype=np.float64)[np.argsort(ids, kind="stable")]
    if not np.all(np.isfinite(xy)):
        raise InstanceFormatError(f"{path}: non-finite coordinates")
    return TSPInstance(header.get("NAME", path.stem), xy, tsplib_cost_matrix(xy))


def read_barreto_dat(path: str | Path) -> MDMTSPInstance:
    """Read a Barreto (Prodhon location-routing) ``.dat`` file, keeping only what the MDMTSP needs.

    Whitespace tokens: ``n``, ``depots``, then ``depots`` (x, y) pairs, then ``n`` (x, y) pairs; the
    rest (capacities, demands) is ignored. Token-based on purpose: it is how the published ATSP
    transformation (and so the LKH-3 best-known costs) read these files -- checked against
    ``INSTANCES/Barreto/*.atsp`` for all 13. (``Or117-14-f`` has two extra columns on its depot lines,
    so its depots and customers differ from a line-based reading; the best-known is for this reading.)
    """
    path = Path(path)
    tokens = _read_text(path).split()
    if len(tokens) < 2:
        raise InstanceFormatError(f"{path}: expected the customer and depot counts first")
    try:
        n = int(tokens[0])
        d = int(tokens[1])
    except ValueError:
        raise InstanceFormatError(f"{path}: the first two values must be integers (customers, depots)") from None
    if n < 1 or d < 1:
        raise InstanceFormatError(f"{path}: need at least one customer and one depot, got n={n}, depots={d}")
    need = 2 * (n + d)
    body = tokens[2 : 2 + need]
    if len(body) < need:
        raise InstanceFormatError(f"{path}: expected {d} depot and {n} customer coordinate pairs, file too short")
    try:
        xy = np.asarray([float(t) for t in body], dtype=np.float64).reshape(-1, 2)
    except ValueError:
        raise InstanceFormatError(f"{path}: coordinates must be numbers") from None
    if not np.all(np.isfinite(xy)):
        raise InstanceFormatError(f"{path}: non-finite coordinates")
    return MDMTSPInstance(path.stem, xy[:d], xy[d:], dat_cost_matrix(xy))


def tsp_tour_cost(cost: np.ndarray, tour: list[int] | np.ndarray) -> int:
    """Closed-tour length under an integer cost matrix."""
    t = np.asarray(tour, dtype=np.int64)
    if t.size < 2:
        return 0
    return int(cost[t, np.roll(t, -1)].sum())


def mdmtsp_tours_cost(cost: np.ndarray, tours: list[list[int]]) -> int:
    """Sum of closed tours (each starts at its depot; the closing edge is implied)."""
    return sum(tsp_tour_cost(cost, t) for t in tours)
