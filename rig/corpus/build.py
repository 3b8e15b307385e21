"""``rig corpus``: draw N scenarios, simulate them on dask.distributed, keep a resumable manifest.

Layout of ``DIR``: ``scenarios/00000.parquet`` .. one file per scenario, and ``manifest.json`` with
the corpus's seed, the distribution's version, the duration, and per finished scenario its spec
(everything needed to run it again), file, row count and content hash. The manifest is rewritten
atomically after every finished scenario, so a corpus stopped at any moment (Ctrl-C, a lost
worker) resumes where it stopped: scenarios in the manifest whose file is there are not run again.
A larger ``--scenarios`` extends a corpus; the same seed gives the same corpus, bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.atomic_io import atomic_path
from rig.corpus.distribution import VERSION, draw_scenario
from rig.errors import RigError

MANIFEST = "manifest.json"
SCENARIO_DIR = "scenarios"


class CorpusError(RigError, ValueError):
    """The folder holds another corpus (other seed, duration or distribution); one line for the user."""


@dataclass(frozen=True)
class CorpusOptions:
    out: Path
    scenarios: int
    seed: int = 0
    duration_s: float = 20.0
    scheduler: str | None = None
    workers: int = 2
    sensor: Path | None = None
    """A virtual-sensor model: the law draws run on its estimates instead of the oracle's (see runner.run_draw)."""
    distribution: int = VERSION
    """Which of the documented distributions the scenarios are drawn from (rig/corpus/distribution.py)."""


def file_name(index: int) -> str:
    return f"{SCENARIO_DIR}/{index:05d}.parquet"


def _laws() -> tuple[str, ...]:
    from ecu.controllers import controller_names

    return tuple(n for n in controller_names() if n != "passive")


def sensor_identity(model: Path | None) -> dict[str, str] | None:
    """What the manifest keeps of the in-loop sensor: its file name and SHA-256 (a resume needs the same one).

    A manifest written before the option existed has no ``sensor`` key and reads as None: an oracle corpus.
    """
    if model is None:
        return None
    import hashlib

    from ecu.virtual_sensor import VirtualSensor

    VirtualSensor.load(model)  # a model the ECU cannot run is refused here, in one line, not on every worker
    files = sorted(model.glob("*.onnx")) if model.is_dir() else [model]
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()
    return {"file": files[0].name if len(files) == 1 else model.name, "sha256": digest}


def _describe(key: str, value: Any) -> str:
    if key == "sensor":
        return "the oracle" if value is None else f"{value.get('file')} (SHA-256 {str(value.get('sha256'))[:12]})"
    return json.dumps(value)


def head_differences(theirs: dict[str, Any], head: dict[str, Any]) -> list[str]:
    """What differs between a folder's corpus and the one asked for, readable (the sensor by its SHA-256 only:
    a model folder and its ONNX file are the same model)."""
    out = []
    for key, want in head.items():
        have = theirs.get(key)
        if key == "sensor":  # by content: a model's folder and its ONNX file are one model
            have_id, want_id = ((v or {}).get("sha256") for v in (have, want))
            same = have_id == want_id
        else:
            same = have == want
        if not same:
            out.append(f"{key} {_describe(key, have)}, asked for {_describe(key, want)}")
    return out


def read_manifest(out: Path) -> dict[str, Any] | None:
    path = out / MANIFEST
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise CorpusError(f"{path}: not a corpus manifest (broken JSON); use another --out") from None


def _write_manifest(out: Path, head: dict[str, Any], done: dict[int, dict[str, Any]]) -> None:
    doc = head | {"scenarios": [done[i] for i in sorted(done)]}
    with atomic_path(out / MANIFEST) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")


def build_corpus(opt: CorpusOptions, progress: Callable[[int, int, dict[str, Any]], None] | None = None,
                 should_stop: Callable[[], bool] = lambda: False) -> dict[str, Any]:
    """Run every scenario of the corpus not yet in ``opt.out``; returns the manifest."""
    from dask.distributed import as_completed

    from rig.corpus.runner import write_draw
    from rig.dist.cluster import dask_client

    out = opt.out
    head = {"version": opt.distribution, "seed": opt.seed, "duration_s": opt.duration_s, "laws": list(_laws()),
            "sensor": sensor_identity(opt.sensor)}
    old = read_manifest(out)
    if old is not None:
        differences = head_differences({k: old.get(k) for k in head}, head)
        if differences:
            raise CorpusError(f"{out} holds another corpus ({'; '.join(differences)}); "
                              "use another --out or the same --seed, --duration, --sensor and --distribution")
    (out / SCENARIO_DIR).mkdir(parents=True, exist_ok=True)
    done = {int(s["index"]): s for s in (old or {}).get("scenarios", [])
            if s.get("failed") or (out / s["file"]).is_file()}
    todo = [i for i in range(opt.scenarios) if i not in done]
    total = len(done) + len(todo)
    if not todo:
        _write_manifest(out, head, done)
        return head | {"scenarios": [done[i] for i in sorted(done)]}
    laws = tuple(head["laws"])
    with dask_client(opt.scheduler, opt.workers) as client:
        sensor = None if opt.sensor is None else str(opt.sensor.resolve())
        draws = [draw_scenario(opt.seed, i, opt.duration_s, laws, opt.distribution) for i in todo]
        futures = [client.submit(write_draw, d, str(out), file_name(d.index), sensor, pure=False) for d in draws]
        try:
            for fut in as_completed(futures):
                row = fut.result()
                done[int(row["index"])] = row
                _write_manifest(out, head, done)
                if progress:
                    progress(len(done), total, row)
                if should_stop():
                    break
        finally:
            for fut in futures:
                fut.cancel()
            _write_manifest(out, head, done)
    return head | {"scenarios": [done[i] for i in sorted(done)]}
