"""TSDF block paging: a map bounded in memory fuses and meshes exactly what an unbounded one does."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from center.mapping import TSDFMap, TSDFParams
from center.mapping.tsdf_pages import BlockPager, PagedTile, sweep_orphans, tile_codes, tile_index
from sim_agents.params import HEAD_CAMERA
from sim_agents.scenes import two_room_scene
from sim_agents.sensors import render_depth

from .views import head_view as _look

SPEC = HEAD_CAMERA



@pytest.fixture(scope="module")
def renders():
    scene = two_room_scene(samples_per_object=200)
    # the left room, the right room, then back to the left room (its tiles must come back from disk)
    poses = [_look(0.8, 4.2, (2.0, 2.5, 0.5)), _look(3.4, 2.5, (2.0, 2.0, 0.5)), _look(6.0, 2.6, (6.0, 0.4, 0.8)),
             _look(5.0, 2.0, (6.0, 0.4, 0.8)), _look(0.7, 2.3, (2.0, 1.5, 0.4)), _look(3.2, 0.8, (2.0, 2.5, 0.4))]
    rc = scene.raycasting_scene()
    return [render_depth(rc, scene.triangle_instance, SPEC, t) for t in poses]


def _fuse(renders, params: TSDFParams, page_dir: Path | None = None) -> TSDFMap:
    tsdf = TSDFMap(params, page_dir=page_dir)
    for r in renders:
        tsdf.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0)
    return tsdf


@pytest.fixture(scope="module")
def unbounded(renders):
    return _fuse(renders, TSDFParams(block_count=4000))


def _all_blocks(tsdf: TSDFMap) -> dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]]:
    """Every block of a map, resident or on disk, keyed by block coordinates (test-only inspection)."""
    h = tsdf._grid.hashmap()
    import open3d as o3d

    act = h.active_buf_indices()
    out = {}
    keys = h.key_tensor()[act].numpy()
    vals = [h.value_tensor(i)[act].numpy() for i in range(2)]
    for j, k in enumerate(keys.tolist()):
        out[tuple(k)] = (vals[0][j], vals[1][j])
    if tsdf._pager is not None:
        for code in tsdf._pager.paged_codes().tolist():
            tile = tsdf._pager.read(code, take=False)
            for j, k in enumerate(tile.keys.tolist()):
                assert tuple(k) not in out, "a block is both resident and paged"
                out[tuple(k)] = (tile.values[0][j], tile.values[1][j])
    del o3d
    return out


def test_bounded_map_holds_the_same_voxels(renders, unbounded, tmp_path) -> None:
    total = unbounded.block_count
    bound = total // 3
    paged = _fuse(renders, TSDFParams(block_count=4000, resident_blocks=bound), tmp_path)
    stats = paged.paging
    assert stats["tiles_written"] > 0 and stats["tiles_read"] > 0, stats  # paged out and read back
    assert paged.resident_block_count <= bound + 3000  # a frame's own blocks may exceed the bound briefly
    assert paged.block_count == total
    a, b = _all_blocks(unbounded), _all_blocks(paged)
    assert a.keys() == b.keys()
    for k, (tsdf_a, w_a) in a.items():
        np.testing.assert_array_equal(w_a, b[k][1])
        np.testing.assert_array_equal(tsdf_a[w_a > 0], b[k][0][w_a > 0])
    assert any(tmp_path.iterdir())  # the pages live under the given directory
    paged.close()
    assert not any(p.suffix == ".tile" for p in tmp_path.rglob("*"))


def test_bounded_map_gives_the_same_mesh_and_points(renders, unbounded) -> None:
    paged = _fuse(renders, TSDFParams(block_count=4000, resident_blocks=unbounded.block_count // 3))
    assert paged.paging["paged_tiles"] > 0
    m_a, m_b = unbounded.extract_mesh(), paged.extract_mesh()
    tri_a = np.sort(np.asarray(m_a.vertices)[np.asarray(m_a.triangles)].mean(axis=1), axis=0)
    tri_b = np.sort(np.asarray(m_b.vertices)[np.asarray(m_b.triangles)].mean(axis=1), axis=0)
    assert len(tri_a) == len(tri_b) > 10_000
    np.testing.assert_allclose(tri_a, tri_b, atol=1e-9)
    # the slabs' seam vertices were merged: the same vertices as the unbounded mesh uses, as many of them
    used_a = np.unique(np.asarray(m_a.triangles))
    np.testing.assert_array_equal(np.unique(np.asarray(m_b.vertices), axis=0),
                                  np.unique(np.asarray(m_a.vertices)[used_a], axis=0))
    assert len(m_b.vertices) == len(used_a) and m_b.has_vertex_normals()
    p_a, p_b = unbounded.extract_points(), paged.extract_points()
    np.testing.assert_allclose(np.sort(p_a, axis=0), np.sort(p_b, axis=0), atol=1e-9)


def test_no_paging_below_the_bound(renders, unbounded) -> None:
    roomy = _fuse(renders, TSDFParams(block_count=4000, resident_blocks=10 * unbounded.block_count))
    assert roomy.paging["tiles_written"] == 0 and roomy.block_count == unbounded.block_count
    assert TSDFMap(TSDFParams()).paging == {}


def test_reused_slots_start_empty(renders, unbounded) -> None:
    """Open3D hands a freed slot to the next new block with its old values; paging must zero them, or a new
    block would start with another block's weights (the weights of an unbounded map are the reference)."""
    paged = _fuse(renders, TSDFParams(block_count=4000, resident_blocks=unbounded.block_count // 4))
    ref = _all_blocks(unbounded)
    for k, (_, w) in _all_blocks(paged).items():
        assert w.max() == ref[k][1].max()


def test_tile_codes_round_trip() -> None:
    blocks = np.array([[0, 0, 0], [7, 7, 7], [8, 0, 0], [-1, -9, 3], [-8, -8, -8]])
    codes = tile_codes(blocks, 8)
    assert codes[0] == codes[1] != codes[2]
    np.testing.assert_array_equal(tile_index(codes), np.floor_divide(blocks, 8))


def test_pager_picks_the_oldest_tiles(tmp_path) -> None:
    pager = BlockPager(8, tmp_path)
    codes = tile_codes(np.array([[0, 0, 0]] * 5 + [[8, 0, 0]] * 3 + [[16, 0, 0]] * 2), 8)
    pager.touch(codes[:5], 3)
    pager.touch(codes[5:8], 1)
    pager.touch(codes[8:], 2)
    assert pager.victims(codes, keep=np.array([], np.int64), free_blocks=3) == [int(codes[5])]
    assert pager.victims(codes, keep=codes[5:6], free_blocks=3) == [int(codes[8]), int(codes[0])]
    tile = PagedTile(np.zeros((2, 3), np.int32), [np.ones((2, 8, 8, 8, 1), np.float32)])
    pager.write(int(codes[0]), tile)
    assert pager.on_disk(codes) == [int(codes[0])] and pager.paged_blocks == 2
    back = pager.read(int(codes[0]))
    np.testing.assert_array_equal(back.values[0], tile.values[0])
    assert pager.paged_tiles == 0 and pager.bytes_on_disk == 0
    with pytest.raises(ValueError):
        BlockPager(0)


def test_pages_of_a_killed_center_are_swept_by_the_next_one(tmp_path) -> None:
    """A SIGKILLed center cannot remove its pages: the next map to page into the same place does, and
    leaves a live process's pages (and anything not named like pages) alone."""
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    dead = tmp_path / f"tsdf-pages-{int(gone.stdout)}-abc"
    dead.mkdir()
    (dead / "0000000000000001.tile").write_bytes(b"x" * 64)
    alive = tmp_path / f"tsdf-pages-{os.getppid()}-def"
    alive.mkdir()
    other = tmp_path / "tsdf-pages-notapid-x"
    other.mkdir()
    pager = BlockPager(8, tmp_path)
    tile = PagedTile(np.zeros((1, 3), np.int32), [np.ones((1, 8, 8, 8, 1), np.float32)])
    pager.write(1, tile)
    assert not dead.exists() and alive.exists() and other.exists()
    mine = [p for p in tmp_path.iterdir() if p.name.startswith(f"tsdf-pages-{os.getpid()}-")]
    assert len(mine) == 1 and any(mine[0].iterdir())
    assert sweep_orphans(tmp_path) == []  # nothing left to sweep; our own pages stay


def test_params_refuse_bad_bounds() -> None:
    for bad in ({"resident_blocks": -1}, {"resident_blocks": 1.5}, {"tile_blocks": 0}, {"page_low_water": 0.0},
                {"page_low_water": True}):
        with pytest.raises(ValueError):
            TSDFParams(**bad)
