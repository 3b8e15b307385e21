"""Several corpus-trained sensors as one ONNX graph that outputs the mean of their estimates.

    python -m rig.sensor.ensemble A.onnx B.onnx [...] --out C.onnx [--corpus DIR --seed S]

Why: two networks of the same family trained on different corpora (different roads, speeds and
damper states) make partly different errors, and their mean is closer to the truth than either
(docs/virtual-sensor.md has the figures). One graph, because the ECU runs one session per cycle and
feeds it one input row: the members share the input (the same names, window and cycle), each runs on
it, and an ONNX ``Mean`` node averages their four outputs. What the ECU feeds back (the wheelbase
preview) is then the mean too, as it must be.

The metadata is what the ECU's guard and the evaluation's ``in_sample`` column need of the whole:
the training scenarios are the union of the members' (a scenario any member saw is in-sample), the
training domain the intersection (the mean is trusted only where every member is: the speed range
and each input's quantile range narrowed to what all share, the damper policies all saw). The
members' agreement limits do not carry over: ``--corpus`` measures the ensemble's own
(rig/sensor/guard_limit.py) on scenarios no member was trained on. On a corpus none of them saw (a
member's metadata lists its training scenarios) that is every scenario of it; on the corpus one member
was trained on, that member's validation tenth (``--seed``: its training seed), which the others never
saw. Members trained on one corpus (two training seeds, say) have each seen the other's validation
scenarios, so there the tool refuses and asks for a fresh corpus (``rig corpus --seed`` of another
seed; about 300 scenarios match the 299 a member's own limit is measured on). Without ``--corpus`` the
file has no limit and the guard uses its default.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ecu.derived_inputs import FILTER_ACCEL_STD_KEY, filter_calibration
from ecu.errors import ModelError
from rig.errors import RigError

SHARED_KEYS = ("input_names", "input_units", "output_names", "window", "cycle_s", "residual_of")
"""Metadata every member must have alike: otherwise they do not read the same inputs or mean the same outputs."""
MEMBERS_KEY = "ensemble_members"


def _load(path: Path):  # -> onnx.ModelProto
    import onnx

    if not path.is_file():
        raise RigError(f"{path}: model file not found")
    try:
        return onnx.load(str(path))
    except Exception as exc:  # onnx raises protobuf's DecodeError and others for a file that is not a model
        raise RigError(f"{path}: not an ONNX model ({type(exc).__name__})") from None


def _meta(model) -> dict[str, str]:
    return {p.key: p.value for p in model.metadata_props}


def _check_members(paths: Sequence[Path], models: list, metas: list[dict[str, str]]) -> None:
    if len(models) < 2:
        raise RigError("an ensemble needs at least two models")
    for path, model, meta in zip(paths, models, metas, strict=True):
        ins = [i.name for i in model.graph.input]
        outs = [o.name for o in model.graph.output]
        if ins != ["features"] or outs != ["zu_dot"]:
            raise RigError(f"{path}: only stateless models (input 'features', output 'zu_dot') can be averaged; "
                           f"it has inputs {ins} and outputs {outs}")
        if "training_domain" not in meta:
            raise RigError(f"{path}: no training_domain in its metadata; average corpus-trained models (rig train "
                           "--corpus)")
    for key in SHARED_KEYS:
        values = {m.get(key) for m in metas}
        if len(values) > 1:
            raise RigError(f"the models differ in their metadata '{key}' ({' / '.join(sorted(map(str, values)))}); "
                           "average models of one family trained with the same inputs and window")
    try:
        filters = {filter_calibration(m, p).accel_std_mps2 for p, m in zip(paths, metas, strict=True)}
    except ModelError as exc:
        raise RigError(str(exc)) from None
    if len(filters) > 1:  # one input row feeds every member: each would need its own filter
        raise RigError(f"the models read quarter-car filters with different noise models ({FILTER_ACCEL_STD_KEY} "
                       f"{' / '.join(f'{v:g}' for v in sorted(filters))} m/s^2); average models trained with the same "
                       "filter")
    noise = {json.loads(m["training_domain"]).get("noise_profile") for m in metas}
    if len(noise) > 1:
        raise RigError(f"the models were trained with different sensor errors ({', '.join(sorted(map(str, noise)))})")


def intersect_domains(domains: Sequence[dict]) -> dict:
    """The training domain all members share: ranges narrowed to their overlap, policies all of them saw."""
    out = {k: v for k, v in domains[0].items() if k != "agreement_abs_limit_mps"}
    speeds = [d.get("speed_mps") for d in domains]
    if all(s is not None for s in speeds):
        out["speed_mps"] = [max(s[0] for s in speeds), min(s[1] for s in speeds)]
    names = set.intersection(*(set(d.get("input_quantiles", {})) for d in domains))
    out["input_quantiles"] = {n: [max(d["input_quantiles"][n][0] for d in domains),
                                  min(d["input_quantiles"][n][1] for d in domains)]
                              for n in domains[0].get("input_quantiles", {}) if n in names}
    out["policies"] = sorted(set.intersection(*(set(d.get("policies", [])) for d in domains)))
    return out


def merge_metadata(paths: Sequence[Path], metas: Sequence[dict[str, str]]) -> dict[str, str]:
    """The ensemble's metadata: the shared keys as they are, the provenance united, the domain intersected."""
    out = {k: metas[0][k] for k in SHARED_KEYS if k in metas[0]}
    seen, scenarios = set(), []
    for m in metas:
        for s in json.loads(m.get("training_scenarios", "[]")):
            key = (s["road"], float(s["speed_kmh"]))
            if key not in seen:
                seen.add(key)
                scenarios.append(s)
    out["training_scenarios"] = json.dumps(scenarios)
    out["training_families"] = json.dumps(sorted(set().union(*(json.loads(m.get("training_families", "[]"))
                                                               for m in metas))))
    out["training_policies"] = json.dumps(sorted(set().union(*(json.loads(m.get("training_policies", "[]"))
                                                               for m in metas))))
    out["training_domain"] = json.dumps(intersect_domains([json.loads(m["training_domain"]) for m in metas]))
    if any(FILTER_ACCEL_STD_KEY in m for m in metas):  # the members' filters are one (_check_members)
        out[FILTER_ACCEL_STD_KEY] = repr(filter_calibration(metas[0]).accel_std_mps2)
    for key in ("model", "training_source", "validation", "loss", "training_preview_noise", "training_stride"):
        if len({m.get(key) for m in metas}) == 1 and key in metas[0]:
            out[key] = metas[0][key]
    out["architecture"] = json.dumps({"mean_of": [json.loads(m.get("architecture", "null")) for m in metas]})
    out[MEMBERS_KEY] = json.dumps([{"file": p.name, "sha256": hashlib.sha256(p.read_bytes()).hexdigest(),
                                    "val_rmse_mps": float(m["val_rmse_mps"]) if "val_rmse_mps" in m else None,
                                    "training_scenarios": len(json.loads(m.get("training_scenarios", "[]")))}
                                   for p, m in zip(paths, metas, strict=True)])
    return out


def ensemble_model(paths: Sequence[str | Path]):  # -> onnx.ModelProto
    """One graph: every member on the shared input ``features``, the mean of their ``zu_dot`` as ``zu_dot``."""
    import onnx
    from onnx import helper

    from ecu.model_file import side_by_side

    files = [Path(p) for p in paths]
    models = [_load(f) for f in files]
    metas = [_meta(m) for m in models]
    _check_members(files, models, metas)
    opset = max(o.version for m in models for o in m.opset_import if o.domain in ("", "ai.onnx"))
    graph = side_by_side(models, "m", "Mean", "virtual_sensor_ensemble", models[0].graph.output[0])
    merged = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)],
                               producer_name=models[0].producer_name or "suspension-vecu")
    merged.ir_version = max(m.ir_version for m in models)
    helper.set_model_props(merged, merge_metadata(files, metas))
    onnx.checker.check_model(merged)
    return merged


def write_ensemble(paths: Sequence[str | Path], out: str | Path, corpus: str | Path | None = None,
                   seed: int = 0) -> float | None:
    """Write the ensemble to ``out``; with ``corpus``, measure and write its agreement limit on that corpus's
    scenarios no member was trained on (:func:`unseen_scenarios`) and return it [m/s]. ``out`` appears only
    when both are done (a temporary file beside it until then), so an interrupted run leaves no file without
    its limit."""
    import onnx

    from common.atomic_io import atomic_path

    model = ensemble_model(paths)
    with atomic_path(out) as tmp:
        onnx.save(model, tmp)
        if corpus is None:
            return None
        from rig.sensor.guard_limit import limit_from_excess, validation_excess, write_limit

        ids = unseen_scenarios(paths, corpus, seed)
        limit = limit_from_excess(validation_excess(tmp, corpus, ids))
        write_limit(tmp, limit)
    return limit


def unseen_scenarios(paths: Sequence[str | Path], corpus: str | Path, seed: int = 0) -> list[int]:
    """The indices of ``corpus``'s scenarios that no member was trained on (see the module's docstring).

    Every usable scenario when no member lists one of them among its training scenarios; the validation
    tenth for training ``seed`` when exactly one member does; a :class:`RigError` when several do.
    """
    import numpy as np

    from rig.sensor.corpus_data import finished_scenarios, split_by_scenario
    from rig.sensor.guard_limit import corpus_ids

    sid = corpus_ids(corpus)
    if sid.size == 0:
        raise RigError(f"{corpus}: no usable scenario to measure the agreement limit on")
    specs = {int(s["index"]): (s["spec"]["road"], float(s["spec"]["speed_kmh"]))
             for s in finished_scenarios(Path(corpus))}
    here = {specs[int(i)] for i in sid}
    trained_here: dict[str, str] = {}  # content hash -> file name: the same file twice is one training
    for p in paths:
        meta = _meta(_load(Path(p)))
        if here & {(s["road"], float(s["speed_kmh"])) for s in json.loads(meta.get("training_scenarios", "[]"))}:
            trained_here.setdefault(hashlib.sha256(Path(p).read_bytes()).hexdigest(), str(p))
    if not trained_here:
        return sid.tolist()
    if len(trained_here) > 1:
        names = ", ".join(trained_here.values())
        raise RigError(f"{corpus}: members {names} were all trained on it, so each has seen the others' "
                       "validation scenarios; measure the limit on a corpus none of them saw "
                       "(rig corpus --out NEW --scenarios 300 --seed S, with a seed of its own)")
    return np.unique(sid[split_by_scenario(sid, seed)]).tolist()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rig.sensor.ensemble", description=__doc__.split("\n")[0])
    ap.add_argument("models", nargs="+", help="corpus-trained ONNX models of one family (two or more)")
    ap.add_argument("--out", required=True, help="the ensemble's ONNX file to write")
    ap.add_argument("--corpus", help="measure the guard's agreement limit on this corpus's scenarios that no member "
                                     "was trained on: all of them on a corpus none saw, the validation tenth on "
                                     "the one a single member was trained on (members of one corpus: refused)")
    ap.add_argument("--seed", type=int, default=0,
                    help="the training seed of the member trained on --corpus (picks its validation scenarios)")
    args = ap.parse_args(argv)
    try:
        limit = write_ensemble(args.models, args.out, args.corpus, args.seed)
    except (RigError, OSError) as exc:
        print(f"ensemble: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: the mean of {len(args.models)} models"
          + (f"; agreement limit {limit:.3f} m/s written to its training_domain" if limit is not None else
             "; no agreement limit (give --corpus to measure one)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
