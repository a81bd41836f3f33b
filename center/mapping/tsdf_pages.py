"""Paging of TSDF voxel blocks to disk, so that a center's memory stays bounded on any scene size.

Why: the TSDF is the only map that grows with the scanned surface at full resolution (~4 KB per 16 cm
block: an apartment scanned close up by 16 robots filled ~460 MB in 10 minutes). It is written by every
frame but read only where the robots are scanning now (and once at the end, for ``scene.ply``), so
blocks far from every robot can live on disk. Blocks are grouped in cubic *tiles* of ``tile_blocks``^3
blocks (1.28 m at the default 2 cm voxels x 8 x 8): a tile is written out and read back whole, least
recently touched first, so a robot coming back to a room reloads a few files rather than thousands of
blocks. Pages are a cache of what the scan store already keeps durably (a resumed center rebuilds the
TSDF from the scans), so they live in a temporary directory removed when the map goes away.

This module holds the bookkeeping and the file format only; :class:`center.mapping.tsdf.TSDFMap` moves
blocks between Open3D's hash map and the pager.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["BlockPager", "PagedTile", "sweep_orphans", "tile_codes"]

_TILE_BITS = 20
_TILE_OFFSET = 1 << (_TILE_BITS - 1)
_TILE_MASK = (1 << _TILE_BITS) - 1


_PREFIX = "tsdf-pages-"


def sweep_orphans(parent: str | Path | None = None) -> list[Path]:
    """Remove page directories left by centers that are gone (killed before their clean-up ran).

    Why: a map removes its pages when it goes away, but a SIGKILLed or crashed center cannot, and every
    such run would leave up to the scene's TSDF on disk. A directory is named after its process id; one
    whose process no longer runs is an orphan (a live or unknowable process is left alone)."""
    removed = []
    for path in Path(parent or tempfile.gettempdir()).glob(f"{_PREFIX}*-*"):
        pid_text = path.name[len(_PREFIX):].split("-", 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or not path.is_dir():
            continue
        try:
            os.kill(int(pid_text), 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
        except (PermissionError, OverflowError):
            continue  # another user's process, or not a pid at all
    return removed


def tile_codes(blocks: np.ndarray, tile_blocks: int) -> np.ndarray:
    """One int64 code per block (N, 3 int) for the tile holding it (20 bits per axis)."""
    t = np.floor_divide(np.asarray(blocks, dtype=np.int64).reshape(-1, 3), int(tile_blocks)) + _TILE_OFFSET
    return (t[:, 0] << (2 * _TILE_BITS)) | (t[:, 1] << _TILE_BITS) | t[:, 2]


def tile_index(codes: np.ndarray) -> np.ndarray:
    """Tile coordinates (N, 3) of tile codes (inverse of :func:`tile_codes` up to the tile size)."""
    c = np.asarray(codes, dtype=np.int64).reshape(-1)
    return np.stack([(c >> (2 * _TILE_BITS)) & _TILE_MASK, (c >> _TILE_BITS) & _TILE_MASK, c & _TILE_MASK],
                    axis=1) - _TILE_OFFSET


@dataclass
class PagedTile:
    """The blocks of one tile as stored on disk: block coordinates and their voxel attributes."""

    keys: np.ndarray  # (N, 3) int32 block coordinates
    values: list[np.ndarray]  # one (N, r, r, r, c) array per attribute, in the grid's attribute order


class BlockPager:
    """Which tiles are on disk, when each resident tile was last touched, and the tile files.

    Touch stamps are a frame counter, not wall time, so paging decisions are reproducible in lockstep.
    """

    def __init__(self, tile_blocks: int = 8, directory: str | Path | None = None) -> None:
        if isinstance(tile_blocks, bool) or not isinstance(tile_blocks, int) or tile_blocks <= 0:
            raise ValueError(f"tile_blocks must be a positive int, got {tile_blocks!r}")
        self.tile_blocks = tile_blocks
        self._parent = Path(directory) if directory else None
        self._dir: Path | None = None
        self._cleanup: weakref.finalize | None = None
        self._stamp: dict[int, int] = {}  # resident tile -> last touch
        self._paged: dict[int, int] = {}  # tile on disk -> blocks in its file
        self._layout: list[tuple[tuple[int, ...], str]] | None = None  # per attribute: block shape, dtype
        self.tiles_written = 0
        self.tiles_read = 0
        self.bytes_on_disk = 0

    # ------------------------------------------------------------------ bookkeeping
    @property
    def paged_tiles(self) -> int:
        return len(self._paged)

    @property
    def paged_blocks(self) -> int:
        return int(sum(self._paged.values()))

    def paged_codes(self) -> np.ndarray:
        """Sorted codes of the tiles on disk."""
        return np.sort(np.fromiter(self._paged.keys(), dtype=np.int64, count=len(self._paged)))

    def touch(self, codes: np.ndarray, stamp: int) -> None:
        """Mark resident tiles as used at ``stamp``."""
        for c in np.unique(np.asarray(codes, dtype=np.int64)).tolist():
            self._stamp[c] = stamp

    def on_disk(self, codes: np.ndarray) -> list[int]:
        """Those of ``codes`` whose tile is paged out."""
        if not self._paged:
            return []
        return [c for c in np.unique(np.asarray(codes, dtype=np.int64)).tolist() if c in self._paged]

    def all_tiles(self, resident_codes: np.ndarray) -> np.ndarray:
        """Sorted codes of every tile holding blocks, resident (given) or on disk."""
        return np.unique(np.concatenate([np.asarray(resident_codes, dtype=np.int64), self.paged_codes()]))

    def victims(self, resident_codes: np.ndarray, keep: np.ndarray, free_blocks: int) -> list[int]:
        """Least recently touched resident tiles, not in ``keep``, holding at least ``free_blocks`` blocks
        together (fewer if that is all there is). ``resident_codes``: the tile of every resident block."""
        tiles, counts = np.unique(np.asarray(resident_codes, dtype=np.int64), return_counts=True)
        movable = ~np.isin(tiles, np.asarray(keep, dtype=np.int64))
        tiles, counts = tiles[movable], counts[movable]
        if len(tiles) == 0 or free_blocks <= 0:
            return []
        stamps = np.array([self._stamp.get(c, -1) for c in tiles.tolist()], dtype=np.int64)
        order = np.lexsort((tiles, stamps))  # oldest first, ties by code (deterministic)
        n = int(np.searchsorted(np.cumsum(counts[order]), free_blocks)) + 1
        return tiles[order[:n]].tolist()

    # ------------------------------------------------------------------ files
    def _path(self, code: int) -> Path:
        if self._dir is None:
            if self._parent is not None:
                self._parent.mkdir(parents=True, exist_ok=True)
            sweep_orphans(self._parent)
            self._dir = Path(tempfile.mkdtemp(prefix=f"{_PREFIX}{os.getpid()}-", dir=self._parent))
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(self._dir), True)
        return self._dir / f"{code:016x}.tile"

    def write(self, code: int, tile: PagedTile) -> None:
        """Store a tile's blocks (replacing an older file of it) and mark it paged out.

        A tile file is the raw arrays back to back (keys, then each attribute): the block count follows
        from the file size and the layout, which every tile of a map shares (checked)."""
        layout = [(v.shape[1:], v.dtype.str) for v in tile.values]
        if self._layout is None:
            self._layout = layout
        elif layout != self._layout:
            raise ValueError(f"tile layout {layout} differs from the map's {self._layout}")
        path = self._path(code)
        with open(path, "wb") as fh:
            np.ascontiguousarray(tile.keys, dtype=np.int32).tofile(fh)
            for v in tile.values:
                np.ascontiguousarray(v).tofile(fh)
        n = int(len(tile.keys))
        self.bytes_on_disk += n * self._block_bytes()
        self._paged[code] = n
        self._stamp.pop(code, None)
        self.tiles_written += 1

    def _block_bytes(self) -> int:
        assert self._layout is not None
        return 12 + sum(int(np.prod(shape)) * np.dtype(dt).itemsize for shape, dt in self._layout)

    def blocks_in(self, codes: list[int]) -> int:
        """Blocks held by these paged tiles together."""
        return int(sum(self._paged[c] for c in codes))

    def read(self, code: int, take: bool = True) -> PagedTile:
        """A paged tile's blocks; with ``take`` the tile becomes resident again (its file stays until the
        tile is written again or the pager closes: rewriting it costs less than removing it)."""
        assert self._layout is not None
        n = self._paged[code]
        with open(self._path(code), "rb") as fh:
            keys = np.fromfile(fh, dtype=np.int32, count=3 * n).reshape(n, 3)
            values = [np.fromfile(fh, dtype=np.dtype(dt), count=n * int(np.prod(shape))).reshape(n, *shape)
                      for shape, dt in self._layout]
        if take:
            self.bytes_on_disk -= n * self._block_bytes()
            del self._paged[code]
            self.tiles_read += 1
        return PagedTile(keys=keys, values=values)

    def close(self) -> None:
        """Remove the page files now (they are removed at garbage collection otherwise)."""
        if self._cleanup is not None:
            self._cleanup()
        self._paged.clear()
        self._stamp.clear()
        self.bytes_on_disk = 0

    def stats(self) -> dict[str, int]:
        return {"paged_tiles": self.paged_tiles, "paged_blocks": self.paged_blocks,
                "tiles_written": self.tiles_written, "tiles_read": self.tiles_read,
                "bytes_on_disk": int(self.bytes_on_disk)}
