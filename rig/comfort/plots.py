"""Figures 4.1-4.8: body acceleration in time and its Welch PSD, reference against proposed, per road."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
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


def plot_road(road: str, runs: Mapping[tuple[float, str], SimResult], out_dir: Path) -> list[Path]:
    """Time and PSD figures of one road; ``runs`` maps (speed, system) to the run."""
    speeds = sorted({s for s, _ in runs})
    title = ROAD_TITLES.get(road, road)
    paths = []
    for kind in ("time", "psd"):
        fig = Figure(figsize=(10, 2.8 * len(speeds)), constrained_layout=True)
        FigureCanvasAgg(fig)
        axes = np.atleast_1d(fig.subplots(len(speeds), 1))
        for ax, v in zip(axes, speeds, strict=True):
            for system, (color, label) in STYLE.items():
                res = runs.get((v, system))
                if res is None:
                    continue
                w = res.window(LEAD_S + 1e-6)
                if kind == "time":
                    ax.plot(w["time"], w["az_cog"], lw=0.7, color=color, label=label)
                    ax.set_ylabel("az_cog [m/s²]")
                else:
                    f, p = welch_psd(w["az_cog"], w.sample_rate_hz)
                    ax.semilogy(f, p, lw=1.0, color=color, label=label)
                    ax.set_xlim(0, 25)
                    ax.set_ylabel("PSD [(m/s²)²/Hz]")
            ax.set_title(f"{v:g} km/h", fontsize=10)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.005, 1.0))  # beside the data, not on it
        axes[-1].set_xlabel("time [s]" if kind == "time" else "frequency [Hz]")
        fig.suptitle(f"{title}: sprung-mass vertical acceleration" + (" (Welch PSD)" if kind == "psd" else ""))
        paths.append(_save(fig, out_dir / f"comfort_{file_slug(road)}_{kind}.png"))
    return paths
