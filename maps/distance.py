"""The exact Euclidean distance transform of a grid, deterministic: every cell's distance (in cells)
to the nearest zero cell, as the float32 square root of the exact integer squared distance.

It gives what OpenCV's `distanceTransform(DIST_L2, DIST_MASK_PRECISE)` gives when OpenCV runs on
several threads; on one thread (`cv2.setNumThreads(1)`, or a one-core machine) OpenCV 4.x/5.x
returns values that differ from call to call by up to 2e-6 cells, which made rounds of the same seed
differ. Felzenszwalb and Huttenlocher's two passes (columns, then the lower envelope of parabolas
along each row), in integers.
"""

from __future__ import annotations

import numpy as np

from ..common.lazy_jit import lazy_njit

_FAR = np.int64(1) << 40  # no zero cell in the column: farther than any real squared distance


@lazy_njit(cache=True, nogil=True)
def _squared(zero, far):  # pragma: no cover - compiled
    rows, cols = zero.shape
    g = np.empty((rows, cols), np.int64)
    for j in range(cols):  # distance along the column to its nearest zero cell, squared
        last = -1
        for i in range(rows):
            if zero[i, j]:
                last = i
            g[i, j] = (i - last) * (i - last) if last >= 0 else far
        last = -1
        for i in range(rows - 1, -1, -1):
            if zero[i, j]:
                last = i
            if last >= 0 and (last - i) * (last - i) < g[i, j]:
                g[i, j] = (last - i) * (last - i)
    out = np.empty((rows, cols), np.int64)
    v = np.empty(cols, np.int64)  # the parabolas of the lower envelope, by their apex column
    z = np.empty(cols + 1, np.float64)  # where each one takes over
    for i in range(rows):
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, cols):
            s = ((g[i, q] + q * q) - (g[i, v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            while s <= z[k]:  # the new parabola hides the last one of the envelope
                k -= 1
                s = ((g[i, q] + q * q) - (g[i, v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        k = 0
        for q in range(cols):
            while z[k + 1] < q:
                k += 1
            p = v[k]
            out[i, q] = (q - p) * (q - p) + g[i, p]
    return out


def exact_distance(grid: np.ndarray) -> np.ndarray:
    """Distance in cells from every cell to the nearest cell where `grid` is 0 (float32; 0 there)."""
    squared = _squared(np.ascontiguousarray(grid == 0), _FAR)
    return np.sqrt(squared.astype(np.float32))
