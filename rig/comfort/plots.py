"""Figures 4.1-4.8: body acceleration in time and its Welch PSD, reference against proposed, per road."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from common.atomic_io import atomic_path
from plant.sim_result import SimResult
from rig.comfort.evaluate import ROAD_TITLES
from rig.comfort.metrics import welch_psd
from rig.comfort.runs import LEAD_S


def file_slug(road: str) -> str:
    """A road spec as a portable file-name part: ``waves:wavelength_m=15`` -> ``waves_wavelength_m-15``."""
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", road.replace("=", "-")).strip("_") or "road"


STYLE = {"passive": ("black", "reference (passive)"),
         "passive-equivalent": ("black", "reference (passive-equivalent)"),
         "proposed": ("tab:orange", "proposed (virtual sensor + control law)")}


def _save(fig: Figure, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    return path


ZOOM_S = 3.0
"""Seconds of the zoomed time window beside each whole run (from the window's middle)."""


def plot_road(road: str, runs: Mapping[tuple[float, str], SimResult], out_dir: Path) -> list[Path]:
    """Time and PSD figures of one road; ``runs`` maps (speed, system) to the run.

    The time figure shows each speed's whole evaluated window (at 100 Hz over 20 s the traces are a band)
    and, beside it, a 3 s zoom from its middle where the individual peaks can be read; one legend for the
    figure, below the plots, off the data.
    """
    speeds = sorted({s for s, _ in runs})
    title = ROAD_TITLES.get(road, road)
    paths = []
    for kind in ("time", "psd"):
        fig = Figure(figsize=(11, 2.6 * len(speeds) + 0.6), constrained_layout=True)
        FigureCanvasAgg(fig)
        grid = fig.subplots(len(speeds), 2, squeeze=False, width_ratios=(3, 1)) if kind == "time" else \
            fig.subplots(len(speeds), 1, squeeze=False)
        handles: dict[str, object] = {}
        for row, v in zip(grid, speeds, strict=True):
            ax = row[0]
            for system, (color, label) in STYLE.items():
                res = runs.get((v, system))
                if res is None:
                    continue
                w = res.window(LEAD_S + 1e-6)
                if kind == "time":
                    (line,) = ax.plot(w["time"], w["az_cog"], lw=0.6, color=color, label=label)
                    t0 = float(w["time"][0]) + (float(w["time"][-1]) - float(w["time"][0]) - ZOOM_S) / 2
                    zoom = (w["time"] >= t0) & (w["time"] <= t0 + ZOOM_S)
                    row[1].plot(w["time"][zoom], w["az_cog"][zoom], lw=1.0, color=color)
                    ax.axvspan(t0, t0 + ZOOM_S, color="0.85", zorder=0)
                    ax.set_ylabel("az_cog [m/s²]")
                    row[1].set_title(f"{v:g} km/h, {ZOOM_S:g} s zoom", fontsize=9)
                    row[1].grid(True, alpha=0.3)
                else:
                    f, p = welch_psd(w["az_cog"], w.sample_rate_hz)
                    (line,) = ax.semilogy(f, p, lw=1.0, color=color, label=label)
                    ax.set_xlim(0, 25)
                    ax.set_ylabel("PSD [(m/s²)²/Hz]")
                handles.setdefault(label, line)
            ax.set_title(f"{v:g} km/h" + (" (the zoom shaded)" if kind == "time" else ""), fontsize=10)
            ax.grid(True, alpha=0.3)
        grid[-1][0].set_xlabel("time [s]" if kind == "time" else "frequency [Hz]")
        if kind == "time":
            grid[-1][1].set_xlabel("time [s]")
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=len(handles),
                   fontsize=9, frameon=False)
        fig.suptitle(f"{title}: sprung-mass vertical acceleration" + (" (Welch PSD)" if kind == "psd" else ""))
        paths.append(_save(fig, out_dir / f"comfort_{file_slug(road)}_{kind}.png"))
    return paths
