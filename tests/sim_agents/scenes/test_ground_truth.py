from __future__ import annotations

import numpy as np
import pytest

from sim_agents.scenes import GroundTruthGrid, Scene, free_space_grid


def test_grid_conventions(two_rooms: Scene) -> None:
    grid = two_rooms.ground_truth()
    assert isinstance(grid, GroundTruthGrid)
    assert grid.free.shape == (100, 160)  # [iy, ix] over 5 m x 8 m at 5 cm
    np.testing.assert_allclose(grid.origin, [0.0, 0.0])
    ij = grid.world_to_cell(np.array([[0.07, 0.12], [7.99, 4.99]]))
    np.testing.assert_array_equal(ij, [[2, 1], [99, 159]])
    np.testing.assert_allclose(grid.cell_to_world(np.array([[2, 1]])), [[0.075, 0.125]])
    rng = np.random.default_rng(0)
    cells = np.column_stack([rng.integers(0, 100, 50), rng.integers(0, 160, 50)])
    np.testing.assert_array_equal(grid.world_to_cell(grid.cell_to_world(cells)), cells)


def test_free_and_occupied_cells(two_rooms: Scene) -> None:
    grid = two_rooms.ground_truth()

    def cell(x: float, y: float) -> tuple[int, int]:
        iy, ix = grid.world_to_cell(np.array([[x, y]]))[0]
        return int(iy), int(ix)

    assert grid.free[cell(1.0, 1.0)] and not grid.occupied[cell(1.0, 1.0)]
    assert not grid.free[cell(4.0, 1.0)] and grid.occupied[cell(4.0, 1.0)]  # inside the middle wall
    assert not grid.free[cell(0.1, 2.5)] and grid.occupied[cell(0.1, 2.5)]  # inside the exterior wall
    assert not grid.free[cell(2.0, 2.5)] and grid.occupied[cell(2.0, 2.5)]  # under the table top
    assert grid.free[cell(4.0, 2.5)]  # doorway floor
    assert not grid.free[cell(6.0, 0.42)]  # shelf
    assert grid.free_area_m2() == pytest.approx(two_rooms.floor_area_m2() - 0.96 - 0.2 - 0.4, abs=1.0)


def test_collision_and_reachability(two_rooms: Scene) -> None:
    grid = two_rooms.ground_truth()
    xy = np.array([[4.0, 2.5], [4.0, 1.0], [0.35, 2.5], [0.6, 2.5], [6.0, 3.0], [2.0, 2.5], [-1.0, 0.0]])
    np.testing.assert_array_equal(grid.is_collision_free(xy), [True, False, False, True, True, False, False])
    assert grid.is_reachable(np.array([[6.0, 3.0], [1.0, 4.0]])).all()
    assert 0 < grid.reachable_area_m2() < grid.free_area_m2()
    assert grid.is_collision_free(two_rooms.start_poses[:, :2]).all()


def test_custom_robot_size_and_resolution(two_rooms: Scene) -> None:
    fat = free_space_grid(two_rooms, resolution=0.1, robot_radius=0.56)
    assert fat.free.shape == (50, 80)
    assert not fat.is_reachable(np.array([[6.0, 3.0]]))[0]  # 1.0 m door too narrow for a 1.12 m robot
    tall = free_space_grid(two_rooms, robot_height=0.5)
    assert tall.free[tall.world_to_cell(np.array([[2.0, 2.5]]))[0][0], tall.world_to_cell(np.array([[2.0, 2.5]]))[0][1]]
    assert two_rooms.ground_truth() is two_rooms.ground_truth()
