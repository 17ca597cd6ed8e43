"""The document model's measurement in one compiled pass: for every particle and beam, the ray cast
in the map (a cone as the nearest of its centre and two edges), the deviation from the reading,
capped, and the particle's log-likelihood -alpha * log(sum of squares). It gives bit for bit what
the numpy path in `localization.py` gives (the same float32 casts, numpy's summation order)."""

from __future__ import annotations

import os

import numpy as np

from ...common.lazy_jit import lazy_njit
from ...common.thread_choice import ThreadChoice
from ...maps.grid import OccupancyGrid, cast_ray

_THREADS = ThreadChoice(os.cpu_count() or 1)  # the particles are weighed each alone: any count gives the same


@lazy_njit(cache=True, nogil=True)
def _row_sum(values, n):  # pragma: no cover - compiled
    """numpy's sum along a contiguous row: in order below 8 values, else its 8-way pairwise sum."""
    if n < 8:
        total = 0.0
        for k in range(n):
            total += values[k]
        return total
    r = values[:8].copy()
    k = 8
    while k < n - (n % 8):
        for q in range(8):
            r[q] += values[k + q]
        k += 8
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while k < n:
        total += values[k]
        k += 1
    return total


@lazy_njit(cache=True, nogil=True, parallel=True)
def _kernel(
    particles, cos, sin, bx, by, bangle, brange, bspread, reach, step, x0, y0, inv, cap, squares, out
):  # pragma: no cover
    n_beams = brange.size
    for p in numba.prange(particles.shape[0]):  # noqa: F821 - numba is put in scope when it compiles
        x, y, theta = particles[p, 0], particles[p, 1], particles[p, 2]
        c, s = cos[p], sin[p]
        for b in range(n_beams):
            ox = np.float32(x + c * bx[b] - s * by[b])
            oy = np.float32(y + s * bx[b] + c * by[b])
            heading = theta + bangle[b]
            limit = np.float32(reach[b])
            expected, _ = cast_ray(ox, oy, np.float32(heading), step, x0, y0, inv, limit, np.float32(np.inf))
            # A cone's edges matter only if they meet a wall nearer than its centre does, and not at
            # all once the centre's deviation is capped: cast them that far, no further.
            if bspread[b] > 0 and brange[b] - np.float64(expected) < cap:
                for k in (-1.0, 1.0):
                    angle = np.float32(heading + k * bspread[b])
                    edge, nearer = cast_ray(ox, oy, angle, step, x0, y0, inv, limit, expected)
                    if nearer:
                        expected = min(expected, edge)
            deviation = min(abs(np.float64(expected) - brange[b]), cap)
            squares[p, b] = deviation * deviation
        out[p] = _row_sum(squares[p], n_beams)


def document_log_likelihood(
    grid: OccupancyGrid, particles: np.ndarray, beams, reach: np.ndarray, cap: float, alpha: float
) -> np.ndarray:
    """Each particle's log-likelihood of the beams under the document model (see the module)."""
    out = np.empty(len(particles))
    particles = np.ascontiguousarray(particles, np.float64)
    _THREADS.run(
        _kernel,
        particles,
        np.cos(particles[:, 2]),  # numpy's sine and cosine, and its log below: the numpy path's own
        np.sin(particles[:, 2]),
        *(np.ascontiguousarray(a, np.float64) for a in (beams.x, beams.y, beams.angle, beams.range, beams.spread)),
        np.ascontiguousarray(reach, np.float64),
        grid._step2d,
        np.float32(grid.x0),
        np.float32(grid.y0),
        np.float32(1.0 / grid.resolution),
        float(cap),
        np.empty((len(particles), len(beams.range))),
        out,
    )
    return -alpha * np.log(out + 1e-4)
