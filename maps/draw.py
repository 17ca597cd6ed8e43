"""Draw a map: prior walls, hidden walls in another style, blocks in their colours, markers, start
and sites. Used by `shelterbot map show` and, later, by the trace viewer's exports."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Polygon, Rectangle

from .model import BLOCK_SIZE_M, ArenaMap

PALETTE = {"red": "#d62728", "blue": "#1f77b4", "yellow": "#e6c229", "orange": "#ff7f0e", "green": "#2ca02c"}


def draw_map(arena: ArenaMap, out: str | Path, dpi: int = 120) -> None:
    b = arena.bounds
    fig, ax = plt.subplots(figsize=(max(4.0, b.width * 1.6), max(3.0, b.height * 1.6)))
    ax.add_patch(Rectangle((b.xmin, b.ymin), b.width, b.height, fill=False, lw=2.5, ec="#333333"))
    for poly in arena.obstacles:
        ax.add_patch(Polygon(poly, closed=True, fc="#7f7f7f", ec="#333333", lw=1))
    for poly in arena.hidden_walls:
        ax.add_patch(Polygon(poly, closed=True, fc="#f4a6a6", ec="#b22222", lw=1.2, ls="--", hatch="///"))
    for blk in arena.blocks:
        side = BLOCK_SIZE_M * (1.4 if blk.size > 1 else 1.0)
        ax.add_patch(
            Rectangle((blk.x - side / 2, blk.y - side / 2), side, side, fc=PALETTE[blk.colour], ec="k", lw=0.6)
        )
    for f in arena.fiducials:
        ax.add_patch(Circle((f.x, f.y), f.bottom_radius, fc=PALETTE[f.bottom_colour], ec="k", lw=0.6))
        ax.add_patch(Circle((f.x, f.y), f.top_radius * 0.55, fc=PALETTE[f.top_colour], ec="k", lw=0.4))
    s = arena.start
    ax.add_patch(
        Rectangle(
            (s.x - 0.189, s.y - 0.189),
            0.378,
            0.378,
            angle=math.degrees(s.theta),
            rotation_point="center",
            fill=False,
            ec="#1a1a80",
            lw=1.5,
        )
    )
    ax.annotate(
        "",
        (s.x + 0.25 * math.cos(s.theta), s.y + 0.25 * math.sin(s.theta)),
        (s.x, s.y),
        arrowprops={"arrowstyle": "->", "color": "#1a1a80", "lw": 1.5},
    )
    for site in arena.sites:
        ax.plot(site.x, site.y, marker="*", ms=16, color="#8a2be2", mec="k")
    ax.set_xlim(b.xmin - 0.15, b.xmax + 0.15)
    ax.set_ylim(b.ymin - 0.15, b.ymax + 0.15)
    ax.set_aspect("equal")
    ax.set_title(f"{arena.name}: {len(arena.blocks)} blocks, {len(arena.hidden_walls)} hidden walls (dashed)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
