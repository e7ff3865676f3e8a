"""Plane geometry of the truck's picture (truck_env.render): rotations into the side and rear
views, rectangles and the jet's arrow, in metres of the drawing."""

from __future__ import annotations

import math

import numpy as np


def rotate_in_view(u: np.ndarray, v: np.ndarray, angle_rad: float,
            sign: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate body-frame in-plane coordinates (u horizontal, v = z) into the view.

    Side view: u = x, pitch about +y gives u' = c·x + s·z, z' = −s·x + c·z (``sign=+1``: the
    nose, x > 0, goes down for θ > 0). Rear view: u = y, roll about +x gives y' = c·y − s·z,
    z' = s·y + c·z (``sign=−1``: the left side, y > 0, goes up for φ > 0).
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return c * u + sign * s * v, -sign * s * u + c * v


def box(u0: float, u1: float, z0: float, z1: float) -> np.ndarray:
    """Corners (4, 2) of an axis-aligned rectangle [m]."""
    return np.array([(u0, z0), (u1, z0), (u1, z1), (u0, z1)])


def arrow_polygon(x0: float, z0: float, dx: float, dz: float,
                   width_m: float) -> np.ndarray:
    """Closed arrow outline (7, 2) from (x0, z0) to (x0+dx, z0+dz) [m]."""
    length = math.hypot(dx, dz)
    ex, ez = dx / length, dz / length
    nx, nz = -ez, ex
    head = min(0.35 * length, 5.0 * width_m)
    hw, sw = 1.8 * width_m, 0.5 * width_m
    bx, bz = x0 + dx - head * ex, z0 + dz - head * ez
    return np.array([
        (x0 + sw * nx, z0 + sw * nz), (bx + sw * nx, bz + sw * nz), (bx + hw * nx, bz + hw * nz),
        (x0 + dx, z0 + dz), (bx - hw * nx, bz - hw * nz), (bx - sw * nx, bz - sw * nz),
        (x0 - sw * nx, z0 - sw * nz),
    ])
