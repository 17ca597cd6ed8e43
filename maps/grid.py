"""Occupancy grid, distance transform and batched ray casting, shared by the sonar model, the
camera renderer and the particle filter.

Ray casting marches each ray through the distance field ("sphere tracing"): every step advances by
the distance to the nearest wall, so a ray crosses open space in a few steps. It is vectorised over
all rays at once; hits are accurate to about one cell.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from ..common.lazy_jit import lazy_njit
from ..common.thread_choice import ThreadChoice
from .distance import exact_distance
from .model import ArenaMap

DEFAULT_RESOLUTION_M = 0.02
SPHERE_STEPS = 30  # sphere-tracing steps before the dense march takes over
PARALLEL_MIN_RAYS = 2048  # fewer rays are cast on one thread
_CAST_THREADS = ThreadChoice(os.cpu_count() or 1)  # each ray is cast alone: any count gives the same


@dataclass
class OccupancyGrid:
    """Cells of `resolution` metres; row i, column j covers y in [y0 + i r, ...), x in [x0 + j r, ...).

    `occupied` is True on walls and outside the world rectangle (a one-cell border is added).
    `distance` holds, for every cell, metres to the nearest occupied cell."""

    occupied: np.ndarray
    distance: np.ndarray
    x0: float
    y0: float
    resolution: float

    @classmethod
    def from_polygons(cls, bounds, polygons, resolution: float = DEFAULT_RESOLUTION_M) -> OccupancyGrid:
        x0, y0 = bounds.xmin - resolution, bounds.ymin - resolution
        cols = int(np.ceil(bounds.width / resolution)) + 2
        rows = int(np.ceil(bounds.height / resolution)) + 2
        import cv2  # here, not at the top: commands that only read a mission (validate, render) skip it

        occ = np.zeros((rows, cols), np.uint8)
        for poly in polygons:
            pts = np.array([[(x - x0) / resolution, (y - y0) / resolution] for x, y in poly])
            cv2.fillPoly(occ, [np.round(pts * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
            cv2.polylines(occ, [np.round(pts * 16).astype(np.int32)], True, 1, lineType=cv2.LINE_4, shift=4)
        occ[0, :] = occ[-1, :] = 1
        occ[:, 0] = occ[:, -1] = 1
        free = (occ == 0).astype(np.uint8)
        dist = exact_distance(free) * resolution
        return cls(occ.astype(bool), dist, x0, y0, resolution)

    def __post_init__(self) -> None:
        # How far a ray may safely advance from each cell: the clearance less half a cell, at least
        # half a cell; 0 inside walls, which is how a ray knows it has hit.
        half = np.float32(self.resolution * 0.5)
        step = np.maximum(self.distance - half, half).astype(np.float32)
        step[self.distance < half] = 0.0
        self._step = step.ravel()
        self._step2d = np.ascontiguousarray(step / np.float32(self.resolution))  # in cells, for the kernel

    @functools.cached_property
    def step_cells(self) -> np.ndarray:
        """The ray step field in cells as float64, for the range model's kernel (made on first use)."""
        return self._step2d.astype(np.float64)

    @classmethod
    def from_map(cls, arena: ArenaMap, include_hidden: bool, resolution: float = DEFAULT_RESOLUTION_M):
        """The world's grid (`include_hidden=True`, simulation truth) or the prior map's."""
        return cls.from_polygons(arena.bounds, arena.walls(include_hidden), resolution)

    def with_polygons(self, polygons) -> OccupancyGrid:
        """A copy with more walls drawn in (the robot's own mapped segments)."""
        import cv2

        occ = self.occupied.astype(np.uint8)
        r = self.resolution
        for poly in polygons:
            pts = np.array([[(x - self.x0) / r, (y - self.y0) / r] for x, y in poly])
            cv2.fillPoly(occ, [np.round(pts * 16).astype(np.int32)], 1, shift=4)
            cv2.polylines(occ, [np.round(pts * 16).astype(np.int32)], True, 1, lineType=cv2.LINE_4, shift=4)
        free = (occ == 0).astype(np.uint8)
        dist = exact_distance(free) * r
        return OccupancyGrid(occ.astype(bool), dist, self.x0, self.y0, r)

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def to_cell(self, x, y):
        """(row, col) indices of points, clipped to the grid."""
        rows, cols = self.occupied.shape
        # minimum/maximum, not clip: the same integers, without clip's per-call overhead on small arrays
        j = np.minimum(np.maximum(((np.asarray(x) - self.x0) / self.resolution).astype(np.int64), 0), cols - 1)
        i = np.minimum(np.maximum(((np.asarray(y) - self.y0) / self.resolution).astype(np.int64), 0), rows - 1)
        return i, j

    def cell_centre(self, i, j):
        return self.x0 + (np.asarray(j) + 0.5) * self.resolution, self.y0 + (np.asarray(i) + 0.5) * self.resolution

    def clearance(self, x, y) -> np.ndarray:
        """Metres from each point to the nearest wall (0 inside walls)."""
        i, j = self.to_cell(x, y)
        return self.distance[i, j]

    def is_free(self, x, y, margin: float = 0.0) -> np.ndarray:
        return self.clearance(x, y) > margin

    def cast(self, x, y, angle, max_range) -> np.ndarray:
        """Distances from points (x, y) along headings `angle` to the first wall, at most `max_range`
        (a number, or one per ray: a ray stops there).

        All arguments broadcast; the result has their common shape (float32). Compiled with numba
        when it is installed (the default); the vectorised numpy version below otherwise."""
        kernel = _cast_kernel()
        if kernel is not None:
            shape = np.broadcast_shapes(np.shape(x), np.shape(y), np.shape(angle), np.shape(max_range))
            x, y, angle, limits = (_filled(shape, a) for a in (x, y, angle, max_range))
            out = np.empty(x.size, np.float32)
            kernel = kernel if x.size >= PARALLEL_MIN_RAYS else _cast_rays_serial  # the same rays either way
            kernel(
                x.ravel(),
                y.ravel(),
                angle.ravel(),
                self._step2d,
                np.float32(self.x0),
                np.float32(self.y0),
                np.float32(1.0 / self.resolution),
                limits.ravel(),
                out,
            )
            return out.reshape(x.shape)
        return self.cast_numpy(x, y, angle, max_range)

    def cast_numpy(self, x, y, angle, max_range) -> np.ndarray:
        """The same cast in plain numpy (vectorised sphere tracing plus a dense march)."""
        x, y, angle, reach = np.broadcast_arrays(
            np.asarray(x, np.float32),
            np.asarray(y, np.float32),
            np.asarray(angle, np.float32),
            np.asarray(max_range, np.float32),
        )
        shape = x.shape
        rows, cols = self.occupied.shape
        inv = np.float32(1.0 / self.resolution)
        # positions in cell units, so that a cell index is just the integer part
        px = ((x.ravel() - np.float32(self.x0)) * inv).astype(np.float32)
        py = ((y.ravel() - np.float32(self.y0)) * inv).astype(np.float32)
        dx = np.cos(angle.ravel()).astype(np.float32)
        dy = np.sin(angle.ravel()).astype(np.float32)
        t = np.zeros(px.shape, np.float32)
        limits = (reach.ravel() * inv).astype(np.float32)
        step_field = self._step * inv
        active = np.arange(px.size)
        ax, ay, adx, ady, at, limit = px, py, dx, dy, t.copy(), limits
        for iteration in range(SPHERE_STEPS):
            j = (ax + at * adx).astype(np.int32)
            i = (ay + at * ady).astype(np.int32)
            np.clip(j, 0, cols - 1, out=j)
            np.clip(i, 0, rows - 1, out=i)
            step = step_field[i * cols + j]
            at += step
            if iteration % 3 == 2:  # drop finished rays now and then: compaction costs too
                going = (step > 0) & (at < limit)
                if not going.all():
                    t[active[~going]] = at[~going]
                    active, ax, ay, adx, ady, at, limit = (a[going] for a in (active, ax, ay, adx, ady, at, limit))
                    if active.size == 0:
                        break
        if active.size:
            # The few rays still going graze along walls, where sphere steps are tiny: finish them
            # with one dense march of half-cell samples, all of them at once.
            samples = np.arange(0, float(limit.max()) + 1, 0.5, dtype=np.float32)
            occupied = self.occupied.ravel()
            for chunk in range(0, active.size, 256):
                sl = slice(chunk, chunk + 256)
                tt = at[sl, None] + samples[None, :]
                j = np.clip((ax[sl, None] + tt * adx[sl, None]).astype(np.int32), 0, cols - 1)
                i = np.clip((ay[sl, None] + tt * ady[sl, None]).astype(np.int32), 0, rows - 1)
                hit = occupied[i * cols + j] | (tt >= limit[sl, None])
                first = hit.argmax(axis=1)
                t[active[sl]] = tt[np.arange(tt.shape[0]), first]
        return np.minimum(t * np.float32(self.resolution), reach.ravel()).reshape(shape)


def _filled(shape: tuple[int, ...], value) -> np.ndarray:
    """A new C-ordered float32 array of `shape` holding `value` broadcast (a plain, writable copy)."""
    out = np.empty(shape, np.float32)
    out[...] = value
    return out


def compiled_kernels() -> bool:
    """Whether numba is here to compile the kernels (it is a dependency; without it numpy runs)."""
    return _cast_kernel() is not None


@lazy_njit(cache=True, nogil=True)
def march(qx, qy, dx, dy, step, limit, stop):  # pragma: no cover - compiled
    """Sphere tracing in cells from (qx, qy) along the unit (dx, dy) through `step` (cells a ray may
    advance from each cell, 0 in walls): the distance to the first wall, at most `limit`, and whether
    one was met; (inf, False) once past `stop` without one."""
    rows, cols = step.shape
    t = 0.0
    while t < limit:
        if t >= stop:
            return np.inf, False
        j = int(qx + t * dx)
        i = int(qy + t * dy)
        j = 0 if j < 0 else cols - 1 if j >= cols else j
        i = 0 if i < 0 else rows - 1 if i >= rows else i
        s = step[i, j]
        if s == 0.0:
            break
        t += s
    return min(t, limit), True


@lazy_njit(cache=True, nogil=True)
def cast_ray(px, py, angle, step, x0, y0, inv, limit_m, stop_m):  # pragma: no cover - compiled
    """One ray by sphere tracing (float32 in, float32 out) and whether it met a wall short of its
    limit; given up, as (inf, False), once past `stop_m` without meeting one."""
    stop = np.float64(stop_m) * np.float64(inv)  # exact: the product of two float32
    t, met = march((px - x0) * inv, (py - y0) * inv, np.cos(angle), np.sin(angle), step, limit_m * inv, stop)
    if not met:
        return np.float32(np.inf), False
    return np.float32(t / inv), True


@lazy_njit(cache=True, nogil=True, parallel=True)
def _cast_rays(xs, ys, angles, step, x0, y0, inv, max_ranges, out):  # pragma: no cover - compiled
    """Every ray of `cast`, in parallel."""
    for k in numba.prange(xs.size):  # noqa: F821 - numba is put in scope when it compiles
        out[k], _ = cast_ray(xs[k], ys[k], angles[k], step, x0, y0, inv, max_ranges[k], np.float32(np.inf))


@lazy_njit(cache=True, nogil=True)
def _cast_rays_serial(xs, ys, angles, step, x0, y0, inv, max_ranges, out):  # pragma: no cover - compiled
    """Every ray of `cast`, one after another: for the few rays of a sensor, where waking threads costs more."""
    for k in range(xs.size):
        out[k], _ = cast_ray(xs[k], ys[k], angles[k], step, x0, y0, inv, max_ranges[k], np.float32(np.inf))


def _cast_parallel(*args) -> None:
    _CAST_THREADS.run(_cast_rays, *args)


@functools.cache
def _cast_kernel():
    """The compiled caster (the same steps as `cast_numpy`, one ray at a time), or None without numba."""
    try:
        import numba  # noqa: F401 - only to know it is there
    except ImportError:  # numba is a dependency; this keeps the grid usable without it
        return None
    return _cast_parallel
