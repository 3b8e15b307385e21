"""One FMPy drive of an FMU, in a process of its own: ``python tests/fmu_drive.py JOB.json``.

The job names the FMU, its inputs and the value rows, the outputs to read after each step, the
communication step and parameters; the rows go to the job's ``out`` as .npy. tests/fmu_factory.py
``drive`` writes the job and reads the result (why a process each: its docstring).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np


def run(job: dict) -> np.ndarray:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmu, step_s = job["fmu"], float(job["step_s"])
    md = read_model_description(fmu, validate=True)
    vr = {v.name: v for v in md.modelVariables}
    unzipped = extract(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="test")
    slave.instantiate(loggingOn=True)
    try:
        slave.setupExperiment(startTime=0.0)
        for name, value in job["parameters"].items():
            setter = {"Real": slave.setReal, "Integer": slave.setInteger, "String": slave.setString}[vr[name].type]
            setter([vr[name].valueReference], [value])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        in_vr = [vr[n].valueReference for n in job["inputs"]]
        out_vr = [vr[n].valueReference for n in job["outputs"]]
        rows = []
        for k, row in enumerate(job["values"]):
            slave.setReal(in_vr, [float(v) for v in row])
            slave.doStep(currentCommunicationPoint=k * step_s, communicationStepSize=step_s)
            rows.append(slave.getReal(out_vr))
        slave.terminate()
        return np.array(rows)
    finally:
        slave.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


def _exit(code: int) -> None:
    """End without the interpreter's teardown, once every result is written and flushed.

    The teardown of a process that hosted PythonFMU 0.7.0's wrapper can find a corrupt heap and abort
    ("corrupted double-linked list", SIGABRT): measured on 2026-12-18 in each of seven pytest runs of
    tests/test_fmu_export.py (one to four drives each), in 8 of 8 standalone drives with a cold numba cache,
    in 0 of 16 with a warm one; always after the last FMI call had returned and the rows were saved. These
    tests check what the FMU computes; the crash at exit is the wrapper's (docs/fmi.md).
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    spec = json.loads(Path(sys.argv[1]).read_text())
    try:
        rows = run(spec)
    except Exception as exc:  # the test reads this line
        sys.stdout.flush()
        print(f"{type(exc).__name__}: {' '.join(str(exc).split())}", file=sys.stderr)
        _exit(1)
    np.save(spec["out"], rows)
    _exit(0)
