"""A one-page plot of a run: comfort signal, wheel vertical velocity, wheel speed, travel.

Uses matplotlib's object API with the Agg canvas (no display, no global pyplot
state) and writes atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from common.atomic_io import atomic_path
from plant.sim_result import SimResult


def plot_run(result: SimResult, path: str | os.PathLike[str], title: str | None = None) -> Path:
    """Write a 4-panel time plot of ``result`` to ``path`` (PNG)."""
    t = result["time"]
    fig = Figure(figsize=(10, 9), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    axes[0].plot(t, result["az_cog"], lw=0.8, color="tab:red")
    axes[0].set_ylabel("az_cog [m/s²]")
    for c in ("fl", "rl"):
        axes[1].plot(t, result[f"zu_dot_{c}"], lw=0.8, label=c.upper())
        axes[2].plot(t, result[f"wheel_speed_{c}"], lw=0.8, label=c.upper())
        axes[3].plot(t, 1000.0 * result[f"susp_travel_{c}"], lw=0.8, label=c.upper())
    axes[1].set_ylabel("zu_dot [m/s]")
    axes[2].set_ylabel("wheel speed [rad/s]")
    axes[3].set_ylabel("susp. travel [mm]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[1].legend(loc="upper right", fontsize=8)
    meta = result.metadata
    fig.suptitle(title or f"{meta.get('road', '')} at {meta.get('speed_kmh', '')} km/h, "
                          f"{meta.get('damper_mode', '')} dampers")
    dest = Path(path)
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return dest
