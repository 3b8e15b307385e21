"""A measured road patch placed for a run: after a flat lead-in, ramped onto, repeated to length.

OpenCRG files are what road measurements come as: a few metres of Belgian block, a pothole, a
test-track section, with a reference line that starts wherever the survey started (u = 730 m) and
elevations in the survey's datum (2.1 m). To drive such a patch the plant

1. resamples it along u to at most 1 cm (OpenCRG evaluates its grid bilinearly, so this keeps the
   surface exactly, and the tyre's enveloping model needs the fine spacing);
2. removes its absolute elevation: the mean of its first cross section is subtracted, so the patch
   starts near z = 0 (slope, banking and every bump stay);
3. puts it after a flat lead-in of ``lead_in_m`` (the car starts settled there) and a raised-cosine
   ramp of ``ramp_m`` that lifts the flat road onto the patch's first cross section;
4. repeats it end to end until the run is covered, every other copy mirrored along u, so the height
   is continuous at every join (a sloped patch becomes a zig-zag, never a step).

``repeat`` is ``auto`` (as many copies as the run needs), a number of copies, or ``off`` (one copy;
a patch too short for the run is refused with both lengths in the message).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.grid import RoadGrid
from plant.roads.lazy import LazyRoad

REPEAT_CHOICES = ("auto", "off")


@dataclass(frozen=True)
class Placement:
    """Where a patch goes and how it is repeated.

    Attributes:
        lead_in_m: flat road before the ramp [m] (the generated roads' 15 m).
        ramp_m: raised-cosine ramp from the flat lead-in onto the patch [m].
        max_dx_m: the finest grid spacing the patch is resampled to along u [m].
    """

    lead_in_m: float = 15.0
    ramp_m: float = 2.0
    max_dx_m: float = 0.01


def parse_repeat(text: str | int) -> str | int:
    """``auto``, ``off`` or a whole number of copies >= 1 (what ``--road-repeat`` takes)."""
    if isinstance(text, int):
        value: str | int = text
    else:
        low = str(text).strip().lower()
        if low in REPEAT_CHOICES:
            return low
        try:
            value = int(low)
        except ValueError:
            raise RoadError(f"road repeat '{text}' must be auto, off or a number of copies >= 1") from None
    if isinstance(value, bool) or value < 1:
        raise RoadError(f"road repeat '{text}' must be auto, off or a number of copies >= 1")
    return value


def _resampled(patch: RoadGrid, max_dx_m: float) -> tuple[np.ndarray, float]:
    """The patch on a grid of at most ``max_dx_m`` along u (linear between its own rows)."""
    if patch.dx_m <= max_dx_m:
        return patch.z_m, patch.dx_m
    n = math.ceil(patch.length_m / max_dx_m - 1e-9)
    dx = patch.length_m / n
    pos = np.arange(n + 1) * dx / patch.dx_m
    i0 = np.minimum(np.floor(pos).astype(np.int64), patch.nx - 2)
    t = (pos - i0)[:, None]
    return patch.z_m[i0] * (1.0 - t) + patch.z_m[i0 + 1] * t, dx


def place_patch(patch: RoadGrid, length_m: float, repeat: str | int = "auto",
                placement: Placement = Placement(), lazy: bool = False) -> RoadGrid | LazyRoad:
    """``patch`` as a road over at least ``0 .. length_m`` [m] (see the module docstring); ``lazy``:
    rows computed when asked (a long run repeats a short patch without holding the copies)."""
    repeat = parse_repeat(repeat)
    z, dx = _resampled(patch, placement.max_dx_m)
    datum = float(np.mean(z[0]))
    z = z - datum
    n_lead = round(placement.lead_in_m / dx)
    n_ramp = max(1, round(placement.ramp_m / dx))
    start_m = (n_lead + n_ramp) * dx
    patch_len = (z.shape[0] - 1) * dx
    needed = length_m - start_m
    copies = max(1, math.ceil(needed / patch_len - 1e-9)) if repeat == "auto" else (1 if repeat == "off" else repeat)
    if copies * patch_len < needed - 1e-9:
        how = "--road-repeat off" if repeat == "off" else f"--road-repeat {repeat}"
        raise RoadError(f"the patch is {patch_len:.2f} m long ({copies} cop"
                        f"{'y' if copies == 1 else 'ies'}: {copies * patch_len:.2f} m) but the run needs "
                        f"{needed:.2f} m after the {start_m:g} m lead-in and ramp; use --road-repeat auto "
                        f"or a number of copies, or a shorter run ({how} refuses it)")
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, n_ramp + 1) / n_ramp))
    head = np.concatenate([np.zeros((n_lead + 1, z.shape[1])), (w[:, None] * z[0][None, :])[:-1]])
    n_body = z.shape[0] + (copies - 1) * (z.shape[0] - 1)  # the join rows coincide

    def rows(i0: int, i1: int) -> np.ndarray:
        """Rows of the placed road: the lead-in and ramp, then copy k of the patch (odd k mirrored)."""
        r = np.arange(i0, i1)
        b = r - head.shape[0]
        k = np.where(b < z.shape[0], 0, 1 + (b - z.shape[0]) // max(z.shape[0] - 1, 1))
        j = np.where(b < z.shape[0], b, 1 + (b - z.shape[0]) % max(z.shape[0] - 1, 1))
        src = np.where(k % 2 == 0, j, z.shape[0] - 1 - j)
        out = z[np.clip(src, 0, z.shape[0] - 1)]
        before = b < 0
        if before.any():
            out[before] = head[r[before]]
        return out

    mirrored = " (every other copy mirrored)" if copies > 1 else ""
    description = (f"{patch.description}; placed after a {placement.lead_in_m:g} m flat lead-in and a "
                   f"{placement.ramp_m:g} m ramp, {copies} cop{'y' if copies == 1 else 'ies'} of "
                   f"{patch_len:.2f} m{mirrored}, its datum {datum:+.3f} m removed"
                   + (f", reference line from u = {patch.x0_m:g} m" if patch.x0_m else ""))
    road = LazyRoad(patch.name, 0.0, dx, patch.y0_m, patch.dy_m, head.shape[0] + n_body, z.shape[1], rows, start_m,
                    description, 2.0 * patch_len if copies > 1 else 0.0)
    return road if lazy else road.materialize()


def drives_as_is(road: RoadGrid, length_m: float, start_x_m: float = 1.0) -> bool:
    """Whether a file road covers the run by itself: from before the car's start, with a lead-in of
    its own (what ``plant roads export`` writes), and long enough."""
    return road.x0_m <= 0.0 <= start_x_m and road.lead_in_m > 0 and road.x_end_m >= length_m
