"""The document model's measurement in one compiled pass: for every particle and beam, the ray cast
in the map (a cone as the nearest of its centre and two edges), the deviation from the reading,
capped, and the particle's log-likelihood -alpha * log(sum of squares). It agrees with the numpy
path in `localization.py` to float rounding (that path casts in float32); each particle is weighed
alone, so any thread count gives the same bits."""

from __future__ import annotations

import os

import numpy as np

from ...common.lazy_jit import lazy_njit
from ...common.thread_choice import ThreadChoice
from ...maps.grid import OccupancyGrid, march

_THREADS = ThreadChoice(os.cpu_count() or 1)  # the particles are weighed each alone: any count gives the same


@lazy_njit(cache=True, nogil=True, parallel=True)
def _kernel(
    particles, cos, sin, bx, by, bcos, bsin, brange, spread_cos, spread_sin, reach, step, x0, y0, inv, cap, out
):  # pragma: no cover
    n_beams = brange.size
    for p in numba.prange(particles.shape[0]):  # noqa: F821 - numba is put in scope when it compiles
        qx0, qy0 = (particles[p, 0] - x0) * inv, (particles[p, 1] - y0) * inv
        c, s = cos[p], sin[p]
        total = 0.0
        for b in range(n_beams):
            qx = qx0 + (c * bx[b] - s * by[b]) * inv
            qy = qy0 + (s * bx[b] + c * by[b]) * inv
            dx, dy = c * bcos[b] - s * bsin[b], s * bcos[b] + c * bsin[b]  # the beam's heading, rotated
            limit = reach[b] * inv
            hit, _ = march(qx, qy, dx, dy, step, limit, np.inf)
            expected = hit / inv
            # A cone's edges matter only if they meet a wall nearer than its centre does, and not at
            # all once the centre's deviation is capped: cast them that far, no further.
            if spread_sin[b] > 0 and brange[b] - expected < cap:
                for k in (-1.0, 1.0):
                    ex = dx * spread_cos[b] - k * dy * spread_sin[b]
                    ey = dy * spread_cos[b] + k * dx * spread_sin[b]
                    edge, nearer = march(qx, qy, ex, ey, step, limit, hit)
                    if nearer:
                        expected = min(expected, edge / inv)
            deviation = min(abs(expected - brange[b]), cap)
            total += deviation * deviation
        out[p] = total


def document_log_likelihood(
    grid: OccupancyGrid, particles: np.ndarray, beams, reach: np.ndarray, cap: float, alpha: float
) -> np.ndarray:
    """Each particle's log-likelihood of the beams under the document model (see the module)."""
    out = np.empty(len(particles))
    particles = np.ascontiguousarray(particles, np.float64)
    angle, spread = (np.asarray(a, np.float64) for a in (beams.angle, beams.spread))
    _THREADS.run(
        _kernel,
        particles,
        np.cos(particles[:, 2]),
        np.sin(particles[:, 2]),
        *(np.ascontiguousarray(a, np.float64) for a in (beams.x, beams.y)),
        np.cos(angle),
        np.sin(angle),
        np.ascontiguousarray(beams.range, np.float64),
        np.cos(spread),
        np.where(spread > 0, np.sin(spread), 0.0),
        np.ascontiguousarray(reach, np.float64),
        grid.step_cells,
        float(grid.x0),
        float(grid.y0),
        1.0 / grid.resolution,
        float(cap),
        out,
    )
    return -alpha * np.log(out + 1e-4)
