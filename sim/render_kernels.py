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


@lazy_njit(cache=True, nogil=True)
def _nan_min(a, b):  # pragma: no cover - compiled
    """numpy's minimum: NaN if either is."""
    return a if a != a else b if b != b else a if a < b else b


@lazy_njit(cache=True, nogil=True)
def _nan_max(a, b):  # pragma: no cover - compiled
    return a if a != a else b if b != b else a if a > b else b


@lazy_njit(cache=True, nogil=True, error_model="numpy")
def box_pass(
    rgb, depth, v0, v1, u0, u1, wx, wy, dz, ca, sa, x_lo, x_hi, y_lo, y_hi, z_lo, z_hi, colour
):  # pragma: no cover
    """A box in the window rows v0:v1, columns u0:u1, by the slab test in the box's frame: the rays'
    directions rotated by (ca, sa); the slabs' near and far offsets from the camera (float32, as
    numpy's float32 arithmetic). Its three face shades tell the sides from the top."""
    shades = (np.float32(1.0), np.float32(0.82), np.float32(1.15))
    for i in range(v0, v1):
        for j in range(u0, u1):
            dxw, dyw, dzw = wx[i, j], wy[i, j], dz[i, j]
            dx = ca * dxw + sa * dyw
            dy = -sa * dxw + ca * dyw
            tx1, tx2 = x_lo / dx, x_hi / dx
            ty1, ty2 = y_lo / dy, y_hi / dy
            tz1, tz2 = z_lo / dzw, z_hi / dzw
            n0, n1, n2 = _nan_min(tx1, tx2), _nan_min(ty1, ty2), _nan_min(tz1, tz2)
            far = _nan_min(_nan_min(_nan_max(tx1, tx2), _nan_max(ty1, ty2)), _nan_max(tz1, tz2))
            t_in = _nan_max(_nan_max(n0, n1), n2)
            if not (far >= t_in and t_in > 0 and t_in < depth[i, j]):
                continue
            face = 0
            if n1 > n0:
                face = 1
            if n2 > (n1 if face == 1 else n0):
                face = 2
            for c in range(3):
                rgb[i, j, c] = colour[c] * shades[face]
            depth[i, j] = t_in


@lazy_njit(cache=True, nogil=True, error_model="numpy")
def ball_pass(rgb, depth, v0, v1, u0, u1, wx, wy, dz, ox, oy, oz, c_term, colour):  # pragma: no cover
    """A ball in the window: the ray-sphere test from the camera at (ox, oy, oz) relative to the
    ball's centre, `c_term` = |o|^2 - r^2 (float32, as numpy's float32 arithmetic)."""
    for i in range(v0, v1):
        for j in range(u0, u1):
            dxw, dyw, dzw = wx[i, j], wy[i, j], dz[i, j]
            a = dxw * dxw + dyw * dyw + dzw * dzw
            b = np.float32(2) * (ox * dxw + oy * dyw + oz * dzw)
            disc = b * b - np.float32(4) * a * c_term
            t = (-b - np.sqrt(disc)) / (np.float32(2) * a)
            if disc > 0 and t > 0 and t < depth[i, j]:
                for c in range(3):
                    rgb[i, j, c] = colour[c]
                depth[i, j] = t
