"""A cheap top-down picture of the warehouse (``render_mode="rgb_array"``): numpy rasterization of the
walls, the goal, the pallet and the robots from their poses, no OpenGL."""

from __future__ import annotations

import numpy as np

from paper_repro import rules

PIXELS_PER_M = 40  # the 7.5 m x 6 m arena as 300 x 240 pixels
WALL_PX = 4
COLORS = {
    "floor": (245, 245, 240),
    "wall": (60, 60, 60),
    "goal": (150, 215, 150),
    "pallet": (160, 110, 60),
    "robots": ((40, 110, 200), (220, 120, 30), (150, 70, 200), (20, 160, 160)),
}


def _inside(px: np.ndarray, py: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Pixels whose centres lie inside the convex polygon ``corners (4, 2)`` (counter-clockwise)."""
    inside = np.ones(px.shape, dtype=bool)
    for (x0, y0), (x1, y1) in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        inside &= (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0) >= 0
    return inside


def top_down(robot_poses: np.ndarray, pallet_pose: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` uint8 image of one env, north up: robots ``(R, 3)`` and pallet ``(3,)`` poses."""
    (x_min, x_max), (y_min, y_max) = rules.ARENA_X, rules.ARENA_Y
    width = round((x_max - x_min) * PIXELS_PER_M) + 2 * WALL_PX
    height = round((y_max - y_min) * PIXELS_PER_M) + 2 * WALL_PX
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[...] = COLORS["wall"]
    image[WALL_PX:-WALL_PX, WALL_PX:-WALL_PX] = COLORS["floor"]
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    px = x_min + (cols - WALL_PX) / PIXELS_PER_M  # metres at each pixel centre
    py = y_max - (rows - WALL_PX) / PIXELS_PER_M
    image[np.hypot(px - rules.GOAL[0], py - rules.GOAL[1]) < rules.D_SUCCESS] = COLORS["goal"]
    image[_inside(px, py, rules.pallet_corners(np.asarray(pallet_pose)))] = COLORS["pallet"]
    for k, corners in enumerate(rules.robot_corners(np.asarray(robot_poses))):
        image[_inside(px, py, corners)] = COLORS["robots"][k % len(COLORS["robots"])]
    return image
