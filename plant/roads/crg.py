"""OpenCRG import and export of road height maps (via the ``pycrg`` package).

OpenCRG (ASAM) stores a road as elevations on a (u, v) grid relative to a
reference line: u along the line, v across it, positive to the left, which is
our (x, y) convention. Export writes a straight reference line along x with
``u = x`` and ``v = y`` and an empty modifier section, so readers keep the data
where it is instead of moving its start to the origin. The ``KDBI`` (double
precision) format is used; OpenCRG itself holds elevations in single
precision, so a round trip is exact to float32 precision (relative 6e-8, about
a nanometre for centimetre-scale roads).

Import accepts any ``.crg``: heights come from OpenCRG's own (u, v) grid after
the file's modifiers (slope, banking and reference elevation included). The
reference line's curvature is ignored: u is taken as x and v as y, which is the
road as the tyres see it when the driver follows the reference line. NaN at
the borders of a cross section (roads of varying width) is replaced by the
nearest valid value in that cross section; NaN between valid values is an
error, as OpenCRG allows NaN only at the borders. Irregularly spaced long
sections are resampled linearly onto a regular v grid. The road name, description and
lead-in written by :func:`write_crg` are kept in the file's ``$CT`` comment;
files without them get the file stem and ``lead_in_m = 0``.

OpenCRG reports through the ``pycrg`` logger; during our calls those messages
are demoted to debug records of this module's logger, so a load does not spam
stderr, and the reason of a failed load ends up in the :class:`RoadError`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pycrg

from common.atomic_io import atomic_path
from plant.errors import RoadError
from plant.roads.grid import RoadGrid

_log = logging.getLogger(__name__)
_MAX_REASON = 200
_CT_WIDTH = 72


class _Demote(logging.Filter):
    """Re-emit ``pycrg`` records as debug records of this module and drop the originals."""

    def filter(self, record: logging.LogRecord) -> bool:
        _log.debug("OpenCRG: %s", record.getMessage())
        return False


@contextlib.contextmanager
def _quiet_pycrg() -> Iterator[None]:
    logger = logging.getLogger("pycrg")
    demote = _Demote()
    logger.addFilter(demote)
    try:
        yield
    finally:
        logger.removeFilter(demote)


def _one_line(text: str, max_len: int = _MAX_REASON) -> str:
    """Printable ASCII on one line, at most ``max_len`` characters."""
    clean = "".join(c if " " <= c <= "~" else " " for c in text)
    clean = " ".join(clean.split())
    return clean if len(clean) <= max_len else clean[: max_len - 3] + "..."


def _reason(exc: BaseException) -> str:
    """Why a load failed, from OpenCRG's messages when it gave any."""
    messages = getattr(exc, "messages", ())
    texts = [t for _, t in messages if t.strip() and not t.startswith(("crgDataSetRelease", "parseFileHeader"))]
    fatal = [t for lvl, t in messages if lvl <= pycrg.MSG_LEVEL_FATAL and t.strip()]
    chosen = fatal[-2:] or texts[-2:]
    if chosen:
        return _one_line("; ".join(chosen))
    if isinstance(exc, OSError):
        return _one_line(exc.strerror or str(exc))
    return _one_line(str(exc)) or type(exc).__name__


def _comment_line(text: str) -> str:
    """One line safe for the ``$CT`` section (printable ASCII, no leading ``$`` or ``*``)."""
    return _one_line(text, max_len=1000).lstrip("$* ")


def write_crg(road: RoadGrid, path: str | os.PathLike[str]) -> Path:
    """Write ``road`` to the OpenCRG file ``path`` (KDBI, straight reference line, u = x, v = y).

    Returns the path written. Raises :class:`RoadError` if pycrg refuses the data
    or the file cannot be written.
    """
    dest = Path(path)
    # OpenCRG header lines hold at most 72 characters: long descriptions continue on "description += ..." lines
    parts = textwrap.wrap(_comment_line(road.description), width=_CT_WIDTH - len("description += ")) or [""]
    comment = [
        f"name = {_comment_line(road.name)[: _CT_WIDTH - len('name = ')]}",
        f"description = {parts[0]}",
        *(f"description += {part}" for part in parts[1:]),
        f"lead_in_m = {road.lead_in_m!r}",
        "straight reference line along x: u = x, v = y (left positive)",
    ]
    try:
        with atomic_path(dest) as tmp:
            pycrg.write(
                tmp,
                road.z_m,
                road.dx_m,
                road.y_m,
                0.0,
                u0=road.x0_m,
                x0=road.x0_m,
                y0=0.0,
                fmt="KDBI",
                comment=comment,
                mods={},
            )
    except OSError as exc:
        raise RoadError(
            f"road file '{dest}': cannot write OpenCRG data ({_reason(exc)}); check the folder is writable"
        ) from exc
    except (ValueError, pycrg.OpenCRGError) as exc:
        raise RoadError(
            f"road file '{dest}': OpenCRG refuses road '{road.name}' ({_reason(exc)}); fix the grid"
        ) from exc
    return dest


def _comment_value(comment: str, key: str) -> str | None:
    """The value of ``key = value`` in the ``$CT`` text, joined with its ``key += more`` lines."""
    found = re.findall(rf"^\s*{re.escape(key)}\s*(\+?=|:)\s*(.*?)\s*$", comment, flags=re.MULTILINE)
    if not found:
        return None
    return " ".join(value for _, value in found if value)


def _fill_nan_borders(z: np.ndarray, where: str) -> np.ndarray:
    """Replace NaN in each cross section (row) by the nearest valid value along v."""
    valid = ~np.isnan(z)
    if valid.all():
        return z
    if not valid.any(axis=1).all():
        bad = int(np.argmin(valid.any(axis=1)))
        raise RoadError(f"road file '{where}': cross section {bad} has no valid elevation; repair the file")
    idx = np.arange(z.shape[1])[None, :]
    first = np.argmax(valid, axis=1)[:, None]
    last = z.shape[1] - 1 - np.argmax(valid[:, ::-1], axis=1)[:, None]
    inside = ~valid & (idx > first) & (idx < last)
    if inside.any():
        row, col = (int(k[0]) for k in np.nonzero(inside))
        raise RoadError(f"road file '{where}': elevation {row}, {col} is NaN between valid values (OpenCRG allows "
                        "NaN only at the borders of a cross section); repair the file")
    forward = np.maximum.accumulate(np.where(valid, idx, -1), axis=1)
    backward = np.minimum.accumulate(np.where(valid, idx, z.shape[1])[:, ::-1], axis=1)[:, ::-1]
    # nearest valid neighbour on either side; ties and borders fall back to whichever exists
    dist_f = np.where(forward >= 0, idx - forward, np.iinfo(np.int64).max)
    dist_b = np.where(backward < z.shape[1], backward - idx, np.iinfo(np.int64).max)
    source = np.where(dist_f <= dist_b, forward, backward)
    return np.take_along_axis(z, source, axis=1)


def _regular_v(v: np.ndarray, z: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(v0, dv, z on a regular v grid); resamples linearly when the long sections are irregular."""
    dv = np.diff(v)
    if np.ptp(dv) <= 1e-9 * max(1.0, float(np.abs(v).max())):
        return float(v[0]), float(dv.mean()), z
    step = float(dv.min())
    count = min(int(np.ceil((v[-1] - v[0]) / step - 1e-9)) + 1, 4001)
    v_new = np.linspace(v[0], v[-1], count)
    hi = np.clip(np.searchsorted(v, v_new, side="right"), 1, v.size - 1)
    w = (v_new - v[hi - 1]) / (v[hi] - v[hi - 1])
    z_new = z[:, hi - 1] * (1.0 - w)[None, :] + z[:, hi] * w[None, :]
    return float(v_new[0]), float(v_new[1] - v_new[0]), z_new


def read_crg(path: str | os.PathLike[str]) -> RoadGrid:
    """Load any OpenCRG file as a :class:`RoadGrid` (u -> x, v -> y; curvature ignored).

    Raises :class:`RoadError` naming the file if it is missing, unreadable or
    not valid OpenCRG data.
    """
    src = Path(path)
    try:
        with _quiet_pycrg():
            header = pycrg.read_header(src)
            with pycrg.DataSet.open(src) as dataset:
                grid = dataset.grid()
                du = float(dataset.increments()[0])
    except (pycrg.OpenCRGError, OSError, ValueError) as exc:
        raise RoadError(
            f"road file '{src}': cannot load OpenCRG data ({_reason(exc)}); "
            f"check the path and that it is a valid .crg file"
        ) from exc
    elevation = np.asarray(grid.elevation, dtype=np.float64)
    if elevation.ndim != 2 or elevation.shape[0] < 2 or elevation.shape[1] < 2 or not du > 0:
        raise RoadError(
            f"road file '{src}': need at least 2 x 2 grid points, got shape {elevation.shape}; "
            f"use a longer or wider road"
        )
    z = _fill_nan_borders(elevation, str(src))
    v0, dv, z = _regular_v(np.asarray(grid.v, dtype=np.float64), z)
    comment = header.comment or ""
    name = _comment_value(comment, "name") or src.stem
    description = _comment_value(comment, "description") or f"OpenCRG file {src.name}"
    lead = _comment_value(comment, "lead_in_m")
    try:
        lead_in = max(0.0, float(lead)) if lead is not None else 0.0
    except ValueError:
        lead_in = 0.0
    if grid.phi.size > 2 and np.ptp(grid.phi[1:]) > 1e-9:
        description += " (curved reference line read as straight: u -> x, v -> y)"
    return RoadGrid(
        name=name,
        x0_m=float(grid.u[0]),
        dx_m=du,
        y0_m=v0,
        dy_m=dv,
        z_m=z,
        lead_in_m=lead_in,
        description=description,
    )
