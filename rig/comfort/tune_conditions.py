"""What the ECU of every run of a law search reads its sensors through (``rig tune --sensor-errors``,
``--law-bias-time``).

Why: a law tuned with exact sensors is tuned for a car that does not exist. Under the production sensor
errors the shipped comfort law lost a quarter of its held-out gain (docs/comfort.md): a setting that
leans on small, exact velocities is not the best one once they are noisy and biased. Searching with the
errors on lets the search see that cost, as the evaluation does.

Every setting meets the same errors on a scenario: scenario k of the set draws them with seed
``NOISE_SEED + k`` (:func:`rig.sensor.set_eval.scenario_errors`, the draw the comfort protocol and the
sensor evaluation use), so two settings differ by their damping only, never by their noise. The
conditions are a property of the whole run folder: its runs are cached by (law, setting, scenario), so
runs under other conditions must not share it. ``tuned_laws.json`` records them; a folder from before
they were recorded holds exact runs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from rig.errors import RigError

EXACT = "exact"


class TuneConditionsError(RigError, ValueError):
    """Run conditions that cannot be, or a run folder whose runs were made under others (one line for the user)."""


@dataclass(frozen=True)
class RunConditions:
    """The sensor-error profile of every run (``exact``: none) and the law's DC-blocker time [s] (0: off)."""

    sensor_errors: str = EXACT
    law_bias_time_s: float = 0.0

    def __post_init__(self) -> None:  # here, in the main process, not on the first dask worker that runs one
        from plant.sensor_profiles import PROFILES

        if self.sensor_errors != EXACT and self.sensor_errors not in PROFILES:
            raise TuneConditionsError(f"unknown sensor-error profile '{self.sensor_errors}': use {EXACT} or "
                                      f"{', '.join(PROFILES)}")
        if self.law_bias_time_s:
            self.simulation_inputs(0)  # the ECU's calibration checks the blocker's time (ControllerError)

    def record(self) -> dict[str, object]:
        """The entries ``tuned_laws.json`` carries."""
        return {"sensor_errors": self.sensor_errors, "law_bias_time_s": self.law_bias_time_s}

    def describe(self) -> str:
        """In words, for the command's summary ('' when exact and without the blocker)."""
        parts = [] if self.sensor_errors == EXACT else [f"the {self.sensor_errors} sensor errors"]
        if self.law_bias_time_s:
            parts.append(f"the law's DC blocker at {self.law_bias_time_s:g} s")
        return " and ".join(parts)

    def simulation_inputs(self, k: int):
        """``(sensor_errors, cal)`` for :func:`rig.comfort.runs.simulate` on scenario ``k`` of the set."""
        from dataclasses import replace

        from ecu.calibration import EcuCalibration
        from rig.sensor.set_eval import scenario_errors

        cal = replace(EcuCalibration(), law_bias_time_s=self.law_bias_time_s) if self.law_bias_time_s else None
        return scenario_errors(self.sensor_errors, k), cal


EXACT_RUNS = RunConditions()
"""Exact sensors, no blocker: what every search ran under before the conditions were an option."""


def folder_conditions(doc: dict | None, runs_file: Path) -> RunConditions | None:
    """The conditions a run folder's runs were made under: from its ``tuned_laws.json`` (``doc``), exact for
    runs from before they were recorded, None for a folder with no runs yet."""
    if doc is not None and "sensor_errors" in doc:
        return RunConditions(str(doc["sensor_errors"]), float(doc.get("law_bias_time_s", 0.0)))
    if doc is not None or (runs_file.exists() and runs_file.stat().st_size > 0):
        return RunConditions()
    return None


def check_folder(doc: dict | None, runs_file: Path, wanted: RunConditions) -> None:
    """Refuse to add runs under ``wanted`` to a folder whose runs were made under other conditions."""
    have = folder_conditions(doc, runs_file)
    if have is not None and have != wanted:
        raise TuneConditionsError(
            f"{runs_file.parent} holds runs made with {have.describe() or 'exact sensors'}, not with "
            f"{wanted.describe() or 'exact sensors'}: use another --out")


def read_doc(path: Path) -> dict | None:
    """``tuned_laws.json`` as a dict, None where there is none."""
    return json.loads(path.read_text()) if path.exists() else None
