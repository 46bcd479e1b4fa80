"""Runs through the plant's FMU instead of in-process (``flexfmu sweep --via fmu``), as a
team that has only the FMU would make them: fmpy steps it, the scene's PID (if any) is
closed outside it at its period, and every output and input is recorded at each step."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..sim.pid import DiscretePID

VARIABLE = ("controller.", "output.")   # what a run through the FMU can vary: the plant is fixed

_extracted: dict = {}                   # this process's unzipped FMUs: .fmu path -> folder


def check_variable(study) -> None:
    fixed = [k for k in [*study.parameters, *study.fixed] if not k.startswith(VARIABLE)]
    if fixed:
        raise InputError("through the FMU only the controller and the output can vary (the "
                         "FMU fixes the plant); run in-process to vary these", where=study.file,
                         field="parameters", value=fixed)


def run_fmu(fmu: str, scene) -> tuple[np.ndarray, dict]:
    """(t, name -> values) of the scene's run through ``fmu``: communication steps of the
    controller's period (or of the output interval), the inputs held over each."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    if fmu not in _extracted:
        _extracted[fmu] = extract(fmu, unzipdir=tempfile.mkdtemp(prefix="flexfmu-fmu-"))
    md = read_model_description(_extracted[fmu])
    variables = {v.name: v.valueReference for v in md.modelVariables
                 if v.causality in ("input", "output")}
    names, refs = list(variables), list(variables.values())
    ctrl = scene.controller
    h = ctrl.period if ctrl is not None else scene.output.interval
    n = int(round(scene.output.end_time / h))
    pid = DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, ctrl.period, ctrl.reference) if ctrl else None
    slave = FMU2Slave(guid=md.guid, unzipDirectory=_extracted[fmu],
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="study")
    rows = np.zeros((n + 1, len(names)))
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        for name, value in scene.inputs.items():
            slave.setReal([variables[name]], [value])
        slave.exitInitializationMode()
        for k in range(n + 1):
            if pid is not None:
                measured = slave.getReal([variables[ctrl.sensor]])[0]
                slave.setReal([variables[ctrl.output]], [pid.update(measured)])
            rows[k] = slave.getReal(refs)
            if k < n:
                slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.arange(n + 1) * h, {name: rows[:, j] for j, name in enumerate(names)}
