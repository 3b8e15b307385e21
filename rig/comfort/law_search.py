"""``rig tune --law NAME --mode M``: every control law tuned the same way, under the mode's limits.

Why one search for all: a law tuned on a finer grid than its rivals, or against comfort alone,
wins by its tuning, not by its idea. Each law gets the same treatment: its parameters live in a
box that is the damper's whole range (front d_min and d_max within the soft and hard ends of the
valve, 1000-6000 N s/m; alpha within 0-1; the mixed law's crossover within 0.5-8 Hz), the search
starts from the box's corners and centre and then runs a compass search (Kolda, Lewis & Torczon
2003): step along each parameter both ways (a quarter of its range at first), move to the best
point that improves, halve the step when none does, stop below an eighth of the range or after
six steps (``rig tune --min-step F --max-iterations N`` searches finer; each result records both).
A point's score on a set is the mean ISO 2631 a_w change against passive-equivalent; a point that
breaks the mode's limits on any scenario is ranked below every point that meets them (by how many
scenarios it breaks, then by its score). So the search can leave any edge of a start grid. The d_max
coordinate runs from d_min (0: a constant-coefficient law) to the damper's hard end (1), so every point
is a valid setting and none is another's twin.

``--max-oracle-gap PCT`` adds one constraint of the same kind: a point whose a_w with the virtual
sensor is more than PCT % above its oracle twin's (the same law and setting fed the true wheel
velocities) on a scenario breaks there, as a limit would. Why: a law that is best only while its
velocities are exact leans on the sensor's errors where they are largest (the cleats at low speed);
with the constraint the search prefers a setting whose gain survives the estimate. The twin's runs go
to the same run file as ``oracle-<law>``.

Each (law, setting, scenario) run is one task on dask.distributed; every finished run is
appended to ``tune_runs.csv`` at once. The search is deterministic, so rerunning the same command
asks for the same points again and finds them on disk: an interrupted search resumes.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig.comfort.limits import violations
from rig.comfort.sets import EvalScenario
from rig.comfort.tune_conditions import EXACT, EXACT_RUNS, RunConditions, check_folder, read_doc
from rig.errors import RigError

SPACES: dict[str, dict[str, tuple[float, float]]] = {
    "skyhook-linear": {"alpha": (0.0, 1.0), "d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
    "skyhook-2state": {"d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
    "groundhook": {"d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
    "add": {"d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
    "hybrid": {"alpha": (0.0, 1.0), "d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
    "mixed-sh-add": {"crossover_hz": (0.5, 8.0), "d_min": (1000.0, 6000.0), "d_max": (1000.0, 6000.0)},
}
"""The box each law is searched in (front values; the rear axle scales by the law's rear_scale)."""
TUNABLE_LAWS = tuple(SPACES)
FIELDS = ("law", "params", "road", "speed_kmh", "a_w", "az_rms", "tyre_load_rms_rel", "tyre_liftoffs",
          "peak_compression_m")
REFERENCE = "passive-equivalent"
MIN_STEP = 1.0 / 8.0
"""The default smallest step of the search, as a fraction of each parameter's range."""
MAX_ITERATIONS = 6
"""The default number of compass steps (moves and halvings) after the start grid."""
ORACLE_PREFIX = "oracle-"
"""A run file's law ``oracle-<law>``: the law's oracle twin, fed the true wheel velocities."""


class TuningError(RigError, ValueError):
    """A result folder that belongs to another search (one line for the command-line user)."""


@dataclass(frozen=True)
class SearchResult:
    """The best setting of one law in one mode, and how it was found."""

    law: str
    mode: str
    params: dict[str, float]
    aw_change_pct_mean: float
    aw_change_pct_worst: float
    meets_limits: bool
    scenarios_breaking: int
    points_evaluated: int
    at_box_edge: tuple[str, ...]
    """Parameters whose final value is an end of their box: for d_min and d_max an end of the damper's
    range, for alpha an end of its definition, for the crossover an end of the 0.5-8 Hz searched."""
    oracle_gap_pct_max: float | None = None
    """With ``max_oracle_gap_pct``: the setting's largest a_w gap to its oracle twin over the set [%]."""


def _params(law: str, u: Sequence[float]) -> dict[str, float]:
    """Box coordinates in [0, 1] -> parameters. d_max's coordinate spans d_min .. the box's top, so every
    point of the box is a setting the law accepts (d_min <= d_max) and no two points are one setting."""
    p = {k: round(lo + (hi - lo) * float(x), 6) for (k, (lo, hi)), x in zip(SPACES[law].items(), u, strict=True)}
    if "d_max" in p:
        top = SPACES[law]["d_max"][1]
        p["d_max"] = round(p["d_min"] + (top - p["d_min"]) * float(u[list(SPACES[law]).index("d_max")]), 6)
    return p


def _key(law: str, params: Mapping[str, float], road: str, speed: float) -> tuple:
    return (law, json.dumps({k: round(float(v), 6) for k, v in sorted(params.items())}), road, round(float(speed), 3))


def run_point(law: str, params: Mapping[str, float], road: str, speed: float,
              conditions: RunConditions = EXACT_RUNS, k: int = 0) -> dict[str, object]:
    """One closed-loop run (the shipped virtual sensor in the loop) on scenario ``k`` of the set, under
    ``conditions`` (rig/comfort/tune_conditions.py); runs on a dask worker."""
    from rig.comfort.evaluate import score
    from rig.comfort.runs import System, passive_equivalent, simulate

    base = law.removeprefix(ORACLE_PREFIX)
    system = (passive_equivalent() if law == REFERENCE
              else System(law, base, oracle=base != law, params=dict(params)))
    errors, cal = conditions.simulation_inputs(k)
    row = score(simulate(system, road, speed, sensor_errors=errors, cal=cal), road, speed, law, None)
    return {"law": law, "params": _key(law, params, road, speed)[1], "road": road, "speed_kmh": speed,
            "a_w": row.a_w, "az_rms": row.az_rms, "tyre_load_rms_rel": row.tyre_load_rms_rel,
            "tyre_liftoffs": row.tyre_liftoffs, "peak_compression_m": row.peak_compression_m}


@dataclass(frozen=True)
class _Metrics:
    a_w: float
    tyre_load_rms_rel: float
    tyre_liftoffs: int
    peak_compression_m: float


def _metrics(row: Mapping[str, str]) -> _Metrics:
    return _Metrics(float(row["a_w"]), float(row["tyre_load_rms_rel"]), int(float(row["tyre_liftoffs"])),
                    float(row["peak_compression_m"]))


class RunCache:
    """``tune_runs.csv``: every finished run, read back on a rerun; missing runs go to dask, each under
    ``conditions`` with its scenario's position in the set (``positions``, by road and speed: the seed of its
    sensor errors)."""

    def __init__(self, path: Path, client, progress: Callable[[int, int], None] | None = None,
                 conditions: RunConditions = EXACT_RUNS,
                 positions: Mapping[tuple[str, float], int] | None = None) -> None:
        self.path = path
        self.client = client
        self.progress = progress
        self.conditions = conditions
        self.positions = dict(positions or {})
        self.rows: dict[tuple, _Metrics] = {}
        if path.exists():
            text = path.read_text()
            if text and not text.endswith("\n"):  # a run cut off mid-line by a kill: drop the fragment
                text = text[:text.rfind("\n") + 1]
                path.write_text(text)
            reader = csv.DictReader(io.StringIO(text))
            if reader.fieldnames and list(reader.fieldnames) != list(FIELDS):
                raise TuningError(f"{path} holds other runs (columns {', '.join(reader.fieldnames)}): use "
                                  "another --out")
            for r in reader:
                self.rows[(r["law"], r["params"], r["road"], round(float(r["speed_kmh"]), 3))] = _metrics(r)

    def ensure(self, jobs: Sequence[tuple[str, Mapping[str, float], str, float]]) -> None:
        """Run every job not on disk yet, appending each result as it finishes."""
        from dask.distributed import as_completed

        todo = list({_key(*j): j for j in jobs if _key(*j) not in self.rows}.values())
        if not todo:
            return
        new_file = not self.path.exists() or self.path.stat().st_size == 0
        done = 0
        futures = [self.client.submit(run_point, *j, self.conditions, self._position(j[2], j[3]), pure=False)
                   for j in todo]
        with self.path.open("w" if new_file else "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS)
            if new_file:
                w.writeheader()
                fh.flush()
            for fut in as_completed(futures):
                # the row kept in memory is the row on disk, digit for digit: a resumed search ranks the same
                row = {k: (f"{v:.9g}" if isinstance(v, float) else str(v)) for k, v in fut.result().items()}
                w.writerow(row)
                fh.flush()  # resumable: every finished run is on disk
                self.rows[(row["law"], row["params"], row["road"], round(float(row["speed_kmh"]), 3))] = _metrics(row)
                done += 1
                if self.progress:
                    self.progress(done, len(todo))

    def _position(self, road: str, speed: float) -> int:
        key = (road, round(float(speed), 3))
        if key not in self.positions and self.conditions.sensor_errors != EXACT:
            raise TuningError(f"{road} at {speed:g} km/h is not a scenario of the set: its sensor errors have no seed")
        return self.positions.get(key, 0)

    def get(self, law: str, params: Mapping[str, float], road: str, speed: float) -> _Metrics:
        return self.rows[_key(law, params, road, speed)]


def _oracle_gap_pct(law: str, params: Mapping[str, float], sc: EvalScenario, cache) -> float:
    """How much higher the setting's a_w is with the sensor than with the true velocities on ``sc`` [%]."""
    return 100.0 * (cache.get(law, params, sc.road, sc.speed_kmh).a_w
                    / cache.get(ORACLE_PREFIX + law, params, sc.road, sc.speed_kmh).a_w - 1.0)


def oracle_gaps(law: str, params: Mapping[str, float], scenarios: Sequence[EvalScenario], cache) -> list[float]:
    """:func:`_oracle_gap_pct` per scenario."""
    return [_oracle_gap_pct(law, params, sc, cache) for sc in scenarios]


def rank(law: str, params: Mapping[str, float], scenarios: Sequence[EvalScenario], cache: RunCache,
         mode: str, max_oracle_gap_pct: float | None = None) -> tuple[int, float, float]:
    """(scenarios breaking the limits, mean a_w change %, worst change %) of one setting; lower is better.
    With ``max_oracle_gap_pct`` a scenario whose gap to the oracle twin is larger breaks too."""
    changes, breaking = [], 0
    for sc in scenarios:
        ref = cache.get(REFERENCE, {}, sc.road, sc.speed_kmh)
        got = cache.get(law, params, sc.road, sc.speed_kmh)
        changes.append(100.0 * (got.a_w / ref.a_w - 1.0))
        far = max_oracle_gap_pct is not None and _oracle_gap_pct(law, params, sc, cache) > max_oracle_gap_pct
        breaking += bool(violations(got, ref, mode)) or far
    return breaking, float(np.mean(changes)), float(np.max(changes))


def search(law: str, mode: str, scenarios: Sequence[EvalScenario], cache: RunCache,
           min_step: float = MIN_STEP, max_iterations: int = MAX_ITERATIONS,
           max_oracle_gap_pct: float | None = None) -> SearchResult:
    """Corners and centre of the box, then a compass search from the best of them (``max_oracle_gap_pct``:
    the gap to the oracle twin as one more constraint, see the module's docstring)."""
    if law not in SPACES:
        raise ValueError(f"law '{law}' cannot be tuned: use one of {', '.join(SPACES)}")
    n = len(SPACES[law])
    evaluated: dict[tuple[float, ...], tuple[int, float, float]] = {}

    def evaluate(points: Sequence[tuple[float, ...]]) -> None:
        fresh = [u for u in points if u not in evaluated]
        twins = (law,) if max_oracle_gap_pct is None else (law, ORACLE_PREFIX + law)
        cache.ensure([(REFERENCE, {}, s.road, s.speed_kmh) for s in scenarios]
                     + [(name, _params(law, u), s.road, s.speed_kmh) for u in fresh for name in twins
                        for s in scenarios])
        for u in fresh:
            evaluated[u] = rank(law, _params(law, u), scenarios, cache, mode, max_oracle_gap_pct)

    start = [tuple(c) for c in itertools.product((0.0, 1.0), repeat=n)] + [tuple([0.5] * n)]
    evaluate(start)
    best = min(start, key=lambda u: evaluated[u][:2])
    step, iterations = 0.25, 0
    while step >= min_step and iterations < max_iterations:
        iterations += 1
        around = {tuple(min(1.0, max(0.0, round(best[i] + s * step * (i == j), 6))) for i in range(n))
                  for j in range(n) for s in (-1.0, 1.0)} - {best}
        evaluate(sorted(around))
        better = min(around, key=lambda u: evaluated[u][:2])
        if evaluated[better][:2] < evaluated[best][:2]:
            best = better
        else:
            step /= 2.0
    breaking, mean, worst = evaluated[best]
    params = _params(law, best)
    edges = tuple(k for k, (lo, hi) in SPACES[law].items() if params[k] in (lo, hi))
    gap = None if max_oracle_gap_pct is None else max(oracle_gaps(law, params, scenarios, cache))
    return SearchResult(law, mode, params, mean, worst, breaking == 0, breaking, len(evaluated), edges, gap)


def tune_laws(laws: Sequence[str], modes: Sequence[str], scenarios: Sequence[EvalScenario], set_name: str,
              out_dir: Path, scheduler: str | None = None, workers: int = 2,
              progress: Callable[[int, int], None] | None = None, min_step: float = MIN_STEP,
              max_iterations: int = MAX_ITERATIONS, max_oracle_gap_pct: float | None = None,
              conditions: RunConditions = EXACT_RUNS) -> dict:
    """Search every law in every mode under ``conditions``; merge the results into ``out_dir/tuned_laws.json``
    and return it."""
    from common.atomic_io import atomic_path
    from rig.dist.cluster import dask_client

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "tuned_laws.json"
    on_disk = read_doc(path)
    doc = on_disk or {}
    scen = [{"road": s.road, "speed_kmh": s.speed_kmh} for s in scenarios]
    if doc.get("scenarios", scen) != scen:
        raise TuningError(f"{path} was tuned on other scenarios (set {doc.get('set')}): use another --out")
    check_folder(on_disk, out_dir / "tune_runs.csv", conditions)
    doc.update({"set": set_name, "reference": REFERENCE, "scenarios": scen, **conditions.record()})
    with atomic_path(path) as tmp:  # the conditions on disk before the first run (check_folder reads them)
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
    positions = {(s.road, round(float(s.speed_kmh), 3)): k for k, s in enumerate(scenarios)}
    with dask_client(scheduler, workers) as client:
        cache = RunCache(out_dir / "tune_runs.csv", client, progress, conditions, positions)
        for law in laws:
            for mode in modes:
                res = search(law, mode, scenarios, cache, min_step, max_iterations, max_oracle_gap_pct)
                search_record = {"min_step": min_step, "max_iterations": max_iterations}
                if max_oracle_gap_pct is not None:
                    search_record["max_oracle_gap_pct"] = max_oracle_gap_pct
                doc.setdefault("laws", {}).setdefault(law, {})[mode] = {
                    "params": res.params, "aw_change_pct_mean": res.aw_change_pct_mean,
                    "aw_change_pct_worst": res.aw_change_pct_worst, "meets_limits": res.meets_limits,
                    "scenarios_breaking": res.scenarios_breaking, "points_evaluated": res.points_evaluated,
                    "at_box_edge": list(res.at_box_edge), "search": search_record,
                    **({} if res.oracle_gap_pct_max is None else {"oracle_gap_pct_max": res.oracle_gap_pct_max})}
                with atomic_path(path) as tmp:  # after each law and mode: nothing lost on an interrupt
                    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    return doc
