"""One FMPy drive of an FMU, in a process of its own: ``python tests/fmu_drive.py JOB.json``.

The job names the FMU, its inputs and the value rows, the outputs to read after each step, the
communication step and parameters; the rows go to the job's ``out`` as .npy. tests/fmu_factory.py
``drive`` writes the job and reads the result (why a process each: its docstring).
"""

from __future__ import annotations

import json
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


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from plant.fmu.teardown import end_without_teardown as _exit  # the wrapper's teardown can abort (docs/fmi.md)

    spec = json.loads(Path(sys.argv[1]).read_text())
    try:
        rows = run(spec)
    except Exception as exc:  # the test reads this line
        sys.stdout.flush()
        print(f"{type(exc).__name__}: {' '.join(str(exc).split())}", file=sys.stderr)
        _exit(1)
    np.save(spec["out"], rows)
    _exit(0)
