"""The one root mean square every package uses (plant summaries, comfort metrics, campaign rows, RMSE).

Why one: three copies differed on an empty input (NaN, an error, a warning); this one returns NaN
for an empty signal, so a row of a table can say "no data" instead of failing.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def rms(x: ArrayLike) -> float:
    """Root mean square of ``x`` (in its own unit); NaN when ``x`` is empty."""
    a = np.asarray(x, dtype=np.float64)
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else math.nan

