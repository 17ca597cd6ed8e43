"""Exact ray casting against the walls' edges, for small batches (the simulator's sensors and
camera): rays x segments in one vectorised solve. Large batches (the particle filter) use the
occupancy grid's `cast`, which costs less per ray once there are thousands of them."""

from __future__ import annotations

import functools

import numpy as np

from .model import ArenaMap


class SegmentSet:
    def __init__(self, starts: np.ndarray, ends: np.ndarray):
        self.p = starts.astype(np.float64)
        self.e = (ends - starts).astype(np.float64)
        self._px, self._py = np.ascontiguousarray(self.p[:, 0]), np.ascontiguousarray(self.p[:, 1])
        self._ex, self._ey = np.ascontiguousarray(self.e[:, 0]), np.ascontiguousarray(self.e[:, 1])

    @classmethod
    def from_map(cls, arena: ArenaMap, include_hidden: bool) -> SegmentSet:
        b = arena.bounds
        rings = [[(b.xmin, b.ymin), (b.xmax, b.ymin), (b.xmax, b.ymax), (b.xmin, b.ymax)]]
        rings += arena.walls(include_hidden)
        starts, ends = [], []
        for ring in rings:
            for a, c in zip(ring, ring[1:] + ring[:1], strict=True):
                starts.append(a)
                ends.append(c)
        return cls(np.array(starts), np.array(ends))

    def cast(self, x, y, angle, max_range: float) -> np.ndarray:
        """Distance along each ray to the nearest wall edge, at most `max_range`; inputs broadcast.
        Compiled with numba (the vectorised numpy solve below when numba is missing)."""
        kernel = _segment_cast()
        if np.ndim(x) == 0 and np.ndim(y) == 0:  # one origin (the camera's fan): no broadcast needed
            angle = np.asarray(angle, float)
            x, y = np.full(angle.shape, float(x)), np.full(angle.shape, float(y))
        else:
            x, y, angle = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(angle, float))
        if kernel is not None:
            out = np.empty(x.size)
            kernel(
                np.ascontiguousarray(x).ravel(),
                np.ascontiguousarray(y).ravel(),
                np.ascontiguousarray(angle).ravel(),
                self._px,
                self._py,
                self._ex,
                self._ey,
                float(max_range),
                out,
            )
            return out.reshape(x.shape)
        shape = x.shape
        ox, oy = x.reshape(-1, 1), y.reshape(-1, 1)
        dx, dy = np.cos(angle).reshape(-1, 1), np.sin(angle).reshape(-1, 1)
        px, py = self.p[:, 0][None, :], self.p[:, 1][None, :]
        ex, ey = self.e[:, 0][None, :], self.e[:, 1][None, :]
        denom = dx * ey - dy * ex
        qx, qy = px - ox, py - oy
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qx * ey - qy * ex) / denom
            u = (qx * dy - qy * dx) / denom
        valid = (np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        t = np.where(valid, t, np.inf).min(axis=1)
        return np.minimum(t, max_range).reshape(shape)


@functools.cache
def _segment_cast():  # compiled on first use: importing this module does not import numba
    try:
        import numba
    except ImportError:  # numba is a dependency; the numpy solve still works without it
        return None

    @numba.njit(cache=True, nogil=True)
    def kernel(ox, oy, angles, px, py, ex, ey, max_range, out):  # pragma: no cover
        """Exact distances along rays to the nearest of a set of segments (p + u e, u in [0, 1])."""
        for r in range(angles.size):
            dx = np.cos(angles[r])
            dy = np.sin(angles[r])
            best = max_range
            for s in range(px.size):
                denom = dx * ey[s] - dy * ex[s]
                if abs(denom) < 1e-12:
                    continue
                qx = px[s] - ox[r]
                qy = py[s] - oy[r]
                t = (qx * ey[s] - qy * ex[s]) / denom
                u = (qx * dy - qy * dx) / denom
                if t > 0 and 0 <= u <= 1 and t < best:
                    best = t
            out[r] = best

    return kernel
