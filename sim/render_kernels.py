"""The camera renderer's per-pixel passes, compiled with numba: one loop over the pixels instead of
a dozen whole-image numpy operations (the renderer was most of the simulator's time per tick)."""

from __future__ import annotations

import numpy as np

from ..common.lazy_jit import lazy_njit


@lazy_njit(cache=True, nogil=True)
def base_pass(fan_d, fan_shade, fan_map, hnorm, dz, s_floor, cz, wall_h, palette, rgb, depth):  # pragma: no cover
    """Walls (from the fan of wall distances, interpolated per pixel), floor and background."""
    rows, cols = hnorm.shape
    last = fan_d.size - 2
    for i in range(rows):
        for j in range(cols):
            f = fan_map[i, j]
            k = int(f)
            k = 0 if k < 0 else last if k > last else k
            t = f - k
            d = fan_d[k] + (fan_d[k + 1] - fan_d[k]) * t
            s_wall = d / hnorm[i, j]
            z = cz + s_wall * dz[i, j]
            sf = s_floor[i, j]
            if s_wall < sf and z <= wall_h:
                shade = fan_shade[k] + (fan_shade[k + 1] - fan_shade[k]) * t
                for c in range(3):
                    rgb[i, j, c] = palette[2, c] * shade
                depth[i, j] = s_wall
            elif sf < np.inf:
                for c in range(3):
                    rgb[i, j, c] = palette[1, c]
                depth[i, j] = sf
            else:
                for c in range(3):
                    rgb[i, j, c] = palette[0, c]
                depth[i, j] = np.inf


@lazy_njit(cache=True, nogil=True)
def finish_pass(
    rgb, depth, gain, rgb_noise, depth_noise, offset, depth_coef, depth_min, depth_max, image, out_depth
):  # pragma: no cover
    """Lighting, attenuation with distance and pixel noise to uint8; depth noise and valid range."""
    rows, cols = depth.shape
    n = 0
    for i in range(rows):
        for j in range(cols):
            d = depth[i, j]
            far = d if d < 6.0 else 6.0
            scale = gain / (1.0 + 0.06 * far)
            for c in range(3):
                v = rgb[i, j, c] * scale + rgb_noise[3 * (offset + n) + c]
                image[i, j, c] = 0 if v < 0 else 255 if v > 255 else np.uint8(v)
            if d < np.inf:
                noisy = d + depth_noise[offset + n] * depth_coef * d * d
                out_depth[i, j] = noisy if depth_min <= noisy <= depth_max else np.nan
            else:
                out_depth[i, j] = np.nan
            n += 1
