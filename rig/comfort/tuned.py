"""The tuned settings an evaluation uses: every law's per mode, the best constant current per mode.

They come from ``rig tune`` on the ``tuning`` set (``tuned_laws.json`` from the law search,
``best_constant.json`` from ``--law constant``), shipped in ``rig/comfort/tuned/`` and read from any
folder holding both (``rig evaluate-comfort --tuned DIR``). The files also list the scenarios they
were tuned on, so a row scored on one of them is marked in-sample. The proposed system of a mode
is the virtual sensor with the law that scored best on the tuning set among those meeting the
mode's limits there: chosen before the held-out set is run, never after.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ecu.law_domain import domain_of_speeds
from rig.comfort.limits import MODES
from rig.errors import RigError
from rig.sensor.provenance import road_realisation

SHIPPED_TUNED = Path(__file__).resolve().parent / "tuned"


class TunedFileError(RigError, ValueError):
    """A tuned-settings folder that is missing a file or holds something else (one line for the user)."""


@dataclass(frozen=True)
class Tuned:
    """Per law and mode its parameters and tuning-set score; per mode the best constant current."""

    laws: dict[str, dict[str, dict]]
    """law -> mode -> {"params", "aw_change_pct_mean", "meets_limits", ...} as tuned_laws.json holds."""
    constant_a: dict[str, float | None]
    """mode -> the best constant current [A] (None: no constant met the mode's limits)."""
    tuned_on: frozenset[tuple[str, float]]
    """(road realisation, speed) of every scenario the settings were tuned on."""
    set_name: str

    speeds_kmh: tuple[float, ...] = ()
    """The speeds of the scenarios the settings were tuned at."""

    def params(self, law: str, mode: str) -> dict[str, float]:
        """The law's setting for ``mode`` with its speed domain, the tuning speeds (ecu/law_domain.py): outside
        them the ECU holds the damper's own passive-equivalent setting."""
        return {**self.laws[law][mode]["params"], **domain_of_speeds(self.speeds_kmh).as_params()}

    def proposed_law(self, mode: str) -> str:
        """The best law of ``mode`` on the tuning set: fewest scenarios breaking the limits (the search's own
        ranking), then the lowest mean a_w change."""
        def rank(law: str) -> tuple[int, float]:
            r = self.laws[law][mode]
            return r.get("scenarios_breaking", 0 if r["meets_limits"] else 1), r["aw_change_pct_mean"]

        return min(self.laws, key=rank)

    def covers(self, road: str, speed_kmh: float) -> bool:
        """True if this scenario was one the settings were tuned on."""
        return (road_realisation(road), round(float(speed_kmh), 3)) in self.tuned_on


def _read(path: Path) -> dict:
    if not path.is_file():
        raise TunedFileError(f"{path}: not found; write it with 'rig tune --set tuning --out {path.parent}' "
                             f"({'--law constant' if path.name == 'best_constant.json' else '--law all'})")
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise TunedFileError(f"{path}: not a readable JSON file ({exc})") from None


def load_tuned(folder: str | Path = SHIPPED_TUNED) -> Tuned:
    """Read ``tuned_laws.json`` and ``best_constant.json`` from ``folder``."""
    folder = Path(folder)
    laws_doc = _read(folder / "tuned_laws.json")
    const_doc = _read(folder / "best_constant.json")
    try:
        laws = laws_doc["laws"]
        missing = [f"{law}/{mode}" for law in laws for mode in MODES if mode not in laws[law]]
        if missing:
            raise TunedFileError(f"{folder / 'tuned_laws.json'}: no setting for {', '.join(missing)}; rerun rig tune "
                                 f"with --mode {' '.join(MODES)}")
        if const_doc["set"] != laws_doc["set"]:
            raise TunedFileError(f"{folder}: the laws were tuned on the {laws_doc['set']} set, the constant current "
                                 f"on the {const_doc['set']} set; tune both on one set")
        constant = {mode: const_doc["modes"][mode]["current_a"] for mode in MODES}
        tuned_on = frozenset((road_realisation(s["road"]), round(float(s["speed_kmh"]), 3))
                             for s in laws_doc["scenarios"])
        speeds = tuple(sorted({float(s["speed_kmh"]) for s in laws_doc["scenarios"]}))
        return Tuned(laws, constant, tuned_on, str(laws_doc["set"]), speeds)
    except (KeyError, TypeError) as exc:
        raise TunedFileError(f"{folder}: tuned settings lack {exc}; write them with rig tune") from None
