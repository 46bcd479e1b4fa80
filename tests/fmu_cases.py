"""FMU scenarios run in a fresh process each (see test_fmu.py): the pythonfmu 0.7 binary
crashes when a second instance is created in a process."""

import sys
from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))


def _slave(unzipped):
    md = read_model_description(unzipped)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def _steps(s, vr, torque, steps, h=1e-3, t0=0.0):
    out = []
    for k in range(steps):
        s.setReal([vr["motor_torque"]], [torque])
        s.doStep(t0 + k * h, h)
        out.append(s.getReal([vr["tip_x"], vr["tip_y"]]))
    return out


def closed_loop(unzipped, end):
    from pid_with_fmpy import closed_loop as run
    t, y, tau = run(unzipped, end)
    return t.tolist(), y.tolist()


def open_loop_table(unzipped, end, h):
    times = np.arange(int(round(end / h)) + 1) * h
    signal = np.array(list(zip(times, 1000 + 300 * np.sin(3 * times))),
                      dtype=[("time", float), ("motor_torque", float)])
    res = simulate_fmu(unzipped, stop_time=end, step_size=h, output_interval=h, input=signal,
                       output=["tip_x", "tip_y"])
    return res["time"].tolist(), res["tip_y"].tolist()


def state_round_trip(unzipped):
    s, vr = _slave(unzipped)
    _steps(s, vr, 800.0, 50)
    state = s.getFMUstate()
    first = _steps(s, vr, 800.0, 50, t0=0.05)
    s.setFMUstate(state)
    again = _steps(s, vr, 800.0, 50, t0=0.05)
    s.setFMUstate(s.deSerializeFMUstate(s.serializeFMUstate(state)))
    restored = _steps(s, vr, 800.0, 50, t0=0.05)
    return first, again, restored


def bad_inputs(unzipped):
    s, vr = _slave(unzipped)
    good = _steps(s, vr, 0.0, 5)[-1]
    statuses = []
    for torque, h in ((float("nan"), 1e-3), (0.0, 0.0), (0.0, -1e-3)):
        s.setReal([vr["motor_torque"]], [torque])
        try:
            s.doStep(0.005, h)
            statuses.append(0)
        except FMICallException as exc:
            statuses.append(exc.status)
    after = s.getReal([vr["tip_x"], vr["tip_y"]])
    recovered = _steps(s, vr, 0.0, 1, t0=0.005)[-1]
    try:
        _steps(s, vr, 1e6, 50, t0=0.006)
        extreme = 0
    except FMICallException as exc:
        extreme = exc.status
    final = s.getReal([vr["tip_x"], vr["tip_y"], vr["tip_z"]])
    return good, statuses, after, recovered, extreme, final


def communication_step(unzipped, h, end):
    s, vr = _slave(unzipped)
    return _steps(s, vr, 0.0, int(round(end / h)), h=h)[-1]


def reset(unzipped):
    s, vr = _slave(unzipped)
    first = _steps(s, vr, 500.0, 30)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return first, _steps(s, vr, 500.0, 30)
