"""What a virtual sensor was trained on, and whether an evaluation is in-sample.

Why: a sensor scored on the roads it was trained on flatters itself (the thesis's random split
does this by construction). Every model the rig exports carries, in its ONNX metadata,
``training_scenarios`` (a JSON list of ``{"road": SPEC, "speed_kmh": V}``) and
``training_families``. An evaluation of a model on a road whose realisation is among its training
roads, at any speed, is in-sample: the same surface at another speed is still a surface it has
seen. Roads are compared by realisation: the family plus every parameter with its default filled
in, so ``fatigue`` and ``fatigue:seed=8608`` are the same road and ``fatigue:seed=205`` is
another. A model without these metadata has an unknown provenance and counts as in-sample.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from dbc.vocabulary import CORNERS


def road_realisation(spec: str) -> str:
    """A canonical name of the surface a road spec makes (family and all parameters), or the file path."""
    from plant.roads import registry  # noqa: F401  (registers the families)
    from plant.roads.spec import parse_road_spec

    parsed = parse_road_spec(spec)
    if parsed.family is None:
        return str(Path(parsed.path).resolve())
    values = parsed.family.parameters() | dict(parsed.values)
    return parsed.family.name + ":" + ",".join(f"{k}={values[k]!r}" for k in sorted(values))


@dataclass(frozen=True)
class TrainingSet:
    """The roads a model was trained on (``None``: the model does not say)."""

    roads: frozenset[str] | None
    families: frozenset[str] | None

    def covers(self, road: str) -> bool:
        """True if ``road`` is in-sample for this model (or its provenance is unknown)."""
        return self.roads is None or road_realisation(road) in self.roads


def metadata_entries(scenarios: list[dict], manifest: dict | None = None) -> dict[str, str]:
    """The ONNX metadata entries that record a training set of ``{"road", "speed_kmh"}`` scenarios; with the
    thesis dataset's ``manifest``, also the damper policy it was collected under (``training_policies``:
    ``passive``, or ``law`` for a dataset collected under a semi-active law), which the ECU's guard checks."""
    fams = sorted({s["road"].split(":")[0] for s in scenarios})
    out = {"training_scenarios": json.dumps([{"road": s["road"], "speed_kmh": float(s["speed_kmh"])}
                                             for s in scenarios]),
           "training_families": json.dumps(fams)}
    if manifest is not None and isinstance(manifest.get("spec"), dict):
        out["training_policies"] = json.dumps(["law" if manifest["spec"].get("controller") else "passive"])
    return out


def _files(model: str | Path) -> list[Path]:
    p = Path(model)
    if p.is_file():
        return [p]
    one = sorted(p.glob("*.onnx"))
    return [f for f in one if any(f.name.endswith(f"{c}.onnx") for c in CORNERS)] or one


def training_set(model: str | Path) -> TrainingSet:
    """The union of the training roads of a model's files (a folder of four corners, or one file)."""
    import onnxruntime as ort

    roads: set[str] = set()
    fams: set[str] = set()
    files = _files(model)
    if not files:
        return TrainingSet(None, None)
    for f in files:
        meta = ort.InferenceSession(str(f), providers=["CPUExecutionProvider"]).get_modelmeta().custom_metadata_map
        if "training_scenarios" not in meta:
            return TrainingSet(None, None)
        roads |= {road_realisation(s["road"]) for s in json.loads(meta["training_scenarios"])}
        fams |= set(json.loads(meta.get("training_families", "[]")))
    return TrainingSet(frozenset(roads), frozenset(fams))
