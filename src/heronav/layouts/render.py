"""Drawing a layout to PNG: semantic colours, obstacle polygons, attractors, sample paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from heronav.layouts.categories import CATEGORIES, COLOURS, WALL
from heronav.layouts.layout import Layout


def render_layout(
    layout: Layout,
    out_path: str | Path,
    *,
    attractor_xy: np.ndarray | None = None,
    paths: list[np.ndarray] | None = None,
    title: str | None = None,
    dpi: int = 110,
) -> Path:
    """Draw ``layout`` to a PNG, written atomically (temporary file, then rename).

    Args:
        layout: the layout.
        out_path: PNG path.
        attractor_xy: ``(K, 2)`` attractor positions, drawn as stars.
        paths: waypoint arrays, drawn as polylines.
        title: figure title; defaults to the layout name.
        dpi: resolution.

    Returns:
        The written path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    x0, x1, y0, y1 = layout.extent_m
    h, w = layout.shape
    fig, ax = plt.subplots(figsize=(max(4.0, min(14.0, w / 40 + 2.5)), max(3.5, min(14.0, h / 40))))
    ax.imshow(
        COLOURS[layout.semantic], origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest"
    )
    for poly, cat in zip(layout.obstacle_polygons, layout.obstacle_categories, strict=True):
        ring = np.vstack([poly, poly[:1]])
        colour = "white" if cat == WALL else "black"
        ax.plot(ring[:, 0], ring[:, 1], color=colour, lw=0.6)
        ax.plot(poly[:, 0], poly[:, 1], ".", color=colour, ms=1.5)
    for k, p in enumerate(paths or []):
        ax.plot(p[:, 0], p[:, 1], "-", color=f"C{k % 10}", lw=1.4)
        ax.plot(p[0, 0], p[0, 1], "o", color=f"C{k % 10}", ms=4)
        ax.plot(p[-1, 0], p[-1, 1], "s", color=f"C{k % 10}", ms=4)
    if attractor_xy is not None and len(attractor_xy):
        ax.plot(
            attractor_xy[:, 0], attractor_xy[:, 1], "*", color="magenta", ms=7, mec="k", mew=0.4
        )
    present = np.unique(layout.semantic)
    handles = [
        Patch(color=np.array(c.colour) / 255, label=f"{c.id} {c.name}")
        for c in CATEGORIES
        if c.id in present
    ]
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False
    )
    ax.set_title(
        title or f"{layout.name} ({layout.free_area_m2:.0f} m2 free, {layout.n_objects} objects)",
        fontsize=9,
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    fig.tight_layout()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    tmp.replace(out)
    return out
