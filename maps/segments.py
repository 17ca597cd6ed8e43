"""Exact ray casting against the walls' edges, for small batches (the simulator's sensors and
camera): rays x segments in one vectorised solve. Large batches (the particle filter) use the
occupancy grid's `cast`, which costs less per ray once there are thousands of them."""

from __future__ import annotations

import numpy as np

from .model import ArenaMap


class SegmentSet:
    def __init__(self, starts: np.ndarray, ends: np.ndarray):
        self.p = starts.astype(np.float64)
        self.e = (ends - starts).astype(np.float64)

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
        """Distance along each ray to the nearest wall edge, at most `max_range`; inputs broadcast."""
        x, y, angle = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(angle, float))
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
