"""The compiled inner loop of :class:`emds_lab.sim.clone_field.FieldMeasurement`.

One numba function (compiled on first use, cached on disk next to this
module): for every particle and tactile link, a branch-and-bound search for
the link sample closest to the object, over the hierarchy links -> coarse
patches -> fine patches -> samples. A patch is skipped when a lower bound of
its samples' distance (the field's nearest node minus half a cell diagonal,
minus the patch radius; the field is 1-Lipschitz) is beyond the link's
reach, or not below the best sample found so far; the search of a link
stops once a sample is at or below the link's ``saturate`` depth. Samples
are scored by trilinear interpolation of the field.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FAR = 1.0  # distance (m) reported outside the grid: beyond every query distance


@njit(cache=True, inline="always")
def _nearest(grid, gx, gy, gz, pad):
    nx, ny, nz = grid.shape
    ix, iy, iz = int(np.rint(gx)), int(np.rint(gy)), int(np.rint(gz))
    if ix < 0 or iy < 0 or iz < 0 or ix >= nx or iy >= ny or iz >= nz:
        return pad
    return grid[ix, iy, iz]


@njit(cache=True, inline="always")
def _trilinear(grid, gx, gy, gz):
    nx, ny, nz = grid.shape
    if gx < 0.0 or gy < 0.0 or gz < 0.0 or gx > nx - 1 or gy > ny - 1 or gz > nz - 1:
        return FAR
    ix, iy, iz = min(int(gx), nx - 2), min(int(gy), ny - 2), min(int(gz), nz - 2)
    fx, fy, fz = gx - ix, gy - iy, gz - iz
    c00 = grid[ix, iy, iz] * (1 - fz) + grid[ix, iy, iz + 1] * fz
    c01 = grid[ix, iy + 1, iz] * (1 - fz) + grid[ix, iy + 1, iz + 1] * fz
    c10 = grid[ix + 1, iy, iz] * (1 - fz) + grid[ix + 1, iy, iz + 1] * fz
    c11 = grid[ix + 1, iy + 1, iz] * (1 - fz) + grid[ix + 1, iy + 1, iz + 1] * fz
    return (c00 * (1 - fy) + c01 * fy) * (1 - fx) + (c10 * (1 - fy) + c11 * fy) * fx


@njit(cache=True, inline="always")
def _grid_coords(points, k, tx, ty, tz, c, s, origin, inv_h):
    """Row k of the world points (m, 3) in the object's grid, for an object at (tx, ty, tz)
    turned by the yaw whose cosine and sine are c and s (grid cells)."""
    dx, dy = points[k, 0] - tx, points[k, 1] - ty
    return ((c * dx + s * dy - origin[0]) * inv_h, (c * dy - s * dx - origin[1]) * inv_h,
            (points[k, 2] - tz - origin[2]) * inv_h)


@njit(cache=True)
def closest_samples(poses, sample_world, fine_start, fine_world, fine_radius, coarse_start,
                    coarse_world, coarse_radius, link_coarse_start, grid, origin, spacing, pad,
                    reach, saturate, distance, best_sample):
    """Fill ``distance`` (n, L) and ``best_sample`` (n, L) for poses (n, 4) = (x, y, yaw, z).

    ``distance`` is the trilinear field value at the closest sample (``inf``
    and ``best_sample = -1`` where nothing lies within ``reach``).
    """
    n_links = len(reach)
    half_cell = 0.5 * np.sqrt(3.0) * spacing
    inv_h = 1.0 / spacing
    for i in range(poses.shape[0]):
        c, s = np.cos(poses[i, 2]), np.sin(poses[i, 2])
        tx, ty, tz = poses[i, 0], poses[i, 1], poses[i, 3]
        for link in range(n_links):
            best = reach[link] + 1e-12
            best_j = -1
            for cp in range(link_coarse_start[link], link_coarse_start[link + 1]):
                gx, gy, gz = _grid_coords(coarse_world, cp, tx, ty, tz, c, s, origin, inv_h)
                if _nearest(grid, gx, gy, gz, pad) - half_cell - coarse_radius[cp] >= best:
                    continue
                for fp in range(coarse_start[cp], coarse_start[cp + 1]):
                    gx, gy, gz = _grid_coords(fine_world, fp, tx, ty, tz, c, s, origin, inv_h)
                    if _nearest(grid, gx, gy, gz, pad) - half_cell - fine_radius[fp] >= best:
                        continue
                    for j in range(fine_start[fp], fine_start[fp + 1]):
                        gx, gy, gz = _grid_coords(sample_world, j, tx, ty, tz, c, s, origin, inv_h)
                        d = _trilinear(grid, gx, gy, gz)
                        if d < best:
                            best, best_j = d, j
                    if best <= saturate[link]:
                        break
                if best <= saturate[link]:
                    break
            if best_j >= 0:
                distance[i, link] = best
                best_sample[i, link] = best_j
            else:
                distance[i, link] = np.inf
                best_sample[i, link] = -1
