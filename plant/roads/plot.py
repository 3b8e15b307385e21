"""Top-view height-map plots of roads, in the style of the thesis's Figures 2.2-2.4.

A colour map of z [mm] over x (horizontal, along travel) and y (vertical, left
up) with a colour bar, and below it the profiles under the left and right wheel
tracks (y = +-0.8 m), so ridge angles and left/right differences are visible at
a glance. The default window is the 30 m after the lead-in, short enough to
resolve individual ridges and cleats.

Figures are built with :class:`matplotlib.figure.Figure` on an Agg canvas, not
pyplot, so plotting leaves no global figure state and needs no display.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from common.atomic_io import atomic_path
from plant.errors import RoadError
from plant.roads.grid import RoadGrid

#: Default plotted length after the lead-in [m].
DEFAULT_WINDOW_M = 30.0
#: Lateral positions of the plotted wheel tracks [m] (left, right).
TRACKS_Y_M = (0.8, -0.8)
_MAX_COLUMNS = 6000


def default_x_range(road: RoadGrid, window_m: float = DEFAULT_WINDOW_M) -> tuple[float, float]:
    """The ``window_m`` [m] after the lead-in, shifted back to fit if the road is shorter."""
    end = road.x_end_m
    start = min(road.x0_m + road.lead_in_m, end - window_m)
    start = max(start, road.x0_m)
    return start, min(start + window_m, end)


def plot_height_map(road: RoadGrid, path: str | os.PathLike[str], x_range_m: tuple[float, float] | None = None) -> Path:
    """Write a PNG of ``road``'s height map over ``x_range_m`` [m] (default: see :func:`default_x_range`).

    Returns the path written. Raises :class:`RoadError` for an empty or inverted
    range or one that misses the road.
    """
    x_lo, x_hi = default_x_range(road) if x_range_m is None else (float(x_range_m[0]), float(x_range_m[1]))
    x_lo, x_hi = max(x_lo, road.x0_m), min(x_hi, road.x_end_m)
    if not x_hi > x_lo:
        raise RoadError(
            f"road '{road.name}': plot range {x_range_m} does not overlap the road "
            f"({road.x0_m:g}..{road.x_end_m:g} m); pass x_range_m=(start, end) inside it"
        )
    i_lo = int(np.floor((x_lo - road.x0_m) / road.dx_m))
    i_hi = int(np.ceil((x_hi - road.x0_m) / road.dx_m)) + 1
    stride = max(1, (i_hi - i_lo) // _MAX_COLUMNS)
    x = road.x_m[i_lo:i_hi:stride]
    z_mm = 1e3 * road.z_m[i_lo:i_hi:stride]
    y = road.y_m

    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1.4))
    image = top.imshow(
        z_mm.T,
        origin="lower",
        aspect="auto",
        cmap="viridis",
        interpolation="nearest",
        extent=(
            x[0] - 0.5 * road.dx_m * stride,
            x[-1] + 0.5 * road.dx_m * stride,
            y[0] - 0.5 * road.dy_m,
            y[-1] + 0.5 * road.dy_m,
        ),
    )
    fig.colorbar(image, ax=top, label="z [mm]")
    for y_track in TRACKS_Y_M:
        top.axhline(y_track, color="white", linewidth=0.6, linestyle="--")
    top.set_ylabel("y [m] (left +)")
    title = f"{road.name}: {road.description}" if road.description else road.name
    top.set_title("\n".join(textwrap.wrap(title, width=110)), fontsize=9)

    for (y_track, label), colour in zip(((TRACKS_Y_M[0], "left"), (TRACKS_Y_M[1], "right")), ("C0", "C3"), strict=True):
        bottom.plot(
            x,
            1e3 * road.height(x, np.full_like(x, y_track)),
            color=colour,
            linewidth=0.8,
            label=f"{label} track (y = {y_track:+g} m)",
        )
    bottom.set_xlabel("x [m]")
    bottom.set_ylabel("z [mm]")
    bottom.set_xlim(x_lo, x_hi)
    bottom.grid(True, linewidth=0.3)
    bottom.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, fontsize=8, frameon=False)

    dest = Path(path)
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    fig.clear()
    return dest
